/* The Slurm executor against the local pool, in the same invocation, the
 * same scenes (a small geometric scene, ~0.05 s of engine time), through
 * the real daemon over HTTP. For each executor:
 *   latency     M jobs one after the other: POST -> successful, each;
 *   throughput  N jobs POSTed at once: the rate they are handed over (for
 *               Slurm: sbatch'ed, /health slurm.submitted) and done;
 *   sweep       one sweep of S points (Slurm: one job array).
 * The overhead per job is the latency of Slurm minus that of the local pool.
 * Usage (inside tests/slurm/cluster.sh, see run.sh):
 *   bench_slurm TUMBLER [N=100] [S=50] [M=10] [PACK=10]
 * (the sweep runs a second time with PACK points an array task). */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../integration/harness.h"

typedef struct {
  double lat_mean, lat_min, lat_max;
  double post_s, handover_s, done_s; /* for the N batch, from the first POST */
  double sweep_s;
  double sbatch_calls;
} figures;

static double health_num(th_daemon *d, const char *key) {
  th_resp r;
  th_get(d, "/health", &r);
  cJSON *h = th_json(&r);
  th_resp_free(&r);
  double v = th_num(cJSON_GetObjectItemCaseSensitive(h, "slurm"), key, -1);
  cJSON_Delete(h);
  return v;
}

static int done(th_daemon *d, const char *id) {
  cJSON *j = th_wait_job(d, id, "successful,failed,dismissed", 600);
  int ok = th_str(j, "status") && strcmp(th_str(j, "status"), "successful") == 0;
  if (!ok) fprintf(stderr, "job %s: %s %s\n", id, th_str(j, "status"), th_str(j, "message"));
  cJSON_Delete(j);
  return ok;
}

static int bench(const char *bin, bool slurm, int n, int s, int m, int pack, figures *f) {
  th_daemon d;
  if (th_daemon_init(&d, bin) != 0) return -1;
  static char shared[400];
  /* The same 2 CPUs for both: 2 local workers, a 2-CPU node. */
  th_daemon_arg(&d, "--workers=2");
  th_daemon_arg(&d, "--max-queue=100000");
  if (slurm) {
    snprintf(shared, sizeof shared, "--slurm-shared-dir=%s/shared", d.dir);
    th_daemon_arg(&d, "--executor=slurm");
    th_daemon_arg(&d, shared);
    th_daemon_arg(&d, "--slurm-poll-interval=0.2");
    static char pk[32];
    snprintf(pk, sizeof pk, "--slurm-pack=%d", pack);
    th_daemon_arg(&d, pk);
  }
  if (th_daemon_start(&d) != 0) return -1;
  int rc = 0;
  char id[32];
  f->lat_min = 1e9;
  for (int i = 0; i < m; i++) {
    double t0 = th_now();
    if (th_submit(&d, th_scene_small("bench-lat", 100 + i), id, sizeof id) != 201 || !done(&d, id))
      rc = -1;
    double t = th_now() - t0;
    f->lat_mean += t / m;
    if (t < f->lat_min) f->lat_min = t;
    if (t > f->lat_max) f->lat_max = t;
  }
  double before = slurm ? health_num(&d, "submitted") : 0;
  char (*ids)[32] = calloc((size_t)n, sizeof *ids);
  double t0 = th_now();
  for (int i = 0; i < n; i++)
    if (th_submit(&d, th_scene_small("bench-n", 1000 + i), ids[i], 32) != 201) rc = -1;
  f->post_s = th_now() - t0;
  if (slurm) {
    while (health_num(&d, "submitted") < before + n && th_now() - t0 < 600) th_sleep_ms(5);
    f->handover_s = th_now() - t0;
  }
  for (int i = 0; i < n; i++)
    if (!done(&d, ids[i])) rc = -1;
  f->done_s = th_now() - t0;
  if (!slurm) f->handover_s = f->post_s; /* queued in memory at the POST */
  free(ids);
  char body[2048];
  snprintf(body, sizeof body,
           "{\"engine\":\"geometric\",\"label\":\"bench-sweep\","
           "\"container\":{\"shape\":\"circle\",\"radius\":0.1},\"fill\":{\"level\":0.3},"
           "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
           "\"rotation\":{\"direction\":\"cw\",\"revolutions\":5},\"resolution\":{\"cells\":64},"
           "\"initial\":{\"layout\":\"side_by_side\"},\"outputs\":[\"efficiency\"],\"seed\":9,"
           "\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.1,\"to\":0.6,\"step\":%.10g}}",
           0.5 / (s - 1) * (1 - 1e-9));
  t0 = th_now();
  if (th_submit(&d, body, id, sizeof id) != 201 || !done(&d, id)) rc = -1;
  f->sweep_s = th_now() - t0;
  f->sbatch_calls = slurm ? health_num(&d, "sbatch_calls") : 0;
  th_daemon_stop(&d);
  th_daemon_cleanup(&d);
  return rc;
}

