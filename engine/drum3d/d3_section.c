/* drum3d cross-sections: unions of convex parts built on the shared 2-D
 * geometry (tm_shape, half-plane cuts, exact area inside a convex polygon), and
 * regions between two free-surface lines with rejection sampling. The frame is
 * the rotating container frame; its origin lies on the axis of rotation. */
#include <gsl/gsl_rng.h>
#include <math.h>
#include <string.h>

#include "d3_internal.h"

static void section_finish(d3_section *s) {
  s->area = 0;
  s->xmin = s->ymin = INFINITY;
  s->xmax = s->ymax = -INFINITY;
  for (int i = 0; i < s->np; i++) {
    const d3_part *p = &s->part[i];
    s->area += p->shape.area;
    double xmin = p->shape.xmin, xmax = p->shape.xmax;
    double ymin = p->shape.ymin, ymax = p->shape.ymax;
    if (p->shape.kind == TM_SHAPE_CIRCLE) {
      xmin = ymin = -p->shape.radius;
      xmax = ymax = p->shape.radius;
    }
    s->xmin = fmin(s->xmin, xmin + p->off.x);
    s->xmax = fmax(s->xmax, xmax + p->off.x);
    s->ymin = fmin(s->ymin, ymin + p->off.y);
    s->ymax = fmax(s->ymax, ymax + p->off.y);
  }
}

bool d3_section_circle(d3_section *s, double r) {
  memset(s, 0, sizeof *s);
  s->np = 1;
  if (!tm_shape_circle(&s->part[0].shape, r))
    return false;
  section_finish(s);
  return true;
}

bool d3_section_polygon(d3_section *s, int sides, double r) {
  memset(s, 0, sizeof *s);
  s->np = 1;
  if (!tm_shape_regular(&s->part[0].shape, sides, r))
    return false;
  section_finish(s);
  return true;
}

/* Drops vertices that repeat their predecessor (a clip through a vertex). */
static int dedupe(tm_vec2 *v, int n, double eps) {
  int m = 0;
  for (int i = 0; i < n; i++) {
    if (m > 0 && fabs(v[i].x - v[m - 1].x) <= eps &&
        fabs(v[i].y - v[m - 1].y) <= eps)
      continue;
    v[m++] = v[i];
  }
  while (m > 1 && fabs(v[0].x - v[m - 1].x) <= eps &&
         fabs(v[0].y - v[m - 1].y) <= eps)
    m--;
  return m;
}

bool d3_section_vee(d3_section *s, double w, double len, double half_angle) {
  memset(s, 0, sizeof *s);
  if (!(w > 0) || !(len > 0))
    return false;
  s->np = 2;
  for (int k = 0; k < 2; k++) {
    double sg = k == 0 ? 1.0 : -1.0;
    /* Arm axis d (up and outward), across-arm direction t; the rectangle
     * spans 0 <= d.p <= len, |t.p| <= w/2; each arm keeps its own side of
     * x = 0 so that the two parts do not overlap at the junction. */
    tm_vec2 d = {sg * sin(half_angle), cos(half_angle)};
    tm_vec2 t = {d.y, -d.x};
    tm_vec2 rect[4] = {
        {-0.5 * w * t.x, -0.5 * w * t.y},
        {0.5 * w * t.x, 0.5 * w * t.y},
        {0.5 * w * t.x + len * d.x, 0.5 * w * t.y + len * d.y},
        {-0.5 * w * t.x + len * d.x, -0.5 * w * t.y + len * d.y}};
    /* Make it counter-clockwise. */
    if (tm_polygon_area(rect, 4, NULL) < 0) {
      tm_vec2 tmp = rect[1];
      rect[1] = rect[3];
      rect[3] = tmp;
    }
    tm_vec2 out[8];
    tm_vec2 nrm = {-sg, 0}; /* keep sg*x >= 0 */
    int m = tm_polygon_clip(rect, 4, nrm, 0, out);
    m = dedupe(out, m, 1e-12 * (w + len));
    tm_vec2 c;
    if (m < 3 || tm_polygon_area(out, m, &c) <= 0)
      return false;
    if (!tm_shape_polygon(&s->part[k].shape, out, m))
      return false;
    s->part[k].off = c;
  }
  section_finish(s);
  return true;
}

static inline double ndot(double phi_c, double phi_s, tm_vec2 o) {
  return phi_c * o.x + phi_s * o.y;
}

double d3_section_area_below(const d3_section *s, double phi, double c) {
  double cs = cos(phi), sn = sin(phi), a = 0;
  for (int i = 0; i < s->np; i++)
    a += tm_shape_area_below(&s->part[i].shape, phi,
                             c - ndot(cs, sn, s->part[i].off));
  return a;
}

