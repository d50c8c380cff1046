/* The half-full singularity (MODEL.md §1, the paper's Figure 4 discussion):
 * with 180/delta whole, a half-full square's wedges tile the bed exactly and
 * mix only within themselves, so mixing efficiency is (nearly) zero there, a
 * minimum between its neighbours — not a spurious optimum from fitting the
 * first avalanche's jump as an infinitely fast growth. Regression for the
 * fit's former rate cap (k = 1000, efficiency 500) at f = 0.5, delta = 6 deg. */
#include <gsl/gsl_errno.h>

#include "geo_test.h"

static const char *k_scene =
    "{\"engine\":\"geometric\",\"container\":{\"shape\":\"regular_polygon\",\"sides\":4},"
    "\"fill\":{\"level\":%.3f},\"rotation\":{\"revolutions\":10},"
    "\"material\":{\"dynamic_angle\":60,\"static_angle\":%g},"
    "\"resolution\":{\"cells\":128},\"outputs\":[\"efficiency\"],\"seed\":1}";

static double efficiency(double level, double static_angle, double *share) {
  char scene[512];
  snprintf(scene, sizeof scene, k_scene, level, static_angle);
  tm_result r;
  tm_errors e = {0};
  tm_status st = geo_run_text(scene, 1, &r, &e);
  CHECK(st == TM_OK, "run at f = %.3f", level);
  double eff = geo_num(&r, "/summary/efficiency");
  if (share) *share = geo_num(&r, "/summary/plateau_share");
  tm_result_free(&r);
  tm_errors_free(&e);
  return eff;
}

int main(void) {
  gsl_set_error_handler_off();
  /* delta = 6 and 10 deg tile exactly (30 and 18 wedges per half turn);
   * delta = 8 deg does not (22.5) and stays an ordinary slow point. */
  const double statics[] = {54, 50};
  for (int i = 0; i < 2; i++) {
    double share = NAN;
    double mid = efficiency(0.5, statics[i], &share);
    double lo = efficiency(0.47, statics[i], NULL);
    double hi = efficiency(0.53, statics[i], NULL);
    printf("delta %g deg: efficiency %.4f at f = 0.47, %.4f at 0.50 (plateau share "
           "%.4f), %.4f at 0.53\n",
           60 - statics[i], lo, mid, share, hi);
    CHECK(isfinite(mid) && mid >= 0 && mid < 0.01,
          "delta %g: efficiency at the singular fill is %.4g, expected ~0", 60 - statics[i], mid);
    CHECK(mid < lo && mid < hi, "delta %g: f = 0.5 is a minimum", 60 - statics[i]);
    CHECK(lo < 1 && hi < 1, "delta %g: neighbours are ordinary efficiencies", 60 - statics[i]);
  }
  /* The opposite extreme: one avalanche of a huge wedge (delta = 60 deg) mixes
   * a nearly empty drum at once. The rate is then the avalanche frequency (6
   * per revolution, flagged as a lower bound), not 0 from refitting a flat
   * plateau. */
  {
    const char *sc = "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\"},"
                     "\"fill\":{\"level\":0.03},\"material\":{\"dynamic_angle\":80,"
                     "\"static_angle\":20},\"rotation\":{\"revolutions\":2},"
                     "\"outputs\":[\"efficiency\"]}";
    tm_result r;
    tm_errors e = {0};
    CHECK(geo_run_text(sc, 1, &r, &e) == TM_OK, "one-avalanche mixing runs");
    double k = geo_num(&r, "/summary/rate_per_rev");
    double mf = geo_num(&r, "/fill/mass_fraction");
    CLOSE(k, 6.0, 1e-9, "rate = avalanches per revolution when one avalanche mixes");
    CLOSE(geo_num(&r, "/summary/efficiency"), 6.0 * mf, 1e-9, "efficiency = 6 x mass fraction");
    CHECK(cJSON_IsTrue(tm_json_at(r.doc, "/summary/fit/rate_is_lower_bound")),
          "the rate is flagged as a lower bound");
    tm_result_free(&r);
    tm_errors_free(&e);
  }
  double ordinary = efficiency(0.25, 52, NULL);
  CHECK(ordinary > 0.5 && ordinary < 1.0, "square f = 0.25 mixes well: %.4f", ordinary);
  printf("%s: %d failure(s)\n", __FILE__, check_failures);
  return check_failures ? 1 : 0;
}
