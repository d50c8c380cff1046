/* engine/result.c and engine/run.c: result documents (series, artifacts,
 * outputs), tm_scene_parse error offsets (also from concurrent threads), the
 * generic checks of tm_scene_check, and the step driver tm_run_single with a
 * small counting engine defined here (cancellation, progress, failures,
 * destroy after partial init). */
#include <pthread.h>
#include <stdlib.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"
#include "tumbler/sweep.h"
#include "../check.h"

static void test_result(void) {
  tm_result r;
  CHECK(tm_result_init(&r) == TM_OK);
  cJSON *pts = tm_result_series(&r, "interface", "revolutions", "interface");
  CHECK(pts != NULL);
  tm_series_add(pts, 0, 0.02);
  tm_series_add(pts, 1, 0.5);
  CHECK(tm_result_series(&r, "interface", "ignored", "ignored") == pts);
  CHECK(cJSON_GetArraySize(pts) == 2);
  CHECK_STR(tm_json_at(r.doc, "/series/interface/x")->valuestring, "revolutions");
  CHECK_STR(tm_json_at(r.doc, "/series/interface/y")->valuestring, "interface");
  CHECK_NEAR(tm_json_at(r.doc, "/series/interface/points/1/1")->valuedouble, 0.5, 0);
  tm_series_add(NULL, 1, 2); /* harmless */

  for (int i = 0; i < 9; i++) { /* grows past the first capacity */
    char name[32];
    snprintf(name, sizeof name, "snapshot-rev%d.png", i);
    unsigned char *data = malloc(16);
    memset(data, i, 16);
    CHECK(tm_result_add_artifact(&r, name, "image/png", data, 16) == TM_OK);
  }
  CHECK(r.n_artifacts == 9);
  CHECK_STR(r.artifacts[8].name, "snapshot-rev8.png");
  CHECK(r.artifacts[8].data[15] == 8);

  tm_result_mark_output(&r, "interface");
  tm_result_mark_output(&r, "core");
  tm_result_mark_output(&r, "interface");
  CHECK(cJSON_GetArraySize(tm_json_at(r.doc, "/outputs")) == 2);
  tm_result_free(&r);
  CHECK(r.doc == NULL && r.artifacts == NULL);
  tm_result_free(&r);
  tm_result_free(NULL);
}

typedef struct {
  const char *text;
  size_t offset; /* expected byte offset of the syntax error */
} parse_case;

/* Offsets point at the first byte that cannot continue the document; when
 * the input ends too early, cJSON names its last byte. */
static const parse_case bad_parses[] = {
    {"", 0},
    {"{\"engine\": \"geometric\",}", 23},
    {"{\"a\": 1} x", 9},
    {"{\"a\": 1}{}", 8},
    {"{\"a\": tru}", 6},
    {"[1, 2", 4},
    {"{\"a\" 1}", 5},
    /* valid JSON, but a NUL would cut the C string: refused at the escape */
    {"{\"label\": \"ab\\u0000cd\"}", 13},
    {"{\"label\": \"\\\\\\u0000\"}", 13},
};

static void test_parse(void) {
  for (size_t i = 0; i < sizeof bad_parses / sizeof bad_parses[0]; i++) {
    size_t off = 999;
    const char *t = bad_parses[i].text;
    cJSON *d = tm_scene_parse(t, strlen(t), &off);
    CHECK(d == NULL);
    if (off != bad_parses[i].offset)
      fprintf(stderr, "parse of '%s': offset %zu, expected %zu\n", t, off, bad_parses[i].offset);
    CHECK(off == bad_parses[i].offset);
    cJSON_Delete(d);
  }
  /* an escaped backslash before u0000 is plain text, and other escapes pass */
  const char *text_u = "{\"label\": \"a\\\\u0000 \\u0041\"}";
  cJSON *l = tm_scene_parse(text_u, strlen(text_u), NULL);
  CHECK(l != NULL && strcmp(tm_json_at(l, "/label")->valuestring, "a\\u0000 A") == 0);
  cJSON_Delete(l);
  const char *ok = " {\"engine\": \"geometric\", \"seed\": 2}\n\t ";
  size_t off = 999;
  cJSON *d = tm_scene_parse(ok, strlen(ok), &off);
  CHECK(d != NULL);
  CHECK_NEAR(tm_json_at(d, "/seed")->valuedouble, 2, 0);
  cJSON_Delete(d);
  /* The length bounds the parse: no read past it, and the prefix is judged. */
  const char *prefix = "{\"a\": 1}GARBAGE";
  d = tm_scene_parse(prefix, 8, &off);
  CHECK(d != NULL);
  cJSON_Delete(d);
  d = tm_scene_parse(prefix, 5, &off);
  CHECK(d == NULL);
  CHECK(off <= 5);
  cJSON_Delete(d);
}

