/* The paper's Figure 7 test (MODEL.md §2): a cylinder with the marker in
 * 0 < z < L/2; the marker centroid must follow the analytic series within 2 %
 * of L/2 at every recorded avalanche, with time made dimensionless by the
 * fitted D, and the fitted D must match D = p sigma^2 omega / (2 delta) from
 * the axial step within 5 %. Half-full drum: D = sigma^2 x revolutions per
 * second whatever delta is (p = delta / pi), within 5 %, and so in half-full
 * square and hexagonal prisms (mean p = delta / pi). Also checks that a
 * requested diffusivity gives back that diffusivity. */
#include "d3_test.h"
#include "drum3d/d3_internal.h"

/* Largest |centroid - series(D_fit t / L^2)| over every point, as a fraction
 * of L/2 (recomputed here from the series, not taken from the engine). */
static double worst_dev(const cJSON *doc, double d_rev, double L, double t0) {
  const cJSON *pts = tm_json_at(doc, "/series/centroid/points");
  double worst = 0;
  const cJSON *p;
  cJSON_ArrayForEach(p, pts) {
    double t = cJSON_GetArrayItem(p, 0)->valuedouble - t0;
    double y = cJSON_GetArrayItem(p, 1)->valuedouble;
    if (t < 0)
      t = 0;
    worst =
        fmax(worst, fabs(y - d3_centroid_series(d_rev * t / (L * L))) / 0.5);
  }
  return worst;
}

