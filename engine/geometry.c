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

static int crossing_inside(const tm_vec2 *v, int n, tm_vec2 p);

bool tm_shape_contains(const tm_shape *s, tm_vec2 p) {
  if (s->kind == TM_SHAPE_CIRCLE)
    return p.x * p.x + p.y * p.y <= s->radius * s->radius;
  if (s->nonconvex) return crossing_inside(s->v, s->n, p);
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
  /* a line crosses a non-convex outline at most n times: n + n vertices */
  tm_vec2 out[2 * TM_POLY_MAX + 2];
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
  /* a non-convex outline may gain a vertex per crossing: room for that, and
   * a clip that could outgrow it is not made (the core is then an upper
   * bound; it is empty long before for the outlines engine/geometry.c makes) */
  if (s->nonconvex) maxv = 4 * (s->n + nphi) + 16;
  tm_vec2 *a = malloc(2 * (size_t)maxv * sizeof *a);
  if (!a) return -1;
  tm_vec2 *b = a + maxv;
  int n = tm_shape_outline(s, 0, a);
  for (int j = 0; j < nphi && n >= 3; j++) {
    if (s->nonconvex && 2 * n + 2 > maxv) break;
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
    if (s->nonconvex && 2 * m + 2 > 2 * TM_POLY_MAX + 2) break; /* may gain m */
    m = tm_polygon_clip(buf[cur], m, nrm, nrm.x * a.x + nrm.y * a.y,
                        buf[1 - cur]);
    cur = 1 - cur;
  }
  double a = m >= 3 ? tm_polygon_area(buf[cur], m, NULL) : 0;
  return a > 0 ? a : 0;
}

/* ---- non-convex outlines -------------------------------------------------
 * Added for non-convex containers (additive; convex shapes never reach this
 * code except through tm_shape_contains' unchanged convex branch). */

int tm_polygon_check_simple(const tm_vec2 *v, int n, const char **why) {
  static const char *reason;
  if (!why) why = &reason;
  const char *w = NULL;
  int bad = tm_polygon_check(v, n, &w);
  *why = w;
  if (bad < 0) return -1;
  /* tm_polygon_check refuses a reflex corner only after every other test has
   * passed (distinct vertices, no crossing edges, positive counter-clockwise
   * area), so a refusal for that reason means the polygon is simple. A spike
   * (an edge doubling back) is still refused: it has no inside. */
  if (!(w && strstr(w, "non-convex"))) return bad;
  double scale = 0;
  for (int i = 0; i < n; i++) scale = fmax(scale, fmax(fabs(v[i].x), fabs(v[i].y)));
  for (int i = 0; i < n; i++) {
    const tm_vec2 a = v[(i + n - 1) % n], b = v[i], c = v[(i + 1) % n];
    if (fabs(cross3(a, b, c)) <= 1e-12 * scale * scale &&
        (b.x - a.x) * (c.x - b.x) + (b.y - a.y) * (c.y - b.y) < 0) {
      *why = "turns back along its own edge (a zero-width spike)";
      return i;
    }
  }
  *why = NULL;
  return -1;
}

/* Crossing number (half-open in y, so a point exactly on a vertex row counts
 * once): any simple polygon. */
static int crossing_inside(const tm_vec2 *v, int n, tm_vec2 p) {
  int in = 0;
  for (int i = 0, j = n - 1; i < n; j = i++)
    if ((v[i].y > p.y) != (v[j].y > p.y)) {
      double x = v[j].x + (p.y - v[j].y) * (v[i].x - v[j].x) / (v[i].y - v[j].y);
      if (p.x < x) in = !in;
    }
  return in;
}

static bool polygon_is_convex(const tm_vec2 *v, int n) {
  const char *why = NULL;
  return tm_polygon_check(v, n, &why) < 0;
}

bool tm_shape_outline_polygon(tm_shape *s, const tm_vec2 *v, int n) {
  if (tm_polygon_check_simple(v, n, NULL) >= 0) return false;
  if (polygon_is_convex(v, n)) return tm_shape_polygon(s, v, n);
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
  s->nonconvex = true;
  return true;
}

/* Distance from the origin to the base's boundary along the unit vector u
 * (the base contains the origin and is convex). */
