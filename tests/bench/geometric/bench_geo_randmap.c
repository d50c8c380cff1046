/* Statistical check and speed of the geometric engine's random map
 * (geo_random_map, engine/geometric/grid.c): a rearrangement of a wedge's 0/1
 * contents that must be distributed exactly as a uniformly random permutation.
 * For every n <= 6 and every count of 1s, the frequency of each of the
 * C(n, ones) arrangements over many maps is compared with the uniform one by a
 * chi-square test (p-value from GSL's chi-square tail; fails below 1e-4), with
 * taus2 (the engine's generator), mt19937 (the fast path too) and ranlxs0
 * (24-bit: the Fisher-Yates fallback); then the per-position share of 1s at
 * n = 70,000 (the one-index-per-draw range), and the speed per cell.
 * Usage: bench_geo_randmap [trials per case = 200000]; exit status 1 on failure. */
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "geometric/geo.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  long trials = argc > 1 ? atol(argv[1]) : 200000;
  const gsl_rng_type *types[3] = {gsl_rng_taus2, gsl_rng_mt19937, gsl_rng_ranlxs0};
  int fails = 0;
  for (int g = 0; g < 3; g++) {
    double pmin = 1;
    gsl_rng *rng = gsl_rng_alloc(types[g]);
    gsl_rng_set(rng, 12345);
    for (int n = 2; n <= 6; n++)
      for (int ones = 1; ones < n; ones++) {
        long cnt[64] = {0};
        int8_t a[8];
        for (long t = 0; t < trials; t++) {
          for (int k = 0; k < n; k++) a[k] = (int8_t)(k < ones);
          geo_random_map(a, n, rng);
          int code = 0, s = 0;
          for (int k = 0; k < n; k++) code |= a[k] << k, s += a[k];
          if (s != ones) fails++; /* the map must keep the contents */
          cnt[code]++;
        }
        long arrangements = 1;
        for (int k = 0; k < ones; k++) arrangements = arrangements * (n - k) / (k + 1);
        double e = (double)trials / (double)arrangements, chi = 0;
        long seen = 0;
        for (int c = 0; c < 64; c++)
          if (cnt[c]) seen++, chi += (cnt[c] - e) * (cnt[c] - e) / e;
        double p = gsl_cdf_chisq_Q(chi, (double)(arrangements - 1));
        if (seen != arrangements || p < 1e-4) {
          fails++;
          printf("FAIL %s n=%d ones=%d: %ld of %ld arrangements, chi2 %.1f, p %.2g\n",
                 gsl_rng_name(rng), n, ones, seen, arrangements, chi, p);
        }
        if (p < pmin) pmin = p;
      }
    printf("%-8s all arrangements of n <= 6, %ld maps each: smallest chi-square p-value of 15 cases %.3g\n",
           gsl_rng_name(rng), trials, pmin);
    gsl_rng_free(rng);
  }
  /* Large wedge: the share of 1s in each tenth of the positions. */
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_taus2);
  gsl_rng_set(rng, 1);
  long n = 70000, ones = 20000, reps = 200;
  int8_t *a = malloc((size_t)n);
  double share[10] = {0};
  if (!a) return 1;
  for (long r = 0; r < reps; r++) {
    for (long k = 0; k < n; k++) a[k] = (int8_t)(k < ones);
    geo_random_map(a, n, rng);
    long s = 0;
    for (long k = 0; k < n; k++) s += a[k], share[k * 10 / n] += a[k];
    if (s != ones) fails++;
  }
  /* binomial-like standard error of one tenth's share over all reps */
  double p1 = (double)ones / n, se = sqrt(p1 * (1 - p1) / (reps * (n / 10.0)));
  printf("n = %ld, %ld ones, %ld maps: share of 1s per tenth of the positions (expect %.4f, se %.4f):\n ",
         n, ones, reps, p1, se);
  for (int b = 0; b < 10; b++) {
    double sh = share[b] / reps / (n / 10.0);
    printf(" %.4f", sh);
    if (fabs(sh - p1) > 5 * se) fails++;
  }
  printf("\n");
  /* Speed: a wedge of 55,000 cells, half 1s (the 2,048-cell circle's size). */
  n = 55000;
  double t0 = now();
  for (long r = 0; r < 400; r++) {
    for (long k = 0; k < n; k++) a[k] = (int8_t)(k & 1);
    geo_random_map(a, n, rng);
  }
  double t1 = now();
  for (long r = 0; r < 400; r++)
    for (long k = 0; k < n; k++) a[k] = (int8_t)(k & 1);
  double t2 = now();
  printf("speed: %.2f ns per cell (taus2, n = %ld, thread CPU time)\n",
         1e9 * ((t1 - t0) - (t2 - t1)) / (400.0 * n), n);
  free(a);
  gsl_rng_free(rng);
  printf("%s\n", fails ? "FAILED" : "ok");
  return fails ? 1 : 0;
}
