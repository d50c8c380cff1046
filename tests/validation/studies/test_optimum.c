/* The optimum study (engine/study/optimum.c):
 * 1. against a closed form: a one-step engine whose efficiency is
 *    1 - 4 (f - 0.37)^2 plus a seed-dependent offset (the same at every fill,
 *    as common random numbers make it) must give f = 0.37 to 1e-6 (the
 *    parabola estimator is exact on a parabola) with the interval holding it;
 * 2. the iterative interface: handing a batch's results back in reverse
 *    order gives the same study as tm_study_run;
 * 3. on the triangle and the circle of Table 1 (256 cells, 10 revolutions,
 *    4 seed replicates) it agrees with the dense sweep (steps of 0.01, the
 *    same seeds; smoothed as in tests/bench/studies) to 0.01 in fill and in
 *    efficiency with at most a third of the sweep's runs. The full five
 *    shapes are tests/bench/studies/bench_optimum (tests/bench/README.md);
 * 4. boundary_layer_fit round trip: core area fractions the geometric engine
 *    gives a square drum with a 6-diameter layer at four fills (computed at
 *    512 cells) are fitted back (model at 256 cells) to 6 +- 0.5 diameters,
 *    the interval holding 6 (issue 13). */
#include "optimum_ref.h"
#include "tumbler/study.h"

static int failures;
#define CHECK(c, ...)                                                     \
  do {                                                                    \
    if (!(c)) {                                                           \
      failures++;                                                         \
      fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);                \
      fprintf(stderr, __VA_ARGS__);                                       \
      fprintf(stderr, "\n");                                              \
    }                                                                     \
  } while (0)

/* ---- a closed-form engine ---- */
static tm_status cf_validate(const cJSON *s, tm_errors *e) {
  tm_json_num_range(s, "/fill/level", 0.25, 0, true, 1, false, e);
  return e->count ? TM_EINVAL : TM_OK;
}
static tm_status cf_estimate(const cJSON *s, tm_estimate *est) {
  (void)s;
  memset(est, 0, sizeof *est);
  est->steps = est->elements = 1;
  return TM_OK;
}
static tm_status cf_init(const cJSON *s, void **st, tm_errors *e) {
  (void)e;
  double *v = malloc(2 * sizeof *v);
  *st = v;
  if (!v) return TM_ENOMEM;
  v[0] = tm_json_num(s, "/fill/level", 0.25, NULL);
  v[1] = tm_json_num(s, "/seed", 1, NULL);
  return TM_OK;
}
static tm_status cf_step(void *st, double *p, bool *done, tm_errors *e) {
  (void)st;
  (void)e;
  *p = 1;
  *done = true;
  return TM_OK;
}
static tm_status cf_finish(void *st, tm_result *r, tm_errors *e) {
  (void)e;
  double *v = st, f = v[0];
  tm_json_set_num(r->doc, "summary.efficiency",
                  1 - 4 * (f - 0.37) * (f - 0.37) + 0.01 * fmod(v[1] * 7.3, 1.0));
  return TM_OK;
}
static void cf_destroy(void *st) { free(st); }
static const tm_engine_ops closed = {
    .name = "closed", .title = "closed form", .validate = cf_validate,
    .estimate = cf_estimate, .init = cf_init, .step = cf_step,
    .finish = cf_finish, .destroy = cf_destroy};

static const char *k_body =
    "{\"study\": \"optimum\", \"scene\": {\"fill\": {\"level\": 0.2}}, \"replicates\": 3}";

static void closed_form(void) {
  cJSON *body = cJSON_Parse(k_body);
  tm_result r;
  tm_errors e = {0};
  tm_result_init(&r);
  tm_run_opts o = {.threads = 2};
  CHECK(tm_study_run(&closed, body, &o, &r, &e) == TM_OK, "closed-form study runs");
  double v = tm_json_num(r.doc, "/study/optimum/value", NAN, NULL);
  double lo = tm_json_num(r.doc, "/study/optimum/interval/0", NAN, NULL);
  double hi = tm_json_num(r.doc, "/study/optimum/interval/1", NAN, NULL);
  int runs = (int)tm_json_num(r.doc, "/study/optimum/runs", 0, NULL);
  printf("closed form: optimum %.9f (exact 0.37), interval [%.4f, %.4f], %d runs\n", v, lo, hi,
         runs);
  CHECK(fabs(v - 0.37) < 1e-6, "parabola vertex exact on a parabola (got %.9f)", v);
  CHECK(lo <= 0.37 && hi >= 0.37 && hi - lo < 0.1, "interval holds 0.37");
  CHECK(runs % 3 == 0 && runs <= 3 * 20, "runs in whole evaluations of 3 replicates (%d)", runs);
  /* 2. the same study driven by hand, results put back in reverse order. */
  tm_study *s = tm_study_create(body, &closed, &e);
  CHECK(s != NULL, "study created");
  int batches = 0;
  while (s) {
    int first, count;
    CHECK(tm_study_iterate(s, &first, &count) == TM_OK, "iterate");
    if (tm_study_test(s)) break;
    batches++;
    for (int k = first + count - 1; k >= first; k--) {
      tm_result cr;
      tm_errors ce = {0};
      tm_result_init(&cr);
      tm_status st = tm_run_leaf(&closed, tm_study_child(s, k), NULL, &cr, &ce);
      tm_study_put(s, k, st, cr.doc, NULL);
      tm_study_put(s, k, TM_EINVAL, NULL, "ignored: a second put"); /* idempotent */
      tm_result_free(&cr);
      tm_errors_free(&ce);
    }
    if (batches > 50) break;
  }
  tm_result r2;
  tm_result_init(&r2);
  CHECK(s && tm_study_finish(s, &r2, &e) == TM_OK, "hand-driven study finishes");
  char *a = cJSON_PrintUnformatted(tm_json_at(r.doc, "/study"));
  char *b = cJSON_PrintUnformatted(tm_json_at(r2.doc, "/study"));
  CHECK(a && b && strcmp(a, b) == 0, "reverse-order puts give the same study as tm_study_run");
  CHECK(batches >= 3, "the optimum runs in several batches (%d)", batches);
  free(a);
  free(b);
  tm_study_destroy(s);
  tm_result_free(&r);
  tm_result_free(&r2);
  tm_errors_free(&e);
  cJSON_Delete(body);
}