/* Error offsets must not come from cJSON's process-wide error pointer, which
 * concurrent parses (HTTP threads) overwrite. */
static void *parse_worker(void *arg) {
  const parse_case *pc = arg;
  long wrong = 0;
  for (int i = 0; i < 20000; i++) {
    size_t off = 999;
    cJSON *d = tm_scene_parse(pc->text, strlen(pc->text), &off);
    if (d || off != pc->offset) wrong++;
    cJSON_Delete(d);
  }
  return (void *)wrong;
}

static void test_parse_threads(void) {
  pthread_t a, b;
  pthread_create(&a, NULL, parse_worker, (void *)&bad_parses[1]);
  pthread_create(&b, NULL, parse_worker, (void *)&bad_parses[5]);
  void *ra, *rb;
  pthread_join(a, &ra);
  pthread_join(b, &rb);
  CHECK(ra == NULL && rb == NULL);
}

/* ---- a small engine for the driver: counts `steps` steps ---------------- */

typedef struct {
  int n, done;
  int fail_at; /* step that fails, or -1 */
  int *destroyed;
} count_state;

static int g_destroyed;

static tm_status cnt_validate(const cJSON *s, tm_errors *e) {
  tm_json_int_range(s, "/steps", 3, 1, 1000, e);
  return e->count ? TM_EINVAL : TM_OK;
}
static tm_status cnt_estimate(const cJSON *s, tm_estimate *est) {
  memset(est, 0, sizeof *est);
  est->steps = tm_json_num(s, "/steps", 3, NULL);
  est->elements = tm_json_num(s, "/elements", 10, NULL);
  snprintf(est->driver, sizeof est->driver, "/elements");
  return TM_OK;
}
static tm_status cnt_init(const cJSON *s, void **st, tm_errors *e) {
  count_state *c = calloc(1, sizeof *c);
  *st = c;
  if (!c) return TM_ENOMEM;
  c->n = (int)tm_json_num(s, "/steps", 3, NULL);
  c->fail_at = (int)tm_json_num(s, "/fail_at", -1, NULL);
  c->destroyed = &g_destroyed;
  if (tm_json_has(s, "/fail_init")) return tm_errors_add(e, "/fail_init", "init refused");
  return TM_OK;
}
static tm_status cnt_step(void *st, double *progress, bool *done, tm_errors *e) {
  count_state *c = st;
  if (c->done == c->fail_at) {
    tm_errors_add(e, "", "unstable at step %d", c->done);
    return TM_EUNSTABLE;
  }
  c->done++;
  *progress = (double)c->done / c->n;
  *done = c->done >= c->n;
  return TM_OK;
}
static tm_status cnt_observe(void *st, tm_result *r) {
  count_state *c = st;
  tm_series_add(tm_result_series(r, "count", "step", "done"), c->done, c->done);
  return TM_OK;
}
static tm_status cnt_finish(void *st, tm_result *r, tm_errors *e) {
  (void)e;
  count_state *c = st;
  tm_json_set_num(r->doc, "summary.done", c->done);
  return TM_OK;
}
static void cnt_destroy(void *st) {
  if (st) (*((count_state *)st)->destroyed)++;
  free(st);
}
static const tm_engine_ops counter = {
    .name = "counter", .title = "counts", .validate = cnt_validate,
    .estimate = cnt_estimate, .init = cnt_init, .step = cnt_step,
    .observe = cnt_observe, .finish = cnt_finish, .destroy = cnt_destroy};

