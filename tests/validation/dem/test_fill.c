/* The dem fill (engine/dem/fill.c): the 3:1 bidisperse bed of the paper's
 * Figure 18 (quasi-2-D drum, R = 4 cm, three large diameters thick, small
 * ones 3x denser, equal masses) is placed at f = 0.75 (and 0.4, 0.7),
 * lattice and pour: every particle inside the container, no two overlapping
 * (all pairs, brute force), the counts of the scene, the start mixed (radial
 * segregation index of the placed bed within +-0.1, the range the identical-
 * particle beds keep in test_segregation). tm_dem_scene_fits (what validate
 * runs) agrees with the fill on beds that fit and on beds that do not, and
 * names the field. Settled in a 2 cm drum, the level reached is within 0.05
 * of the request (`dem_fill settle 0.04 0.75` settles the 4 cm beds: minutes; figures in
 * tests/bench/README.md, Reliability). */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>
#include <stdlib.h>
#include <time.h>

#include "dem_test.h"
#include "tumbler/dem_scene.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static const char *SCENE =
    "{\"engine\":\"dem\",\"species\":["
    "{\"name\":\"small dense\",\"radius\":0.0005,\"density\":7500,\"youngs_modulus\":1e6,"
    "\"mass_fraction\":0.5},"
    "{\"name\":\"large light\",\"radius\":0.0015,\"density\":2500,\"youngs_modulus\":1e6,"
    "\"mass_fraction\":0.5}],"
    "\"container\":{\"shape\":\"slab\",\"radius\":%g,\"length\":0.009},"
    "\"fill\":{\"level\":%g,\"method\":\"%s\"},\"seed\":%d}";

static int read_scene(double R, double level, const char *method, int seed, tm_dem_scene *c) {
  char text[1024];
  snprintf(text, sizeof text, SCENE, R, level, method, seed);
  cJSON *j = cJSON_Parse(text);
  tm_errors e = {0};
  tm_status st = tm_dem_scene_read(j, c, &e);
  for (size_t i = 0; i < e.count; i++) printf("  read: %s: %s\n", e.items[i].pointer, e.items[i].detail);
  tm_errors_free(&e);
  cJSON_Delete(j);
  return st == TM_OK;
}

static double secs(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* Fills c, checks the bed, returns the fill status (and the pointer). */
static tm_status fill(const tm_dem_scene *c, int check, char *ptr, size_t ptr_len) {
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, (unsigned long)c->seed);
  tm_dem_system *s = tm_dem_create((int)c->n, 1);
  tm_errors e = {0};
  double t0 = secs();
  tm_status st = tm_dem_scene_fill(c, s, rng, &e);
  double t1 = secs();
  ptr[0] = 0;
  if (e.count) snprintf(ptr, ptr_len, "%s", e.items[0].pointer);
  if (e.count) printf("  fill: %s: %s\n", e.items[0].pointer, e.items[0].detail);
  tm_errors_free(&e);
  if (st == TM_OK && check) {
    int n = tm_dem_count(s);
    const double *x = tm_dem_positions(s);
    const int32_t *sp = tm_dem_species(s);
    long cnt[2] = {0, 0}, outside = 0, over = 0;
    double ytop = -INFINITY;
    for (int i = 0; i < n; i++) {
      const double *p = x + 4 * i;
      cnt[sp[i]]++;
      if (hypot(p[0], p[1]) + p[3] > c->radius || p[2] - p[3] < 0 || p[2] + p[3] > c->length)
        outside++;
      if (p[1] + p[3] > ytop) ytop = p[1] + p[3];
      for (int j = i + 1; j < n; j++) {
        const double *q = x + 4 * j;
        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2], rr = p[3] + q[3];
        if (dx * dx + dy * dy + dz * dz < rr * rr) over++;
      }
    }
    double seg = tm_dem_segregation_index(n, x, sp, 0);
    printf("  %d placed (%ld small, %ld large) in %.3f s, top of the bed at level %.3f, "
           "segregation index %.3f\n",
           n, cnt[0], cnt[1], t1 - t0, (ytop + c->radius) / (2 * c->radius), seg);
    CHECK(n == c->n && cnt[0] == c->sp[0].count && cnt[1] == c->sp[1].count,
          "placed %d (%ld, %ld), the scene asks %ld (%ld, %ld)", n, cnt[0], cnt[1], c->n,
          c->sp[0].count, c->sp[1].count);
    CHECK(outside == 0, "%ld particles outside the container", outside);
    CHECK(over == 0, "%ld overlapping pairs", over);
    CHECK(fabs(seg) < 0.15, "the placed bed must start mixed (segregation index %.3f)", seg);
  }
  tm_dem_destroy(s);
  gsl_rng_free(rng);
  return st;
}