void d3_section_support(const d3_section *s, double phi, double *lo,
                        double *hi) {
  double cs = cos(phi), sn = sin(phi);
  *lo = INFINITY;
  *hi = -INFINITY;
  for (int i = 0; i < s->np; i++) {
    double a, b, o = ndot(cs, sn, s->part[i].off);
    tm_shape_support(&s->part[i].shape, phi, &a, &b);
    *lo = fmin(*lo, a + o);
    *hi = fmax(*hi, b + o);
  }
}

double d3_section_cut(const d3_section *s, double phi, double area) {
  if (s->np == 1 && s->part[0].off.x == 0 && s->part[0].off.y == 0)
    return tm_shape_cut_for_area(&s->part[0].shape, phi, area);
  double lo, hi;
  d3_section_support(s, phi, &lo, &hi);
  if (area <= 0)
    return lo;
  if (area >= s->area)
    return hi;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * (fabs(lo) + fabs(hi)); it++) {
    double mid = 0.5 * (lo + hi);
    if (d3_section_area_below(s, phi, mid) < area)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

bool d3_section_contains(const d3_section *s, tm_vec2 p) {
  for (int i = 0; i < s->np; i++) {
    tm_vec2 q = {p.x - s->part[i].off.x, p.y - s->part[i].off.y};
    if (tm_shape_contains(&s->part[i].shape, q))
      return true;
  }
  return false;
}

static double parts_area_in_convex(const d3_section *s, int k0, int k1,
                                   const tm_vec2 *poly, int n);

double d3_section_area_in_convex(const d3_section *s, const tm_vec2 *poly,
                                 int n) {
  return parts_area_in_convex(s, 0, s->np, poly, n);
}

/* A square around the section, large enough to stand for the whole plane. */
static int big_square(const d3_section *s, tm_vec2 *v) {
  double e = 4 * fmax(fmax(fabs(s->xmin), fabs(s->xmax)),
                      fmax(fabs(s->ymin), fabs(s->ymax))) +
             1e-9;
  v[0] = (tm_vec2){-e, -e};
  v[1] = (tm_vec2){e, -e};
  v[2] = (tm_vec2){e, e};
  v[3] = (tm_vec2){-e, e};
  return 4;
}

/* Polygon of the plane region n1.p <= c1, n2.p >= c2 (clipped to the square).
 */
static int band_polygon(const d3_section *s, tm_vec2 n1, double c1, tm_vec2 n2,
                        double c2, tm_vec2 *out) {
  tm_vec2 a[8], b[8];
  int m = big_square(s, a);
  m = tm_polygon_clip(a, m, n1, c1, b);
  if (m < 3)
    return 0;
  tm_vec2 m2 = {-n2.x, -n2.y};
  m = tm_polygon_clip(b, m, m2, -c2, out);
  return m >= 3 ? m : 0;
}

/* Area of parts [k0, k1) of the section inside a convex polygon (summed in
 * part order, as d3_section_area_in_convex does). */
static double parts_area_in_convex(const d3_section *s, int k0, int k1,
                                   const tm_vec2 *poly, int n) {
  tm_vec2 q[TM_POLY_MAX];
  if (n > TM_POLY_MAX)
    return 0;
  double a = 0;
  for (int i = k0; i < k1; i++) {
    for (int k = 0; k < n; k++) {
      q[k].x = poly[k].x - s->part[i].off.x;
      q[k].y = poly[k].y - s->part[i].off.y;
    }
    a += tm_shape_area_in_convex(&s->part[i].shape, q, n);
  }
  return a;
}

/* The region of d3_region_build restricted to parts [k0, k1). */
static void region_build(d3_region *g, const d3_section *s, int k0, int k1,
                         tm_vec2 n1, double c1, tm_vec2 n2, double c2) {
  memset(g, 0, sizeof *g);
  g->n1 = n1;
  g->c1 = c1;
  g->n2 = n2;
  g->c2 = c2;
  g->eu = (tm_vec2){n1.y, -n1.x};
  g->ev = n1;
  tm_vec2 band[8];
  int m = band_polygon(s, n1, c1, n2, c2, band);
  if (m < 3)
    return;
  g->area = parts_area_in_convex(s, k0, k1, band, m);
  if (!(g->area > 0)) {
    g->area = 0;
    return;
  }
  /* Bounding box: the band clipped by an outer polygon of every part (a
   * circle by its circumscribed 32-gon, a polygon by itself). */
  g->u0 = g->v0 = INFINITY;
  g->u1 = g->v1 = -INFINITY;
  for (int i = k0; i < k1; i++) {
    const d3_part *p = &s->part[i];
    tm_vec2 outer[TM_POLY_MAX + 2], tmp[TM_POLY_MAX + 16];
    int no;
    if (p->shape.kind == TM_SHAPE_CIRCLE) {
      no = 32;
      double rr = p->shape.radius / cos(M_PI / no);
      for (int k = 0; k < no; k++) {
        outer[k].x = p->off.x + rr * cos(2 * M_PI * k / no);
        outer[k].y = p->off.y + rr * sin(2 * M_PI * k / no);
      }
    } else {
      no = p->shape.n;
      for (int k = 0; k < no; k++) {
        outer[k].x = p->shape.v[k].x + p->off.x;
        outer[k].y = p->shape.v[k].y + p->off.y;
      }
    }
    int k1 = tm_polygon_clip(outer, no, n1, c1, tmp);
    if (k1 < 3)
      continue;
    tm_vec2 m2 = {-n2.x, -n2.y};
    int k2 = tm_polygon_clip(tmp, k1, m2, -c2, outer);
    for (int k = 0; k < k2; k++) {
      double u = g->eu.x * outer[k].x + g->eu.y * outer[k].y;
      double v = g->ev.x * outer[k].x + g->ev.y * outer[k].y;
      g->u0 = fmin(g->u0, u);
      g->u1 = fmax(g->u1, u);
      g->v0 = fmin(g->v0, v);
      g->v1 = fmax(g->v1, v);
    }
  }
  if (!(g->u1 > g->u0) || !(g->v1 > g->v0))
    g->area = 0;
}

void d3_region_build(d3_region *g, const d3_section *s, tm_vec2 n1, double c1,
                     tm_vec2 n2, double c2) {
  region_build(g, s, 0, s->np, n1, c1, n2, c2);
}

void d3_region_build_part(d3_region *g, const d3_section *s, int k, tm_vec2 n1,
                          double c1, tm_vec2 n2, double c2) {
  region_build(g, s, k, k + 1, n1, c1, n2, c2);
}

/* Uniform point of the region within parts [k0, k1), by rejection. */
static bool region_sample(const d3_region *g, const d3_section *s, int k0,
                          int k1, gsl_rng *r, tm_vec2 *out) {
  if (!(g->area > 0))
    return false;
  for (int tries = 0; tries < 20000; tries++) {
    double u = g->u0 + (g->u1 - g->u0) * gsl_rng_uniform(r);
    double v = g->v0 + (g->v1 - g->v0) * gsl_rng_uniform(r);
    tm_vec2 p = {u * g->eu.x + v * g->ev.x, u * g->eu.y + v * g->ev.y};
    if (g->n1.x * p.x + g->n1.y * p.y > g->c1)
      continue;
    if (!(g->n2.x * p.x + g->n2.y * p.y > g->c2))
      continue;
    bool in = false;
    for (int i = k0; i < k1 && !in; i++)
      in = tm_shape_contains(&s->part[i].shape, (tm_vec2){p.x - s->part[i].off.x,
                                                          p.y - s->part[i].off.y});
    if (!in)
      continue;
    *out = p;
    return true;
  }
  return false;
}

bool d3_region_sample(const d3_region *g, const d3_section *s, gsl_rng *r,
                      tm_vec2 *out) {
  return region_sample(g, s, 0, s->np, r, out);
}

bool d3_region_sample_part(const d3_region *g, const d3_section *s, int k,
                           gsl_rng *r, tm_vec2 *out) {
  return region_sample(g, s, k, k + 1, r, out);
}

/* ---- V-blender legs ------------------------------------------------------ */

double d3_part_area_below(const d3_section *s, int k, double phi, double c) {
  const d3_part *p = &s->part[k];
  return tm_shape_area_below(&p->shape, phi,
                             c - (cos(phi) * p->off.x + sin(phi) * p->off.y));
}

double d3_part_cut(const d3_section *s, int k, double phi, double area) {
  const d3_part *p = &s->part[k];
  return tm_shape_cut_for_area(&p->shape, phi, area) +
         cos(phi) * p->off.x + sin(phi) * p->off.y;
}

bool d3_section_join(const d3_section *s, tm_vec2 j[2]) {
  if (s->np != 2)
    return false;
  /* The vertices of leg 0 on the symmetry plane x = 0 (d3_section_vee clips
   * each arm there), in the container frame. */
  const d3_part *p = &s->part[0];
  double eps = 1e-9 * (s->xmax - s->xmin + s->ymax - s->ymin);
  int m = 0;
  for (int i = 0; i < p->shape.n && m < 2; i++) {
    tm_vec2 q = {p->shape.v[i].x + p->off.x, p->shape.v[i].y + p->off.y};
    if (fabs(q.x) <= eps)
      j[m++] = (tm_vec2){0, q.y};
  }
  return m == 2;
}
