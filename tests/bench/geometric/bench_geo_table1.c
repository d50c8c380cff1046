/* The paper's Table 1 with the geometric engine: fill sweeps for circle,
 * hexagon, pentagon, square and triangle with ONE delta and ONE grid, the
 * optimum (sweep point and parabolic vertex), best efficiency, core onset and
 * the maxima/minima against the table, the wall time of all five sweeps, and
 * the five efficiency-versus-fill curves as one PNG.
 * Usage: bench_geo_table1 [cells=256] [revolutions=10] [step=0.025]
 *                         [threads=2] [png=table1-efficiency.png] [csv=-] */
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "plot.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static const struct {
  const char *name, *container;
  double opt_f, opt_mf, max_eff, onset_f, onset_mf;
  int maxima;
  uint8_t rgb[3];
} k_rows[] = {
    {"circle", "{\"shape\":\"circle\"}", 0.25, 0.20, 0.72, 0.50, 0.50, 2, {214, 39, 40}},
    {"hexagon", "{\"shape\":\"regular_polygon\",\"sides\":6}", 0.25, 0.21, 0.71, 0.50, 0.50, 2, {31, 119, 180}},
    {"pentagon", "{\"shape\":\"regular_polygon\",\"sides\":5}", 0.25, 0.22, 0.73, 0.45, 0.50, 3, {44, 160, 44}},
    {"square", "{\"shape\":\"regular_polygon\",\"sides\":4}", 0.25, 0.25, 0.73, 0.50, 0.50, 2, {148, 103, 189}},
    {"triangle", "{\"shape\":\"regular_polygon\",\"sides\":3}", 0.15, 0.28, 0.88, 0.33, 0.55, 3, {255, 127, 14}},
};

