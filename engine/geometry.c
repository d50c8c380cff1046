/* Container geometry: circles and convex polygons in the container frame
 * (centroid at the origin), half-plane cuts, fill level <-> mass fraction. */
#include "tumbler/geometry.h"

#include <math.h>
#include <string.h>

double tm_polygon_area(const tm_vec2 *v, int n, tm_vec2 *centroid) {
  double a = 0, cx = 0, cy = 0;
  for (int i = 0; i < n; i++) {
    const tm_vec2 p = v[i], q = v[(i + 1) % n];
    double cr = p.x * q.y - q.x * p.y;
    a += cr;
    cx += (p.x + q.x) * cr;
    cy += (p.y + q.y) * cr;
  }
  a *= 0.5;
  if (centroid) {
    if (a != 0) {
      centroid->x = cx / (6 * a);
      centroid->y = cy / (6 * a);
    } else {
      centroid->x = centroid->y = 0;
    }
  }
  return a;
}

int tm_polygon_clip(const tm_vec2 *in, int n, tm_vec2 nrm, double c,
                    tm_vec2 *out) {
  int m = 0;
  for (int i = 0; i < n; i++) {
    const tm_vec2 p = in[i], q = in[(i + 1) % n];
    double dp = nrm.x * p.x + nrm.y * p.y - c;
    double dq = nrm.x * q.x + nrm.y * q.y - c;
    if (dp <= 0) out[m++] = p;
    if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
      double t = dp / (dp - dq);
      tm_vec2 r = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
      out[m++] = r;
    }
  }
  return m;
}

static double cross3(tm_vec2 a, tm_vec2 b, tm_vec2 c) {
  return (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
}

/* Proper or touching intersection of segments ab and cd. */
static int segments_meet(tm_vec2 a, tm_vec2 b, tm_vec2 c, tm_vec2 d) {
  double d1 = (d.x - c.x) * (a.y - c.y) - (d.y - c.y) * (a.x - c.x);
  double d2 = (d.x - c.x) * (b.y - c.y) - (d.y - c.y) * (b.x - c.x);
  double d3 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  double d4 = (b.x - a.x) * (d.y - a.y) - (b.y - a.y) * (d.x - a.x);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) &&
      ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return 1;
  return 0;
}

int tm_polygon_check(const tm_vec2 *v, int n, const char **why) {
  static const char *reason;
  if (!why) why = &reason;
  if (n < 3) {
    *why = "a polygon needs at least 3 vertices";
    return n > 0 ? n - 1 : 0;
  }
  if (n > TM_POLY_MAX) {
    *why = "too many vertices (at most 256)";
    return TM_POLY_MAX;
  }
  double scale = 0;
  for (int i = 0; i < n; i++) {
    if (!isfinite(v[i].x) || !isfinite(v[i].y)) {
      *why = "has a coordinate that is not a finite number";
      return i;
    }
    scale = fmax(scale, fmax(fabs(v[i].x), fabs(v[i].y)));
  }
  double eps = 1e-12 * scale;
  for (int i = 0; i < n; i++) {
    const tm_vec2 p = v[i], q = v[(i + 1) % n];
    if (fabs(p.x - q.x) <= eps && fabs(p.y - q.y) <= eps) {
      *why = "repeats the previous vertex";
      return (i + 1) % n;
    }
  }
  for (int i = 0; i < n; i++)
    for (int j = i + 2; j < n; j++) {
      if (i == 0 && j == n - 1) continue; /* adjacent through the wrap */
      if (segments_meet(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n])) {
        *why = "its edge crosses another edge (self-intersecting polygon)";
        return j;
      }
    }
  double a = tm_polygon_area(v, n, NULL);
  if (fabs(a) <= 1e-12 * scale * scale) {
    *why = "the polygon has zero area";
    return 0;
  }
  if (a < 0) {
    *why = "the vertices run clockwise; list them counter-clockwise";
    return 0;
  }
  for (int i = 0; i < n; i++) {
    const tm_vec2 a = v[(i + n - 1) % n], b = v[i], c = v[(i + 1) % n];
    double cr = cross3(a, b, c);
    if (cr < -1e-12 * scale * scale) {
      *why = "makes the polygon non-convex (a reflex corner)";
      return i;
    }
    /* in line with its neighbours but going back: a zero-width spike, which
     * no point inside could lie left of */
    if (cr <= 1e-12 * scale * scale &&
        (b.x - a.x) * (c.x - b.x) + (b.y - a.y) * (c.y - b.y) < 0) {
      *why = "turns back along its own edge (a zero-width spike)";
      return i;
    }
  }
  return -1;
}

