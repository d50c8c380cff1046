/* initial.layout, the one implementation the dem and hybrid engines share
 * (tm_dem_scene_layout, engine/dem/layout.c):
 * 1. on a hand-built bed it gives each species its count of the lowest x
 *    (side_by_side) or y (layered), ties broken by id, in any slot order;
 * 2. dem and hybrid start the same scene from the same colouring: their
 *    first Lacey and segregation samples (revolution 0, the settled bed) are
 *    bitwise equal;
 * 3. a segregated start gives a Lacey index near 0 and the mixed one near 1;
 * 4. the seed: with the lattice fill a bed of identical spheres is the same
 *    whatever the seed (the seed only shuffles species over the sites, which
 *    side_by_side then overwrites); with fill.method "pour" the packing, and
 *    so the run, depends on the seed (tests/bench/README.md, "hybrid":
 *    the seed spread needs pour). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/dem_scene.h"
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

/* Two identical 1.5 mm species in a quasi-2-D slab (about 1,000 particles). */
static const char *SCENE =
    "{\"engine\": \"dem\","
    " \"species\": ["
    "  {\"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6, \"mass_fraction\": 0.5},"
    "  {\"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6, \"mass_fraction\": 0.5}],"
    " \"container\": {\"shape\": \"slab\", \"radius\": 0.025, \"length\": 0.006},"
    " \"fill\": {\"level\": 0.4}, \"rotation\": {\"rpm\": 5, \"revolutions\": 0.004},"
    " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 24},"
    " \"initial\": {\"layout\": \"side_by_side\"},"
    " \"dem\": {\"settle\": {\"max_time\": 0.12}, \"series_points\": 1},"
    " \"outputs\": [\"lacey\", \"segregation\"], \"seed\": 1}";

typedef struct {
  double lacey0, seg0, lacey_end;
  long particles;
} first;

static double point(const cJSON *ser, const char *name, int last) {
  const cJSON *p = cJSON_GetObjectItem(cJSON_GetObjectItem(ser, name), "points");
  int n = cJSON_GetArraySize(p);
  if (n < 1) return NAN;
  return cJSON_GetArrayItem(cJSON_GetArrayItem(p, last ? n - 1 : 0), 1)->valuedouble;
}

/* Runs SCENE with the engine, layout, fill method and seed given. */
static first run(const char *engine, const char *layout, const char *method, int seed) {
  cJSON *sc = cJSON_Parse(SCENE);
  cJSON_ReplaceItemInObject(sc, "engine", cJSON_CreateString(engine));
  if (strcmp(engine, "dem") == 0) cJSON_DeleteItemFromObject(sc, "material");
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(sc, "initial"), "layout", cJSON_CreateString(layout));
  cJSON_AddStringToObject(cJSON_GetObjectItem(sc, "fill"), "method", method);
  cJSON_ReplaceItemInObject(sc, "seed", cJSON_CreateNumber(seed));
  tm_errors e = {0};
  tm_run_opts o = {0};
  o.threads = 1;
  o.limits = tm_limits_default();
  tm_result res;
  tm_result_init(&res);
  first f = {NAN, NAN, NAN, 0};
  tm_status st = tm_run(sc, &o, &res, &e);
  CHECK(st == TM_OK, "%s %s %s seed %d: status %d %s %s", engine, layout, method, seed, st,
        e.count ? e.items[0].pointer : "", e.count ? e.items[0].detail : "");
  if (st == TM_OK) {
    const cJSON *ser = cJSON_GetObjectItem(res.doc, "series");
    f.lacey0 = point(ser, "lacey", 0);
    f.seg0 = point(ser, "segregation", 0);
    f.lacey_end = point(ser, "lacey", 1);
    f.particles = (long)cJSON_GetObjectItem(cJSON_GetObjectItem(res.doc, "cost"), "particles")->valuedouble;
  }
  printf("%-6s %-12s %-7s seed %d: %ld particles, Lacey %.6f (end %.6f), segregation %.6f\n", engine,
         layout, method, seed, f.particles, f.lacey0, f.lacey_end, f.seg0);
  tm_result_free(&res);
  tm_errors_free(&e);
  cJSON_Delete(sc);
  return f;
}

