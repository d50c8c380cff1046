/* A cheap check of the wobbling protocol (the full curve is in tests/bench):
 * cylinder of aspect ratio 2:1 at f = 0.4, amplitude 1 deg, axial step 4 mm.
 * The model's enhancement D_eff(wobble) / D(no wobble) grows from r = 1/8 to
 * r = 1/2, stays on a plateau to r = 1 (the paper's peak is at r = 1/2), and
 * collapses at r = 2, where each pair of consecutive wobbles (opposite tilts)
 * carries the same top layer there and back (tests/bench/drum3d.md). Time is
 * counted in avalanches of either kind, as in the paper's protocol. */
#include "d3_test.h"

static double enhancement(double ratio, double *r2) {
  char sc[1024];
  snprintf(sc, sizeof sc,
           "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\","
           "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.4},"
           "\"rotation\":{\"revolutions\":30,\"rpm\":60,\"wobble\":{\"ratio\":"
           "%g,\"amplitude\":1}},\"material\":{\"axial_step\":0.004},"
           "\"resolution\":{\"particles\":30000,\"slices\":32},\"outputs\":"
           "[\"axial_diffusivity\"],\"seed\":21}",
           ratio);
  cJSON *d = d3_run(sc, 0, NULL);
  if (!d) return NAN;
  double D = d3_num(d, "/summary/axial_diffusivity");
  double D0 = d3_num(d, "/summary/axial_diffusivity_expected");
  *r2 = d3_num(d, "/summary/fit/r2");
  cJSON_Delete(d);
  return D / D0;
}

int main(void) {
  gsl_set_error_handler_off();
  const double r[5] = {0, 0.125, 0.5, 1, 2};
  double e[5], q[5];
  for (int k = 0; k < 5; k++) {
    e[k] = enhancement(r[k], &q[k]);
    printf("      ratio %-5g enhancement %8.2f  (fit r2 %.4f)\n", r[k], e[k], q[k]);
  }
  CHECK(fabs(e[0] - 1) < 0.1, "no wobbling: fitted D is the step's D (%.3f)", e[0]);
  CHECK(e[1] > 3, "r = 1/8 already enhances axial transport (%.1fx)", e[1]);
  CHECK(e[2] > 1.5 * e[1], "r = 1/2 beats r = 1/8 (%.1fx vs %.1fx)", e[2], e[1]);
  CHECK(e[3] > 0.8 * e[2] && e[3] < 1.6 * e[2],
        "r = 1 on the plateau of r = 1/2 (%.1fx vs %.1fx)", e[3], e[2]);
  CHECK(e[4] < 0.25 * e[2], "r = 2 collapses: paired wobbles cancel (%.1fx vs %.1fx)", e[4],
        e[2]);
  printf("%s\n", d3_failures ? "FAILED" : "all passed");
  return d3_failures ? 1 : 0;
}
