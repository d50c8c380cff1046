/* Geometry of the hybrid engine (include/tumbler/hybrid.h): free-surface fit
 * of a particle bed, the surfaces of given inclination that keep the bed's
 * area, and the wedge / boundary layer / shell / bulk split. */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

#include "tumbler/hybrid.h"

/* room for the clip of a polygon of TM_POLY_MAX vertices by two half planes
 * (each crossing of a non-convex outline adds a vertex) */
#define HY_CLIP_MAX (4 * TM_POLY_MAX + 8)

/* Least squares over the columns b0..b1 of tops that are still in use. */
static int fit_tops(const double *top, const uint8_t *use, int b0, int b1, double xmin, double w,
                    double *slope, double *icpt) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int k = 0;
  for (int b = b0; b < b1; b++) {
    if (!isfinite(top[b]) || (use && !use[b])) continue;
    double x = xmin + (b + 0.5) * w, y = top[b];
    sx += x, sy += y, sxx += x * x, sxy += x * y;
    k++;
  }
  if (k < 3) return 0;
  double den = k * sxx - sx * sx;
  if (!(den > 0)) return 0;
  *slope = (k * sxy - sx * sy) / den, *icpt = (sy - *slope * sx) / k;
  return k;
}

/* The column-top fit; reject > 0 drops, one at a time, the column farthest
 * from the line while it lies more than reject away (at most half of them). */
static double surface_fit(int n, const double *xr, double theta, int sense, double col_width,
                          double reject, tm_hybrid_line *line) {
  if (n < 3 || !(col_width > 0)) return NAN;
  double ca = cos(theta), sa = sin(theta);
  double xmin = INFINITY, xmax = -INFINITY;
  for (int i = 0; i < n; i++) {
    double x = ca * xr[4 * i] - sa * xr[4 * i + 1];
    if (x < xmin) xmin = x;
    if (x > xmax) xmax = x;
  }
  int nb = (int)ceil((xmax - xmin) / col_width);
  if (nb < 3) return NAN;
  if (nb > 1000000) nb = 1000000;
  double w = (xmax - xmin) / nb;
  double *top = malloc(sizeof(double) * (size_t)nb);
  uint8_t *use = reject > 0 ? malloc((size_t)nb) : NULL;
  if (!top || (reject > 0 && !use)) {
    free(top);
    free(use);
    return NAN;
  }
  for (int b = 0; b < nb; b++) top[b] = -INFINITY;
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    double x = ca * p[0] - sa * p[1], y = sa * p[0] + ca * p[1];
    int b = (int)floor((x - xmin) / w);
    if (b >= nb) b = nb - 1;
    if (b < 0) b = 0;
    if (y + p[3] > top[b]) top[b] = y + p[3];
  }
  /* the ends meet the wall, where the surface bends: fit the middle */
  int b0 = (int)(0.2 * nb), b1 = (int)ceil(0.8 * nb);
  double slope = 0, icpt = 0;
  int k = fit_tops(top, NULL, b0, b1, xmin, w, &slope, &icpt);
  if (k && use) {
    /* a non-convex outline: a pocket carried above the surface or a column
     * under an overhang is not the free surface */
    int k0 = k;
    for (int b = 0; b < nb; b++) use[b] = 1;
    while (k > 3 && 2 * (k - 1) >= k0) {
      int worst = -1;
      double dmax = reject;
      for (int b = b0; b < b1; b++) {
        if (!isfinite(top[b]) || !use[b]) continue;
        double d = fabs(top[b] - icpt - slope * (xmin + (b + 0.5) * w));
        if (d > dmax) dmax = d, worst = b;
      }
      if (worst < 0) break;
      use[worst] = 0;
      int k1 = fit_tops(top, use, b0, b1, xmin, w, &slope, &icpt);
      if (!k1) break;
      k = k1;
    }
  }
  free(top);
  free(use);
  if (!k) return NAN;
  if (line) {
    /* y = icpt + slope x in the lab frame: normal (-slope, 1)/|.| */
    double h = hypot(slope, 1.0);
    line->phi = atan2(1.0 / h, -slope / h) - theta;
    line->c = icpt / h;
  }
  return sense * atan(slope);
}

double tm_hybrid_surface_fit(int n, const double *xr, double theta, int sense,
                             double col_width, tm_hybrid_line *line) {
  return surface_fit(n, xr, theta, sense, col_width, 0, line);
}

double tm_hybrid_surface_fit_robust(int n, const double *xr, double theta, int sense,
                                    double col_width, double reject, tm_hybrid_line *line) {
  return surface_fit(n, xr, theta, sense, col_width, reject > 0 ? reject : 0, line);
}

