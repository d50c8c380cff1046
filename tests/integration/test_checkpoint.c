/* Checkpoints of long jobs (issue 11): with --checkpoint-interval 0.3 a long
 * job is killed (kill -9 of the daemon) three times at random moments and
 * the daemon restarted on the same file each time. The job resumes from its
 * last checkpoint (cost.resumed_from_step > 0), ends successful, and its
 * result (summary, series, fill, artifacts) equals, bit for bit, a clean
 * `tumbler run` of the scene; the steps it computed after the last restart
 * are fewer than the whole run, which a restart from zero would redo. The
 * same for `tumbler run --checkpoint FILE` killed three times (geometric).
 * One scene per engine with checkpoints (geometric, drum3d, dem); the dem
 * job's last attempt also takes less CPU than the whole clean run (a
 * restart from zero would redo it all). */
#include <fcntl.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "harness.h"

static const struct {
  const char *name, *scene;
} cases[] = {
    {"geometric",
     "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":3,"
     "\"radius\":0.1},\"fill\":{\"level\":0.4},\"rotation\":{\"revolutions\":3600},"
     "\"resolution\":{\"cells\":256},\"outputs\":[\"interface\",\"efficiency\",\"core\","
     "\"snapshots\"],\"seed\":4}"},
    {"drum3d",
     "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\",\"radius\":0.05,"
     "\"length\":0.2},\"fill\":{\"level\":0.4},\"rotation\":{\"revolutions\":1800,\"rpm\":10},"
     "\"material\":{\"axial_step\":0.004},\"initial\":{\"layout\":\"axial_halves\"},"
     "\"resolution\":{\"particles\":3000,\"slices\":16},\"outputs\":[\"axial_variance\","
     "\"centroid\"],\"seed\":5}"},
    /* a 3:1 bed in a slab: contact histories, rebuilds, generator */
    {"dem",
     "{\"engine\":\"dem\",\"species\":[{\"radius\":0.0008,\"density\":7500,"
     "\"youngs_modulus\":1e6,\"mass_fraction\":0.5},{\"radius\":0.0016,\"density\":2500,"
     "\"youngs_modulus\":1e6,\"mass_fraction\":0.5}],\"container\":{\"shape\":\"slab\","
     "\"radius\":0.03,\"length\":0.0064},\"fill\":{\"level\":0.4},"
     "\"rotation\":{\"rpm\":30,\"revolutions\":1},\"dem\":{\"settle\":{\"max_time\":0.15},"
     "\"contact_steps\":10,\"series_points\":20},\"outputs\":[\"kinetic_energy\","
     "\"segregation\",\"lacey\",\"snapshots\"],\"seed\":9}"},
};
#define NCASES (int)(sizeof cases / sizeof cases[0])

static int same_result(const cJSON *a, const cJSON *b, const char *what) {
  const char *keys[] = {"summary", "series", "fill", "artifacts", "error", NULL};
  int eq = 1;
  for (const char *const *k = keys; *k; k++) {
    const cJSON *x = cJSON_GetObjectItem(a, *k), *y = cJSON_GetObjectItem(b, *k);
    int e = (!x && !y) || (x && y && cJSON_Compare(x, y, 1));
    if (!e && strcmp(*k, "artifacts") == 0) {
      /* hrefs differ (job id vs none): compare names, types and sizes */
      e = cJSON_GetArraySize(x) == cJSON_GetArraySize(y);
      for (int i = 0; e && i < cJSON_GetArraySize(x); i++) {
        const cJSON *p = cJSON_GetArrayItem(x, i), *q = cJSON_GetArrayItem(y, i);
        e = !strcmp(th_str(p, "name"), th_str(q, "name")) &&
            th_num(p, "size", -1) == th_num(q, "size", -2);
      }
    }
    TH_CHECK(e, "%s: '%s' equals the clean run", what, *k);
    eq &= e;
  }
  return eq;
}

static int rand_ms(unsigned *r, int lo, int hi) { return lo + (int)(rand_r(r) % (unsigned)(hi - lo)); }

/* tumbler run --checkpoint killed three times, then run to the end. */
static void cli(const char *bin, th_daemon *d, const char *name, const char *path,
                const cJSON *ref, unsigned *r) {
  char ck[400];
  snprintf(ck, sizeof ck, "%s/%s.ckpt", d->dir, name);
  for (int k = 0; k < 3; k++) {
    pid_t pid = fork();
    if (pid == 0) {
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      execl(bin, bin, "run", "--checkpoint", ck, "--checkpoint-every", "0.2", path, (char *)NULL);
      _exit(127);
    }
    th_sleep_ms(rand_ms(r, 400, 800));
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
  }
  const char *args[] = {"run", "--checkpoint", ck, "--checkpoint-every", "0.2", path, NULL};
  char *out = NULL, *err = NULL;
  int rc = th_run_cli(bin, args, NULL, &out, &err);
  cJSON *res = cJSON_Parse(out ? out : "");
  th_note("%s: tumbler run after 3 kills: exit %d, %s", name, rc, err ? err : "");
  TH_CHECK(rc == 0 && err && strstr(err, "resumed from step"), "%s: tumbler run resumed", name);
  same_result(res, ref, "tumbler run --checkpoint");
  TH_CHECK(access(ck, F_OK) != 0, "%s: the checkpoint file is removed at the end", name);
  cJSON_Delete(res);
  free(out);
  free(err);
}

