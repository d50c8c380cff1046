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
    double cr = cross3(v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
    if (cr < -1e-12 * scale * scale) {
      *why = "makes the polygon non-convex (a reflex corner)";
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