static void polygon_finish(tm_shape *s) {
  s->area = tm_polygon_area(s->v, s->n, NULL);
  s->xmin = s->ymin = INFINITY;
  s->xmax = s->ymax = -INFINITY;
  s->radius = 0;
  for (int i = 0; i < s->n; i++) {
    s->xmin = fmin(s->xmin, s->v[i].x);
    s->xmax = fmax(s->xmax, s->v[i].x);
    s->ymin = fmin(s->ymin, s->v[i].y);
    s->ymax = fmax(s->ymax, s->v[i].y);
    s->radius = fmax(s->radius, hypot(s->v[i].x, s->v[i].y));
  }
}

bool tm_shape_circle(tm_shape *s, double radius) {
  if (!(radius > 0) || !isfinite(radius)) return false;
  memset(s, 0, sizeof *s);
  s->kind = TM_SHAPE_CIRCLE;
  s->radius = radius;
  s->area = M_PI * radius * radius;
  s->xmin = s->ymin = -radius;
  s->xmax = s->ymax = radius;
  return true;
}

bool tm_shape_regular(tm_shape *s, int sides, double radius) {
  if (sides < 3 || sides > TM_POLY_MAX || !(radius > 0) || !isfinite(radius))
    return false;
  memset(s, 0, sizeof *s);
  s->kind = TM_SHAPE_POLYGON;
  s->n = sides;
  /* The bottom edge is centred on -y: vertices at -pi/2 -+ pi/n. */
  double a0 = -M_PI / 2 - M_PI / sides;
  for (int k = 0; k < sides; k++) {
    double a = a0 + 2 * M_PI * k / sides;
    s->v[k].x = radius * cos(a);
    s->v[k].y = radius * sin(a);
  }
  s->v[0].y = s->v[1].y = -radius * cos(M_PI / sides); /* exactly flat */
  polygon_finish(s);
  return true;
}

bool tm_shape_polygon(tm_shape *s, const tm_vec2 *v, int n) {
  if (tm_polygon_check(v, n, NULL) >= 0) return false;
  memset(s, 0, sizeof *s);
  s->kind = TM_SHAPE_POLYGON;
  s->n = n;
  tm_vec2 c;
  tm_polygon_area(v, n, &c);
  for (int i = 0; i < n; i++) {
    s->v[i].x = v[i].x - c.x;
    s->v[i].y = v[i].y - c.y;
  }
  polygon_finish(s);
  return true;
}

bool tm_shape_contains(const tm_shape *s, tm_vec2 p) {
  if (s->kind == TM_SHAPE_CIRCLE)
    return p.x * p.x + p.y * p.y <= s->radius * s->radius;
  for (int i = 0; i < s->n; i++) {
    const tm_vec2 a = s->v[i], b = s->v[(i + 1) % s->n];
    if ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x) < 0) return false;
  }
  return true;
}

void tm_shape_support(const tm_shape *s, double phi, double *lo, double *hi) {
  if (s->kind == TM_SHAPE_CIRCLE) {
    *lo = -s->radius;
    *hi = s->radius;
    return;
  }
  double nx = cos(phi), ny = sin(phi);
  double a = INFINITY, b = -INFINITY;
  for (int i = 0; i < s->n; i++) {
    double d = nx * s->v[i].x + ny * s->v[i].y;
    a = fmin(a, d);
    b = fmax(b, d);
  }
  *lo = a;
  *hi = b;
}

double tm_shape_area_below(const tm_shape *s, double phi, double c) {
  if (s->kind == TM_SHAPE_CIRCLE) {
    double R = s->radius;
    if (c >= R) return s->area;
    if (c <= -R) return 0;
    /* Whole disk minus the circular segment beyond the chord at distance c. */
    return s->area - (R * R * acos(c / R) - c * sqrt(R * R - c * c));
  }
  tm_vec2 out[TM_POLY_MAX + 1];
  tm_vec2 nrm = {cos(phi), sin(phi)};
  int m = tm_polygon_clip(s->v, s->n, nrm, c, out);
  return m >= 3 ? tm_polygon_area(out, m, NULL) : 0;
}

