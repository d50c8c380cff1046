/* Chaos (issue 11, "Must show"): a stream of mixed jobs (geometric, sweep,
 * drum3d, dem) is submitted by one thread while the main thread kills the
 * daemon with SIGKILL at random moments and restarts it on the same file
 * (TUMBLER_CHAOS_KILLS times, default 10; tests/bench/reliability/chaos.sh does 50).
 * Afterwards every job that got a 201 exists, ends successful, and its result
 * (summary, series, fill) equals a clean `tumbler run` of its scene.
 * The random moments come from TUMBLER_CHAOS_SEED (default: the time),
 * printed so that a failure can be replayed. */
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "harness.h"

static const char *const scenes[] = {
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
    "\"fill\":{\"level\":0.3},\"rotation\":{\"revolutions\":300},\"resolution\":{\"cells\":128},"
    "\"outputs\":[\"efficiency\"],\"seed\":1}",
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":3},"
    "\"fill\":{\"level\":0.4},\"rotation\":{\"revolutions\":20},\"resolution\":{\"cells\":64},"
    "\"outputs\":[\"interface\",\"efficiency\",\"core\"],\"seed\":2}",
    "{\"engine\":\"geometric\",\"fill\":{\"level\":0.3},\"rotation\":{\"revolutions\":4},"
    "\"resolution\":{\"cells\":32},\"sweep\":{\"parameter\":\"fill.level\","
    "\"values\":[0.2,0.35,0.5,0.6]},\"seed\":3}",
    "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":4,"
    "\"radius\":0.05,\"length\":0.1},\"fill\":{\"mass_fraction\":0.4},\"rotation\":{"
    "\"revolutions\":6,\"rpm\":10,\"wobble\":{\"ratio\":0.5,\"amplitude\":2}},\"material\":{"
    "\"axial_step\":0.01},\"initial\":{\"layout\":\"axial_halves\"},\"resolution\":{"
    "\"particles\":400,\"slices\":8},\"outputs\":[\"centroid\",\"axial_variance\"]}",
    "{\"engine\":\"dem\",\"container\":{\"shape\":\"cylinder\",\"radius\":0.006,"
    "\"length\":0.004},\"species\":[{\"name\":\"a\",\"radius\":0.001,\"count\":6},"
    "{\"name\":\"b\",\"radius\":0.001,\"count\":6}],\"rotation\":{\"revolutions\":0.01,"
    "\"rpm\":10},\"outputs\":[\"lacey\",\"kinetic_energy\"]}",
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":4},"
    "\"fill\":{\"level\":0.5},\"rotation\":{\"revolutions\":150},\"resolution\":{\"cells\":96},"
    "\"outputs\":[\"efficiency\",\"snapshots\"],\"seed\":6}",
};
#define N_SCENES ((int)(sizeof scenes / sizeof scenes[0]))
#define MAX_JOBS 2000

typedef struct {
  char id[64];
  int scene;
} sent_job;

static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
static th_daemon daemon_now; /* the current run's address, copied under mu */
static sent_job sent[MAX_JOBS];
static int n_sent, n_refused;
static atomic_bool stop_submit;
static unsigned seed;

static void *submitter(void *arg) {
  (void)arg;
  unsigned r = seed ^ 0x9e3779b9u;
  while (!atomic_load(&stop_submit)) {
    pthread_mutex_lock(&mu);
    th_daemon d = daemon_now;
    bool full = n_sent >= MAX_JOBS;
    pthread_mutex_unlock(&mu);
    if (full) break;
    int k = (int)(rand_r(&r) % N_SCENES);
    char id[64];
    long st = d.port > 0 ? th_submit(&d, scenes[k], id, sizeof id) : -1;
    pthread_mutex_lock(&mu);
    if (st == 201) {
      snprintf(sent[n_sent].id, sizeof sent[0].id, "%s", id);
      sent[n_sent++].scene = k;
    } else if (st >= 0) {
      n_refused++; /* cut by a kill (or refused): no promise was made */
    }
    pthread_mutex_unlock(&mu);
    th_sleep_ms(40 + (int)(rand_r(&r) % 120));
  }
  return NULL;
}

