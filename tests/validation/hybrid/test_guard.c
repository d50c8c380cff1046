/* The hybrid's guard (engine/hybrid/hybrid.c): flowing particles must never
 * come to rest inside the frozen bulk. A 3:1 bed (the Figure 18 mix: small
 * dense, large light) with a thin boundary layer (2 diameters) turns 0.2
 * revolution; the deepest overlap of any pair in the bed (relative to the
 * smaller radius), read from the vtk snapshots, must stay what gravity
 * settling gives (the same run's snapshot at revolution 0) and the guard must
 * have entered bulk particles. Reference: without the guard (main 9ee9739)
 * the same scene reached 1.12 at 0.1 revolution and 2.54 at 0.2 (273 pairs
 * beyond 0.2), against 0.100 after settling: small particles worked through
 * the shell and fell into bulk particles that were not in the DEM system,
 * which blew up the Figure 18 run at f = 0.4 (avalanche 11). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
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
    "{\"engine\": \"hybrid\","
    " \"species\": ["
    "  {\"name\": \"small dense\", \"radius\": 0.0005, \"density\": 7500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5},"
    "  {\"name\": \"large light\", \"radius\": 0.0015, \"density\": 2500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5}],"
    " \"container\": {\"shape\": \"slab\", \"radius\": 0.016, \"length\": 0.009},"
    " \"fill\": {\"level\": 0.5, \"method\": \"lattice\"},"
    " \"rotation\": {\"rpm\": 1, \"revolutions\": 0.2},"
    " \"material\": {\"dynamic_angle\": 31, \"static_angle\": 25},"
    " \"hybrid\": {\"boundary_layer\": 2},"
    " \"dem\": {\"settle\": {\"max_time\": 0.3}},"
    " \"outputs\": [\"vtk\"], \"snapshots\": {\"revolutions\": [0, 0.1, 0.2]}, \"seed\": 1}";

/* Deepest pair overlap / smaller radius of the particles in a vtk artifact
 * (POINTS then SCALARS radius, as tm_dem_bed_vtk writes them); -1 if bad. */
static double worst_overlap(const char *text, int *count) {
  const char *p = strstr(text, "POINTS ");
  int n = 0;
  if (!p || sscanf(p, "POINTS %d", &n) != 1 || n <= 0) return -1;
  double *x = malloc(sizeof(double) * 4 * (size_t)n);
  if (!x) return -1;
  p = strchr(p, '\n');
  for (int i = 0; i < n && p; i++) {
    char *e;
    for (int k = 0; k < 3; k++) x[4 * i + k] = strtod(p, &e), p = e;
  }
  p = p ? strstr(p, "SCALARS radius") : NULL;
  p = p ? strstr(p, "LOOKUP_TABLE default") : NULL;
  if (!p) {
    free(x);
    return -1;
  }
  p += strlen("LOOKUP_TABLE default");
  for (int i = 0; i < n; i++) {
    char *e;
    x[4 * i + 3] = strtod(p, &e), p = e;
  }
  double worst = 0;
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++) {
      const double *a = x + 4 * i, *b = x + 4 * j;
      double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
      double o = (a[3] + b[3] - sqrt(dx * dx + dy * dy + dz * dz)) / fmin(a[3], b[3]);
      if (o > worst) worst = o;
    }
  free(x);
  *count = n;
  return worst;
}

static double overlap_of(const tm_result *r, const char *name, int *count) {
  for (size_t k = 0; k < r->n_artifacts; k++)
    if (!strcmp(r->artifacts[k].name, name)) {
      char *t = malloc(r->artifacts[k].size + 1);
      if (!t) return -1;
      memcpy(t, r->artifacts[k].data, r->artifacts[k].size);
      t[r->artifacts[k].size] = 0;
      double w = worst_overlap(t, count);
      free(t);
      return w;
    }
  return -1;
}

int main(void) {
  cJSON *sc = cJSON_Parse(SCENE);
  tm_result res;
  tm_errors e = {0};
  tm_run_opts o = {0};
  o.threads = 1;
  o.limits = tm_limits_default();
  tm_result_init(&res);
  tm_status st = tm_run(sc, &o, &res, &e);
  CHECK(st == TM_OK, "run: status %d (%s %s)", st, e.count ? e.items[0].pointer : "",
        e.count ? e.items[0].detail : "");
  if (st == TM_OK) {
    int n0 = 0, n1 = 0, n2 = 0;
    double w0 = overlap_of(&res, "particles-rev0.vtk", &n0);
    double w1 = overlap_of(&res, "particles-rev0.1.vtk", &n1);
    double w2 = overlap_of(&res, "particles-rev0.2.vtk", &n2);
    printf("deepest overlap / smaller radius: settled %.3f, 0.1 rev %.3f, 0.2 rev %.3f (%d particles)\n",
           w0, w1, w2, n0);
    CHECK(w0 > 0 && w0 < 0.3, "the settled bed's deepest overlap %.3f is a contact, not a defect", w0);
    CHECK(n0 > 500 && n1 == n0 && n2 == n0, "snapshots hold the bed (%d, %d, %d)", n0, n1, n2);
    /* 1.5x: the settled bed's own overlap with room for the avalanche's
     * impacts; the unguarded engine gave 11x and 25x */
    CHECK(w1 <= 1.5 * w0 && w2 <= 1.5 * w0,
          "no flowing particle ends inside the bulk: deepest overlap %.3f and %.3f, settled %.3f", w1,
          w2, w0);
    const cJSON *h = tm_json_at(res.doc, "/summary/hybrid");
    const cJSON *j = cJSON_GetObjectItem(h, "guard_joins");
    CHECK(cJSON_IsNumber(j) && j->valuedouble > 0,
          "the guard entered bulk particles (summary.hybrid.guard_joins = %g)",
          cJSON_IsNumber(j) ? j->valuedouble : -1);
  }
  tm_errors_free(&e);
  tm_result_free(&res);
  cJSON_Delete(sc);
  if (failures) printf("hybrid_guard: %d failed\n", failures);
  else printf("hybrid_guard: all passed\n");
  return failures ? 1 : 0;
}
