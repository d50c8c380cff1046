/* Radial segregation (paper Figure 13 / Figure 18): a bidisperse bed, 3:1 size
 * ratio with the small particles three times denser, in a quasi-2-D drum
 * (slab three large diameters thick) starts mixed and segregates: the radial
 * segregation index (mean distance of the large ones from the bed centroid
 * minus that of the small ones, over the mean distance) rises and stays up
 * within one revolution. Two species of identical particles (colour only) in
 * the same drum stay mixed: the index stays near zero. Coarse on purpose (the
 * ctest budget): ~1,600 soft particles (Y = 1 MPa), 10 steps per contact. */
#include <gsl/gsl_errno.h>
#include <stdlib.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static int series(const char *text, double *pts, double *xs, int cap, double *wall) {
  size_t off;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  int n = 0;
  if (tm_scene_check(scene, NULL, NULL, &errs) == TM_OK) {
    tm_run_opts o = {0};
    o.threads = 1;
    tm_result r;
    tm_result_init(&r);
    if (tm_run(scene, &o, &r, &errs) == TM_OK) {
      const cJSON *p = tm_json_at(r.doc, "/series/segregation/points"), *q;
      cJSON_ArrayForEach(q, p) {
        if (n < cap) {
          xs[n] = cJSON_GetNumberValue(cJSON_GetArrayItem(q, 0));
          pts[n++] = cJSON_GetNumberValue(cJSON_GetArrayItem(q, 1));
        }
      }
      *wall = cJSON_GetNumberValue(tm_json_at(r.doc, "/cost/wall_seconds"));
      printf("  %g particles, dt %.3g s\n",
             cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/particles")),
             cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/dt")));
    }
    tm_result_free(&r);
  }
  for (size_t i = 0; i < errs.count; i++)
    printf("  error %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  tm_errors_free(&errs);
  cJSON_Delete(scene);
  return n;
}

#define DRUM                                                                   \
  "\"container\":{\"shape\":\"slab\",\"radius\":0.015,\"length\":0.0075},"    \
  "\"fill\":{\"level\":0.5},\"rotation\":{\"rpm\":30,\"revolutions\":1},"     \
  "\"dem\":{\"settle\":{\"max_time\":0.2},\"series_points\":10,"               \
  "\"contact_steps\":10},\"outputs\":[\"segregation\"],\"seed\":3}"

int main(void) {
  gsl_set_error_handler_off();
  const char *bi =
      "{\"engine\":\"dem\",\"species\":["
      "{\"name\":\"small dense\",\"radius\":0.0004,\"density\":7500,\"youngs_modulus\":1e6,"
      "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5},"
      "{\"name\":\"large light\",\"radius\":0.0012,\"density\":2500,\"youngs_modulus\":1e6,"
      "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5}]," DRUM;
  const char *same =
      "{\"engine\":\"dem\",\"species\":["
      "{\"name\":\"red\",\"radius\":0.0008,\"density\":2500,\"youngs_modulus\":1e6,"
      "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5},"
      "{\"name\":\"blue\",\"radius\":0.0008,\"density\":2500,\"youngs_modulus\":1e6,"
      "\"restitution\":0.5,\"friction\":0.5,\"mass_fraction\":0.5}]," DRUM;
  double a[64], b[64], xa[64], xb[64], wa = 0, wb = 0;
  printf("bidisperse 3:1, small ones 3x denser:\n");
  int na = series(bi, a, xa, 64, &wa);
  printf("identical particles in two colours:\n");
  int nb = series(same, b, xb, 64, &wb);
  printf("revolution  bidisperse  identical\n");
  for (int i = 0; i < na || i < nb; i++)
    printf("%6.3f  %10.4f  %10.4f\n", i < na ? xa[i] : xb[i], i < na ? a[i] : NAN,
           i < nb ? b[i] : NAN);
  printf("wall time: %.1f s and %.1f s\n", wa, wb);
  CHECK(na >= 10 && nb >= 10, "series too short (%d, %d points)", na, nb);
  if (na >= 10) {
    CHECK(fabs(a[0]) < 0.1, "the bidisperse bed must start mixed (index %.3f)", a[0]);
    /* rises: above 0.25 from 0.4 revolutions on, and stays there (the
     * identical beds stay within +-0.1) */
    for (int i = 4; i < na; i++)
      CHECK(a[i] > 0.25, "bidisperse index %.3f at %.3f rev, expected > 0.25", a[i], xa[i]);
  }
  for (int i = 0; i < nb; i++)
    CHECK(fabs(b[i]) < 0.1, "identical particles: index %.3f at %.3f rev, expected |.| < 0.1",
          b[i], xb[i]);
  printf("%s (%d failures)\n", check_failures ? "FAILED" : "passed", check_failures);
  return check_failures ? 1 : 0;
}
