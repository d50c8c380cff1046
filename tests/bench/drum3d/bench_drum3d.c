/* drum3d benchmarks (not run by ctest):
 *   bench_drum3d error   centroid error against the analytic curve versus
 *                        particles and wall time (Figure 7 scene)
 *   bench_drum3d perf    moves per second; 1e6 particles over 20 revolutions
 *   bench_drum3d wobble  enhancement D_eff(wobble)/D(no wobble) over the
 *                        wobbling : rotational ratio, 2:1 cylinder, f = 0.4
 * Each prints a Markdown table (tests/bench/README.md holds the figures). */
#include <cjson/cJSON.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "drum3d/d3_internal.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static cJSON *run(const char *text, int threads) {
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  tm_limits lim = {0};
  if (!scene || tm_scene_check(scene, &lim, NULL, &errs) != TM_OK) {
    fprintf(stderr, "invalid scene: %s\n",
            errs.count ? errs.items[0].detail : "parse");
    exit(2);
  }
  tm_result res;
  tm_result_init(&res);
  tm_run_opts o = {.threads = threads};
  if (tm_run(scene, &o, &res, &errs) != TM_OK) {
    fprintf(stderr, "run failed\n");
    exit(2);
  }
  cJSON_Delete(scene);
  tm_errors_free(&errs);
  cJSON *d = res.doc;
  res.doc = NULL;
  tm_result_free(&res);
  return d;
}

static double num(const cJSON *d, const char *p) {
  const cJSON *n = tm_json_at(d, p);
  return cJSON_IsNumber(n) ? n->valuedouble : NAN;
}

static void bench_error(void) {
  printf("| particles | wall s (2 thr) | cpu s | max centroid error vs "
         "series(D_step), fraction of L/2 | rms | D_fit/D_step - 1 |\n");
  printf("|---:|---:|---:|---:|---:|---:|\n");
  const long ns[] = {3000, 10000, 30000, 100000, 300000, 1000000};
  for (int k = 0; k < 6; k++) {
    char sc[1024];
    snprintf(sc, sizeof sc,
             "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\","
             "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.25},"
             "\"rotation\":{\"revolutions\":12,\"rpm\":60},\"material\":{"
             "\"axial_step\":0.02},\"resolution\":{\"particles\":%ld,"
             "\"slices\":32},\"outputs\":[\"centroid\",\"axial_diffusivity\"],"
             "\"seed\":7}",
             ns[k]);
    cJSON *d = run(sc, 2);
    double De = num(d, "/summary/axial_diffusivity_expected_per_rev");
    double t0 = num(d, "/summary/fit/time_origin_rev");
    double worst = 0, ss = 0;
    int n = 0;
    const cJSON *p;
    cJSON_ArrayForEach(p, tm_json_at(d, "/series/centroid/points")) {
      double t = fmax(cJSON_GetArrayItem(p, 0)->valuedouble - t0, 0);
      double e = (cJSON_GetArrayItem(p, 1)->valuedouble -
                  d3_centroid_series(De * t / 0.04)) /
                 0.5;
      worst = fmax(worst, fabs(e));
      ss += e * e;
      n++;
    }
    printf("| %ld | %.2f | %.2f | %.4f | %.4f | %+.4f |\n", ns[k],
           num(d, "/cost/wall_seconds"), num(d, "/cost/cpu_seconds"), worst,
           sqrt(ss / n), num(d, "/summary/axial_diffusivity_ratio") - 1);
    fflush(stdout);
    cJSON_Delete(d);
  }
}

static void bench_perf(void) {
  printf("| particles | revolutions | threads | wall s | cpu s | moves | "
         "moves/s | particle-avalanches/s |\n");
  printf("|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int th = 1; th <= 2; th++) {
    const char *sc =
        "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\","
        "\"radius\":"
        "0.05,\"length\":0.2},\"fill\":{\"level\":0.25},\"rotation\":{"
        "\"revolutions\":20,\"rpm\":60},\"material\":{\"axial_step\":0.005},"
        "\"resolution\":{\"particles\":1000000,\"slices\":64},\"outputs\":"
        "[\"centroid\"],\"seed\":1}";
    cJSON *d = run(sc, th);
    double w = num(d, "/cost/wall_seconds"), mv = num(d, "/cost/moves");
    double pa = 1e6 * num(d, "/cost/steps");
    printf("| 1000000 | 20 | %d | %.2f | %.2f | %.3g | %.3g | %.3g |\n", th, w,
           num(d, "/cost/cpu_seconds"), mv, mv / w, pa / w);
    fflush(stdout);
    cJSON_Delete(d);
  }
}

static void bench_wobble(int argc, char **argv) {
  double amps[3] = {0.25, 1, 8};
  int namp = 3;
  if (argc > 2) {
    namp = 1;
    amps[0] = atof(argv[2]);
  }
  const char *seq = argc > 3 ? argv[3] : "swing";
  double sigma = argc > 4 ? atof(argv[4]) : 0.004;
  double revs_arg = argc > 5 ? atof(argv[5]) : 0;
  int seed = argc > 6 ? atoi(argv[6]) : 21;
  const double r[] = {0.125, 0.25, 0.5, 0.75, 1, 1.5, 2, 3, 4};
  const int nr = sizeof r / sizeof r[0];
  printf("| sequence | amplitude deg | sigma m | revolutions | ratio W:R | "
         "D_eff/D(no wobble), fit | fit r2 | max dev (L/2) | D_eff/D, mixing "
         "time |\n");
  printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int a = 0; a < namp; a++)
    for (int k = 0; k < nr; k++) {
      char sc[1024];
      /* Larger amplitudes mix within a few revolutions: shorten the run so
       * that the centroid's rise is sampled by enough avalanches. */
      double revs = revs_arg > 0 ? revs_arg : amps[a] <= 1 ? 40 : 40 / amps[a];
      snprintf(sc, sizeof sc,
               "{\"engine\":\"drum3d\",\"container\":{\"shape\":\"cylinder\","
               "\"radius\":0.05,\"length\":0.2},\"fill\":{\"level\":0.4},"
               "\"rotation\":{\"revolutions\":%g,\"rpm\":60,\"wobble\":{"
               "\"ratio\":%g,\"amplitude\":%g,\"sequence\":\"%s\"}},"
               "\"material\":{\"axial_step\":"
               "%g},\"resolution\":{\"particles\":50000,\"slices\":32},"
               "\"outputs\":[\"axial_diffusivity\"],\"seed\":%d}",
               revs, r[k], amps[a], seq, sigma, seed);
      cJSON *d = run(sc, 2);
      printf("| %s | %g | %g | %g | %g | %.2f | %.4f | %.4f | %.2f |\n", seq,
             amps[a], sigma, revs, r[k], num(d, "/summary/wobble_enhancement"),
             num(d, "/summary/fit/r2"), num(d, "/summary/fit/max_deviation"),
             num(d, "/summary/wobble_enhancement_mixing_time"));
      fflush(stdout);
      cJSON_Delete(d);
    }
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  const char *mode = argc > 1 ? argv[1] : "";
  if (strcmp(mode, "error") == 0)
    bench_error();
  else if (strcmp(mode, "perf") == 0)
    bench_perf();
  else if (strcmp(mode, "wobble") == 0)
    bench_wobble(argc, argv);
  else {
    fprintf(stderr, "usage: bench_drum3d error|perf|wobble [amplitude_deg "
                    "[swing|alternate [sigma_m [revolutions [seed]]]]]\n");
    return 2;
  }
  return 0;
}
