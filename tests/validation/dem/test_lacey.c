/* The Lacey index (tm_dem_lacey_index) on hand-built beds whose answer is
 * known by construction: a fully segregated bed gives 0 and a random mixture
 * gives 1, for equal sizes and for a 3:1 size ratio (where the index the
 * engine had before, count weights and the equal-size random variance, read
 * far below 1 for a random mixture). Then the bidisperse slab of
 * schema/examples/dem-segregation-slab.json through tm_run: its initial
 * random mixture must read near 1, and no point below -0.1.
 *
 * Tolerance of the random beds: the estimator of the cell variance has a
 * relative standard deviation sqrt(2 / cells) about sR^2 for a random mixture,
 * so M has sd(M) = sqrt(2 / cells) sR^2 / (s0^2 - sR^2); the test prints it
 * and accepts |M - 1| < 5 sd(M) + 0.02 (0.02: the linearisation of the
 * fraction in the random-variance formula, output.c, at these sample sizes). */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>
#include <stdint.h>
#include <stdlib.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

#define BOX 0.06 /* m: the beds fill [0, BOX]^2 x [0, DEPTH] */
#define DEPTH 0.012

typedef struct {
  int n, cap;
  double *xr;
  int32_t *sp;
} bed;

static void put(bed *b, double x, double y, double z, double r, int s) {
  if (b->n == b->cap) {
    b->cap = b->cap ? 2 * b->cap : 1024;
    b->xr = realloc(b->xr, sizeof(double) * 4 * (size_t)b->cap);
    b->sp = realloc(b->sp, sizeof(int32_t) * (size_t)b->cap);
  }
  double *p = b->xr + 4 * b->n;
  p[0] = x, p[1] = y, p[2] = z, p[3] = r;
  b->sp[b->n++] = s;
}

/* Equal spheres of radius r on a cubic lattice of spacing 2r; species 0 where
 * x < BOX/2 (segregated) or at random with probability 1/2. */
static void lattice(bed *b, double r, int segregated, gsl_rng *rng) {
  double d = 2 * r;
  for (double z = r; z < DEPTH; z += d)
    for (double y = r; y < BOX; y += d)
      for (double x = r; x < BOX; x += d)
        put(b, x, y, z, r, segregated ? x >= 0.5 * BOX : gsl_rng_uniform(rng) < 0.5);
}

/* Two sizes, 3:1, at equal total volume: small ones (radius r) and large
 * ones (3r) at independent uniform positions (a random mixture by definition;
 * overlaps do not matter to the index) or the large ones confined to
 * x < BOX/2 and the small ones to x >= BOX/2, at the same densities. */
static void bidisperse(bed *b, double r, int segregated, gsl_rng *rng) {
  double vbox = BOX * BOX * DEPTH, phi = 0.55;
  double vs = 4.0 / 3.0 * M_PI * r * r * r, vl = 27 * vs;
  long ns = lround(0.5 * phi * vbox / vs), nl = lround(0.5 * phi * vbox / vl);
  for (long k = 0; k < nl + ns; k++) {
    int large = k < nl;
    double x = gsl_rng_uniform(rng) * BOX;
    if (segregated) x = 0.5 * x + (large ? 0 : 0.5 * BOX);
    /* species 0 = small */
    put(b, x, gsl_rng_uniform(rng) * BOX, gsl_rng_uniform(rng) * DEPTH, large ? 3 * r : r,
        large ? 1 : 0);
  }
}