bool tm_hybrid_shape_reflex(const tm_shape *s) {
  if (s->kind != TM_SHAPE_POLYGON) return false;
  for (int i = 0; i < s->n; i++) {
    tm_vec2 a = s->v[(i + s->n - 1) % s->n], b = s->v[i], c = s->v[(i + 1) % s->n];
    /* counter-clockwise: a right turn is a reflex corner (collinear is not) */
    double z = (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
    if (z < -1e-12 * s->radius * s->radius) return true;
  }
  return false;
}

tm_hybrid_line tm_hybrid_surface_line(const tm_shape *s, double theta, int sense,
                                      double incl, double area) {
  tm_hybrid_line l;
  l.phi = 0.5 * M_PI + sense * incl - theta;
  if (area <= 0) {
    double lo, hi;
    tm_shape_support(s, l.phi, &lo, &hi);
    l.c = lo;
  } else if (area >= s->area) {
    double lo, hi;
    tm_shape_support(s, l.phi, &lo, &hi);
    l.c = hi;
  } else {
    l.c = tm_shape_cut_for_area(s, l.phi, area);
  }
  return l;
}

int tm_hybrid_classify(int n, const double *xr, const tm_hybrid_line *ld,
                       const tm_hybrid_line *ls, double depth, double reach,
                       uint8_t *cls, int *n_shell) {
  double cd = cos(ld->phi), sd = sin(ld->phi), cs = cos(ls->phi), ss = sin(ls->phi);
  int mob = 0, sh = 0;
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    /* height above each surface (negative below it); the larger decides */
    double hd = cd * p[0] + sd * p[1] - ld->c, hs = cs * p[0] + ss * p[1] - ls->c;
    double h = hd > hs ? hd : hs;
    if (h > -depth) {
      cls[i] = TM_HYBRID_MOBILE;
      mob++;
    } else if (h > -depth - reach) {
      cls[i] = TM_HYBRID_SHELL;
      sh++;
    } else {
      cls[i] = TM_HYBRID_BULK;
    }
  }
  if (n_shell) *n_shell = sh;
  return mob;
}

double tm_hybrid_mobile_area(const tm_shape *s, const tm_hybrid_line *ld,
                             const tm_hybrid_line *ls, double depth) {
  enum { NC = 240 };
  /* a half-plane clip of a non-convex outline adds a vertex per crossing:
   * two clips of n vertices stay below 4n */
  tm_vec2 a[HY_CLIP_MAX], b[HY_CLIP_MAX];
  int n;
  if (s->kind == TM_SHAPE_CIRCLE) {
    n = NC;
    for (int k = 0; k < n; k++) {
      a[k].x = s->radius * cos(2 * M_PI * k / n);
      a[k].y = s->radius * sin(2 * M_PI * k / n);
    }
  } else {
    n = s->n;
    for (int k = 0; k < n; k++) a[k] = s->v[k];
  }
  tm_vec2 nd = {cos(ld->phi), sin(ld->phi)}, ns = {cos(ls->phi), sin(ls->phi)};
  double bed;
  n = tm_polygon_clip(a, n, nd, ld->c, b);
  bed = n >= 3 ? fabs(tm_polygon_area(b, n, NULL)) : 0;
  n = tm_polygon_clip(a, s->kind == TM_SHAPE_CIRCLE ? NC : s->n, nd, ld->c - depth, b);
  if (n >= 3) n = tm_polygon_clip(b, n, ns, ls->c - depth, a);
  double frozen = n >= 3 ? fabs(tm_polygon_area(a, n, NULL)) : 0;
  return bed - frozen > 0 ? bed - frozen : 0;
}

/* Polygon of the shape (circles: 240 vertices); returns the count. */
static int shape_poly(const tm_shape *s, tm_vec2 *a) {
  if (s->kind != TM_SHAPE_CIRCLE) {
    for (int k = 0; k < s->n; k++) a[k] = s->v[k];
    return s->n;
  }
  for (int k = 0; k < 240; k++) {
    a[k].x = s->radius * cos(2 * M_PI * k / 240);
    a[k].y = s->radius * sin(2 * M_PI * k / 240);
  }
  return 240;
}

double tm_hybrid_surface_centroid(const tm_shape *s, double area, int n,
                                  const double *xr, double theta, int sense) {
  double sx = 0, sy = 0, sv = 0;
  for (int i = 0; i < n; i++) {
    const double *p = xr + 4 * i;
    double v = p[3] * p[3] * p[3];
    sx += v * p[0], sy += v * p[1], sv += v;
  }
  if (!(sv > 0)) return NAN;
  /* measured direction of the centroid, container frame */
  double psi = atan2(sy / sv, sx / sv);
  tm_vec2 poly[HY_CLIP_MAX], out[HY_CLIP_MAX];
  int np = shape_poly(s, poly);
  /* the ideal region's centroid turns with the inclination: find the one
   * that points where the particles' does (relative angle in (-pi, pi]) */
  double lo = -89 * M_PI / 180, hi = 89 * M_PI / 180;
  double f_lo = NAN;
  for (int it = 0; it < 60; it++) {
    double b = it == 0 ? lo : 0.5 * (lo + hi);
    tm_hybrid_line l = tm_hybrid_surface_line(s, theta, sense, b, area);
    tm_vec2 nrm = {cos(l.phi), sin(l.phi)}, cen = {0, 0};
    int m = tm_polygon_clip(poly, np, nrm, l.c, out);
    if (m < 3) return NAN;
    tm_polygon_area(out, m, &cen);
    double d = remainder(atan2(cen.y, cen.x) - psi, 2 * M_PI);
    if (it == 0) {
      f_lo = d;
      continue;
    }
    if ((d < 0) == (f_lo < 0)) lo = b, f_lo = d;
    else hi = b;
  }
  return 0.5 * (lo + hi);
}