static double ray_to_boundary(const tm_vec2 *b, int n, tm_vec2 u) {
  double best = INFINITY;
  for (int i = 0; i < n; i++) {
    tm_vec2 p = b[i], q = b[(i + 1) % n];
    double ex = q.x - p.x, ey = q.y - p.y;
    double den = u.x * ey - u.y * ex;
    if (fabs(den) < 1e-300) continue;
    double t = (p.x * ey - p.y * ex) / den;       /* along u */
    double s = (p.x * u.y - p.y * u.x) / den;     /* along the edge */
    if (t > 0 && s >= -1e-12 && s <= 1 + 1e-12) best = fmin(best, t);
  }
  return best;
}

/* Cuts one slot into the polygon in[0..n): the boundary between the two
 * lines at lateral -w/2 and +w/2 (along v, on the side u > 0) is replaced by
 * the slot's three faces, whose far face is at `reach` along u. */
static int apply_slot(const tm_vec2 *in, int n, tm_vec2 u, double w, double reach,
                      tm_vec2 *out, int cap) {
  tm_vec2 v = {-u.y, u.x};
  double hw = 0.5 * w;
  int m = 0, entered = 0, left = 0;
#define LAT(p) ((p).x * v.x + (p).y * v.y)
#define RAD(p) ((p).x * u.x + (p).y * u.y)
#define EMIT(P)                  \
  do {                           \
    if (m >= cap) return -1;     \
    out[m++] = (P);              \
  } while (0)
  /* start the walk outside the slot, so its entry comes before its exit */
  int s0 = 0;
  while (s0 < n && fabs(LAT(in[s0])) <= hw && RAD(in[s0]) > 0) s0++;
  if (s0 == n) return -1;
  for (int i0 = 0; i0 < n; i0++) {
    int i = (i0 + s0) % n;
    tm_vec2 p = in[i], q = in[(i + 1) % n];
    double lp = LAT(p), lq = LAT(q);
    bool inside = fabs(lp) <= hw && RAD(p) > 0;
    if (!inside) EMIT(p);
    if (lp < -hw && lq >= -hw) {
      double t = (-hw - lp) / (lq - lp);
      tm_vec2 x = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
      if (RAD(x) > 0 && !entered) {
        entered = 1;
        EMIT(x);
        tm_vec2 q1 = {reach * u.x - hw * v.x, reach * u.y - hw * v.y};
        tm_vec2 q2 = {reach * u.x + hw * v.x, reach * u.y + hw * v.y};
        EMIT(q1);
        EMIT(q2);
      }
    }
    if (lp <= hw && lq > hw) {
      double t = (hw - lp) / (lq - lp);
      tm_vec2 x = {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
      if (RAD(x) > 0 && entered && !left) {
        left = 1;
        EMIT(x);
      }
    }
  }
#undef LAT
#undef RAD
#undef EMIT
  return entered && left ? m : -1;
}

int tm_baffle_outline(int sides, double radius, const tm_baffles *b, tm_vec2 *out,
                      int cap, int *bad, const char **why) {
  static const char *reason;
  int bad_local;
  if (!why) why = &reason;
  if (!bad) bad = &bad_local;
  *bad = -1;
  if (!(radius > 0) || !isfinite(radius) || b->count < 1 || b->count > TM_BAFFLES_MAX ||
      cap < TM_POLY_MAX) {
    *why = "needs a positive radius and 1 to 16 baffles";
    return -1;
  }
  tm_vec2 base[TM_POLY_MAX], tmp[TM_POLY_MAX];
  int n;
  if (sides == 0) {
    /* A circle sampled finely, leaving room for four vertices a slot (area
     * short of the true disk by ~(2 pi^2 / 3) / n^2 ~ 2e-4 at n = 192). */
    n = TM_POLY_MAX - 4 * b->count - 4;
    int want = b->circle_points > 0 ? b->circle_points : 192;
    if (want < 24) want = 24;
    if (n > want) n = want;
    for (int i = 0; i < n; i++) {
      double a = 2 * M_PI * (i + 0.5) / n;
      base[i].x = radius * cos(a);
      base[i].y = radius * sin(a);
    }
  } else {
    tm_shape reg;
    if (!tm_shape_regular(&reg, sides, radius)) {
      *why = "needs a regular polygon of 3 to 12 sides";
      return -1;
    }
    n = reg.n;
    for (int i = 0; i < n; i++) base[i] = reg.v[i];
  }
  double ang[TM_BAFFLES_MAX];
  for (int k = 0; k < b->count; k++)
    ang[k] = (b->n_angles == b->count ? b->angles_deg[k] : 90.0 + 360.0 * k / b->count) *
             M_PI / 180.0;
  double w = b->width, d = b->depth;
  if (!(w > 0) || !(d > 0) || !isfinite(w) || !isfinite(d)) {
    *why = "depth and width must be positive";
    return -1;
  }
  /* Each slot must sit on the wall (narrower than the base there), an inward
   * plate must stop short of the centre, and two slots must not overlap:
   * their nearest corners are farther apart than the width. */
  for (int k = 0; k < b->count; k++) {
    tm_vec2 u = {cos(ang[k]), sin(ang[k])};
    double rho = ray_to_boundary(base, n, u);
    if (w >= rho) {
      *bad = k;
      *why = "is as wide as the container's radius there: make it narrower";
      return -1;
    }
    if (b->inward && d > 0.8 * rho) {
      *bad = k;
      *why = "intrudes past 0.8 of the way to the centre: make it shallower";
      return -1;
    }
    for (int j = 0; j < k; j++) {
      double da = fabs(remainder(ang[k] - ang[j], 2 * M_PI));
      double reach = b->inward ? rho : rho + d;
      if (da < 1e-9 || (da < M_PI / 2 && reach * sin(da) <= 1.5 * w) ||
          (!b->inward && da < M_PI / 2 && (rho - w) * sin(da) <= w)) {
        *bad = k;
        *why = "overlaps another baffle: space them further apart or make them narrower";
        return -1;
      }
    }
  }
  int m = n;
  tm_vec2 *cur = base, *nxt = tmp;
  for (int k = 0; k < b->count; k++) {
    tm_vec2 u = {cos(ang[k]), sin(ang[k])};
    double rho = ray_to_boundary(cur == base ? base : cur, m, u);
    /* the far face: depth beyond the wall (out) or short of it (in) */
    double reach = b->inward ? rho - d : rho + d;
    m = apply_slot(cur, m, u, w, reach, nxt, TM_POLY_MAX);
    if (m < 0) {
      *bad = k;
      *why = "does not fit on the wall (too many vertices or overlapping baffles)";
      return -1;
    }
    tm_vec2 *t = cur;
    cur = nxt;
    nxt = t;
  }
  const char *w2 = NULL;
  if (tm_polygon_check_simple(cur, m, &w2) >= 0) {
    *why = "gives a self-intersecting outline: space the baffles further apart";
    return -1;
  }
  for (int i = 0; i < m; i++) out[i] = cur[i];
  return m;
}

int tm_bent_star_outline(int arms, double radius, double inner_radius, double bend_deg,
                         tm_vec2 *out, int cap, const char **why) {
  static const char *reason;
  if (!why) why = &reason;
  if (arms < 3 || arms > 12 || !(radius > 0) || !isfinite(radius)) {
    *why = "needs 3 to 12 arms and a positive radius";
    return -1;
  }
  if (!(inner_radius > 0) || !(inner_radius < radius)) {
    *why = "inner_radius must be positive and below radius";
    return -1;
  }
  if (!isfinite(bend_deg) || fabs(bend_deg) > 180) {
    *why = "bend must be between -180 and 180 degrees";
    return -1;
  }
  int S = (cap < TM_POLY_MAX ? cap : TM_POLY_MAX) / (2 * arms);
  if (S > 10) S = 10;
  if (S < 1) {
    *why = "too many vertices";
    return -1;
  }
  double bend = bend_deg * M_PI / 180.0, half = M_PI / arms;
  int m = 0;
  /* Each side runs from a valley to the tip of the straight star, every point
   * turned about the centre by bend x (its share of the way out): the arm
   * bends progressively, valleys stay put. */
  for (int k = 0; k < arms; k++) {
    double th = M_PI / 2 + 2 * M_PI * k / arms;
    tm_vec2 va = {inner_radius * cos(th - half), inner_radius * sin(th - half)};
    tm_vec2 vb = {inner_radius * cos(th + half), inner_radius * sin(th + half)};
    tm_vec2 tip = {radius * cos(th), radius * sin(th)};
    for (int side = 0; side < 2; side++)
      for (int i = 0; i < S; i++) {
        /* side 0: valley a -> just before the tip; side 1: tip -> just
         * before valley b (the next arm starts at its valley a = this b) */
        double s = side == 0 ? (double)i / S : 1.0 - (double)i / S;
        tm_vec2 from = side == 0 ? va : vb;
        tm_vec2 p = {from.x + s * (tip.x - from.x), from.y + s * (tip.y - from.y)};
        double share = (hypot(p.x, p.y) - inner_radius) / (radius - inner_radius);
        if (share < 0) share = 0;
        out[m++] = tm_vec2_rot(p, bend * share);
      }
  }
  const char *w2 = NULL;
  int bad = tm_polygon_check_simple(out, m, &w2);
  if (bad >= 0) {
    *why = "gives a self-intersecting outline: the bend is too large for these arms";
    return -1;
  }
  return m;
}

/* ---- pools below a line (added by drum3d's V-blender; additive) ----------
 * The part of a simple polygon below a line falls apart into pools where the
 * outline rises above the line between them. Its boundary alternates between
 * chains of the outline (below the line) and pieces of the line; along the
 * line the inside pieces are the consecutive pairs of crossings sorted in the
 * direction u = (-n.y, n.x), each running from an exit (outline leaving the
 * material) to an entry, because the material lies on the left of the
 * counter-clockwise boundary. Following chain -> line piece -> chain gives
 * each pool as one closed loop. */

typedef struct {
  tm_vec2 p;
  double t;  /* position along u */
  int edge;  /* edge i -> i+1 that crosses */
  int entry; /* 1: the outline goes below the line here, 0: it leaves */
} pool_cross;

int tm_polygon_pools(const tm_vec2 *v, int n, tm_vec2 nrm, double c,
                     double *areas, int cap) {
  if (n < 3 || n > TM_POLY_MAX) return -1;
  pool_cross x[TM_POLY_MAX];
  int order[TM_POLY_MAX], partner[TM_POLY_MAX], next_exit[TM_POLY_MAX];
  bool seen[TM_POLY_MAX];
  int nx = 0, below = 0;
  double scale = 0;
  for (int i = 0; i < n; i++) scale = fmax(scale, fmax(fabs(v[i].x), fabs(v[i].y)));
  tm_vec2 u = {-nrm.y, nrm.x};
  for (int i = 0; i < n; i++) {
    const tm_vec2 p = v[i], q = v[(i + 1) % n];
    /* A point on the line counts as above: a pool that touches another at a
     * single point is then split from it there. */
    double dp = nrm.x * p.x + nrm.y * p.y - c, dq = nrm.x * q.x + nrm.y * q.y - c;
    below += dp < 0;
    if ((dp < 0) == (dq < 0)) continue;
    double f = dp / (dp - dq);
    tm_vec2 r = {p.x + f * (q.x - p.x), p.y + f * (q.y - p.y)};
    x[nx] = (pool_cross){r, u.x * r.x + u.y * r.y, i, dq < 0};
    nx++;
  }
  if (nx == 0) {
    if (below == 0) return 0;
    if (cap > 0 && areas) areas[0] = fabs(tm_polygon_area(v, n, NULL));
    return 1;
  }
  /* Sort the crossings along the line (insertion sort: n is small). */
  for (int i = 0; i < nx; i++) order[i] = i;
  for (int i = 1; i < nx; i++)
    for (int j = i; j > 0 && x[order[j - 1]].t > x[order[j]].t; j--) {
      int k = order[j];
      order[j] = order[j - 1];
      order[j - 1] = k;
    }
  for (int k = 0; k + 1 < nx; k += 2) {
    int a = order[k], b = order[k + 1];
    if (x[a].entry || !x[b].entry) return -1; /* degenerate: a touch point */
    partner[a] = b;
  }
  /* Each entry's chain ends at the next crossing along the outline (an exit). */
  for (int k = 0; k < nx; k++) next_exit[k] = (k + 1) % nx;
  int pools = 0;
  double tiny = 1e-14 * scale * scale;
  memset(seen, 0, sizeof seen);
  for (int e0 = 0; e0 < nx; e0++) {
    if (!x[e0].entry || seen[e0]) continue;
    double a2 = 0;
    int e = e0;
    do {
      seen[e] = true;
      int xo = next_exit[e];
      if (x[xo].entry) return -1;
      /* Chain: entry point, vertices edge(e)+1 .. edge(xo), exit point. */
      tm_vec2 prev = x[e].p;
      for (int i = (x[e].edge + 1) % n;; i = (i + 1) % n) {
        a2 += prev.x * v[i].y - v[i].x * prev.y;
        prev = v[i];
        if (i == x[xo].edge) break;
      }
      a2 += prev.x * x[xo].p.y - x[xo].p.x * prev.y;
      /* Line piece from the exit to its partner entry. */
      int en = partner[xo];
      a2 += x[xo].p.x * x[en].p.y - x[en].p.x * x[xo].p.y;
      e = en;
    } while (e != e0 && !seen[e]);
    if (e != e0) return -1;
    double a = 0.5 * a2;
    if (a > tiny) {
      if (areas && pools < cap) areas[pools] = a;
      pools++;
    }
  }
  return pools;
}
