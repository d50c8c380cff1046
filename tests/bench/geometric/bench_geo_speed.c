/* Speed of the geometric engine's avalanche on one core: wedge cells moved per
 * second at N cells across (default 2048), timing only the avalanche loop in thread CPU seconds
 * (the grid is built and filled before the clock starts), for a circle at
 * fill levels 0.25 and 0.5 and a triangle at 0.15. Also shows that the cost
 * of an avalanche follows the wedge, not the bed: the time per avalanche at a
 * fixed wedge size (delta scaled so the wedge area stays put) as the grid grows.
 * Usage: bench_geo_speed [cells] [revolutions] [case 0-2: that case only, no
 * fixed-wedge table — for callgrind] */
#include <gsl/gsl_errno.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

extern const tm_engine_ops tm_engine_geometric;

/* Thread CPU time: the machine is shared, and wall time would count the
 * time other processes hold the core. */
static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Runs the scene's avalanches; returns seconds in the step loop and writes the
 * cells moved and avalanche count. */
static double run(const char *text, double *moved, double *aval, double *init_s) {
  cJSON *sc = cJSON_Parse(text);
  tm_errors e = {0};
  void *st = NULL;
  double t0 = now();
  if (tm_engine_geometric.init(sc, &st, &e) != TM_OK) {
    for (size_t i = 0; i < e.count; i++) printf("error %s: %s\n", e.items[i].pointer, e.items[i].detail);
    exit(1);
  }
  double t1 = now();
  double p;
  bool done = false;
  while (!done && tm_engine_geometric.step(st, &p, &done, &e) == TM_OK) {
  }
  double t2 = now();
  tm_result r;
  tm_result_init(&r);
  tm_engine_geometric.finish(st, &r, &e);
  *moved = tm_json_at(r.doc, "/cost/wedge_cells_moved")->valuedouble;
  *aval = tm_json_at(r.doc, "/cost/steps")->valuedouble;
  *init_s = t1 - t0;
  tm_result_free(&r);
  tm_engine_geometric.destroy(st);
  tm_errors_free(&e);
  cJSON_Delete(sc);
  return t2 - t1;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  omp_set_num_threads(1);
  int cells = argc > 1 ? atoi(argv[1]) : 2048;
  double revs = argc > 2 ? atof(argv[2]) : 4;
  const char *cases[][2] = {
      {"circle f=0.25", "{\"shape\":\"circle\"},\"fill\":{\"level\":0.25}"},
      {"circle f=0.50", "{\"shape\":\"circle\"},\"fill\":{\"level\":0.5}"},
      {"triangle f=0.15", "{\"shape\":\"regular_polygon\",\"sides\":3},\"fill\":{\"level\":0.15}"},
  };
  printf("| case | cells across | avalanches | wedge cells moved | loop cpu s | init cpu s | cells moved / s |\n");
  printf("|---|---|---|---|---|---|---|\n");
  int only = argc > 3 ? atoi(argv[3]) : -1;
  for (int c = 0; c < 3; c++) {
    if (only >= 0 && c != only) continue;
    char text[1024];
    snprintf(text, sizeof text,
             "{\"engine\":\"geometric\",\"container\":%s,\"resolution\":{\"cells\":%d},"
             "\"rotation\":{\"revolutions\":%g},\"outputs\":[]}",
             cases[c][1], cells, revs);
    double moved, aval, init_s;
    double s = run(text, &moved, &aval, &init_s);
    printf("| %s | %d | %.0f | %.3g | %.3f | %.3f | %.3g |\n", cases[c][0], cells, aval, moved,
           s, init_s, moved / s);
  }
  /* Cost per avalanche with the wedge held fixed (delta ~ 1/N^2 keeps the
   * wedge's cell count constant) while the bed grows 16x. */
  if (only >= 0) return 0;
  printf("\n| cells across | bed cells | delta deg | wedge cells / avalanche | us / avalanche |\n");
  printf("|---|---|---|---|---|\n");
  for (int n = 256; n <= 1024; n *= 2) {
    double delta = 8.0 * (256.0 / n) * (256.0 / n);
    char text[1024];
    snprintf(text, sizeof text,
             "{\"engine\":\"geometric\",\"container\":{\"shape\":\"circle\"},\"fill\":{\"level\":0.25},"
             "\"material\":{\"delta\":%g},\"resolution\":{\"cells\":%d},"
             "\"rotation\":{\"revolutions\":%g},\"outputs\":[]}",
             delta, n, 0.25 * delta / 8.0 * 4);
    double moved, aval, init_s;
    double s = run(text, &moved, &aval, &init_s);
    printf("| %d | %.3g | %.3f | %.0f | %.1f |\n", n, 0.785 * n * n, delta, moved / aval,
           1e6 * s / aval);
  }
  return 0;
}
