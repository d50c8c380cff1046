/* A cheap check of wobbling (the full curves are in tests/bench/README.md):
 * cylinder of aspect ratio 2:1 at f = 0.4, the default amplitude (one
 * wobbling avalanche turns the surface along the axis by delta, as a
 * rotational one does across it) and an axial step of 15 mm. The paper
 * (Figure 12) puts the peak of D_eff(wobble) / D(no wobble) at one wobbling
 * avalanche per two rotational ones and reports enhancements up to 25x; the
 * model must peak at r = 1/2 among 1/8 ... 2, 10 % above the next ratio, with
 * a peak of 15x to 40x.
 * With the "alternate" sequence two wobbles in a row carry the same top
 * layer there and back, so r = 2 must collapse. Time counts avalanches of
 * both kinds, as in the paper's protocol. */
#include "d3_test.h"

static double enhancement(double ratio, const char *seq, double *r2) {
  char sc[1024];
  snprintf(sc, sizeof sc,
           "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\","
           "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.4},"
           "\"rotation\":{\"revolutions\":4,\"rpm\":60,\"wobble\":{\"ratio\":"
           "%g,\"sequence\":\"%s\"}},\"material\":{\"axial_step\":0.015},"
           "\"resolution\":{\"particles\":30000,\"slices\":32},\"outputs\":"
           "[\"axial_diffusivity\"],\"seed\":21}",
           ratio, seq);
  cJSON *d = d3_run(sc, 0, NULL);
  if (!d)
    return NAN;
  double e = d3_num(d, "/summary/wobble_enhancement");
  *r2 = d3_num(d, "/summary/fit/r2");
  cJSON_Delete(d);
  return e;
}

int main(void) {
  gsl_set_error_handler_off();
  const double r[6] = {0.125, 0.25, 0.5, 0.75, 1, 2};
  double e[6], q[6];
  int best = 0;
  for (int k = 0; k < 6; k++) {
    e[k] = enhancement(r[k], "swing", &q[k]);
    printf("      ratio %-5g enhancement %7.2f  (fit r2 %.4f)\n", r[k], e[k],
           q[k]);
    if (e[k] > e[best])
      best = k;
  }
  double second = 0;
  for (int k = 0; k < 6; k++)
    if (k != best)
      second = fmax(second, e[k]);
  CHECK(best == 2 && e[2] > 1.1 * second,
        "peak at r = 1/2 (paper Figure 12): %.1fx, next best %.1fx", e[2],
        second);
  CHECK(e[2] > 15 && e[2] < 40, "peak enhancement %.1fx (paper: up to 25x)",
        e[2]);
  CHECK(q[2] > 0.98, "diffusion fit at the peak r2 = %.4f", q[2]);
  CHECK(e[5] < 0.6 * e[2], "r = 2 well below the peak (%.1fx)", e[5]);
  double qa, ea = enhancement(2, "alternate", &qa);
  CHECK(ea < 0.3 * e[2],
        "alternate sequence, r = 2: paired wobbles cancel (%.1fx)", ea);
  printf("%s\n", check_failures ? "FAILED" : "all passed");
  return check_failures ? 1 : 0;
}