static int cancel_after;
static int progress_calls;
static double last_progress;
static int cancel_cb(void *u) {
  int *calls = u;
  return ++*calls > cancel_after;
}
static void progress_cb(void *u, double f) {
  (void)u;
  progress_calls++;
  last_progress = f;
}

static void test_driver(void) {
  cJSON *scene = cJSON_Parse("{\"steps\": 5}");
  tm_result r;
  tm_errors e = {0};
  int calls = 0;
  tm_run_opts opts = {.cancelled = cancel_cb, .progress = progress_cb, .user = &calls};
  cancel_after = 1000;
  g_destroyed = 0;
  tm_result_init(&r);
  CHECK(tm_run_single(&counter, scene, &opts, &r, &e) == TM_OK);
  CHECK(e.count == 0);
  CHECK_NEAR(tm_json_at(r.doc, "/summary/done")->valuedouble, 5, 0);
  CHECK(cJSON_GetArraySize(tm_json_at(r.doc, "/series/count/points")) == 5);
  CHECK_NEAR(tm_json_at(r.doc, "/cost/engine_steps")->valuedouble, 5, 0);
  CHECK(cJSON_IsNumber(tm_json_at(r.doc, "/cost/wall_seconds")));
  CHECK(progress_calls >= 1 && last_progress == 1.0); /* the last step always reports */
  CHECK(g_destroyed == 1);
  tm_result_free(&r);

  /* Cancellation between steps: after two steps, finish is not called. */
  calls = 0;
  cancel_after = 2;
  tm_result_init(&r);
  CHECK(tm_run_single(&counter, scene, &opts, &r, &e) == TM_ECANCELED);
  CHECK(tm_json_at(r.doc, "/summary/done") == NULL);
  CHECK_NEAR(tm_json_at(r.doc, "/cost/engine_steps")->valuedouble, 2, 0);
  CHECK(g_destroyed == 2);
  tm_result_free(&r);

  /* A failing step returns its status with the engine's message. */
  cJSON_AddNumberToObject(scene, "fail_at", 3);
  tm_result_init(&r);
  CHECK(tm_run_single(&counter, scene, NULL, &r, &e) == TM_EUNSTABLE);
  CHECK(e.count == 1);
  CHECK_HAS(e.items[0].detail, "unstable at step 3");
  CHECK(g_destroyed == 3);
  tm_result_free(&r);
  tm_errors_clear(&e);

  /* A failed init still hands its partial state to destroy. */
  cJSON_AddTrueToObject(scene, "fail_init");
  tm_result_init(&r);
  CHECK(tm_run_single(&counter, scene, NULL, &r, &e) == TM_EINVAL);
  CHECK(g_destroyed == 4);
  CHECK_STR(e.items[0].pointer, "/fail_init");
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(scene);
}

static void test_scene_check(void) {
  tm_errors e = {0};
  cJSON *arr = cJSON_Parse("[1]");
  CHECK(tm_scene_check(arr, NULL, NULL, &e) == TM_EINVAL);
  CHECK(e.count == 1 && strcmp(e.items[0].pointer, "") == 0);
  tm_errors_clear(&e);
  cJSON *s = cJSON_Parse("{\"engine\": \"nonesuch\"}");
  CHECK(tm_scene_check(s, NULL, NULL, &e) == TM_EINVAL);
  CHECK(e.count >= 1);
  CHECK_STR(e.items[0].pointer, "/engine");
  CHECK_HAS(e.items[0].detail, "\"geometric\"");
  tm_errors_clear(&e);
  cJSON *noeng = cJSON_Parse("{\"label\": \"x\"}");
  CHECK(tm_scene_check(noeng, NULL, NULL, &e) == TM_EINVAL);
  CHECK(e.count >= 1);
  CHECK_STR(e.items[0].pointer, "/engine");
  tm_limits l = tm_limits_default();
  CHECK(l.max_elements > 0 && l.max_steps > 0 && l.max_bytes > 0 && l.max_seconds > 0);
  CHECK(tm_engine_find("geometric") != NULL);
  CHECK(tm_engine_find("nonesuch") == NULL);
  CHECK(tm_engine_find(NULL) == NULL);
  int n = 0;
  for (const tm_engine_ops *const *p = tm_engines(); *p; p++, n++) {
    const tm_engine_ops *o = *p;
    CHECK(o->name && o->validate && o->estimate && o->init && o->step && o->finish && o->destroy);
    CHECK(tm_engine_find(o->name) == o);
  }
  CHECK(n >= 3);
  CHECK_STR(tm_version(), "0.1.0");
  tm_errors_free(&e);
  cJSON_Delete(arr);
  cJSON_Delete(s);
  cJSON_Delete(noeng);
}

