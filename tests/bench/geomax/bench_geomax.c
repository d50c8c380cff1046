/* Efficiency against fill level with error bars: the Table 1 sweep for the
 * five shapes through the generic sweep driver with sweep.replicates, printing
 * every point's replicate mean and standard error and every turning point with
 * its prominence in standard errors (tests/bench/README.md).
 * Usage: bench_geomax CELLS REVS FROM TO STEP REPLICATES THREADS [SHAPES] [CSV]
 *        [STATIC_ANGLE]
 * SHAPES: comma list of circle,hexagon,pentagon,square,triangle (default all);
 * CSV "-" for none; STATIC_ANGLE in degrees (default 52: delta = 60 - 52). */
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

static const struct {
  const char *name, *container;
} k_shapes[] = {
    {"circle", "{\"shape\":\"circle\",\"radius\":0.1}"},
    {"hexagon", "{\"shape\":\"regular_polygon\",\"sides\":6,\"radius\":0.1}"},
    {"pentagon", "{\"shape\":\"regular_polygon\",\"sides\":5,\"radius\":0.1}"},
    {"square", "{\"shape\":\"regular_polygon\",\"sides\":4,\"radius\":0.1}"},
    {"triangle", "{\"shape\":\"regular_polygon\",\"sides\":3,\"radius\":0.1}"},
};

static double num(const cJSON *o, const char *ptr) {
  const cJSON *n = tm_json_at(o, ptr);
  return cJSON_IsNumber(n) ? n->valuedouble : NAN;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  if (argc < 8) {
    fprintf(stderr, "usage: %s CELLS REVS FROM TO STEP REPLICATES THREADS [SHAPES] [CSV]\n",
            argv[0]);
    return 2;
  }
  int cells = atoi(argv[1]), reps = atoi(argv[6]), threads = atoi(argv[7]);
  double revs = atof(argv[2]), from = atof(argv[3]), to = atof(argv[4]), step = atof(argv[5]);
  const char *shapes = argc > 8 ? argv[8] : "circle,hexagon,pentagon,square,triangle";
  FILE *csv = argc > 9 && strcmp(argv[9], "-") ? fopen(argv[9], "w") : NULL;
  double stat = argc > 10 ? atof(argv[10]) : 52;
  if (csv) fprintf(csv, "shape,cells,level,efficiency,efficiency_stderr,rate_per_rev,"
                        "rate_per_rev_stderr,core_fraction\n");
  for (size_t s = 0; s < sizeof k_shapes / sizeof k_shapes[0]; s++) {
    if (!strstr(shapes, k_shapes[s].name)) continue;
    char text[1024];
    snprintf(text, sizeof text,
             "{\"engine\":\"geometric\",\"container\":%s,"
             "\"material\":{\"dynamic_angle\":60,\"static_angle\":%g},"
             "\"rotation\":{\"revolutions\":%g},\"resolution\":{\"cells\":%d},"
             "\"outputs\":[\"efficiency\",\"core\"],\"seed\":1,"
             "\"sweep\":{\"parameter\":\"fill.level\",\"from\":%g,\"to\":%g,\"step\":%g,"
             "\"replicates\":%d}}",
             k_shapes[s].container, stat, revs, cells, from, to, step, reps);
    cJSON *sc = cJSON_Parse(text);
    tm_limits lim = {0}; /* no limits: a study */
    tm_result r;
    tm_errors e = {0};
    tm_result_init(&r);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    tm_status st = tm_scene_check(sc, &lim, NULL, &e);
    if (st == TM_OK) {
      tm_run_opts o = {0};
      o.threads = threads;
      o.limits = lim;
      st = tm_run(sc, &o, &r, &e);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    for (size_t k = 0; k < e.count; k++)
      printf("error %s: %s\n", e.items[k].pointer, e.items[k].detail);
    if (st != TM_OK) return 1;
    double wall = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("## %s: delta %g deg, %d cells, %g revolutions, fill %g..%g step %g, %d replicates: "
           "%.1f s wall, %.1f cpu s\n", k_shapes[s].name, 60 - stat, cells, revs, from, to, step, reps,
           wall, num(r.doc, "/cost/points_cpu_seconds"));
    printf("level  efficiency  stderr   rate     stderr   core\n");
    const cJSON *p;
    cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/points")) {
      double f = num(p, "/value"), y = num(p, "/summary/efficiency"),
             ye = num(p, "/summary/efficiency_stderr"), k = num(p, "/summary/rate_per_rev"),
             ke = num(p, "/summary/rate_per_rev_stderr"), c = num(p, "/summary/core_fraction");
      printf("%.3f  %.4f      %.4f   %.4f   %.4f   %.4f\n", f, y, ye, k, ke, c);
      if (csv)
        fprintf(csv, "%s,%d,%.4f,%.6f,%.6f,%.6f,%.6f,%.6f\n", k_shapes[s].name, cells, f, y,
                ye, k, ke, c);
    }
    printf("turning points (prominence, key col, noise = stderr of the difference):\n");
    cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/turning_points")) {
      printf("  %-7s f=%.3f eff=%.4f prom=%.4f col=%.3f noise=%.4f -> %.1f sigma, %.1f %% of "
             "range %s\n",
             cJSON_GetStringValue(cJSON_GetObjectItem(p, "kind")), num(p, "/value"),
             num(p, "/efficiency"), num(p, "/prominence"), num(p, "/col"), num(p, "/noise"),
             num(p, "/sigmas"), 100 * num(p, "/share_of_range"),
             cJSON_IsTrue(cJSON_GetObjectItem(p, "kept")) ? "KEPT" : "");
    }
    printf("maxima:");
    cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/maxima")) printf(" %.3f", p->valuedouble);
    printf("  minima:");
    cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/minima")) printf(" %.3f", p->valuedouble);
    printf("  optimum %.3f (vertex %.3f)  core onset %.3f\n", num(r.doc, "/sweep/optimum/value"),
           num(r.doc, "/sweep/optimum/interpolated"), num(r.doc, "/sweep/core_onset"));
    printf("rule: %s\n\n", cJSON_GetStringValue(tm_json_at(r.doc, "/sweep/extrema_rule")));
    fflush(stdout);
    tm_result_free(&r);
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  if (csv) fclose(csv);
  return 0;
}