/* Slurm on its own, for reference: k sbatch calls of a no-op (seconds per
 * call) and an array of s no-op tasks until all ended (seconds). */
static void slurm_alone(int k, int s, double *per_sbatch, double *array_s) {
  char cmd[512];
  double t0 = th_now();
  for (int i = 0; i < k; i++)
    if (system("sbatch --parsable -o /dev/null --mem=10M --time=1 --job-name=ref-one --wrap true"
               " >/dev/null") != 0)
      fprintf(stderr, "sbatch failed\n");
  *per_sbatch = (th_now() - t0) / k;
  /* Let those end before the array starts. */
  while (system("test -z \"$(squeue -h -n ref-one -t PD,R,CG -o %i | head -1)\"") != 0) th_sleep_ms(100);
  snprintf(cmd, sizeof cmd,
           "sbatch --parsable -o /dev/null --mem=10M --time=1 --job-name=ref-array"
           " --array=0-%d --wrap true >/dev/null", s - 1);
  t0 = th_now();
  if (system(cmd) != 0) fprintf(stderr, "sbatch --array failed\n");
  while (system("test -z \"$(squeue -h -n ref-array -t PD,R,CG -o %i | head -1)\"") != 0) th_sleep_ms(100);
  *array_s = th_now() - t0;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  int n = argc > 2 ? atoi(argv[2]) : 100;
  int s = argc > 3 ? atoi(argv[3]) : 50;
  int m = argc > 4 ? atoi(argv[4]) : 10;
  int pack = argc > 5 ? atoi(argv[5]) : 10;
  figures loc = {0}, sl = {0}, sp = {0};
  if (bench(argv[1], false, n, s, m, 1, &loc) != 0) fprintf(stderr, "local: errors\n");
  if (bench(argv[1], true, n, s, m, 1, &sl) != 0) fprintf(stderr, "slurm: errors\n");
  /* The sweep again with `pack` points an array task. */
  if (bench(argv[1], true, 0, s, 0, pack, &sp) != 0) fprintf(stderr, "slurm pack: errors\n");
  double per_sbatch = 0, noop_array = 0;
  slurm_alone(20, s, &per_sbatch, &noop_array);
  printf("\n%d single jobs, a sweep of %d points, %d sequential jobs; small geometric scene\n",
         n, s, m);
  printf("| figure | local | slurm | slurm / local |\n|---|---:|---:|---:|\n");
  printf("| latency POST -> successful, mean s (min..max) | %.3f (%.3f..%.3f) | %.3f (%.3f..%.3f) | %.1f |\n",
         loc.lat_mean, loc.lat_min, loc.lat_max, sl.lat_mean, sl.lat_min, sl.lat_max,
         sl.lat_mean / loc.lat_mean);
  printf("| overhead per job (latency - local latency), s | 0 | %.3f | |\n",
         sl.lat_mean - loc.lat_mean);
  printf("| %d POSTs, s | %.3f | %.3f | %.2f |\n", n, loc.post_s, sl.post_s, sl.post_s / loc.post_s);
  printf("| handed over (queued / sbatch'ed), jobs/s | %.0f | %.1f | %.3f |\n", n / loc.handover_s,
         n / sl.handover_s, loc.handover_s / sl.handover_s);
  printf("| %d jobs done, jobs/s | %.1f | %.1f | %.3f |\n", n, n / loc.done_s, n / sl.done_s,
         loc.done_s / sl.done_s);
  printf("| sweep of %d points done, s | %.2f | %.2f | %.2f |\n", s, loc.sweep_s, sl.sweep_s,
         sl.sweep_s / loc.sweep_s);
  printf("| sweep of %d points, slurm-pack %d (%d tasks), s | %.2f | %.2f | %.2f |\n", s, pack,
         (s + pack - 1) / pack, loc.sweep_s, sp.sweep_s, sp.sweep_s / loc.sweep_s);
  printf("| Slurm alone: one sbatch of a no-op, s | | %.3f | |\n", per_sbatch);
  printf("| Slurm alone: array of %d no-op tasks done, s | | %.2f | |\n", s, noop_array);
  printf("| tumbler's cost per sweep point over Slurm's own, s | | %.3f | |\n",
         (sl.sweep_s - noop_array) / s);
  printf("| tumbler's cost per single job handed over, over one sbatch, s | | %.3f | |\n",
         sl.handover_s / n - per_sbatch);
  printf("| sbatch calls in all (%d + %d singles, 1 sweep) | | %.0f | |\n", m, n, sl.sbatch_calls);
  return 0;
}
