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

/* Puts particle i at p (and znew along the axis), with the block's sums. */
static inline void land(size_t i, tm_vec2 p, double znew, double *x, double *y,
                        double *z, const uint8_t *sp, d3_acc *acc) {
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
    land(i, p, znew, x, y, z, sp, acc);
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
    land(i, p, znew, x, y, z, sp, acc);
  }
}

/* ---- V-blender: a surface per leg ---------------------------------------- */

/* The leg a particle of slice plan q lands in: its own, or when the
 * avalanche flows over the junction either one, by the gained areas. */
static inline int vee_land_leg(const d3_vee_plan *q, int k, gsl_rng *r) {
  if (!q->across)
    return k;
  double g0 = q->gain[0].area, g1 = q->gain[1].area;
  if (!(g0 > 0))
    return 1;
  if (!(g1 > 0))
    return 0;
  return gsl_rng_uniform(r) * (g0 + g1) < g0 ? 0 : 1;
}

static inline double vee_weight(const d3_vee_plan *q, int k) {
  return q->across ? q->w[0] + q->w[1] : q->w[k];
}

static void vee_rotational(const d3_vee_event *e, size_t i0, size_t i1,
                           double *x, double *y, double *z, const uint8_t *sp,
                           gsl_rng *r, d3_acc *acc) {
  const double nx = e->n.x, ny = e->n.y;
  for (size_t i = i0; i < i1; i++) {
    int s = z ? d3_slice_of(z[i], e->dz, e->ns) : 0, k = d3_leg_of(x[i]);
    const d3_vee_plan *q = &e->plan[s];
    if (!(nx * x[i] + ny * y[i] > q->c[k]))
      continue;
    if (!(q->w[k] > 0))
      continue;
    int s2 = s;
    double znew = z ? z[i] : 0;
    if (z && e->sigma > 0) {
      double zt =
          reflect(z[i] + e->sigma * gsl_ran_gaussian_ziggurat(r, 1.0), e->L);
      int st = d3_slice_of(zt, e->dz, e->ns);
      /* Metropolis on the wedge areas of the particle's pool: the slice's
       * where the avalanche flows over the junction (as in one pool), else
       * its own leg's (an axial step stays in its arm, and each leg keeps
       * its fill along the axis). */
      double ws = vee_weight(q, k), wt = vee_weight(&e->plan[st], k);
      if (wt >= ws || gsl_rng_uniform(r) * ws < wt) {
        znew = zt;
        s2 = st;
      }
    }
    tm_vec2 p;
    int k2 = vee_land_leg(&e->plan[s2], k, r);
    if (!d3_region_sample_part(&e->plan[s2].gain[k2], &e->sec[s2], k2, r, &p)) {
      k2 = vee_land_leg(q, k, r);
      if (s2 == s || !d3_region_sample_part(&q->gain[k2], &e->sec[s], k2, r, &p)) {
        acc->fails++;
        continue;
      }
      znew = z ? z[i] : 0;
    }
    land(i, p, znew, x, y, z, sp, acc);
  }
}

static void vee_wobble(const d3_vee_event *e, size_t i0, size_t i1, double *x,
                       double *y, double *z, const uint8_t *sp, gsl_rng *r,
                       d3_acc *acc) {
  const double nx = e->n.x, ny = e->n.y;
  const int ns = e->ns;
  const d3_vee_plan *pl = e->plan;
  for (size_t i = i0; i < i1; i++) {
    int s = d3_slice_of(z[i], e->dz, ns), k = d3_leg_of(x[i]);
    if (!(nx * x[i] + ny * y[i] > pl[s].c[k]))
      continue;
    /* A uniform place in the gained layers of the particle's pool: the
     * whole bed (binary search over 2s + leg) or its own leg's arm. */
    int s2, k2;
    if (e->wobble == 1) {
      double total = pl[ns - 1].w[1];
      if (!(total > 0))
        continue;
      double u = gsl_rng_uniform(r) * total;
      int lo = 0, hi = 2 * ns - 1;
      while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (pl[mid / 2].w[mid % 2] > u)
          hi = mid;
        else
          lo = mid + 1;
      }
      s2 = lo / 2;
      k2 = lo % 2;
    } else {
      double total = pl[ns - 1].w[k];
      if (!(total > 0))
        continue;
      double u = gsl_rng_uniform(r) * total;
      int lo = 0, hi = ns - 1;
      while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (pl[mid].w[k] > u)
          hi = mid;
        else
          lo = mid + 1;
      }
      s2 = lo;
      k2 = k;
    }
    tm_vec2 p;
    if (!d3_region_sample_part(&pl[s2].gain[k2], &e->sec[s2], k2, r, &p)) {
      acc->fails++;
      continue;
    }
    double znew = (s2 + gsl_rng_uniform(r)) * e->dz;
    land(i, p, znew, x, y, z, sp, acc);
  }
}

void d3_kernel_vee(const d3_vee_event *e, size_t i0, size_t i1, double *x,
                   double *y, double *z, const uint8_t *sp, gsl_rng *r,
                   d3_acc *acc) {
  if (e->wobble)
    vee_wobble(e, i0, i1, x, y, z, sp, r, acc);
  else
    vee_rotational(e, i0, i1, x, y, z, sp, r, acc);
}
