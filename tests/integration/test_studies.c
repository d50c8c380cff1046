/* Studies and sweeps as parent jobs with ordinary children, through the real
 * daemon: every sweep point is a child job that GET /jobs filters and sorts
 * find; the parent's row carries the optimum and core onset; the result is
 * the one `tumbler run` computes in process; progress is the share of
 * children done; DELETE of a running parent dismisses its unfinished
 * children; DELETE of a finished one keeps its children unless
 * ?children=dismiss; kill -9 mid-study and a restart finish with the same
 * answer. For the sweep and the optimum study (argv[2] = source dir). */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"

static int is(const cJSON *j, const char *state) {
  const char *s = th_str(j, "status");
  return s && !strcmp(s, state);
}

static cJSON *get_json(th_daemon *d, const char *path, long want) {
  th_resp r;
  cJSON *j = NULL;
  if (th_get(d, path, &r) == want) j = th_json(&r);
  else th_note("GET %s: %ld %.300s", path, r.status, r.body ? r.body : "");
  th_resp_free(&r);
  return j;
}

static cJSON *results(th_daemon *d, const char *id) {
  char path[256];
  snprintf(path, sizeof path, "/jobs/%s/results", id);
  return get_json(d, path, 200);
}

/* The children of a parent, up to 1000, optionally with more query text. */
static cJSON *children(th_daemon *d, const char *id, const char *more) {
  char path[512];
  snprintf(path, sizeof path, "/jobs?parent=%s&limit=1000%s", id, more ? more : "");
  cJSON *o = get_json(d, path, 200);
  cJSON *jobs = o ? cJSON_DetachItemFromObjectCaseSensitive(o, "jobs") : NULL;
  cJSON_Delete(o);
  return jobs;
}

static int count_state(const cJSON *jobs, const char *state) {
  int n = 0;
  const cJSON *j;
  cJSON_ArrayForEach(j, jobs) n += is(j, state);
  return n;
}

/* Removes timing (members whose name holds "wall" and the cost model's
 * exponent, fitted to wall times) at any depth. */
static void strip_timing(cJSON *o) {
  cJSON *c = o ? o->child : NULL;
  while (c) {
    cJSON *next = c->next;
    if (c->string && (strstr(c->string, "wall") || !strcmp(c->string, "cost_exponent")))
      cJSON_Delete(cJSON_DetachItemViaPointer(o, c));
    else
      strip_timing(c);
    c = next;
  }
}

/* The analysis part of a result, without timing: the sweep block or the
 * study block and the summary, printed. */
static char *answer(const cJSON *res) {
  cJSON *o = cJSON_CreateObject();
  const char *keys[] = {"sweep", "study", "summary", "error"};
  for (int i = 0; i < 4; i++) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(res, keys[i]);
    if (v) cJSON_AddItemToObject(o, keys[i], cJSON_Duplicate(v, 1));
  }
  strip_timing(o);
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return t;
}

/* `tumbler run` of the same body, in process. */
static cJSON *run_cli(th_daemon *d, const char *body) {
  char path[512], cmd[1400];
  if (th_write_file(d, "cli.json", body, path, sizeof path) != 0) return NULL;
  snprintf(cmd, sizeof cmd, "%s run %s", d->bin, path);
  FILE *p = popen(cmd, "r");
  if (!p) return NULL;
  size_t cap = 1 << 20, n = 0;
  char *buf = malloc(cap);
  size_t k;
  while (buf && (k = fread(buf + n, 1, cap - n - 1, p)) > 0) {
    n += k;
    if (n + 1 >= cap) {
      char *b2 = realloc(buf, cap *= 2);
      if (!b2) break;
      buf = b2;
    }
  }
  pclose(p);
  if (!buf) return NULL;
  buf[n] = 0;
  cJSON *j = cJSON_Parse(buf);
  free(buf);
  return j;
}

/* Waits until at least `k` children of id are successful while some are
 * not yet (the study is mid-way); returns 1 then. */
