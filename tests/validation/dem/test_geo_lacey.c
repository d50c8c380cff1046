/* The dem engine's Lacey index on the geometric grid (geometric output
 * "lacey", engine/geometric/lacey.c), the measure tests/bench/hybrid/ident.sh
 * compares the engines with:
 * 1. a side-by-side start reads near 0: only the sample cells the vertical
 *    interface cuts hold both species, so the index is at most their share
 *    of the sampled cells (one column of about 20 here: below 0.1);
 * 2. after 20 revolutions the circle at 30 % fill is mixed at the scale of
 *    the sample cells: with one particle per grid cell the index reaches
 *    about 1, like the engine's own interface measure (a random mixture
 *    scores 1 on both);
 * 3. the random-mixture variance follows particles_per_cell: with n particles
 *    per cell M = (s0 - s) / (s0 - s0 / n), so for the same grid (same s)
 *    M (1 - 1/n) is the same: M rises when n falls, and n = phi ppc with
 *    phi the sampled cells' mean fill (0.5-1: cells under a quarter full
 *    are not sampled) solves M1 (1 - 1/(25 phi)) = M2 (1 - 1/(5 phi));
 * 4. bad fields are refused by JSON pointer. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

static int failures;
#define CHECK(c, ...)                             \
  do {                                            \
    if (!(c)) {                                   \
      failures++;                                 \
      printf("FAIL %s:%d: ", __FILE__, __LINE__); \
      printf(__VA_ARGS__);                        \
      printf("\n");                               \
    }                                             \
  } while (0)

static const char *SCENE =
    "{\"engine\": \"geometric\", \"container\": {\"shape\": \"circle\", \"radius\": 0.03},"
    " \"fill\": {\"level\": 0.3}, \"rotation\": {\"direction\": \"ccw\", \"revolutions\": 20},"
    " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 23},"
    " \"initial\": {\"layout\": \"side_by_side\"}, \"resolution\": {\"cells\": 200},"
    " \"outputs\": [\"interface\", \"lacey\"], \"lacey\": {\"cell\": 0.0015}, \"seed\": 1}";

static cJSON *run(const char *patch_ptr, const char *patch_val, tm_status *st, tm_errors *e) {
  cJSON *sc = cJSON_Parse(SCENE);
  if (patch_ptr) {
    cJSON *v = cJSON_Parse(patch_val);
    tm_json_put(sc, patch_ptr, v);
    cJSON_Delete(v);
  }
  tm_run_opts o = {0};
  o.threads = 1;
  o.limits = tm_limits_default();
  tm_result res;
  tm_result_init(&res);
  *st = tm_run(sc, &o, &res, e);
  cJSON *doc = *st == TM_OK ? cJSON_Duplicate(res.doc, 1) : NULL;
  tm_result_free(&res);
  cJSON_Delete(sc);
  return doc;
}

static double pt(const cJSON *doc, const char *ser, int last) {
  const cJSON *p = cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "series"), ser), "points");
  int n = cJSON_GetArraySize(p);
  return n ? cJSON_GetArrayItem(cJSON_GetArrayItem(p, last ? n - 1 : 0), 1)->valuedouble : NAN;
}

static void refused(const char *ptr, const char *val, const char *want) {
  tm_status st;
  tm_errors e = {0};
  cJSON *d = run(ptr, val, &st, &e);
  int found = 0;
  for (size_t i = 0; i < e.count; i++) found |= !strcmp(e.items[i].pointer, want);
  CHECK(st == TM_EINVAL && found, "%s = %s refused at %s (status %d, first %s)", ptr, val, want, st,
        e.count ? e.items[0].pointer : "-");
  cJSON_Delete(d);
  tm_errors_free(&e);
}

int main(void) {
  tm_status st;
  tm_errors e = {0};
  /* 200 cells across 6 cm: h = 0.3 mm, the 1.5 mm sample cell is 5 x 5 grid cells */
  cJSON *a = run(NULL, NULL, &st, &e);
  CHECK(st == TM_OK, "run: %d %s", st, e.count ? e.items[0].detail : "");
  tm_errors_free(&e);
  double m0 = pt(a, "lacey", 0), m1 = pt(a, "lacey", 1), i1 = pt(a, "interface", 1);
  printf("one particle per grid cell: Lacey %.4f -> %.4f, interface -> %.4f\n", m0, m1, i1);
  CHECK(m0 > -0.05 && m0 < 0.1, "side-by-side start: Lacey %g in (-0.05, 0.1)", m0);
  CHECK(m1 > 0.7 && m1 < 1.3, "after 20 revolutions: Lacey %g in (0.7, 1.3)", m1);
  CHECK(i1 > 0.7, "the interface measure agrees that it is mixed (%g)", i1);
  const cJSON *sm = cJSON_GetObjectItem(a, "summary");
  CHECK(cJSON_IsNumber(cJSON_GetObjectItem(sm, "lacey_final")) &&
            cJSON_GetObjectItem(sm, "lacey_final")->valuedouble == m1,
        "summary.lacey_final is the last point");
  /* the same grid with 5 particles per sample cell instead of 25 */
  e = (tm_errors){0};
  cJSON *b = run("/lacey/particles_per_cell", "5", &st, &e);
  CHECK(st == TM_OK, "run ppc 5: %d", st);
  tm_errors_free(&e);
  double b1 = pt(b, "lacey", 1);
  double phi = (b1 / 5 - m1 / 25) / (b1 - m1);
  printf("5 particles per cell: Lacey -> %.4f; mean fill of a sampled cell %.3f\n", b1, phi);
  CHECK(b1 > m1, "fewer particles per cell, a larger random-mixture variance: %g > %g", b1, m1);
  CHECK(phi > 0.5 && phi <= 1.0 + 1e-9, "the two runs imply a mean fill %g in (0.5, 1]", phi);
  refused("/lacey/cell", "0.0001", "/lacey/cell");             /* below a grid cell */
  refused("/lacey/particles_per_cell", "0.5", "/lacey/particles_per_cell");
  refused("/outputs", "[\"interface\"]", "/lacey");            /* lacey fields without the output */
  refused("/lacey/bogus", "1", "/lacey/bogus");
  cJSON_Delete(a);
  cJSON_Delete(b);
  printf("dem_geo_lacey: %d failures\n", failures);
  return failures ? 1 : 0;
}
