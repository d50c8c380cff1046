/* Non-convex containers (issue 10, the paper's Figures 8-10): the share of the
 * bed never yet in an avalanche against revolutions, at mass fraction 0.6
 * (just above core onset), for a plain circle and baffled/star containers,
 * and the cost of a non-convex avalanche against a convex one: CPU seconds
 * per avalanche per inside cell, same resolution, same invocation, from the
 * difference of a run of N and one of N/4 revolutions (the grid build and the
 * final core geometry cancel), best of 3.
 * Avalanche step delta 8 +- 2 deg (normal, seed 1), as the ctest.
 *   bench_geo_nonconvex [cells=160] [revolutions=40] [figure.png]
 * Prints one line per case and writes the figure. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

typedef struct {
  const char *name, *container, *dir;
} bench_case;

#define B "{\"shape\":\"circle\",\"radius\":0.1"
static const bench_case k_cases[] = {
    {"circle", B "}", "cw"},
    {"out3", B ",\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2}}", "cw"},
    {"out4", B ",\"baffles\":{\"count\":4,\"depth\":0.25,\"width\":0.2}}", "cw"},
    {"out4_45", B ",\"baffles\":{\"count\":4,\"depth\":0.25,\"width\":0.2,\"angles\":[45,135,225,315]}}", "cw"},
    {"out5", B ",\"baffles\":{\"count\":5,\"depth\":0.25,\"width\":0.2}}", "cw"},
    {"out6", B ",\"baffles\":{\"count\":6,\"depth\":0.25,\"width\":0.2}}", "cw"},
    {"in4", B ",\"baffles\":{\"count\":4,\"depth\":0.25,\"width\":0.1,\"direction\":\"in\"}}", "cw"},
    {"in3", B ",\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.1,\"direction\":\"in\"}}", "cw"},
    {"nonuni3", B ",\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2,\"angles\":[90,180,300]}}", "cw"},
    {"star_cw", "{\"shape\":\"bent_star\",\"radius\":0.1,\"arms\":5,\"inner_radius\":0.06,\"bend\":30}", "cw"},
    {"star_ccw", "{\"shape\":\"bent_star\",\"radius\":0.1,\"arms\":5,\"inner_radius\":0.06,\"bend\":30}", "ccw"},
};
#define NCASE ((int)(sizeof k_cases / sizeof k_cases[0]))

/* CPU seconds per avalanche per 1000 inside cells of one container, from
 * the difference of a run of revs and one of revs/4 revolutions (the grid
 * build and the final core geometry cancel), best of reps; *inside gets the
 * inside cell count. */
static double step_cost_of(const char *container, const char *dir, int cells, double revs,
                           int reps, double *inside) {
  double best = INFINITY;
  for (int rep = 0; rep < reps; rep++) {
    double cpu2[2], st2[2];
    for (int h = 0; h < 2; h++) {
      char t2[1024];
      snprintf(t2, sizeof t2,
               "{\"engine\":\"geometric\",\"container\":%s,\"fill\":{\"mass_fraction\":0.6},"
               "\"rotation\":{\"revolutions\":%g,\"direction\":\"%s\"},\"resolution\":{\"cells\":%d},"
               "\"material\":{\"delta\":8,\"delta_spread\":2},\"seed\":1,"
               "\"outputs\":[\"core\"]}",
               container, h ? revs : revs / 4, dir, cells);
      cJSON *s2 = cJSON_Parse(t2);
      tm_result r2;
      tm_result_init(&r2);
      tm_errors e2 = {0};
      tm_run_opts o2 = {0};
      o2.threads = 1;
      o2.limits = tm_limits_default();
      if (tm_run(s2, &o2, &r2, &e2) != TM_OK) return NAN;
      cpu2[h] = tm_json_at(r2.doc, "/cost/cpu_seconds")->valuedouble;
      st2[h] = tm_json_at(r2.doc, "/cost/steps")->valuedouble;
      *inside = tm_json_at(r2.doc, "/cost/cells")->valuedouble;
      tm_result_free(&r2);
      tm_errors_free(&e2);
      cJSON_Delete(s2);
    }
    double per = (cpu2[1] - cpu2[0]) / (st2[1] - st2[0]) / (*inside / 1000) * 1e6;
    best = per < best ? per : best;
  }
  return best;
}