static void check(const char *what, bed *b, double want) {
  double lo[3] = {0, 0, 0}, hi[3] = {BOX, BOX, DEPTH};
  double cell = tm_dem_lacey_cell(b->n, b->xr);
  /* for the segregated beds, cells must not straddle x = BOX/2 */
  int k = (int)ceil(BOX / cell);
  if (k % 2) k++;
  cell = BOX / k;
  tm_dem_lacey_info in;
  double M = tm_dem_lacey_index(b->n, b->xr, b->sp, 0, cell, lo, hi, &in);
  double sd = sqrt(2.0 / in.cells) * in.variance_random /
              (in.variance_segregated - in.variance_random);
  double tol = want == 0 ? 0.02 : 5 * sd + 0.02;
  printf("%-34s n %6d cells %4d (side %.4g m) p %.3f s2 %.4g s0^2 %.4g sR^2 %.4g  M %.4f "
         "(want %g +- %.3f)\n",
         what, b->n, in.cells, cell, in.mean, in.variance, in.variance_segregated,
         in.variance_random, M, want, tol);
  CHECK(fabs(M - want) < tol, "%s: Lacey index %.4f, expected %g +- %.3f", what, M, want, tol);
  free(b->xr);
  free(b->sp);
  memset(b, 0, sizeof *b);
}

/* The slab example, settled and turned briefly: its Lacey series. */
static void slab(void) {
  FILE *f = fopen(TUMBLER_SOURCE_DIR "/schema/examples/dem-segregation-slab.json", "rb");
  CHECK(f != NULL, "cannot open the slab example");
  if (!f) return;
  char text[8192];
  size_t len = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[len] = 0;
  size_t off;
  cJSON *scene = tm_scene_parse(text, len, &off);
  /* a fiftieth of a revolution: the index of the initial mixture is the point;
   * the segregation run itself is in tests/validation/dem/test_segregation.c */
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(scene, "rotation"), "revolutions",
                            cJSON_CreateNumber(0.02));
  cJSON_DeleteItemFromObject(scene, "snapshots");
  cJSON_ReplaceItemInObject(scene, "outputs", cJSON_CreateStringArray(
                                                  (const char *[]){"lacey", "segregation"}, 2));
  cJSON *dem = cJSON_GetObjectItem(scene, "dem");
  cJSON_AddNumberToObject(dem, "series_points", 2);
  tm_errors errs = {0};
  tm_result r;
  tm_result_init(&r);
  tm_status st = tm_scene_check(scene, NULL, NULL, &errs);
  if (st == TM_OK) {
    tm_run_opts o = {0};
    o.threads = 1;
    st = tm_run(scene, &o, &r, &errs);
  }
  for (size_t i = 0; i < errs.count; i++)
    printf("  error %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  CHECK(st == TM_OK, "slab run failed");
  const cJSON *pts = tm_json_at(r.doc, "/series/lacey/points"), *q;
  int n = 0;
  cJSON_ArrayForEach(q, pts) {
    double x = cJSON_GetNumberValue(cJSON_GetArrayItem(q, 0));
    double y = cJSON_GetNumberValue(cJSON_GetArrayItem(q, 1));
    printf("slab: %g particles, rev %.3f Lacey %.4f\n",
           cJSON_GetNumberValue(tm_json_at(r.doc, "/cost/particles")), x, y);
    /* a random fill of a settled bed: near 1 (the fill places the large ones
     * at random and the small ones on the lattice between them; 0.8 leaves
     * room for the settling's own sorting), and never far below 0 */
    if (n == 0) CHECK(y > 0.8 && y < 1.2, "initial Lacey index %.4f, expected near 1", y);
    CHECK(y > -0.1, "Lacey index %.4f at %.3f rev: below 0", y, x);
    n++;
  }
  CHECK(n >= 2, "lacey series has %d points", n);
  tm_result_free(&r);
  tm_errors_free(&errs);
  cJSON_Delete(scene);
}

int main(void) {
  gsl_set_error_handler_off();
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 11);
  bed b = {0};
  lattice(&b, 0.0005, 1, rng);
  check("equal sizes, segregated", &b, 0);
  lattice(&b, 0.0005, 0, rng);
  check("equal sizes, random", &b, 1);
  bidisperse(&b, 0.0005, 1, rng);
  check("3:1, segregated", &b, 0);
  bidisperse(&b, 0.0005, 0, rng);
  check("3:1, random", &b, 1);
  gsl_rng_free(rng);
  slab();
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