static int wait_midway(th_daemon *d, const char *id, int k, double timeout) {
  double t0 = th_now();
  while (th_now() - t0 < timeout) {
    cJSON *ch = children(d, id, NULL);
    int ok = count_state(ch, "successful");
    int open = count_state(ch, "accepted") + count_state(ch, "running");
    cJSON_Delete(ch);
    if (ok >= k && open > 0) return 1;
    if (ok >= k && open == 0) return 0;
    th_sleep_ms(30);
  }
  return 0;
}

#define TRI "\"container\": {\"shape\": \"regular_polygon\", \"sides\": 3, \"radius\": 0.1}, " \
            "\"material\": {\"dynamic_angle\": 60, \"static_angle\": 52}"

/* A quick sweep: its children, their filters and sorts, the parent's row,
 * the same answer as `tumbler run`; deleting it keeps or removes children. */
static void sweep_basics(th_daemon *d) {
  const char *body =
      "{\"engine\": \"geometric\", \"label\": \"studies-sweep\", " TRI ", "
      "\"rotation\": {\"revolutions\": 5}, \"resolution\": {\"cells\": 96}, "
      "\"outputs\": [\"efficiency\", \"core\"], "
      "\"sweep\": {\"parameter\": \"fill.level\", \"from\": 0.1, \"to\": 0.6, \"step\": 0.05}}";
  char id[64];
  /* The 201 body has the family fields GET gives: parent null, the kind and
   * a children link (issue 13). */
  th_resp r0;
  if (!TH_CHECK(th_post_json(d, "/jobs", body, &r0) == 201, "sweep accepted")) {
    th_resp_free(&r0);
    return;
  }
  cJSON *created = cJSON_Parse(r0.body);
  th_resp_free(&r0);
  snprintf(id, sizeof id, "%s", th_str(created, "id") ? th_str(created, "id") : "");
  const cJSON *par = cJSON_GetObjectItemCaseSensitive(created, "parent");
  TH_CHECK(par && cJSON_IsNull(par), "201 body: parent null");
  TH_CHECK(th_str(created, "kind") && !strcmp(th_str(created, "kind"), "sweep"), "201 body: kind sweep");
  int chl = 0;
  const cJSON *lk;
  cJSON_ArrayForEach(lk, cJSON_GetObjectItemCaseSensitive(created, "links")) {
    char want[96];
    snprintf(want, sizeof want, "/jobs?parent=%s", id);
    chl |= th_str(lk, "rel") && !strcmp(th_str(lk, "rel"), "children") && th_str(lk, "href") &&
           !strcmp(th_str(lk, "href"), want);
  }
  TH_CHECK(chl, "201 body: a children link");
  cJSON_Delete(created);
  {
    /* a single run: parent null and no kind, as GET says */
    th_resp r1;
    th_post_json(d, "/jobs", "{\"engine\": \"geometric\", \"label\": \"studies-single\", " TRI
                 ", \"rotation\": {\"revolutions\": 1}, \"resolution\": {\"cells\": 48}}", &r1);
    cJSON *one = cJSON_Parse(r1.body);
    TH_CHECK(r1.status == 201 && one && cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(one, "parent")) &&
                 !cJSON_GetObjectItemCaseSensitive(one, "kind"),
             "201 body of a single run: parent null, no kind");
    cJSON *g = one && th_str(one, "id") ? th_job(d, th_str(one, "id")) : NULL;
    TH_CHECK(g && cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(g, "parent")) &&
                 !cJSON_GetObjectItemCaseSensitive(g, "kind"), "and GET agrees");
    cJSON_Delete(g);
    cJSON_Delete(one);
    th_resp_free(&r1);
  }
  cJSON *fin = th_wait_job(d, id, "successful,failed,dismissed", 60);
  TH_CHECK(is(fin, "successful"), "sweep successful (got %s)", th_str(fin, "status"));
  TH_CHECK(th_str(fin, "kind") && !strcmp(th_str(fin, "kind"), "sweep"), "parent kind sweep");
  TH_CHECK(th_num(fin, "progress", -1) == 100, "finished parent progress 100");
  cJSON_Delete(fin);
  cJSON *ch = children(d, id, "&sort=-efficiency");
  int n = cJSON_GetArraySize(ch);
  TH_CHECK(n == 11, "11 sweep points are 11 children (got %d)", n);
  double prev = 1e9;
  int sorted = 1, linked = 1;
  const cJSON *c;
  cJSON_ArrayForEach(c, ch) {
    double e = th_num(cJSON_GetObjectItemCaseSensitive(c, "summary"), "efficiency", -1);
    sorted &= e <= prev;
    prev = e;
    linked &= th_str(c, "parent") && !strcmp(th_str(c, "parent"), id) && is(c, "successful");
  }
  TH_CHECK(sorted, "children sorted by -efficiency");
  TH_CHECK(linked, "every child names its parent and is successful");
  cJSON *res = results(d, id);
  const cJSON *swo = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(res, "sweep"), "optimum");
  double opt = th_num(swo, "value", -1);
  const cJSON *best = cJSON_GetArrayItem(ch, 0);
  const cJSON *sum = cJSON_GetObjectItemCaseSensitive(res, "summary");
  TH_CHECK(fabs(th_num(best ? cJSON_GetObjectItemCaseSensitive(best, "summary") : NULL,
                       "efficiency", -1) -
                th_num(sum, "optimum_efficiency", -2)) < 1e-12,
           "the best child's efficiency is the sweep's optimum_efficiency");
  TH_CHECK(th_num(sum, "optimum_value", -1) == opt, "parent row summary has the optimum value");
  TH_CHECK(th_num(sum, "core_onset", -1) > 0.3 && th_num(sum, "core_onset", -1) < 0.36,
           "parent row has the core onset (triangle 1/3, Table 1; got %g)",
           th_num(sum, "core_onset", -1));
  /* The store's listing finds the points like any run. */
  cJSON *lst = get_json(d, "/jobs?shape=triangle&label=studies-sweep&sort=-efficiency&limit=3",
                        200);
  const cJSON *top = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(lst, "jobs"), 0);
  TH_CHECK(top && th_str(top, "parent") && !strcmp(th_str(top, "parent"), id),
           "GET /jobs?shape=triangle&sort=-efficiency lists a sweep point first");
  cJSON_Delete(lst);
  lst = get_json(d, "/jobs?parent=none&label=studies-sweep", 200);
  TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(lst, "jobs")) == 1,
           "parent=none lists the sweep alone");
  cJSON_Delete(lst);
  {
    th_resp r;
    TH_CHECK(th_get(d, "/jobs?parent=001a27f5ffffffff", &r) == 400,
             "parent=unknown id is refused with 400");
    th_resp_free(&r);
  }
  /* The same answer in process. */
  cJSON *cli = run_cli(d, body);
  char *a = answer(res), *b = cli ? answer(cli) : NULL;
  TH_CHECK(a && b && !strcmp(a, b), "daemon and `tumbler run` give the same sweep");
  free(a);
  free(b);
  cJSON_Delete(cli);
  cJSON_Delete(res);
  cJSON_Delete(ch);
  /* Deleting the finished parent keeps its children (documented). */
  char path[256];
  th_resp r;
  snprintf(path, sizeof path, "/jobs/%s", id);
  TH_CHECK(th_delete(d, path, &r) == 200, "DELETE finished sweep");
  th_resp_free(&r);
  ch = children(d, id, NULL);
  TH_CHECK(count_state(ch, "successful") == 11, "its 11 children are kept");
  cJSON_Delete(ch);
  snprintf(path, sizeof path, "/jobs/%s?children=dismiss", id);
  TH_CHECK(th_delete(d, path, &r) == 200, "DELETE ?children=dismiss");
  th_resp_free(&r);
  ch = children(d, id, NULL);
  TH_CHECK(count_state(ch, "dismissed") == 11, "then its children are dismissed");
  cJSON_Delete(ch);
  snprintf(path, sizeof path, "/jobs/%s?children=maybe", id);
  TH_CHECK(th_delete(d, path, &r) == 400, "children=maybe refused");
  th_resp_free(&r);
}

