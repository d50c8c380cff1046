/* The hybrid engine through the real daemon: a small hybrid scene runs to
 * success with the dem result keys plus the per-avalanche series and
 * cost.dem_particle_steps; GET /jobs?engine=hybrid lists it (and
 * engine=dem does not); `tumbler run` of the same file gives the same
 * summary and series; a large hybrid job (70,000 particles, cancelled while
 * it fills and settles) is dismissed within 1 s of the DELETE. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "harness.h"

/* About 500 identical 1.5 mm spheres side by side in a quasi-2-D drum, a
 * few avalanches: seconds of work. */
static const char *SMALL =
    "{\"engine\": \"hybrid\", \"label\": \"it-hybrid\","
    " \"species\": ["
    "  {\"name\": \"a\", \"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5},"
    "  {\"name\": \"b\", \"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5}],"
    " \"container\": {\"shape\": \"slab\", \"radius\": 0.02, \"length\": 0.005},"
    " \"fill\": {\"level\": 0.4}, \"rotation\": {\"rpm\": 1, \"revolutions\": 0.1},"
    " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 24},"
    " \"initial\": {\"layout\": \"side_by_side\"},"
    " \"dem\": {\"settle\": {\"max_time\": 0.2}},"
    " \"outputs\": [\"segregation\", \"lacey\"], \"seed\": 3}";

/* 70,000 small spheres: the fill and settling alone take minutes. */
static const char *LARGE =
    "{\"engine\": \"hybrid\", \"label\": \"it-hybrid-large\","
    " \"species\": [{\"radius\": 0.0005, \"youngs_modulus\": 1e6, \"mass_fraction\": 1}],"
    " \"container\": {\"shape\": \"cylinder\", \"radius\": 0.05, \"length\": 0.02},"
    " \"fill\": {\"level\": 0.4}, \"rotation\": {\"rpm\": 1, \"revolutions\": 0.02},"
    " \"dem\": {\"settle\": {\"max_time\": 0.3}},"
    " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 24}, \"seed\": 1}";

static int is(const cJSON *j, const char *state) {
  const char *s = th_str(j, "status");
  return s && !strcmp(s, state);
}

static cJSON *get(th_daemon *d, const char *path) {
  th_resp r;
  th_get(d, path, &r);
  TH_CHECK(r.status == 200, "GET %s: %ld %.200s", path, r.status, r.body);
  cJSON *j = th_json(&r);
  th_resp_free(&r);
  return j;
}

static cJSON *cli_run(const char *bin, const char *file) {
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "'%s' run '%s' 2>/dev/null", bin, file);
  FILE *p = popen(cmd, "r");
  if (!p) return NULL;
  size_t cap = 1 << 20, n = 0, k;
  char *buf = malloc(cap);
  while (buf && (k = fread(buf + n, 1, cap - n - 1, p)) > 0) {
    n += k;
    if (cap - n < 2) {
      char *nb = realloc(buf, cap * 2);
      if (!nb) break;
      buf = nb;
      cap *= 2;
    }
  }
  int st = pclose(p);
  TH_CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0, "tumbler run exits 0");
  if (buf) buf[n] = 0;
  cJSON *j = buf ? cJSON_Parse(buf) : NULL;
  free(buf);
  return j;
}