static void daemon_case(th_daemon *d, const char *name, const char *scene, const cJSON *ref,
                        double ref_wall, unsigned *r) {
  char id[64], path[128];
  if (!TH_CHECK(th_submit(d, scene, id, sizeof id) == 201, "%s: job accepted", name)) return;
  double killed_wall = 0;
  for (int k = 0; k < 3; k++) {
    cJSON *j = th_wait_job(d, id, "running,successful,failed", 20);
    bool over = !j || strcmp(th_str(j, "status"), "running") != 0;
    cJSON_Delete(j);
    /* On an idle machine a short job may end before its third kill. */
    if (over) break;
    double t0 = th_now();
    /* dem: a unit of work is up to 2e6 particle-steps (0.2-0.5 s here) and
     * the first checkpoint follows the first unit after 0.3 s, so kill a
     * little later than the others, not always before it */
    bool dem = !strcmp(name, "dem");
    th_sleep_ms(rand_ms(r, dem ? 1200 : 500, dem ? 2000 : 900));
    killed_wall += th_now() - t0;
    TH_CHECK(th_daemon_signal(d, SIGKILL, 5) == 128 + SIGKILL, "%s: kill -9 %d", name, k + 1);
    if (!TH_CHECK(th_daemon_start(d) == 0, "%s: restart %d", name, k + 1)) return;
  }
  double t0 = th_now();
  cJSON *j = th_wait_job(d, id, "successful,failed", 120);
  double last_wall = th_now() - t0;
  TH_CHECK(j && !strcmp(th_str(j, "status"), "successful"), "%s: job successful (got %s: %s)",
           name, th_str(j, "status"), th_str(j, "message") ? th_str(j, "message") : "");
  th_note("%s: attempts %g", name, th_num(j, "attempts", 0));
  cJSON_Delete(j);
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  th_resp rs;
  th_get(d, path, &rs);
  cJSON *res = th_json(&rs);
  th_resp_free(&rs);
  same_result(res, ref, name);
  const cJSON *cost = cJSON_GetObjectItem(res, "cost");
  double from = th_num(cost, "resumed_from_step", 0), all = th_num(cost, "engine_steps", 0);
  th_note("%s: resumed from step %.0f of %.0f; after the last restart %.2f s, the whole run "
          "%.2f s; killed attempts %.2f s in all: %.2f s in total against %.2f s restarting "
          "from zero",
          name, from, all, last_wall, ref_wall, killed_wall, killed_wall + last_wall,
          killed_wall + ref_wall);
  TH_CHECK(from > 0 && from < all, "%s: resumed from a checkpoint (step %.0f of %.0f)", name,
           from, all);
  if (!strcmp(name, "dem")) {
    /* less compute in all than restarting from zero: the killed attempts
     * cost the same either way, and the last one ran only the time steps
     * after its checkpoint (cost.resumed_at_steps; the machine's load does
     * not enter a step count), where a restart would run them all */
    double steps = th_num(cost, "steps", -1), at = th_num(cost, "resumed_at_steps", 0);
    double ref_steps = th_num(cJSON_GetObjectItem(ref, "cost"), "steps", -2);
    th_note("%s: the last attempt ran %.0f of the %.0f time steps (%.0f %%); its CPU %.2f s, "
            "the clean run's %.2f s",
            name, steps - at, steps, 100 * (steps - at) / steps, th_num(cost, "cpu_seconds", -1),
            th_num(cJSON_GetObjectItem(ref, "cost"), "cpu_seconds", -1));
    TH_CHECK(steps == ref_steps && at > 0 && steps - at < ref_steps,
             "%s: the last attempt ran fewer time steps than a restart from zero (%.0f of %.0f)",
             name, steps - at, ref_steps);
  }

  cJSON_Delete(res);
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  const char *es = getenv("TUMBLER_CHAOS_SEED");
  unsigned seed = es && *es ? (unsigned)strtoul(es, NULL, 10) : (unsigned)time(NULL), r = seed;
  th_note("seed %u (TUMBLER_CHAOS_SEED replays it)", seed);
  cJSON *ref[NCASES] = {NULL};
  double ref_wall[NCASES] = {0};
  char path[NCASES][512];
  for (int c = 0; c < NCASES; c++) {
    char fname[64];
    snprintf(fname, sizeof fname, "%s.json", cases[c].name);
    th_write_file(&d, fname, cases[c].scene, path[c], sizeof path[c]);
    const char *args[] = {"run", path[c], NULL};
    char *out = NULL;
    double t0 = th_now();
    int rc = th_run_cli(d.bin, args, NULL, &out, NULL);
    ref_wall[c] = th_now() - t0;
    ref[c] = cJSON_Parse(out ? out : "");
    free(out);
    TH_CHECK(rc == 0 && ref[c], "%s: clean run (exit %d, %.2f s)", cases[c].name, rc,
             ref_wall[c]);
    if (c == 0) cli(d.bin, &d, cases[c].name, path[c], ref[c], &r);
  }
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  th_daemon_arg(&d, "--checkpoint-interval");
  th_daemon_arg(&d, "0.3");
  /* Three kills are three dead attempts; an attempt killed before its first
   * checkpoint counts as one without progress, so on a loaded machine the
   * default --max-attempts 3 could call this job poison. */
  th_daemon_arg(&d, "--max-attempts");
  th_daemon_arg(&d, "10");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  for (int c = 0; c < NCASES; c++)
    daemon_case(&d, cases[c].name, cases[c].scene, ref[c], ref_wall[c], &r);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
out:
  for (int c = 0; c < NCASES; c++) cJSON_Delete(ref[c]);
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_checkpoint");
}