static void list(const cJSON *a, char *buf, size_t n) {
  size_t k = 0;
  buf[0] = 0;
  const cJSON *v;
  cJSON_ArrayForEach(v, a) k += (size_t)snprintf(buf + k, n - k, "%s%.3g", k ? ", " : "", v->valuedouble);
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  int cells = argc > 1 ? atoi(argv[1]) : 256;
  double revs = argc > 2 ? atof(argv[2]) : 10;
  double step = argc > 3 ? atof(argv[3]) : 0.025;
  int threads = argc > 4 ? atoi(argv[4]) : 2;
  const char *png = argc > 5 ? argv[5] : "table1-efficiency.png";
  const char *csvp = argc > 6 ? argv[6] : NULL;
  FILE *csv = csvp ? fopen(csvp, "w") : NULL;
  if (csv) fprintf(csv, "shape,level,mass_fraction,efficiency,rate_per_rev,r2,core_fraction,error\n");
  plot pl;
  plot_init(&pl, 1000, 640, 0, 1, 0, 1.0);
  plot_axes(&pl, 0.1, 0.1, "fill level f", "efficiency");
  printf("delta = 60 - 52 = 8 deg, %d cells across, %g revolutions, fill step %g, seed 1, "
         "%d threads\n\n", cells, revs, step, threads);
  printf("| shape | optimum f (vertex) | table | best efficiency | table | core onset f (mass fraction) "
         "| table | maxima | table | minima | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  double t_all = now();
  int npts = 0;
  for (int s = 0; s < 5; s++) {
    char scene[1024];
    snprintf(scene, sizeof scene,
             "{\"engine\":\"geometric\",\"container\":%s,\"material\":{\"dynamic_angle\":60,"
             "\"static_angle\":52},\"rotation\":{\"revolutions\":%g},\"resolution\":{\"cells\":%d},"
             "\"outputs\":[\"efficiency\",\"core\"],\"seed\":1,"
             "\"sweep\":{\"parameter\":\"fill.level\",\"from\":%g,\"to\":0.95,\"step\":%g}}",
             k_rows[s].container, revs, cells, step >= 0.05 ? 0.05 : step, step);
    cJSON *sc = cJSON_Parse(scene);
    tm_result r;
    tm_result_init(&r);
    tm_errors e = {0};
    tm_limits lim = tm_limits_default();
    tm_run_opts o = {.threads = threads, .limits = lim};
    double t0 = now();
    tm_status st = tm_scene_check(sc, &lim, NULL, &e);
    if (st == TM_OK) st = tm_run(sc, &o, &r, &e);
    double wall = now() - t0;
    if (st != TM_OK) {
      for (size_t i = 0; i < e.count; i++) printf("error %s: %s\n", e.items[i].pointer, e.items[i].detail);
      return 1;
    }
    const cJSON *sw = tm_json_at(r.doc, "/sweep");
    char mx[128], mn[128];
    list(tm_json_at(sw, "/maxima"), mx, sizeof mx);
    list(tm_json_at(sw, "/minima"), mn, sizeof mn);
    const cJSON *p0 = tm_json_at(sw, "/points/0/summary/core_onset");
    printf("| %s | %.3g (%.3f) | %.2f | %.3f | %.2f | %.3f (%.3f) | %.2f (%.2f) | %d: %s | %d | %s | %.2f |\n",
           k_rows[s].name, tm_json_at(sw, "/optimum/value")->valuedouble,
           tm_json_at(sw, "/optimum/interpolated") ? tm_json_at(sw, "/optimum/interpolated")->valuedouble : NAN,
           k_rows[s].opt_f, tm_json_at(sw, "/optimum/efficiency")->valuedouble, k_rows[s].max_eff,
           tm_json_at(sw, "/core_onset")->valuedouble,
           p0 ? tm_json_at(p0, "/mass_fraction")->valuedouble : NAN, k_rows[s].onset_f,
           k_rows[s].onset_mf, cJSON_GetArraySize(tm_json_at(sw, "/maxima")), mx,
           k_rows[s].maxima, mn, wall);
    int n = cJSON_GetArraySize(tm_json_at(sw, "/points"));
    double *x = malloc(sizeof(double) * (size_t)n), *y = malloc(sizeof(double) * (size_t)n);
    int i = 0;
    const cJSON *pt;
    cJSON_ArrayForEach(pt, tm_json_at(sw, "/points")) {
      x[i] = tm_json_at(pt, "/value")->valuedouble;
      y[i] = tm_json_at(pt, "/summary/efficiency")->valuedouble;
      if (csv)
        fprintf(csv, "%s,%.4f,%.6f,%.6f,%.6f,%.5f,%.6f,%.6f\n", k_rows[s].name, x[i],
                tm_json_at(pt, "/fill/mass_fraction")->valuedouble, y[i],
                tm_json_at(pt, "/summary/rate_per_rev")->valuedouble,
                tm_json_at(pt, "/summary/fit/r2")->valuedouble,
                tm_json_at(pt, "/summary/core_fraction")->valuedouble,
                tm_json_at(pt, "/error/estimate")->valuedouble);
      i++;
    }
    npts += n;
    plot_line(&pl, x, y, n, k_rows[s].rgb);
    plot_vline(&pl, tm_json_at(sw, "/core_onset")->valuedouble, k_rows[s].rgb);
    plot_legend(&pl, s, k_rows[s].name, k_rows[s].rgb);
    free(x);
    free(y);
    tm_result_free(&r);
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  double total = now() - t_all;
  printf("\nall five sweeps: %d points, %.2f s wall on %d threads\n", npts, total, threads);
  char title[160];
  snprintf(title, sizeof title, "delta 8, %d cells, %g rev, dashed = core onset", cells, revs);
  plot_text(&pl, pl.left + 20, pl.top + 4, title, (const uint8_t[3]){90, 90, 90}, 2);
  if (png && strcmp(png, "-") != 0) {
    if (plot_save(&pl, png) == 0) printf("figure: %s\n", png);
    else printf("could not write %s\n", png);
  }
  plot_free(&pl);
  if (csv) fclose(csv);
  return 0;
}