/* A slow study: progress rises, a cancel mid-way dismisses the children
 * still open; another copy killed with -9 mid-way finishes after a restart
 * with the answer of an uninterrupted copy. */
static void slow_study(th_daemon *d, const char *what, const char *body, int n_expect,
                       void (*check_result)(const cJSON *res)) {
  char id[64], path[256];
  th_resp r;
  /* Progress and cancel. */
  if (!TH_CHECK(th_submit(d, body, id, sizeof id) == 201, "%s accepted", what)) return;
  double last = -1;
  int rising = 1, seen_mid = 0;
  double t0 = th_now();
  while (th_now() - t0 < 60) {
    cJSON *j = th_job(d, id);
    double p = th_num(j, "progress", -1);
    int run = is(j, "running");
    cJSON_Delete(j);
    if (run) {
      rising &= p >= last;
      last = p;
      seen_mid |= p > 0 && p < 100;
      if (p >= 25) break;
    }
    th_sleep_ms(40);
  }
  TH_CHECK(seen_mid && rising, "%s: progress rises through (0, 100) while running (last %g)",
           what, last);
  TH_CHECK(wait_midway(d, id, 2, 60), "%s: mid-way (some children done, some open)", what);
  snprintf(path, sizeof path, "/jobs/%s", id);
  TH_CHECK(th_delete(d, path, &r) == 200, "%s: DELETE running parent", what);
  th_resp_free(&r);
  th_sleep_ms(1500);
  cJSON *ch = children(d, id, NULL);
  int open = count_state(ch, "accepted") + count_state(ch, "running");
  int dis = count_state(ch, "dismissed"), ok = count_state(ch, "successful");
  TH_CHECK(open == 0 && dis > 0, "%s: cancelled parent leaves no open child (%d open, %d "
           "dismissed, %d kept successful)", what, open, dis, ok);
  cJSON_Delete(ch);
  cJSON *j = th_job(d, id);
  TH_CHECK(is(j, "dismissed"), "%s: parent dismissed", what);
  cJSON_Delete(j);

  /* kill -9 mid-study, restart, same answer as an uninterrupted copy. */
  char id2[64];
  if (!TH_CHECK(th_submit(d, body, id2, sizeof id2) == 201, "%s: second copy", what)) return;
  TH_CHECK(wait_midway(d, id2, 3, 60), "%s: second copy mid-way", what);
  TH_CHECK(th_daemon_signal(d, SIGKILL, 5) == 128 + SIGKILL, "%s: kill -9", what);
  if (!TH_CHECK(th_daemon_start(d) == 0, "%s: restart", what)) return;
  cJSON *a = th_wait_job(d, id2, "successful,failed,dismissed", 90);
  TH_CHECK(is(a, "successful"), "%s: killed study finishes after the restart (got %s: %s)",
           what, th_str(a, "status"), th_str(a, "message"));
  TH_CHECK(th_num(a, "attempts", 0) >= 2, "%s: parent ran again (attempts %g)", what,
           th_num(a, "attempts", 0));
  cJSON_Delete(a);
  char ref[64];
  TH_CHECK(th_submit(d, body, ref, sizeof ref) == 201, "%s: reference copy", what);
  cJSON *b = th_wait_job(d, ref, "successful,failed,dismissed", 90);
  TH_CHECK(is(b, "successful"), "%s: reference successful", what);
  cJSON_Delete(b);
  cJSON *ra = results(d, id2), *rb = results(d, ref);
  char *ta = ra ? answer(ra) : NULL, *tb = rb ? answer(rb) : NULL;
  TH_CHECK(ta && tb && !strcmp(ta, tb), "%s: same answer after kill -9 as uninterrupted", what);
  if (check_result && rb) check_result(rb);
  if (ta && tb && strcmp(ta, tb)) th_note("%.400s\n%.400s", ta, tb);
  ch = children(d, id2, NULL);
  int n = cJSON_GetArraySize(ch);
  TH_CHECK(n_expect <= 0 || n == n_expect, "%s: %d children (want %d)", what, n, n_expect);
  TH_CHECK(count_state(ch, "successful") == n, "%s: every child successful", what);
  cJSON_Delete(ch);
  free(ta);
  free(tb);
  cJSON_Delete(ra);
  cJSON_Delete(rb);
}