static void unit(void) {
  /* 7 particles, 3 of species 0 and 4 of species 1; x has a tie (ids 2, 5) */
  tm_dem_scene c;
  memset(&c, 0, sizeof c);
  c.nspecies = 2;
  c.sp[0].count = 3;
  c.sp[1].count = 4;
  double x[7] = {0.5, -0.2, 0.1, 0.9, -0.7, 0.1, 0.3}, y[7] = {3, 1, 0, 2, 6, 5, 4};
  double xr[28];
  for (int i = 0; i < 7; i++) xr[4 * i] = x[i], xr[4 * i + 1] = y[i], xr[4 * i + 2] = 0, xr[4 * i + 3] = 1;
  int32_t sp[7];
  /* side by side: lowest x are ids 4 (-0.7), 1 (-0.2), then the tie 2/5 at 0.1: id 2 */
  c.layout = TM_DEM_LAYOUT_SIDE;
  CHECK(tm_dem_scene_layout(&c, 7, xr, sp) == TM_OK, "side_by_side runs");
  int want_side[7] = {1, 0, 0, 1, 0, 1, 1};
  for (int i = 0; i < 7; i++) CHECK(sp[i] == want_side[i], "side_by_side: id %d species %d, want %d", i, sp[i], want_side[i]);
  /* layered: lowest y are ids 2 (0), 1 (1), 3 (2) */
  c.layout = TM_DEM_LAYOUT_LAYERED;
  tm_dem_scene_layout(&c, 7, xr, sp);
  int want_lay[7] = {1, 0, 0, 0, 1, 1, 1};
  for (int i = 0; i < 7; i++) CHECK(sp[i] == want_lay[i], "layered: id %d species %d, want %d", i, sp[i], want_lay[i]);
  /* mixed leaves the colours alone */
  int32_t keep[7] = {5, 5, 5, 5, 5, 5, 5};
  c.layout = TM_DEM_LAYOUT_MIXED;
  tm_dem_scene_layout(&c, 7, xr, keep);
  for (int i = 0; i < 7; i++) CHECK(keep[i] == 5, "mixed changed id %d", i);
}

int main(void) {
  unit();
  first d = run("dem", "side_by_side", "lattice", 1), h = run("hybrid", "side_by_side", "lattice", 1);
  /* the same settled bed (the hybrid settles with dem's reader, fill and
   * settling) and the same colouring: bitwise the same first sample */
  CHECK(d.particles > 300 && d.particles == h.particles, "particles %ld and %ld", d.particles, h.particles);
  CHECK(d.lacey0 == h.lacey0 && fabs(d.seg0 - h.seg0) < 1e-12,
        "dem and hybrid start from the same colouring: Lacey %.17g vs %.17g, segregation %.17g vs %.17g "
        "(the segregation index sums in slot order, so only to rounding)",
        d.lacey0, h.lacey0, d.seg0, h.seg0);
  /* Segregated: only the sample cells (3 diameters, tm_dem_lacey_cell) the
   * interface cuts hold both species; a cut cell loses at most all of its
   * share of the segregated variance (when cut in half), so the index is at
   * most the cut cells' share of the sampled ones: side by side one column
   * of the 9-10 across the bed (R = 25 mm, f = 0.4), below 0.2; layered one
   * row of the 3-4 sampled rows, below 0.34 (at a uniform cut fraction the
   * expectation is 2/3 of the share). Mixed: the lattice fill shuffles
   * species over the sites, a random mixture, so about 1 (hand-built mixed
   * and segregated beds: tests/validation/dem/test_lacey). */
  CHECK(d.lacey0 >= -0.05 && d.lacey0 < 0.2, "side_by_side start: Lacey %g in [-0.05, 0.2)", d.lacey0);
  first l = run("dem", "layered", "lattice", 1);
  CHECK(l.lacey0 >= -0.05 && l.lacey0 < 0.34, "layered start: Lacey %g in [-0.05, 0.34)", l.lacey0);
  first m = run("dem", "mixed", "lattice", 1);
  CHECK(m.lacey0 > 0.7 && m.lacey0 < 1.3, "mixed start: Lacey %g in (0.7, 1.3)", m.lacey0);
  /* the seed: no effect on the lattice bed of identical spheres, an effect
   * on the poured one */
  first d2 = run("dem", "side_by_side", "lattice", 2);
  CHECK(d2.lacey0 == d.lacey0 && d2.lacey_end == d.lacey_end,
        "lattice fill, seeds 1 and 2: the same run (Lacey %.17g / %.17g)", d.lacey_end, d2.lacey_end);
  first p1 = run("dem", "side_by_side", "pour", 1), p2 = run("dem", "side_by_side", "pour", 2);
  CHECK(p1.lacey0 != p2.lacey0, "pour fill, seeds 1 and 2: different packings (Lacey %.17g / %.17g)",
        p1.lacey0, p2.lacey0);
  CHECK(p1.lacey0 >= -0.05 && p1.lacey0 < 0.2, "pour side_by_side start: Lacey %g < 0.2", p1.lacey0);
  printf("dem_layout: %d failures\n", failures);
  return failures ? 1 : 0;
}