int main(int argc, char **argv) {
  int cells = argc > 1 ? atoi(argv[1]) : 160;
  double revs = argc > 2 ? atof(argv[2]) : 40;
  const char *fig = argc > 3 ? argv[3] : NULL;
  static double xs[NCASE][512], ys[NCASE][512];
  int np[NCASE] = {0};
  int reps = getenv("NC_NOCOST") ? 0 : 3;
  /* x_conv: against a plain circle with the same inside cells (its
   * resolution scaled so: pi/4 res^2 cells), measured next to each case */
  printf("%-9s %8s %8s %8s %8s %8s %9s %7s %10s %10s %7s %8s %8s %7s\n", "case", "core@2",
         "core@N", "N/2", "late", "vs_circ", "collapses", "cells", "us/av/kc", "circ_same",
         "x_conv", "est_s", "cpu_s", "est/cpu");
  for (int k = 0; k < NCASE; k++) {
    double inside = 0, inside_c = 0, per = NAN, per_c = NAN;
    if (reps) {
      per = step_cost_of(k_cases[k].container, k_cases[k].dir, cells, revs, reps, &inside);
      int res_c = (int)lround(sqrt(inside / (M_PI / 4)));
      per_c = step_cost_of(k_cases[0].container, "cw", res_c, revs, reps, &inside_c);
    }

    char text[1024];
    snprintf(text, sizeof text,
             "{\"engine\":\"geometric\",\"container\":%s,\"fill\":{\"mass_fraction\":0.6},"
             "\"rotation\":{\"revolutions\":%g,\"direction\":\"%s\"},\"resolution\":{\"cells\":%d},"
                 "\"material\":{\"delta\":8,\"delta_spread\":%s},\"seed\":%s,"
             "\"outputs\":[\"core\",\"voids\"]}",
             k_cases[k].container, revs, k_cases[k].dir, cells,
             getenv("NC_SPREAD") ? getenv("NC_SPREAD") : "2", getenv("NC_SEED") ? getenv("NC_SEED") : "1");
    cJSON *sc = cJSON_Parse(text);
    tm_result r;
    tm_result_init(&r);
    tm_errors e = {0};
    tm_run_opts o = {0};
    o.threads = 1;
    o.limits = tm_limits_default();
    if (tm_run(sc, &o, &r, &e) != TM_OK) {
      printf("%s: run failed\n", k_cases[k].name);
      return 1;
    }
    const cJSON *pts = tm_json_at(r.doc, "/series/core/points"), *p;
    cJSON_ArrayForEach(p, pts) {
      if (np[k] >= 512) break;
      xs[k][np[k]] = cJSON_GetArrayItem(p, 0)->valuedouble;
      ys[k][np[k]] = cJSON_GetArrayItem(p, 1)->valuedouble;
      np[k]++;
    }
    double coll = tm_json_at(r.doc, "/summary/voids/arches_collapsed")->valuedouble;
    /* the engine's cost estimate against the run's CPU seconds (issue 10: it
     * multiplied non-convex scenes by 5) */
    double cpu = tm_json_at(r.doc, "/cost/cpu_seconds")->valuedouble;
    tm_estimate est;
    tm_errors ee = {0};
    tm_limits lim = tm_limits_default();
    double est_s = tm_scene_check(sc, &lim, &est, &ee) == TM_OK ? est.seconds : NAN;
    tm_errors_free(&ee);
    /* late: the core at N over the core at N/2 (steady erosion or not) */
    printf("%-9s %8.4f %8.4f %8.3f %8.3f %8.3f %9.0f %7.0f %10.3f %10.3f %7.2f %8.3f %8.3f %7.2f\n",
           k_cases[k].name, ys[k][2], ys[k][np[k] - 1], ys[k][np[k] - 1] / ys[k][2],
           ys[k][np[k] - 1] / ys[k][(np[k] - 1) / 2], ys[k][np[k] - 1] / ys[0][np[0] - 1], coll,
           inside, per, per_c, per / per_c, est_s, cpu, est_s / cpu);
    tm_result_free(&r);
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  if (fig) {
    plot pl;
    /* the core relative to the plain circle's at the same revolution */
    if (plot_init(&pl, 900, 560, 0, revs, 0, 1.2)) return 1;
    plot_axes(&pl, revs / 10, 0.1, "revolutions", "core / circle's core");
    static const uint8_t col[NCASE][3] = {{0, 0, 0},      {220, 30, 30}, {30, 90, 220},
                                          {100, 170, 255},
                                          {240, 140, 0},  {0, 160, 160}, {130, 60, 200},
                                          {170, 130, 90}, {200, 0, 140}, {90, 160, 30},
                                          {120, 120, 120}};
    for (int k = 0; k < NCASE; k++) {
      double rel[512];
      for (int i = 0; i < np[k]; i++) rel[i] = i < np[0] && ys[0][i] > 0 ? ys[k][i] / ys[0][i] : 0;
      plot_line(&pl, xs[k], rel, np[k], col[k]);
      plot_legend(&pl, k, k_cases[k].name, col[k]);
    }
    if (plot_save(&pl, fig)) return 1;
    printf("figure: %s\n", fig);
  }
  return 0;
}