/* boundary_layer_fit from the ids of finished jobs: three geometric runs of
 * a square drum with a 6-diameter layer, fitted back to 6 +- 0.5. */
static void bl_from_jobs(th_daemon *d) {
  const double fills[] = {0.7, 0.8, 0.9};
  char ids[3][64], body[2000];
  for (int i = 0; i < 3; i++) {
    snprintf(body, sizeof body,
             "{\"engine\": \"geometric\", \"label\": \"studies-bl-data\", \"container\": "
             "{\"shape\": \"regular_polygon\", \"sides\": 4, \"radius\": 0.1}, \"material\": "
             "{\"dynamic_angle\": 60, \"static_angle\": 52}, \"rotation\": {\"revolutions\": 1}, "
             "\"fill\": {\"level\": %g}, \"boundary_layer\": {\"depth\": 6, "
             "\"particle_diameter\": 0.001}, \"outputs\": [\"core\"]}", fills[i]);
    if (!TH_CHECK(th_submit(d, body, ids[i], sizeof ids[i]) == 201, "data job %d", i)) return;
  }
  for (int i = 0; i < 3; i++) cJSON_Delete(th_wait_job(d, ids[i], "successful,failed", 30));
  const char *scene =
      "{\"engine\": \"geometric\", \"container\": {\"shape\": \"regular_polygon\", "
      "\"sides\": 4, \"radius\": 0.1}, \"material\": {\"dynamic_angle\": 60, "
      "\"static_angle\": 52}, \"rotation\": {\"revolutions\": 1}, \"outputs\": [\"core\"]}";
  snprintf(body, sizeof body, "{\"study\": \"boundary_layer_fit\", \"scene\": %s, "
           "\"particle_diameter\": 0.001, \"jobs\": [\"%s\", \"%s\", \"%s\"]}", scene,
           ids[0], ids[1], ids[2]);
  char id[64];
  if (!TH_CHECK(th_submit(d, body, id, sizeof id) == 201, "fit from job ids accepted")) return;
  cJSON *j = th_wait_job(d, id, "successful,failed,dismissed", 60);
  TH_CHECK(is(j, "successful"), "fit from job ids successful (%s)", th_str(j, "message"));
  cJSON_Delete(j);
  cJSON *res = results(d, id);
  const cJSON *bl = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(res, "study"), "boundary_layer");
  double dd = th_num(bl, "diameters", -1);
  TH_CHECK(fabs(dd - 6) <= 0.5, "jobs with a 6-diameter layer fitted back to 6 +- 0.5 (%g)", dd);
  TH_CHECK(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(bl, "points")) == 3,
           "three data points read from the jobs");
  cJSON_Delete(res);
  th_resp r;
  snprintf(body, sizeof body, "{\"study\": \"boundary_layer_fit\", \"scene\": %s, "
           "\"particle_diameter\": 0.001, \"jobs\": [\"%s\", \"nonesuch\"]}", scene, ids[0]);
  th_post_json(d, "/jobs", body, &r);
  cJSON *p = th_check_problem(&r, 422, 0, "fit from an unknown job");
  TH_CHECK(r.body && strstr(r.body, "/jobs/1"), "refusal names /jobs/1");
  cJSON_Delete(p);
  th_resp_free(&r);
}