int main(void) {
  gsl_set_error_handler_off();
  /* Figure 7: f = 0.25 (p is not delta/pi here), 60 rpm, 12 revolutions:
   * D t / L^2 reaches ~0.2, well into the curve. */
  const char *fig7 =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\",\"radius\":"
      "0.05,\"length\":0.2},\"fill\":{\"level\":0.25},\"rotation\":{"
      "\"revolutions\":12,\"rpm\":60},\"material\":{\"axial_step\":0.02},"
      "\"initial\":{\"layout\":\"axial_halves\"},\"resolution\":{\"particles\":"
      "150000,\"slices\":32},\"outputs\":[\"centroid\",\"axial_diffusivity\"],"
      "\"seed\":7}";
  cJSON *d = d3_run(fig7, 0, NULL);
  CHECK(d != NULL, "Figure 7 scene runs");
  if (d) {
    double D = d3_num(d, "/summary/axial_diffusivity");
    double De = d3_num(d, "/summary/axial_diffusivity_expected");
    double Drev = d3_num(d, "/summary/axial_diffusivity_per_rev");
    double p = d3_num(d, "/summary/wedge_fraction");
    double t0 = d3_num(d, "/summary/fit/time_origin_rev");
    CHECK(fabs(D / De - 1) < 0.05,
          "fitted D %.4g m^2/s vs p sigma^2 omega/(2 delta) = %.4g (ratio "
          "%.4f, p = %.4f)",
          D, De, D / De, p);
    double w = worst_dev(d, Drev, 0.2, t0);
    int n = cJSON_GetArraySize(tm_json_at(d, "/series/centroid/points"));
    CHECK(
        w < 0.02,
        "centroid within 2%% of L/2 of the series at all %d times (worst %.4f)",
        n, w);
    double tau_end = Drev * (12 - t0) / 0.04;
    CHECK(tau_end > 0.1,
          "the run reaches D t / L^2 = %.3f (past the reference points)",
          tau_end);
    double fin = d3_num(d, "/summary/centroid_final");
    CHECK(fabs(fin - d3_centroid_series(tau_end)) < 0.01,
          "final centroid %.4f vs series %.4f", fin,
          d3_centroid_series(tau_end));
    CHECK(d3_num(d, "/summary/fit/r2") > 0.999, "fit r2 = %.5f",
          d3_num(d, "/summary/fit/r2"));
    CHECK(d3_num(d, "/error/estimate") < 0.02,
          "error estimate %.4f (fraction of L/2)",
          d3_num(d, "/error/estimate"));
    cJSON_Delete(d);
  }

  /* Half full: D = sigma^2 rev/s independent of delta, in the cylinder (p =
   * delta / pi exactly) and in prisms of centrally symmetric section (square,
   * hexagon): there the free surface always passes through the axis, so over
   * a revolution the upper wedges sweep the section once and the mean p is
   * delta / pi again (p varies from avalanche to avalanche; the axial
   * variance adds p sigma^2 each time, so the mean is what counts). */
  const struct {
    const char *container;
    double dyn, sta, p_tol; /* p_tol: relative tolerance on the mean p */
  } half[] = {
      {"{\"shape\":\"cylinder\",\"radius\":0.05,\"length\":0.2}", 60, 56, 1e-9},
      {"{\"shape\":\"cylinder\",\"radius\":0.05,\"length\":0.2}", 60, 52, 1e-9},
      {"{\"shape\":\"cylinder\",\"radius\":0.05,\"length\":0.2}", 60, 45, 1e-9},
      {"{\"shape\":\"regular_polygon\",\"sides\":4,\"radius\":0.05,\"length\":0.2}", 40, 32,
       0.01},
      {"{\"shape\":\"regular_polygon\",\"sides\":6,\"radius\":0.05,\"length\":0.2}", 40, 32,
       0.01},
  };
  for (size_t k = 0; k < sizeof half / sizeof half[0]; k++) {
    char sc[1024];
    double sigma = 0.02, rpm = 30, delta = half[k].dyn - half[k].sta;
    snprintf(sc, sizeof sc,
             "{\"engine\":\"drum3d\",\"container\":%s,\"fill\":{\"mass_fraction\":0.5},"
             "\"rotation\":{\"revolutions\":16,\"rpm\":%g},\"material\":{"
             "\"dynamic_angle\":%g,\"static_angle\":%g,\"axial_step\":%g},"
             "\"resolution\":{\"particles\":60000,\"slices\":16},\"outputs\":"
             "[\"centroid\",\"axial_diffusivity\"],\"seed\":%d}",
             half[k].container, rpm, half[k].dyn, half[k].sta, sigma, 11 + (int)k);
    d = d3_run(sc, 0, NULL);
    CHECK(d != NULL, "half full, %s, delta = %g deg, runs", half[k].container, delta);
    if (!d)
      continue;
    double D = d3_num(d, "/summary/axial_diffusivity");
    double want = sigma * sigma * rpm / 60;
    double p = d3_num(d, "/summary/wedge_fraction");
    printf("half full, %s, delta = %g deg: D = %.4g vs sigma^2 x rev/s = %.4g (ratio %.4f), "
           "mean p %.5f vs delta/pi %.5f\n",
           half[k].container, delta, D, want, D / want, p, delta / 180);
    CHECK(fabs(D / want - 1) < 0.05,
          "half full, %s, delta = %g deg: D = %.4g vs sigma^2 x rev/s = %.4g (ratio %.4f)",
          half[k].container, delta, D, want, D / want);
    CHECK(fabs(p / (delta / 180) - 1) < half[k].p_tol,
          "half full, %s: mean wedge fraction %.6f vs delta/pi %.6f", half[k].container, p,
          delta / 180);
    cJSON_Delete(d);
  }

  /* A requested diffusivity (m^2/s) is honoured: the step follows from it. */
  const char *byd =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\",\"radius\":"
      "0.05,\"length\":0.2},\"fill\":{\"mass_fraction\":0.3},\"rotation\":{"
      "\"revolutions\":20,\"rpm\":20},\"material\":{\"axial_diffusivity\":"
      "2e-4},\"resolution\":{\"particles\":100000,\"slices\":8},\"outputs\":"
      "[\"axial_diffusivity\"],\"seed\":3}";
  d = d3_run(byd, 0, NULL);
  CHECK(d != NULL, "scene with material.axial_diffusivity runs");
  if (d) {
    double D = d3_num(d, "/summary/axial_diffusivity");
    CHECK(fabs(D / 2e-4 - 1) < 0.05, "requested D 2e-4 m^2/s, fitted %.4g", D);
    CHECK(fabs(d3_num(d, "/fill/mass_fraction") - 0.3) < 1e-9,
          "mass fraction 0.3 kept (%.12f)", d3_num(d, "/fill/mass_fraction"));
    CHECK(tm_json_at(d, "/series") == NULL,
          "no series when only axial_diffusivity is asked");
    cJSON_Delete(d);
  }
  /* Varying section: a double cone. Its centroid must follow the diffusion
   * model with the slices' bed areas as capacity and their wedge areas as
   * conductance; with a step of L/40 the fitted D is within 12 % of the
   * step's D (Metropolis takes the smaller of two wedges, so a longer step
   * across the cone's waist makes D smaller: tests/bench/README.md). */
  const char *cone =
      "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"double_cone\","
      "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.4},\"rotation\":"
      "{\"revolutions\":40,\"rpm\":60},\"material\":{\"axial_step\":0.005},"
      "\"resolution\":{\"particles\":60000,\"slices\":32},\"outputs\":"
      "[\"axial_diffusivity\"],\"seed\":4}";
  d = d3_run(cone, 0, NULL);
  CHECK(d != NULL, "double cone runs");
  if (d) {
    double r = d3_num(d, "/summary/axial_diffusivity_ratio");
    CHECK(d3_num(d, "/summary/fit/r2") > 0.999 &&
              d3_num(d, "/summary/fit/max_deviation") < 0.01,
          "double cone: centroid follows the varying-section diffusion model "
          "(r2 %.5f, max dev %.4f)",
          d3_num(d, "/summary/fit/r2"),
          d3_num(d, "/summary/fit/max_deviation"));
    CHECK(r > 0.88 && r < 1.02,
          "double cone, step L/40: fitted D / step's D = %.3f", r);
    cJSON_Delete(d);
  }
  printf("%s\n", check_failures ? "FAILED" : "all passed");
  return check_failures ? 1 : 0;
}
