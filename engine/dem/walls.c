/* Polygon profile walls (tumbler/dem.h): set-up checks and the signed
 * distance to the outline. The contact search itself is in step.c. */
#include <math.h>
#include <string.h>

#include "dem_kernel.h"

/* Do segments ab and cd cross or touch? (orientation tests) */
static int seg_hit(double ax, double ay, double bx, double by, double cx, double cy, double dx,
                   double dy) {
  double d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  double d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax);
  double d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx);
  double d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return 1;
  /* collinear touching */
  if (d1 == 0 && fmin(ax, bx) <= cx && cx <= fmax(ax, bx) && fmin(ay, by) <= cy && cy <= fmax(ay, by))
    return 1;
  if (d2 == 0 && fmin(ax, bx) <= dx && dx <= fmax(ax, bx) && fmin(ay, by) <= dy && dy <= fmax(ay, by))
    return 1;
  if (d3 == 0 && fmin(cx, dx) <= ax && ax <= fmax(cx, dx) && fmin(cy, dy) <= ay && ay <= fmax(cy, dy))
    return 1;
  if (d4 == 0 && fmin(cx, dx) <= bx && bx <= fmax(cx, dx) && fmin(cy, dy) <= by && by <= fmax(cy, dy))
    return 1;
  return 0;
}

static int inside(const tm_dem_profile *p, double x, double y) {
  int in = 0;
  for (int e = 0; e < p->n; e++) {
    int f = e + 1 == p->n ? 0 : e + 1;
    double ax = p->x[e], ay = p->y[e], bx = p->x[f], by = p->y[f];
    if ((ay > y) != (by > y) && x < ax + (y - ay) * (bx - ax) / (by - ay)) in ^= 1;
  }
  return in;
}

double tm_dem_profile_distance(const tm_dem_profile *p, double x, double y) {
  double best = INFINITY;
  for (int e = 0; e < p->n; e++) {
    double dx = x - p->x[e], dy = y - p->y[e];
    double t = dx * p->ex[e] + dy * p->ey[e];
    t = t < 0 ? 0 : t > p->len[e] ? p->len[e] : t;
    double d = hypot(dx - t * p->ex[e], dy - t * p->ey[e]);
    if (d < best) best = d;
  }
  return inside(p, x, y) ? best : -best;
}

int tm_dem_profile_set(tm_dem_profile *p, const double *xy, int n, int rotates,
                       const char **why) {
  static const char *dummy;
  if (!why) why = &dummy;
  memset(p, 0, sizeof *p);
  if (n < 3 || n > TM_DEM_PROFILE_MAX) {
    *why = "needs 3 to 256 vertices";
    return 0;
  }
  double area = 0;
  for (int k = 0; k < n; k++) {
    int f = (k + 1) % n;
    if (!isfinite(xy[2 * k]) || !isfinite(xy[2 * k + 1])) {
      *why = "is not a finite point";
      return k;
    }
    if (xy[2 * k] == xy[2 * f] && xy[2 * k + 1] == xy[2 * f + 1]) {
      *why = "repeats the previous vertex";
      return f;
    }
    area += xy[2 * k] * xy[2 * f + 1] - xy[2 * f] * xy[2 * k + 1];
  }
  if (!(area > 0)) {
    *why = "the polygon is clockwise or has zero area (give it counter-clockwise)";
    return 0;
  }
  for (int a = 0; a < n; a++)
    for (int b = a + 1; b < n; b++) {
      int a1 = (a + 1) % n, b1 = (b + 1) % n;
      if (b == a1 || a == b1) {
        /* neighbours share a vertex: they must not fold back onto each other */
        int s = b == a1 ? a : b, m = b == a1 ? b : a, e = b == a1 ? b1 : a1;
        double ux = xy[2 * m] - xy[2 * s], uy = xy[2 * m + 1] - xy[2 * s + 1];
        double vx = xy[2 * e] - xy[2 * m], vy = xy[2 * e + 1] - xy[2 * m + 1];
        if (ux * vy - uy * vx == 0 && ux * vx + uy * vy < 0) {
          *why = "doubles back along the previous edge";
          return m;
        }
        continue;
      }
      if (seg_hit(xy[2 * a], xy[2 * a + 1], xy[2 * a1], xy[2 * a1 + 1], xy[2 * b], xy[2 * b + 1],
                  xy[2 * b1], xy[2 * b1 + 1])) {
        *why = "its edge crosses another edge (the polygon must be simple)";
        return b;
      }
    }
  p->n = n;
  p->rotates = rotates ? 1 : 0;
  for (int k = 0; k < n; k++) p->x[k] = xy[2 * k], p->y[k] = xy[2 * k + 1];
  for (int k = 0; k < n; k++) {
    int f = (k + 1) % n;
    double ex = p->x[f] - p->x[k], ey = p->y[f] - p->y[k], l = hypot(ex, ey);
    p->ex[k] = ex / l, p->ey[k] = ey / l, p->len[k] = l;
  }
  /* particles nearer the axis than this (minus their radius) cannot touch */
  p->clear = inside(p, 0, 0) ? tm_dem_profile_distance(p, 0, 0) : 0;
  return -1;
}
