/* Error against run time for the geometric engine (MODEL.md section 6): the
 * Table 1 sweep (five shapes, fill 0.05..0.95 step 0.05, delta 8 deg, 10
 * revolutions, seed 1) at 64, 128, 256, 512 and 1024 cells across. For each
 * grid: the wall and CPU time of all five sweeps, the error of each shape's
 * best efficiency against the finest grid (max and mean over shapes), the
 * shift of the optimum fill, and the error of the tracked core fraction
 * (cells never in a wedge, fills >= 0.6) against the finest grid.
 * Usage: bench_geo_resolution [threads=2] [max_cells=1024] */
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

#define NF 19
static const char *k_shapes[5] = {
    "{\"shape\":\"circle\"}", "{\"shape\":\"regular_polygon\",\"sides\":6}",
    "{\"shape\":\"regular_polygon\",\"sides\":5}", "{\"shape\":\"regular_polygon\",\"sides\":4}",
    "{\"shape\":\"regular_polygon\",\"sides\":3}"};
static const char *k_names[5] = {"circle", "hexagon", "pentagon", "square", "triangle"};

static double clock_s(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  int threads = argc > 1 ? atoi(argv[1]) : 2;
  int maxc = argc > 2 ? atoi(argv[2]) : 1024;
  int grids[8], ng = 0;
  for (int n = 64; n <= maxc && ng < 8; n *= 2) grids[ng++] = n;
  static double best[8][5], optf[8][5], core[8][5][NF], wall[8], cpu[8];
  for (int g = 0; g < ng; g++) {
    double w0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
    for (int s = 0; s < 5; s++) {
      char scene[1024];
      snprintf(scene, sizeof scene,
               "{\"engine\":\"geometric\",\"container\":%s,\"rotation\":{\"revolutions\":10},"
               "\"resolution\":{\"cells\":%d},\"outputs\":[\"efficiency\",\"core\"],\"seed\":1,"
               "\"sweep\":{\"parameter\":\"fill.level\",\"from\":0.05,\"to\":0.95,\"step\":0.05}}",
               k_shapes[s], grids[g]);
      cJSON *sc = cJSON_Parse(scene);
      tm_result r;
      tm_result_init(&r);
      tm_errors e = {0};
      tm_run_opts o = {.threads = threads, .limits = tm_limits_default()};
      if (tm_run(sc, &o, &r, &e) != TM_OK) {
        for (size_t i = 0; i < e.count; i++) printf("error %s: %s\n", e.items[i].pointer, e.items[i].detail);
        return 1;
      }
      best[g][s] = tm_json_at(r.doc, "/sweep/optimum/efficiency")->valuedouble;
      const cJSON *iv = tm_json_at(r.doc, "/sweep/optimum/interpolated");
      optf[g][s] = iv ? iv->valuedouble : tm_json_at(r.doc, "/sweep/optimum/value")->valuedouble;
      int i = 0;
      const cJSON *p;
      cJSON_ArrayForEach(p, tm_json_at(r.doc, "/sweep/points")) {
        if (i < NF) core[g][s][i] = tm_json_at(p, "/summary/cells_never_in_wedge_fraction")->valuedouble;
        i++;
      }
      tm_result_free(&r);
      tm_errors_free(&e);
      cJSON_Delete(sc);
    }
    wall[g] = clock_s(CLOCK_MONOTONIC) - w0;
    cpu[g] = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
    fprintf(stderr, "grid %d done: %.1f s\n", grids[g], wall[g]);
  }
  int F = ng - 1;
  printf("Reference: the finest grid, %d cells across. Errors are absolute.\n\n", grids[F]);
  printf("| cells across | wall s (%d threads) | cpu s | best efficiency: max error | mean error "
         "| optimum fill: max shift | core fraction (f >= 0.6): max error | mean error |\n",
         threads);
  printf("|---|---|---|---|---|---|---|---|\n");
  for (int g = 0; g < ng; g++) {
    double emax = 0, esum = 0, omax = 0, cmax = 0, csum = 0;
    int cn = 0;
    for (int s = 0; s < 5; s++) {
      double d = fabs(best[g][s] - best[F][s]);
      emax = fmax(emax, d);
      esum += d;
      omax = fmax(omax, fabs(optf[g][s] - optf[F][s]));
      for (int i = 11; i < NF; i++) { /* fill 0.60 .. 0.95 */
        double c = fabs(core[g][s][i] - core[F][s][i]);
        cmax = fmax(cmax, c);
        csum += c;
        cn++;
      }
    }
    printf("| %d | %.2f | %.2f | %.4f | %.4f | %.3f | %.4f | %.4f |\n", grids[g], wall[g], cpu[g],
           emax, esum / 5, omax, cmax, csum / cn);
  }
  printf("\nBest efficiency per shape:\n\n| cells |");
  for (int s = 0; s < 5; s++) printf(" %s |", k_names[s]);
  printf("\n|---|---|---|---|---|---|\n");
  for (int g = 0; g < ng; g++) {
    printf("| %d |", grids[g]);
    for (int s = 0; s < 5; s++) printf(" %.3f (f %.3f) |", best[g][s], optf[g][s]);
    printf("\n");
  }
  return 0;
}