static void table1(void) {
  static const struct { const char *name, *container; } shapes[] = {
      {"triangle", "{\"shape\": \"regular_polygon\", \"sides\": 3, \"radius\": 0.1}"},
      {"circle", "{\"shape\": \"circle\", \"radius\": 0.1}"},
  };
  for (int k = 0; k < 2; k++) {
    char scene[800], body[1200];
    table1_scene(scene, sizeof scene, shapes[k].container, 256);
    snprintf(body, sizeof body, "%s, \"sweep\": {\"parameter\": \"fill.level\", \"from\": 0.05, "
             "\"to\": 0.95, \"step\": 0.01, \"replicates\": 4}}", scene);
    double w1, w2;
    cJSON *sw = run(body, &w1);
    snprintf(body, sizeof body, "{\"study\": \"optimum\", \"scene\": %s}, \"replicates\": 4}",
             scene);
    cJSON *op = run(body, &w2);
    CHECK(sw && op, "%s: sweep and study run", shapes[k].name);
    if (!sw || !op) continue;
    double sf = tm_json_num(sw, "/sweep/optimum/value", NAN, NULL);
    double sm = sweep_smoothed(sw, sf);
    double se = tm_json_num(sw, "/sweep/optimum/efficiency", NAN, NULL);
    double of = tm_json_num(op, "/study/optimum/value", NAN, NULL);
    double oe = tm_json_num(op, "/study/optimum/metric", NAN, NULL);
    int runs = (int)tm_json_num(op, "/study/optimum/runs", 0, NULL);
    printf("%-8s sweep f=%.3f (smoothed %.3f) eff %.4f, %d runs %.1f s | study f=%.3f eff "
           "%.4f, %d runs %.1f s\n", shapes[k].name, sf, sm, se, 91 * 4, w1, of, oe, runs, w2);
    CHECK(fabs(of - sm) <= 0.01, "%s: fill within 0.01 of the sweep's (%.4f vs %.4f)",
          shapes[k].name, of, sm);
    CHECK(fabs(oe - se) <= 0.01, "%s: efficiency within 0.01 (%.4f vs %.4f)", shapes[k].name,
          oe, se);
    CHECK(3 * runs <= 91 * 4, "%s: at most a third of the sweep's runs (%d of %d)",
          shapes[k].name, runs, 91 * 4);
    cJSON_Delete(sw);
    cJSON_Delete(op);
  }
}

static void boundary_layer_round_trip(void) {
  const char *base =
      "{\"engine\": \"geometric\", \"container\": {\"shape\": \"regular_polygon\", "
      "\"sides\": 4, \"radius\": 0.1}, \"rotation\": {\"revolutions\": 1}, \"material\": "
      "{\"dynamic_angle\": 60, \"static_angle\": 52}, \"outputs\": [\"core\"]";
  const double fills[] = {0.6, 0.7, 0.8, 0.9};
  char data[1000] = "", text[3000];
  for (int i = 0; i < 4; i++) {
    snprintf(text, sizeof text, "%s, \"resolution\": {\"cells\": 512}, \"fill\": {\"level\": "
             "%g}, \"boundary_layer\": {\"depth\": 6, \"particle_diameter\": 0.001}}", base,
             fills[i]);
    double w;
    cJSON *r = run(text, &w);
    double c = tm_json_num(r, "/summary/core_fraction", NAN, NULL);
    CHECK(isfinite(c) && c >= 0, "core fraction at fill %g", fills[i]);
    snprintf(data + strlen(data), sizeof data - strlen(data), "%s{\"fill\": %g, "
             "\"core_fraction\": %.17g}", i ? ", " : "", fills[i], c);
    cJSON_Delete(r);
  }
  snprintf(text, sizeof text, "{\"study\": \"boundary_layer_fit\", \"scene\": %s, "
           "\"resolution\": {\"cells\": 256}}, \"particle_diameter\": 0.001, \"data\": [%s]}",
           base, data);
  double w;
  cJSON *r = run(text, &w);
  double dd = tm_json_num(r, "/study/boundary_layer/diameters", NAN, NULL);
  double lo = tm_json_num(r, "/study/boundary_layer/interval/0", NAN, NULL);
  double hi = tm_json_num(r, "/study/boundary_layer/interval/1", NAN, NULL);
  double m = tm_json_num(r, "/study/boundary_layer/metres", NAN, NULL);
  printf("boundary layer round trip: %.4f diameters (%.5f m), interval [%.3f, %.3f], %.0f runs, "
         "%.1f s\n", dd, m, lo, hi, tm_json_num(r, "/study/boundary_layer/runs", 0, NULL), w);
  CHECK(fabs(dd - 6) <= 0.5, "fitted back to 6 +- 0.5 diameters (got %g)", dd);
  CHECK(lo <= 6 && hi >= 6, "interval holds 6");
  CHECK(fabs(m - dd * 0.001) < 1e-12, "metres = diameters x particle diameter");
  cJSON_Delete(r);
}

int main(void) {
  closed_form();
  boundary_layer_round_trip();
  table1();
  printf("validation_studies_optimum: %d failure(s)\n", failures);
  return failures ? 1 : 0;
}
