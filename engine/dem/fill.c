/* Filling: particles on a lattice from the bottom of the container (method
 * "lattice"), or released from a looser jittered lattice with a small downward
 * velocity (method "pour"); species shuffled over the sites with the scene's
 * seed. Settling is the engine's first phase; the bed height it reaches is
 * measured here from the tops of the particles in the central columns. */
#include <gsl/gsl_randist.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "dem_internal.h"

/* Is p inside the container with clearance cl? (container frame, angle 0) */
static int inside(const tm_dem_scene *c, double x, double y, double z, double cl) {
  if (z < cl || z > c->length - cl) return 0;
  if (c->shape == TM_DEM_POLYGON) {
    for (int k = 0; k < c->cross.n; k++) {
      tm_vec2 a = c->cross.v[k], b = c->cross.v[(k + 1) % c->cross.n];
      double ex = b.x - a.x, ey = b.y - a.y, l = hypot(ex, ey);
      double nx = -ey / l, ny = ex / l;
      if (nx * (x - a.x) + ny * (y - a.y) < cl) return 0;
    }
    return 1;
  }
  double r = c->radius - cl;
  return r > 0 && x * x + y * y <= r * r;
}

static double mean_vol(const tm_dem_species_cfg *s) {
  if (s->dist == TM_DEM_RADIUS_UNIFORM) {
    double a = s->rmin, b = s->rmax;
    return (4.0 / 3.0) * M_PI * (b * b * b * b - a * a * a * a) / (4 * (b - a));
  }
  double m = s->radius, d = s->dist == TM_DEM_RADIUS_NORMAL ? s->rstd : 0;
  return (4.0 / 3.0) * M_PI * (m * m * m + 3 * m * d * d);
}

static double draw_radius(const tm_dem_species_cfg *s, gsl_rng *rng) {
  if (s->dist == TM_DEM_RADIUS_UNIFORM) return s->rmin + (s->rmax - s->rmin) * gsl_rng_uniform(rng);
  if (s->dist == TM_DEM_RADIUS_NORMAL) {
    for (;;) {
      double g = gsl_ran_gaussian(rng, 1.0);
      if (fabs(g) <= 3) return s->radius + s->rstd * g;
    }
  }
  return s->radius;
}

/* Visits lattice sites bottom-up (y, then x, then z); returns how many of at
 * most `want` sites were written to xyz (NULL: only count). */
static long sites(const tm_dem_scene *c, double sp, double cl, long want, double *xyz) {
  long k = 0;
  double R = c->radius, L = c->length;
  int nz = (int)floor((L - 2 * cl) / sp) + 1;
  if (nz < 1) nz = 1;
  double z0 = nz == 1 ? 0.5 * L : 0.5 * (L - (nz - 1) * sp);
  for (double y = -R + cl; y <= R - cl && k < want; y += sp)
    for (double x = -R + cl; x <= R - cl && k < want; x += sp)
      for (int iz = 0; iz < nz && k < want; iz++) {
        double z = z0 + iz * sp;
        if (!inside(c, x, y, z, cl)) continue;
        if (xyz) {
          xyz[3 * k] = x;
          xyz[3 * k + 1] = y;
          xyz[3 * k + 2] = z;
        }
        k++;
      }
  return k;
}

/* Grid hash of placed particles for overlap checks during placement. */
typedef struct {
  double lo[3], h;
  int n[3];
  int *head, *next;
} phash;

static int ph_init(phash *g, const tm_dem_scene *c, long cap) {
  g->h = 2 * c->rmax_all;
  g->lo[0] = g->lo[1] = -c->radius - g->h;
  g->lo[2] = -g->h;
  g->n[0] = g->n[1] = (int)(2 * (c->radius + g->h) / g->h) + 1;
  g->n[2] = (int)((c->length + 2 * g->h) / g->h) + 1;
  size_t nc = (size_t)g->n[0] * g->n[1] * g->n[2];
  g->head = malloc(sizeof(int) * nc);
  g->next = malloc(sizeof(int) * (size_t)(cap > 0 ? cap : 1));
  if (!g->head || !g->next) return -1;
  memset(g->head, 0xff, sizeof(int) * nc);
  return 0;
}

static void ph_cell(const phash *g, const double *p, int q[3]) {
  for (int k = 0; k < 3; k++) {
    int v = (int)((p[k] - g->lo[k]) / g->h);
    q[k] = v < 0 ? 0 : v >= g->n[k] ? g->n[k] - 1 : v;
  }
}