/* The precession result's structure: a run per material x count, each with
 * its fill reached and points, and a slope with a standard error or a null
 * with the reason (the fit itself: validation_studies_precession). */
static void precession_result(const cJSON *res) {
  const cJSON *runs = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(res, "study"),
                                       "precession"), "runs");
  TH_CHECK(cJSON_GetArraySize(runs) == 4, "precession: 4 runs (%d)", cJSON_GetArraySize(runs));
  const char *mats[] = {"steep", "steep", "flat", "flat"};
  int k = 0, fitted = 0;
  const cJSON *r;
  cJSON_ArrayForEach(r, runs) {
    TH_CHECK(th_str(r, "material") && !strcmp(th_str(r, "material"), mats[k & 3]),
             "precession run %d: material %s", k, mats[k & 3]);
    TH_CHECK(th_num(r, "fill", -1) > 0.5 && th_num(r, "fill", -1) < 1,
             "precession run %d: fill reached %g", k, th_num(r, "fill", -1));
    const cJSON *tp = cJSON_GetObjectItemCaseSensitive(r, "theta_p_deg_per_rev");
    if (cJSON_IsNumber(tp)) {
      fitted++;
      TH_CHECK(th_num(r, "stderr", -1) >= 0 && th_num(r, "points", 0) >= 3,
               "precession run %d: slope with stderr and >= 3 points", k);
      /* the hybrid moves no particle outside an avalanche, so its core
       * cannot precess: the split's angle changes only in steps, when the
       * core loses particles (erosion; 18 core particles here, a step of 29
       * degrees fits as 35 degrees a revolution), and stays put between
       * them. A precessing core turns at every sample: at least half of
       * the consecutive samples from fit_from (1 revolution) on must agree
       * to 0.01 degree. */
      const cJSON *ang = cJSON_GetObjectItemCaseSensitive(r, "angles"), *p, *prev = NULL;
      int pairs = 0, same = 0;
      cJSON_ArrayForEach(p, ang) {
        double x = cJSON_GetArrayItem(p, 0) ? cJSON_GetArrayItem(p, 0)->valuedouble : -1;
        if (x < 1 - 1e-9) continue;
        if (prev) {
          pairs++;
          same += fabs(cJSON_GetArrayItem(p, 1)->valuedouble -
                       cJSON_GetArrayItem(prev, 1)->valuedouble) < 0.01;
        }
        prev = p;
      }
      TH_CHECK(pairs >= 2 && 2 * same >= pairs,
               "precession run %d: the hybrid core's angle stays put between erosion steps "
               "(%d of %d consecutive samples equal; theta_p %g)", k, same, pairs, tp->valuedouble);
    } else {
      TH_CHECK(cJSON_IsNull(tp) && th_str(r, "why"), "precession run %d: null with a reason", k);
    }
    k++;
  }
  TH_CHECK(fitted >= 1, "precession: at least one run fitted (%d)", fitted);
  int svg = 0;
  const cJSON *a;
  cJSON_ArrayForEach(a, cJSON_GetObjectItemCaseSensitive(res, "artifacts"))
    svg |= th_str(a, "name") && !strcmp(th_str(a, "name"), "precession.svg");
  TH_CHECK(svg, "precession: the figure precession.svg");
}