static const cJSON *at(const cJSON *o, const char *a, const char *b) {
  const cJSON *x = cJSON_GetObjectItem(o, a);
  return b ? cJSON_GetObjectItem(x, b) : x;
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  th_resp r;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;

  cJSON *eng = get(&d, "/engines/hybrid");
  TH_CHECK(th_str(eng, "name") && !strcmp(th_str(eng, "name"), "hybrid"),
           "GET /engines/hybrid names the engine");
  cJSON_Delete(eng);

  char id[128], path[256];
  if (!TH_CHECK(th_submit(&d, SMALL, id, sizeof id) == 201, "hybrid job accepted")) goto stop;
  cJSON *j = th_wait_job(&d, id, "successful,failed,dismissed", 100);
  TH_CHECK(is(j, "successful"), "hybrid job successful (got %s: %s)", th_str(j, "status"),
           th_str(j, "message"));
  cJSON_Delete(j);
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  cJSON *res = get(&d, path);
  const cJSON *sm = at(res, "summary", NULL);
  TH_CHECK(cJSON_IsNumber(at(sm, "segregation_final", NULL)) &&
               cJSON_IsNumber(at(sm, "lacey_final", NULL)),
           "summary has segregation_final and lacey_final");
  double frac = th_num(at(sm, "hybrid", NULL), "dem_fraction_mean", -1);
  TH_CHECK(frac > 0 && frac <= 1, "dem_fraction_mean %g in (0, 1]", frac);
  TH_CHECK(th_num(at(sm, "hybrid", NULL), "avalanches", 0) >= 1, "at least one avalanche");
  const cJSON *ser = at(res, "series", NULL);
  TH_CHECK(at(ser, "dem_fraction", "points") && at(ser, "dem_steps", "points") &&
               at(ser, "wedge_angle", "points") && at(ser, "segregation", "points") &&
               at(ser, "lacey", "points"),
           "series dem_fraction, dem_steps, wedge_angle, segregation, lacey");
  TH_CHECK(th_num(at(res, "cost", NULL), "dem_particle_steps", 0) > 0 &&
               th_num(at(res, "cost", NULL), "particles", 0) > 100,
           "cost.dem_particle_steps and cost.particles");

  /* The listing filters by engine. */
  cJSON *list = get(&d, "/jobs?engine=hybrid");
  int found = 0, wrong = 0;
  const cJSON *e;
  cJSON_ArrayForEach(e, cJSON_GetObjectItem(list, "jobs")) {
    const char *jid = th_str(e, "jobID"), *en = th_str(e, "engine");
    if (jid && !strcmp(jid, id)) found = 1;
    if (!en || strcmp(en, "hybrid")) wrong++;
  }
  TH_CHECK(found && !wrong, "GET /jobs?engine=hybrid lists the job and only hybrid jobs");
  cJSON_Delete(list);
  list = get(&d, "/jobs?engine=dem");
  found = 0;
  cJSON_ArrayForEach(e, cJSON_GetObjectItem(list, "jobs")) {
    const char *jid = th_str(e, "jobID");
    if (jid && !strcmp(jid, id)) found = 1;
  }
  TH_CHECK(!found, "GET /jobs?engine=dem does not list the hybrid job");
  cJSON_Delete(list);

  /* One code path: the CLI gives the same numbers. */
  char file[512];
  th_write_file(&d, "hybrid.json", SMALL, file, sizeof file);
  cJSON *cli = cli_run(d.bin, file);
  TH_CHECK(cli != NULL, "tumbler run prints a result");
  if (cli) {
    const cJSON *cs = at(cli, "summary", NULL);
    TH_CHECK(cJSON_Compare(at(cs, "segregation_final", NULL), at(sm, "segregation_final", NULL), 1) &&
                 cJSON_Compare(at(cs, "lacey_final", NULL), at(sm, "lacey_final", NULL), 1),
             "tumbler run gives the daemon's final segregation and Lacey index");
    TH_CHECK(cJSON_Compare(at(at(cli, "series", NULL), "segregation", "points"),
                           at(ser, "segregation", "points"), 1) &&
                 cJSON_Compare(at(at(cli, "series", NULL), "dem_steps", "points"),
                               at(ser, "dem_steps", "points"), 1),
             "tumbler run gives the daemon's segregation and dem_steps series");
  }
  cJSON_Delete(cli);
  cJSON_Delete(res);

  /* Cancel a large run mid-way: dismissed within 1 s. */
  if (!TH_CHECK(th_submit(&d, LARGE, id, sizeof id) == 201, "large hybrid job accepted")) goto stop;
  j = th_wait_job(&d, id, "running,successful,failed", 30);
  TH_CHECK(is(j, "running"), "large job running (got %s)", th_str(j, "status"));
  cJSON_Delete(j);
  th_sleep_ms(3000);
  snprintf(path, sizeof path, "/jobs/%s", id);
  double tc = th_now();
  th_delete(&d, path, &r);
  TH_CHECK(r.status == 200 || r.status == 202, "DELETE running hybrid job: %ld", r.status);
  th_resp_free(&r);
  j = th_wait_job(&d, id, "dismissed,successful,failed", 10);
  double dt = th_now() - tc;
  TH_CHECK(is(j, "dismissed"), "large hybrid job dismissed (got %s)", th_str(j, "status"));
  TH_CHECK(dt < 1.0, "dismissed %.3f s after DELETE (limit 1 s)", dt);
  th_note("hybrid cancel took %.3f s", dt);
  cJSON_Delete(j);
  /* the worker is free again: a new small job runs to the end */
  if (TH_CHECK(th_submit(&d, SMALL, id, sizeof id) == 201, "job after the cancel accepted")) {
    j = th_wait_job(&d, id, "successful,failed,dismissed", 100);
    TH_CHECK(is(j, "successful"), "job after the cancel successful (got %s)", th_str(j, "status"));
    cJSON_Delete(j);
  }

stop:
  TH_CHECK(th_daemon_stop(&d) == 0, "daemon exits 0 on SIGTERM");
out:
  if (th_failures) th_daemon_dump_log(&d);
  th_daemon_cleanup(&d);
  return th_finish("integration_hybrid");
}
