/* The optimum study against the dense sweep on the five Table 1 shapes
 * (geometric engine, delta = 8 deg, 256 cells, 10 revolutions): the fill
 * level of the best efficiency found by golden-section search over seed
 * replicates, against the best point of a sweep over 0.05..0.95 in steps
 * of 0.01 with the same replicates (the same seeds), and the runs each took.
 * |df| compares with the sweep's smoothed optimum (parabola through its
 * points within 0.04 of its best point): the best point of 91 noisy points
 * is itself off by the noise (see the smooth_f column).
 * Usage: bench_optimum [replicates=4] [cells=256] [tolerance=0.01] [grid=9]
 * Prints one row per shape and a RESULT line. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "optimum_ref.h"

int main(int argc, char **argv) {
  int R = argc > 1 ? atoi(argv[1]) : 4;
  int cells = argc > 2 ? atoi(argv[2]) : 256;
  double tol = argc > 3 ? atof(argv[3]) : 0.01;
  int grid = argc > 4 ? atoi(argv[4]) : 9;
  static const struct { const char *name, *container; } shapes[] = {
      {"circle", "{\"shape\": \"circle\", \"radius\": 0.1}"},
      {"triangle", "{\"shape\": \"regular_polygon\", \"sides\": 3, \"radius\": 0.1}"},
      {"square", "{\"shape\": \"regular_polygon\", \"sides\": 4, \"radius\": 0.1}"},
      {"pentagon", "{\"shape\": \"regular_polygon\", \"sides\": 5, \"radius\": 0.1}"},
      {"hexagon", "{\"shape\": \"regular_polygon\", \"sides\": 6, \"radius\": 0.1}"},
  };
  printf("optimum study vs dense sweep: %d replicates, %d cells, tolerance %g, grid %d\n", R,
         cells, tol, grid);
  printf("%-9s %8s %8s %8s %7s %8s %8s %7s %6s %6s %6s %8s\n", "shape", "sweep_f", "smooth_f",
         "study_f", "|df|",
         "sweep_e", "study_e", "|de|", "runs", "sweep", "ratio", "in_int");
  int worst_runs = 0, ok_f = 1, ok_e = 1;
  double max_df = 0, max_de = 0, max_ratio = 0, ts = 0, to = 0;
  for (size_t k = 0; k < sizeof shapes / sizeof shapes[0]; k++) {
    char scene[800], body[1200];
    table1_scene(scene, sizeof scene, shapes[k].container, cells);
    snprintf(body, sizeof body,
             "%s, \"sweep\": {\"parameter\": \"fill.level\", \"from\": 0.05, \"to\": 0.95, "
             "\"step\": 0.01, \"replicates\": %d}}", scene, R);
    double w1, w2;
    cJSON *sw = run(body, &w1);
    snprintf(body, sizeof body,
             "{\"study\": \"optimum\", \"scene\": %s}, \"replicates\": %d, \"tolerance\": %g, "
             "\"grid\": %d}", scene, R, tol, grid);
    cJSON *op = run(body, &w2);
    if (!sw || !op) {
      printf("%-9s run failed\n", shapes[k].name);
      return 1;
    }
    double sf = tm_json_num(sw, "/sweep/optimum/value", NAN, NULL);
    double se = tm_json_num(sw, "/sweep/optimum/efficiency", NAN, NULL);
    double of = tm_json_num(op, "/study/optimum/value", NAN, NULL);
    double oe = tm_json_num(op, "/study/optimum/metric", NAN, NULL);
    double lo = tm_json_num(op, "/study/optimum/interval/0", NAN, NULL);
    double hi = tm_json_num(op, "/study/optimum/interval/1", NAN, NULL);
    int runs = (int)tm_json_num(op, "/study/optimum/runs", 0, NULL);
    int sruns = 91 * R;
    double sm = sweep_smoothed(sw, sf);
    double df = fabs(sm - of), de = fabs(se - oe);
    printf("%-9s %8.3f %8.3f %8.3f %7.4f %8.4f %8.4f %7.4f %6d %6d %6.3f %8s\n", shapes[k].name,
           sf, sm, of, df, se, oe, de, runs, sruns, (double)runs / sruns,
           sm >= lo - 1e-9 && sm <= hi + 1e-9 ? "yes" : "no");
    max_df = fmax(max_df, df);
    max_de = fmax(max_de, de);
    max_ratio = fmax(max_ratio, (double)runs / sruns);
    if (runs > worst_runs) worst_runs = runs;
    ok_f &= df <= 0.01 + 1e-9;
    ok_e &= de <= 0.01;
    ts += w1;
    to += w2;
    cJSON_Delete(sw);
    cJSON_Delete(op);
  }
  printf("RESULT max|df|=%.4f max|de|=%.4f max_run_ratio=%.3f fill_within_0.01=%s "
         "eff_within_0.01=%s wall sweep=%.1fs study=%.1fs\n",
         max_df, max_de, max_ratio, ok_f ? "yes" : "no", ok_e ? "yes" : "no", ts, to);
  return 0;
}