/* ---- the sweep driver's core onset, with a one-step engine whose core
 * fraction is known in closed form: core = (f - 0.5)^2 above f = 0.5, so
 * sqrt(core) is linear in f and the driver's interpolation must give the
 * onset 0.5 exactly, whatever the order of the sweep values. */

static tm_status core_validate(const cJSON *s, tm_errors *e) {
  tm_json_num_range(s, "/fill/level", 0.25, 0, true, 1, false, e);
  return e->count ? TM_EINVAL : TM_OK;
}
static tm_status core_estimate(const cJSON *s, tm_estimate *est) {
  (void)s;
  memset(est, 0, sizeof *est);
  est->steps = 1;
  est->elements = 1;
  return TM_OK;
}
static tm_status core_init(const cJSON *s, void **st, tm_errors *e) {
  (void)e;
  double *f = malloc(sizeof *f);
  *st = f;
  if (!f) return TM_ENOMEM;
  *f = tm_json_num(s, "/fill/level", 0.25, NULL);
  return TM_OK;
}
static tm_status core_step(void *st, double *progress, bool *done, tm_errors *e) {
  (void)st;
  (void)e;
  *progress = 1;
  *done = true;
  return TM_OK;
}
static tm_status core_finish(void *st, tm_result *r, tm_errors *e) {
  (void)e;
  double f = *(double *)st;
  tm_json_set_num(r->doc, "summary.efficiency", f);
  tm_json_set_num(r->doc, "summary.core_fraction", f > 0.5 ? (f - 0.5) * (f - 0.5) : 0);
  return TM_OK;
}
static void core_destroy(void *st) { free(st); }
static const tm_engine_ops corer = {
    .name = "corer", .title = "closed-form core", .validate = core_validate,
    .estimate = core_estimate, .init = core_init, .step = core_step,
    .finish = core_finish, .destroy = core_destroy};

static double sweep_onset(const char *sweep) {
  char text[256];
  snprintf(text, sizeof text, "{\"fill\": {\"level\": 0.2}, \"sweep\": %s}", sweep);
  cJSON *scene = cJSON_Parse(text);
  tm_result r;
  tm_errors e = {0};
  tm_run_opts opts = {.threads = 1};
  tm_result_init(&r);
  CHECK(tm_sweep_run(&corer, scene, &opts, &r, &e) == TM_OK);
  double onset = tm_json_num(r.doc, "/sweep/core_onset", NAN, NULL);
  tm_result_free(&r);
  tm_errors_free(&e);
  cJSON_Delete(scene);
  return onset;
}

static void test_sweep_core_onset(void) {
  CHECK_NEAR(sweep_onset("{\"parameter\": \"fill.level\", \"values\": [0.3, 0.4, 0.6, 0.7]}"),
             0.5, 1e-12);
  /* A downward from/to/step sweep and an unordered values list have the same
   * points, so the same onset (not their first point, which has a core). */
  CHECK_NEAR(sweep_onset("{\"parameter\": \"fill.level\", \"from\": 0.7, \"to\": 0.3, "
                         "\"step\": 0.1}"),
             0.5, 1e-12);
  CHECK_NEAR(sweep_onset("{\"parameter\": \"fill.level\", \"values\": [0.7, 0.3, 0.6, 0.4]}"),
             0.5, 1e-12);
  /* Every point has a core: the onset is at or below the lowest point. */
  CHECK_NEAR(sweep_onset("{\"parameter\": \"fill.level\", \"values\": [0.9, 0.7, 0.8]}"),
             0.7, 0);
}

int main(void) {
  test_result();
  test_parse();
  test_parse_threads();
  test_driver();
  test_scene_check();
  test_sweep_core_onset();
  return check_report("unit_result_run");
}