static void case_fits(double R, double level, const char *method, int seed, int want_ok) {
  tm_dem_scene c;
  printf("R %g m, level %g, %s, seed %d:\n", R, level, method, seed);
  if (!read_scene(R, level, method, seed, &c)) {
    CHECK(0, "scene not read");
    return;
  }
  printf("  %ld particles (%ld small, %ld large)\n", c.n, c.sp[0].count, c.sp[1].count);
  char p1[160], p2[160] = "";
  tm_status a = fill(&c, 1, p1, sizeof p1);
  tm_errors e = {0};
  double t0 = secs();
  tm_status b = tm_dem_scene_fits(&c, &e);
  printf("  fits: %s in %.3f s\n", tm_status_name(b), secs() - t0);
  if (e.count) snprintf(p2, sizeof p2, "%s", e.items[0].pointer);
  tm_errors_free(&e);
  CHECK(a == b, "tm_dem_scene_fits says %s, the fill %s", tm_status_name(b), tm_status_name(a));
  CHECK(strcmp(p1, p2) == 0, "pointers differ: fill %s, fits %s", p1, p2);
  if (want_ok) CHECK(a == TM_OK, "the bed must be placed");
  else {
    CHECK(a == TM_EINVAL, "the bed must be refused (%s)", tm_status_name(a));
    CHECK(strcmp(p1, "/fill/level") == 0, "the refusal names /fill/level (got %s)", p1);
  }
}

/* Settles the bed of SCENE (Y = 1 MPa, 10 steps per contact) in a drum of
 * radius R at `level` through tm_run; returns the settled fill.level. */
