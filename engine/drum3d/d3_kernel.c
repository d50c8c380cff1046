/* drum3d particle kernels: one rotational avalanche and one wobbling avalanche
 * over a contiguous block of particles, drawing from that block's own GSL
 * generator. Plain loops over plain arrays, no allocation, no locking: blocks
 * are independent, so the engine runs them in parallel in any order and gets
 * the same bytes at any thread count. */
#include <gsl/gsl_randist.h>
#include <math.h>

#include "d3_internal.h"

/* Folds z into [0, L] by reflection at both end walls (any step size). */
static inline double reflect(double z, double L) {
  double p = fmod(fabs(z), 2 * L);
  return p > L ? 2 * L - p : p;
}

void d3_kernel_avalanche(const d3_avalanche *a, size_t i0, size_t i1, double *x,
                         double *y, double *z, const uint8_t *sp, gsl_rng *r,
                         d3_acc *acc) {
  const double nx = a->n_new.x, ny = a->n_new.y;
  for (size_t i = i0; i < i1; i++) {
    int s = z ? d3_slice_of(z[i], a->dz, a->ns) : 0;
    if (!(nx * x[i] + ny * y[i] > a->c_new[s]))
      continue;
    double ws = a->w[s];
    if (!(ws > 0))
      continue; /* rounding at an empty wedge: nothing moves */
    int s2 = s;
    double znew = z ? z[i] : 0;
    if (z && a->sigma > 0) {
      double zt =
          reflect(z[i] + a->sigma * gsl_ran_gaussian_ziggurat(r, 1.0), a->L);
      int st = d3_slice_of(zt, a->dz, a->ns);
      double wt = a->w[st];
      /* Metropolis on the wedge areas: detailed balance with a density
       * proportional to the bed's cross-section keeps every slice's fill. */
      if (wt >= ws || gsl_rng_uniform(r) * ws < wt) {
        znew = zt;
        s2 = st;
      }
    }
    tm_vec2 p;
    if (!d3_region_sample(&a->lower[s2], &a->sec[s2], r, &p)) {
      if (s2 == s || !d3_region_sample(&a->lower[s], &a->sec[s], r, &p)) {
        acc->fails++;
        continue;
      }
      znew = z[i];
    }
    x[i] = p.x;
    y[i] = p.y;
    if (z) {
      if (sp[i]) {
        acc->dsum += znew - z[i];
        acc->dsum2 += znew * znew - z[i] * z[i];
      }
      acc->dall += znew - z[i];
      z[i] = znew;
    }
    acc->moves++;
  }
}

void d3_kernel_wobble(const d3_wobble *w, size_t i0, size_t i1, double *x,
                      double *y, double *z, const uint8_t *sp, gsl_rng *r,
                      d3_acc *acc) {
  const double nx = w->n.x, ny = w->n.y;
  const double total = w->cdf[w->ns - 1];
  if (!(total > 0))
    return;
  for (size_t i = i0; i < i1; i++) {
    int s = d3_slice_of(z[i], w->dz, w->ns);
    if (!(nx * x[i] + ny * y[i] > w->c_to[s]))
      continue;
    /* Random map within the axial wedge: a uniform place in the gained
     * layers, slice chosen by gained volume (binary search on the cdf). */
    double u = gsl_rng_uniform(r) * total;
    int lo = 0, hi = w->ns - 1;
    while (lo < hi) {
      int mid = (lo + hi) / 2;
      if (w->cdf[mid] > u)
        hi = mid;
      else
        lo = mid + 1;
    }
    tm_vec2 p;
    if (!d3_region_sample(&w->gain[lo], &w->sec[lo], r, &p)) {
      acc->fails++;
      continue;
    }
    double znew = (lo + gsl_rng_uniform(r)) * w->dz;
    x[i] = p.x;
    y[i] = p.y;
    if (sp[i]) {
      acc->dsum += znew - z[i];
      acc->dsum2 += znew * znew - z[i] * z[i];
    }
    acc->dall += znew - z[i];
    z[i] = znew;
    acc->moves++;
  }
}