static void bad_input(th_daemon *d) {
  th_resp r;
  const char *bodies[][2] = {
      {"{\"study\": \"nonesuch\", \"scene\": {\"engine\": \"geometric\"}}", "/study"},
      {"{\"study\": \"optimum\"}", "/scene"},
      {"{\"study\": \"optimum\", \"scene\": {\"engine\": \"geometric\"}, \"range\": [0.9, 0.1]}",
       "/range"},
      {"{\"study\": \"optimum\", \"scene\": {\"engine\": \"geometric\"}, \"replicates\": 0}",
       "/replicates"},
      {"{\"study\": \"optimum\", \"scene\": {\"engine\": \"geometric\", \"fill\": {\"level\": 2}}, "
       "\"parameter\": \"rotation.revolutions\", \"range\": [1, 3]}", "/scene/fill/level"},
  };
  for (size_t i = 0; i < sizeof bodies / sizeof bodies[0]; i++) {
    th_post_json(d, "/jobs", bodies[i][0], &r);
    cJSON *p = th_check_problem(&r, 422, 0, bodies[i][1]);
    const cJSON *errs = cJSON_GetObjectItemCaseSensitive(p, "errors");
    int hit = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, errs) hit |= th_str(e, "pointer") && !strcmp(th_str(e, "pointer"),
                                                                      bodies[i][1]);
    TH_CHECK(hit, "refusal names %s (body %zu: %.200s)", bodies[i][1], i, r.body);
    cJSON_Delete(p);
    th_resp_free(&r);
  }
}

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  th_daemon d;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "2");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "daemon starts")) goto out;
  sweep_basics(&d);
  bad_input(&d);
  bl_from_jobs(&d);
  /* Children of ~0.05-0.2 s on an idle machine (200 revolutions at 96 cells). */
  slow_study(&d, "sweep",
             "{\"engine\": \"geometric\", \"label\": \"studies-slow-sweep\", " TRI ", "
             "\"rotation\": {\"revolutions\": 200}, \"resolution\": {\"cells\": 96}, "
             "\"outputs\": [\"efficiency\"], "
             "\"sweep\": {\"parameter\": \"fill.level\", \"from\": 0.1, \"to\": 0.6, "
             "\"step\": 0.05}}",
             11, NULL);
  /* The optimum: batches that depend on earlier results (grid, golden). */
  slow_study(&d, "optimum",
             "{\"study\": \"optimum\", \"label\": \"studies-optimum\", \"scene\": "
             "{\"engine\": \"geometric\", " TRI ", \"rotation\": {\"revolutions\": 150}, "
             "\"resolution\": {\"cells\": 96}, \"outputs\": [\"efficiency\"]}, "
             "\"grid\": 5, \"replicates\": 2, \"tolerance\": 0.02}",
             0, NULL);
  /* Work-precision: one batch, a ladder of grids (48..128 cells). */
  slow_study(&d, "work_precision",
             "{\"study\": \"work_precision\", \"label\": \"studies-wp\", \"scene\": "
             "{\"engine\": \"geometric\", " TRI ", \"fill\": {\"level\": 0.3}, "
             "\"rotation\": {\"revolutions\": 150}, \"outputs\": [\"efficiency\"]}, "
             "\"values\": [48, 64, 80, 96, 112, 128], \"target_error\": 0.01}",
             6, NULL);
  /* Boundary-layer fit: grid then golden batches over the depth. */
  slow_study(&d, "boundary_layer_fit",
             "{\"study\": \"boundary_layer_fit\", \"label\": \"studies-bl\", \"scene\": "
             "{\"engine\": \"geometric\", \"container\": {\"shape\": \"regular_polygon\", "
             "\"sides\": 4, \"radius\": 0.1}, \"material\": {\"dynamic_angle\": 60, "
             "\"static_angle\": 52}, \"rotation\": {\"revolutions\": 40}, \"outputs\": "
             "[\"core\"]}, \"particle_diameter\": 0.001, \"grid\": 6, \"tolerance\": 0.5, "
             "\"data\": [{\"fill\": 0.7, \"core_fraction\": 0.0511}, {\"fill\": 0.8, "
             "\"core_fraction\": 0.165}, {\"fill\": 0.9, \"core_fraction\": 0.3795}]}",
             0, NULL);
  /* Precession: tiny hybrid drums (~3-5 s a child), 2 materials x 2 counts. */
  slow_study(&d, "precession",
             "{\"study\": \"precession\", \"label\": \"studies-precession\", \"scene\": "
             "{\"engine\": \"hybrid\", \"species\": [{\"radius\": 0.0005, \"density\": 2500, "
             "\"youngs_modulus\": 1e5, \"restitution\": 0.5, \"friction\": 0.5, \"count\": 320}], "
             "\"container\": {\"shape\": \"slab\", \"radius\": 0.008, \"length\": 0.0022}, "
             "\"fill\": {\"method\": \"lattice\"}, \"rotation\": {\"rpm\": 2, \"revolutions\": 2}, "
             "\"material\": {\"dynamic_angle\": 40, \"static_angle\": 25}, \"hybrid\": "
             "{\"boundary_layer\": 1}, \"dem\": {\"contact_steps\": 16, \"settle\": {\"max_time\": "
             "0.2}, \"series_points\": 8}}, \"counts\": [300, 320], \"materials\": [{\"name\": "
             "\"steep\", \"set\": {\"/material/dynamic_angle\": 40}}, {\"name\": \"flat\", "
             "\"set\": {\"/material/dynamic_angle\": 37}}], \"fit_from\": 1}",
             4, precession_result);
  th_daemon_stop(&d);
out:
  th_daemon_cleanup(&d);
  return th_finish("integration_studies");
}