static cJSON *results(th_daemon *d, const char *id) {
  char path[2048];
  th_resp r;
  snprintf(path, sizeof path, "/jobs/%.64s/results", id);
  cJSON *j = NULL;
  if (th_get(d, path, &r) == 200) j = th_json(&r);
  th_resp_free(&r);
  return j;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  const char *ek = getenv("TUMBLER_CHAOS_KILLS"), *es = getenv("TUMBLER_CHAOS_SEED");
  int kills = ek && *ek ? atoi(ek) : 10;
  seed = es && *es ? (unsigned)strtoul(es, NULL, 10) : (unsigned)time(NULL);
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_note("chaos: %d kills, seed %u (TUMBLER_CHAOS_SEED replays it)", kills, seed);

  /* References first: a clean `tumbler run` of every scene. */
  cJSON *ref[N_SCENES];
  for (int k = 0; k < N_SCENES; k++) {
    char name[32], path[512];
    snprintf(name, sizeof name, "scene%d.json", k);
    th_write_file(&d, name, scenes[k], path, sizeof path);
    const char *args[] = {"run", path, NULL};
    char *out = NULL;
    int rc = th_run_cli(d.bin, args, NULL, &out, NULL);
    ref[k] = cJSON_Parse(out ? out : "");
    free(out);
    TH_CHECK(rc == 0 && ref[k], "clean run of scene %d (exit %d)", k, rc);
  }
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  th_daemon_arg(&d, "--grace");
  th_daemon_arg(&d, "1");
  /* A job may be running at many of the kills: it is not poison. */
  th_daemon_arg(&d, "--max-attempts");
  th_daemon_arg(&d, "1000");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  pthread_mutex_lock(&mu);
  daemon_now = d;
  pthread_mutex_unlock(&mu);
  pthread_t sub;
  pthread_create(&sub, NULL, submitter, NULL);
  unsigned r = seed;
  double t0 = th_now();
  int done = 0;
  for (; done < kills && th_now() - t0 < 60; done++) {
    th_sleep_ms(150 + (int)(rand_r(&r) % 900));
    pthread_mutex_lock(&mu);
    daemon_now.port = 0; /* the submitter stops using this run */
    pthread_mutex_unlock(&mu);
    int code = th_daemon_signal(&d, SIGKILL, 5);
    if (!TH_CHECK(code == 128 + SIGKILL, "kill -9 number %d (got %d)", done + 1, code)) break;
    if (!TH_CHECK(th_daemon_start(&d) == 0, "restart %d", done + 1)) break;
    pthread_mutex_lock(&mu);
    daemon_now = d;
    pthread_mutex_unlock(&mu);
  }
  atomic_store(&stop_submit, true);
  pthread_join(sub, NULL);
  th_note("chaos: %d kills in %.1f s; %d jobs got 201, %d POSTs cut by a kill", done,
          th_now() - t0, n_sent, n_refused);
  TH_CHECK(done >= kills, "all %d kills done (%d)", kills, done);
  if (d.pid <= 0) goto out;

  int ok = 0, equal = 0, max_attempts = 0;
  double tw = th_now();
  for (int i = 0; i < n_sent; i++) {
    double left = 120 - (th_now() - tw);
    cJSON *j = th_wait_job(&d, sent[i].id, "successful,failed,dismissed", left > 1 ? left : 1);
    int good = j && th_str(j, "status") && !strcmp(th_str(j, "status"), "successful");
    TH_CHECK(j != NULL, "201'd job %s exists", sent[i].id);
    TH_CHECK(good, "job %s (scene %d) successful (got %s: %s)", sent[i].id, sent[i].scene,
             th_str(j, "status"), th_str(j, "message") ? th_str(j, "message") : "");
    if (th_num(j, "attempts", 0) > max_attempts) max_attempts = (int)th_num(j, "attempts", 0);
    cJSON_Delete(j);
    if (!good) continue;
    ok++;
    cJSON *res = results(&d, sent[i].id);
    const char *keys[] = {"summary", "series", "fill", "sweep", NULL};
    int eq = 1;
    for (const char *const *k = keys; *k; k++) {
      const cJSON *a = cJSON_GetObjectItem(res, *k), *b = cJSON_GetObjectItem(ref[sent[i].scene], *k);
      if (!a && !b) continue;
      eq &= a && b && cJSON_Compare(a, b, 1);
    }
    TH_CHECK(eq, "job %s equals the clean run of scene %d", sent[i].id, sent[i].scene);
    equal += eq;
    cJSON_Delete(res);
  }
  th_note("chaos: %d/%d successful, %d/%d equal to the clean run, most attempts %d", ok,
          n_sent, equal, n_sent, max_attempts);
  TH_CHECK(n_sent >= kills, "the stream submitted at least one job per kill (%d)", n_sent);
  TH_CHECK(th_daemon_stop(&d) == 0, "clean stop");
out:
  for (int k = 0; k < N_SCENES; k++) cJSON_Delete(ref[k]);
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_chaos");
}