static int ph_free(const phash *g, const tm_dem_system *s, const double *p, double r) {
  int q[3];
  ph_cell(g, p, q);
  for (int a = q[0] - 1; a <= q[0] + 1; a++)
    for (int b = q[1] - 1; b <= q[1] + 1; b++)
      for (int e = q[2] - 1; e <= q[2] + 1; e++) {
        if (a < 0 || b < 0 || e < 0 || a >= g->n[0] || b >= g->n[1] || e >= g->n[2]) continue;
        for (int j = g->head[((size_t)e * g->n[1] + b) * g->n[0] + a]; j >= 0; j = g->next[j]) {
          const double *x = s->xr + 4 * j;
          double dx = x[0] - p[0], dy = x[1] - p[1], dz = x[2] - p[2], rr = 1.01 * (r + x[3]);
          if (dx * dx + dy * dy + dz * dz < rr * rr) return 0;
        }
      }
  return 1;
}

static void ph_add(phash *g, const tm_dem_system *s, int i) {
  int q[3];
  ph_cell(g, s->xr + 4 * i, q);
  size_t c = ((size_t)q[2] * g->n[1] + q[1]) * g->n[0] + q[0];
  g->next[i] = g->head[c];
  g->head[c] = i;
}

tm_status tm_dem_scene_fill(const tm_dem_scene *c, tm_dem_system *s, gsl_rng *rng,
                         tm_errors *errs) {
  long n = c->n;
  if (n == 0) return TM_OK;
  /* species of similar size share the lattice; markedly larger ones
   * (radius > 1.5 x the smallest) are first dropped at random positions
   * of the bed region so that the start is mixed */
  double rsmall = INFINITY;
  for (int q = 0; q < c->nspecies; q++)
    if (c->sp[q].count > 0 && c->sp[q].radius < rsmall) rsmall = c->sp[q].radius;
  int big[TM_DEM_MAX_SPECIES];
  double ytop_big = INFINITY;
  double rlat = 0, vsolid = 0, rbig = 0;
  long nlat = 0;
  for (int q = 0; q < c->nspecies; q++) {
    big[q] = c->sp[q].radius > 1.5 * rsmall;
    vsolid += c->sp[q].count * (4.0 / 3.0) * M_PI * pow(c->sp[q].radius, 3);
    if (big[q]) {
      if (c->sp[q].count > 0 && c->sp[q].rmax > rbig) rbig = c->sp[q].rmax;
      continue;
    }
    nlat += c->sp[q].count;
    if (c->sp[q].count > 0 && c->sp[q].rmax > rlat) rlat = c->sp[q].rmax;
  }
  phash g = {0};
  double *xyz = NULL;
  int *lab = malloc(sizeof(int) * (size_t)n);
  tm_status st = TM_OK;
  if (!lab || ph_init(&g, c, n)) {
    st = TM_ENOMEM;
    goto done;
  }
  double jit_v = c->lattice ? 0 : 0.1 * sqrt(c->gravity * 2 * c->rmax_all);
  if (rbig > 0) {
    /* bed region: the bottom of the container holding the solid at 0.45 */
    /* region: holds the large ones at a solid fraction of 0.25 at most and
     * leaves the small ones room on their lattice */
    double vbig = 0;
    for (int q = 0; q < c->nspecies; q++)
      if (big[q]) vbig += c->sp[q].count * mean_vol(&c->sp[q]);
    double vreg = fmax(vsolid / 0.45, fmax(vbig / 0.25, 1.15 * ((vsolid - vbig) / 0.4 + vbig)));
    double ytop = c->cross.ymin, want = vreg / c->length;
    double lo = c->cross.ymin, hi = c->cross.ymax;
    for (int it = 0; it < 60; it++) {
      double mid = 0.5 * (lo + hi);
      if (tm_shape_area_below(&c->cross, M_PI / 2, mid) < want) lo = mid;
      else hi = mid;
    }
    ytop = hi;
    if (ytop < c->cross.ymin + 4 * rbig) ytop = c->cross.ymin + 4 * rbig;
    for (int q = 0; q < c->nspecies; q++) {
      if (!big[q]) continue;
      for (long k = 0; k < c->sp[q].count; k++) {
        double r = draw_radius(&c->sp[q], rng), p[3];
        int ok = 0;
        for (int t = 0; t < 2000 && !ok; t++) {
          p[0] = (2 * gsl_rng_uniform(rng) - 1) * (c->radius - r);
          p[1] = c->cross.ymin + r + gsl_rng_uniform(rng) * (ytop - c->cross.ymin - r);
          p[2] = r + gsl_rng_uniform(rng) * (c->length - 2 * r);
          ok = inside(c, p[0], p[1], p[2], 1.02 * r) && ph_free(&g, s, p, r);
          if (t > 500 && ytop < c->cross.ymax) ytop += 0.01 * (c->cross.ymax - c->cross.ymin);
        }
        if (!ok) {
          st = tm_errors_add(errs, "/species",
                             "could not place the large particles of species %d without "
                             "overlap: lower their count or enlarge the container", q);
          goto done;
        }
        int id = tm_dem_add(s, p[0], p[1], p[2], r, c->sp[q].mat.density, q);
        if (id < 0) {
          st = TM_EINTERNAL;
          goto done;
        }
        ph_add(&g, s, id);
      }
    }
    ytop_big = ytop;
  }
  if (nlat > 0) {
    double d = 2 * rlat;
    double dense = 1.03 * d, loose = 1.3 * d;
    double sp = c->lattice ? dense : loose;
    double jit = c->lattice ? 0 : 0.5 * (sp - d);
    double cl = 1.02 * rlat + jit;
    /* with large particles in the way, take the sites of the whole
     * container, and use the ones of the bed region in random order */
    long need = rbig > 0 ? LONG_MAX : nlat;
    long cap = sites(c, sp, cl, need, NULL);
    if (cap < nlat && !c->lattice) {
      sp = dense;
      jit = 0.5 * (sp - d);
      cl = 1.02 * rlat + jit;
      cap = sites(c, sp, cl, need, NULL);
    }
    xyz = malloc(sizeof(double) * 3 * (size_t)(cap > 0 ? cap : 1));
    if (!xyz) {
      st = TM_ENOMEM;
      goto done;
    }
    sites(c, sp, cl, cap, xyz);
    if (rbig > 0) {
      long nin = 0;
      for (long i = 0; i < cap; i++)
        if (xyz[3 * i + 1] <= ytop_big) nin++;
      /* region sites come first (bottom-up order), then shuffle them */
      gsl_ran_shuffle(rng, xyz, (size_t)nin, 3 * sizeof(double));
    }
    long k = 0;
    for (int q = 0; q < c->nspecies; q++)
      for (long i = 0; !big[q] && i < c->sp[q].count; i++) lab[k++] = q;
    gsl_ran_shuffle(rng, lab, (size_t)nlat, sizeof(int));
    long placed = 0;
    for (long i = 0; i < cap && placed < nlat; i++) {
      const tm_dem_species_cfg *q = &c->sp[lab[placed]];
      double r = draw_radius(q, rng);
      double p[3] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
      if (jit > 0) {
        p[0] += jit * (2 * gsl_rng_uniform(rng) - 1);
        p[1] += jit * (2 * gsl_rng_uniform(rng) - 1);
        if (c->length - 2 * cl > sp) p[2] += jit * (2 * gsl_rng_uniform(rng) - 1);
      }
      if (rbig > 0 && !ph_free(&g, s, p, r)) continue;
      int id = tm_dem_add(s, p[0], p[1], p[2], r, q->mat.density, lab[placed]);
      if (id < 0) {
        st = TM_EINTERNAL;
        goto done;
      }
      ph_add(&g, s, id);
      placed++;
    }
    if (placed < nlat) {
      st = tm_errors_add(errs, c->by_count ? "/species" : "/fill",
                         "%ld particles do not fit in the container on the "
                         "placement lattice (room for %ld at spacing %.3g m): "
                         "lower the fill or the counts, or enlarge the container",
                         n, (long)(s->n), sp);
      goto done;
    }
  }
  if (jit_v > 0)
    for (int i = 0; i < s->n; i++) {
      s->vm[4 * i] = jit_v * (2 * gsl_rng_uniform(rng) - 1);
      s->vm[4 * i + 1] = -jit_v * (1 + gsl_rng_uniform(rng));
    }
done:
  free(xyz);
  free(lab);
  free(g.head);
  free(g.next);
  return st;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

double tm_dem_scene_surface_height(const tm_dem_scene *c, const tm_dem_system *s) {
  dem_sync((tm_dem_system *)s);
  if (s->n == 0) return NAN;
  double w = 2 * (2 * c->rmax_all);
  double half = 0.5 * c->radius;
  int nb = (int)ceil(2 * half / w);
  if (nb < 1) nb = 1;
  double *top = malloc(sizeof(double) * (size_t)nb);
  if (!top) return NAN;
  for (int b = 0; b < nb; b++) top[b] = -INFINITY;
  double best = -INFINITY;
  for (int i = 0; i < s->n; i++) {
    const double *p = s->xr + 4 * i;
    double t = p[1] + p[3];
    if (t > best) best = t;
    int b = (int)floor((p[0] + half) / w);
    if (b < 0 || b >= nb) continue;
    if (t > top[b]) top[b] = t;
  }
  int k = 0;
  for (int b = 0; b < nb; b++)
    if (isfinite(top[b])) top[k++] = top[b];
  double h = best;
  if (k > 0) {
    qsort(top, (size_t)k, sizeof(double), cmp_double);
    h = top[k / 2];
  }
  free(top);
  return h;
}