double tm_shape_cut_for_area(const tm_shape *s, double phi, double area) {
  double lo, hi;
  tm_shape_support(s, phi, &lo, &hi);
  if (area <= 0) return lo;
  if (area >= s->area) return hi;
  /* The area below is continuous and strictly increasing in c inside the
   * support: bisection is robust and reaches double precision in ~60 steps. */
  for (int it = 0; it < 200 && hi - lo > 1e-15 * (fabs(lo) + fabs(hi)); it++) {
    double mid = 0.5 * (lo + hi);
    if (tm_shape_area_below(s, phi, mid) < area)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double tm_fill_mass_fraction(const tm_shape *s, double level) {
  double c = s->ymin + level * (s->ymax - s->ymin);
  return tm_shape_area_below(s, M_PI / 2, c) / s->area;
}

double tm_fill_level(const tm_shape *s, double mass_fraction) {
  double c = tm_shape_cut_for_area(s, M_PI / 2, mass_fraction * s->area);
  return (c - s->ymin) / (s->ymax - s->ymin);
}

/* ---- the geometric core --------------------------------------------------
 * Added for the geometric engine (additive; nothing above changed). */

#include <stdlib.h>

int tm_shape_outline(const tm_shape *s, int nv, tm_vec2 *out) {
  if (s->kind == TM_SHAPE_POLYGON) {
    for (int i = 0; i < s->n; i++) out[i] = s->v[i];
    return s->n;
  }
  for (int i = 0; i < nv; i++) {
    double a = 2 * M_PI * i / nv;
    out[i].x = s->radius * cos(a);
    out[i].y = s->radius * sin(a);
  }
  return nv;
}

/* The cut holding `area` along phi by the Illinois (modified regula falsi)
 * method: the area below is smooth and increasing in c, so this converges
 * superlinearly (~10 area evaluations against ~55 for bisection), which is
 * what makes the many-orientation core affordable. */
static double cut_fast(const tm_shape *s, double phi, double area) {
  double lo, hi;
  tm_shape_support(s, phi, &lo, &hi);
  if (area <= 0) return lo;
  if (area >= s->area) return hi;
  double flo = -area, fhi = s->area - area;
  int side = 0;
  double tol = 1e-13 * (fabs(lo) + fabs(hi) + s->radius);
  double c = 0.5 * (lo + hi);
  for (int it = 0; it < 100 && hi - lo > tol; it++) {
    c = (lo * fhi - hi * flo) / (fhi - flo);
    if (!(c > lo && c < hi)) c = 0.5 * (lo + hi);
    double f = tm_shape_area_below(s, phi, c) - area;
    if (f == 0) return c;
    if (f < 0) {
      lo = c, flo = f;
      if (side == -1) fhi *= 0.5;
      side = -1;
    } else {
      hi = c, fhi = f;
      if (side == 1) flo *= 0.5;
      side = 1;
    }
  }
  return c;
}

double tm_shape_core_area(const tm_shape *s, double mass_fraction,
                          double offset, int nphi, tm_vec2 *poly, int cap,
                          int *np) {
  if (np) *np = 0;
  if (!(mass_fraction > 0.5)) return 0; /* empty at and below half (see .h) */
  if (nphi < 8) nphi = 8;
  double target = fmin(mass_fraction, 1.0) * s->area;
  if (s->kind == TM_SHAPE_CIRCLE) {
    /* Every orientation cuts at the same distance c: the core is a disk. */
    double r = tm_shape_cut_for_area(s, 0, target) - offset;
    if (!(r > 0)) return 0;
    if (poly && np) {
      int m = cap < nphi ? cap : nphi;
      for (int i = 0; i < m; i++) {
        poly[i].x = r * cos(2 * M_PI * i / m);
        poly[i].y = r * sin(2 * M_PI * i / m);
      }
      *np = m;
    }
    return M_PI * r * r;
  }
  /* A clip adds at most one vertex: n + nphi bounds every intermediate. */
  int maxv = s->n + nphi + 2;
  tm_vec2 *a = malloc(2 * (size_t)maxv * sizeof *a);
  if (!a) return -1;
  tm_vec2 *b = a + maxv;
  int n = tm_shape_outline(s, 0, a);
  for (int j = 0; j < nphi && n >= 3; j++) {
    double phi = 2 * M_PI * j / nphi;
    double c = cut_fast(s, phi, target) - offset;
    tm_vec2 nrm = {cos(phi), sin(phi)};
    n = tm_polygon_clip(a, n, nrm, c, b);
    tm_vec2 *t = a;
    a = b;
    b = t;
  }
  double area = n >= 3 ? tm_polygon_area(a, n, NULL) : 0;
  if (area < 0) area = 0;
  if (poly && np && n >= 3) {
    int m = n < cap ? n : cap;
    for (int i = 0; i < m; i++) poly[i] = a[i];
    *np = m;
  }
  free(a < b ? a : b);
  return area;
}

double tm_shape_core_onset(const tm_shape *s, double offset, int nphi,
                           double tol, double *level) {
  /* The core is empty up to a mass fraction of 1/2 and grows monotonically
   * with the fill, so bisection on "area > 1e-9 of the container" brackets its
   * first appearance (the area grows quadratically above onset, so the
   * threshold costs ~3e-5 in mass fraction). */
  double lo = 0.5, hi = 1.0;
  double thr = 1e-9 * s->area;
  if (!(tm_shape_core_area(s, 1.0 - 1e-9, offset, nphi, NULL, 0, NULL) > thr)) {
    if (level) *level = 1.0;
    return 1.0;
  }
  if (!(tol > 0)) tol = 1e-6;
  while (hi - lo > tol) {
    double mid = 0.5 * (lo + hi);
    if (tm_shape_core_area(s, mid, offset, nphi, NULL, 0, NULL) > thr)
      hi = mid;
    else
      lo = mid;
  }
  double mf = 0.5 * (lo + hi);
  if (level) *level = tm_fill_level(s, mf);
  return mf;
}

/* ---- exact area of a shape inside a convex polygon -----------------------
 * Added by the drum3d engine (additive; nothing above changed). Used to size
 * avalanching wedges exactly (a wedge is the shape cut by two half planes). */

/* Signed area of the disk |p| <= R intersected with the triangle (O, a, b):
 * the segment ab is split where it crosses the circle; inside pieces count as
 * triangles, outside pieces as circular sectors. */
static double disk_triangle_area(double R, tm_vec2 a, tm_vec2 b) {
  double dx = b.x - a.x, dy = b.y - a.y;
  double A = dx * dx + dy * dy, B = 2 * (a.x * dx + a.y * dy);
  double C = a.x * a.x + a.y * a.y - R * R;
  double ts[4] = {0, 0, 0, 1};
  int nt = 1;
  double disc = B * B - 4 * A * C;
  if (A > 0 && disc > 0) {
    double sq = sqrt(disc);
    double t1 = (-B - sq) / (2 * A), t2 = (-B + sq) / (2 * A);
    if (t1 > 0 && t1 < 1) ts[nt++] = t1;
    if (t2 > 0 && t2 < 1) ts[nt++] = t2;
  }
  ts[nt++] = 1;
  double area = 0;
  for (int i = 0; i + 1 < nt; i++) {
    tm_vec2 p = {a.x + ts[i] * dx, a.y + ts[i] * dy};
    tm_vec2 q = {a.x + ts[i + 1] * dx, a.y + ts[i + 1] * dy};
    double mx = 0.5 * (p.x + q.x), my = 0.5 * (p.y + q.y);
    double cr = p.x * q.y - p.y * q.x;
    if (mx * mx + my * my <= R * R)
      area += 0.5 * cr;
    else
      area += 0.5 * R * R * atan2(cr, p.x * q.x + p.y * q.y);
  }
  return area;
}

double tm_shape_area_in_convex(const tm_shape *s, const tm_vec2 *poly, int n) {
  if (n < 3 || n > TM_POLY_MAX) return 0;
  if (s->kind == TM_SHAPE_CIRCLE) {
    double a = 0;
    for (int i = 0; i < n; i++)
      a += disk_triangle_area(s->radius, poly[i], poly[(i + 1) % n]);
    return a > 0 ? a : 0;
  }
  /* Clip the shape by every edge of the polygon (interior on the left). */
  tm_vec2 buf[2][2 * TM_POLY_MAX + 2];
  int m = s->n;
  for (int i = 0; i < m; i++) buf[0][i] = s->v[i];
  int cur = 0;
  for (int i = 0; i < n && m >= 3; i++) {
    tm_vec2 a = poly[i], b = poly[(i + 1) % n];
    double ex = b.x - a.x, ey = b.y - a.y, len = hypot(ex, ey);
    if (!(len > 0)) continue;
    tm_vec2 nrm = {ey / len, -ex / len};
    if (m + 1 > 2 * TM_POLY_MAX + 2) break;
    m = tm_polygon_clip(buf[cur], m, nrm, nrm.x * a.x + nrm.y * a.y,
                        buf[1 - cur]);
    cur = 1 - cur;
  }
  double a = m >= 3 ? tm_polygon_area(buf[cur], m, NULL) : 0;
  return a > 0 ? a : 0;
}