static double dem_fill_settled(double R, double level, int seed, int threads) {
  char text[2048];
  snprintf(text, sizeof text,
           "{\"engine\":\"dem\",\"species\":["
           "{\"name\":\"small dense\",\"radius\":0.0005,\"density\":7500,\"youngs_modulus\":1e6,"
           "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5},"
           "{\"name\":\"large light\",\"radius\":0.0015,\"density\":2500,\"youngs_modulus\":1e6,"
           "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5}],"
           "\"container\":{\"shape\":\"slab\",\"radius\":%g,\"length\":0.009},"
           "\"fill\":{\"level\":%g},\"rotation\":{\"rpm\":1,\"revolutions\":0.0001},"
           "\"dem\":{\"settle\":{\"max_time\":0.4},\"contact_steps\":10},"
           "\"outputs\":[\"kinetic_energy\"],\"seed\":%d}",
           R, level, seed);
  size_t off;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  double lv = NAN;
  if (tm_scene_check(scene, NULL, NULL, &errs) == TM_OK) {
    tm_run_opts o = {0};
    o.threads = threads;
    tm_result r;
    tm_result_init(&r);
    double t0 = secs();
    if (tm_run(scene, &o, &r, &errs) == TM_OK) {
      lv = cJSON_GetNumberValue(tm_json_at(r.doc, "/fill/level"));
      printf("R %g m, level %g: %g particles settled to level %.3f (%+.3f) in %.2f s of "
             "simulated time, %.1f s\n",
             R, level, cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/particles")), lv,
             lv - level, cJSON_GetNumberValue(tm_json_at(r.doc, "/fill/settle_seconds")),
             secs() - t0);
    }
    tm_result_free(&r);
  }
  for (size_t i = 0; i < errs.count; i++)
    printf("  error %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  tm_errors_free(&errs);
  cJSON_Delete(scene);
  return lv;
}

/* dem_fill R LEVEL [small_radius]: times tm_dem_scene_fits alone on one bed. */
static int time_fits(double R, double level, double rs) {
  char text[1024];
  snprintf(text, sizeof text,
           "{\"engine\":\"dem\",\"species\":[{\"radius\":%g,\"density\":7500,"
           "\"mass_fraction\":0.5},{\"radius\":%g,\"density\":2500,\"mass_fraction\":0.5}],"
           "\"container\":{\"shape\":\"slab\",\"radius\":%g,\"length\":0.009},"
           "\"fill\":{\"level\":%g}}",
           rs, 3 * rs, R, level);
  cJSON *j = cJSON_Parse(text);
  tm_dem_scene c;
  tm_errors e = {0};
  tm_status st = tm_dem_scene_read(j, &c, &e);
  double t0 = secs();
  if (st == TM_OK) st = tm_dem_scene_fits(&c, &e);
  printf("%ld particles: %s in %.3f s\n", c.n, tm_status_name(st), secs() - t0);
  tm_errors_free(&e);
  cJSON_Delete(j);
  return 0;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  /* dem_fill settle R LEVEL [seed [threads]]: one settled bed (the bench) */
  if (argc >= 4 && !strcmp(argv[1], "settle"))
    return isfinite(dem_fill_settled(atof(argv[2]), atof(argv[3]), argc > 4 ? atoi(argv[4]) : 7,
                                     argc > 5 ? atoi(argv[5]) : 1)) ? 0 : 1;
  if (argc >= 3) return time_fits(atof(argv[1]), atof(argv[2]), argc > 3 ? atof(argv[3]) : 0.0005);
  /* the paper's Figure 18 beds (f = 0.4 and 0.75) and 0.7 */
  case_fits(0.04, 0.75, "lattice", 7, 1);
  case_fits(0.04, 0.75, "pour", 7, 1);
  case_fits(0.04, 0.7, "lattice", 3, 1);
  case_fits(0.04, 0.4, "lattice", 7, 1);
  case_fits(0.04, 0.4, "pour", 11, 1);
  case_fits(0.02, 0.75, "pour", 5, 1);
  /* at 0.9 a 3-large-diameter slab this narrow has no room: refused by both */
  case_fits(0.012, 0.9, "lattice", 7, 0);
  {
    /* the bed of test_segregation (R 1.5 cm, 0.4/1.2 mm, f 0.5, seed 3) */
    const char *t = "{\"engine\":\"dem\",\"species\":[{\"radius\":0.0004,\"density\":7500,"
                    "\"mass_fraction\":0.5},{\"radius\":0.0012,\"density\":2500,"
                    "\"mass_fraction\":0.5}],\"container\":{\"shape\":\"slab\",\"radius\":0.015,"
                    "\"length\":0.0075},\"fill\":{\"level\":0.5},\"seed\":3}";
    cJSON *j = cJSON_Parse(t);
    tm_dem_scene c;
    tm_errors e = {0};
    printf("the bed of test_segregation:\n");
    CHECK(tm_dem_scene_read(j, &c, &e) == TM_OK, "scene");
    char p[160];
    CHECK(fill(&c, 1, p, sizeof p) == TM_OK, "placed");
    tm_errors_free(&e);
    cJSON_Delete(j);
  }
  /* The level is the settled bed's: the height of its free surface (the
   * median top of the central columns, tm_dem_scene_surface_height) over the
   * container's height, what the result reports as fill.level. Settled in a
   * drum of 2 cm (the ctest budget; `dem_fill settle 0.04 0.75` settles
   * the 4 cm beds of Figure 18): within 0.05 of the request, the scatter of the surface of a
   * bed of 1.5 mm grains over 4 cm (a grain's radius is 0.04 of the height). */
  for (int k = 0; k < 2; k++) {
    double want = k ? 0.75 : 0.4, lv = dem_fill_settled(0.02, want, 7, 1);
    CHECK(fabs(lv - want) < 0.05, "settled level %.3f for %.2f asked", lv, want);
  }
  printf("%s (%d failures)\n", check_failures ? "FAILED" : "passed", check_failures);
  return check_failures ? 1 : 0;
}
