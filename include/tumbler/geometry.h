/* 2-D container geometry shared by the geometric, drum3d and hybrid engines:
 * circles and convex polygons, areas cut by a straight free surface, fill level
 * <-> mass fraction, and the geometric core. All lengths in metres, angles in
 * radians inside the library (scenes use degrees).
 *
 * Conventions: a shape is stored in the container frame with its centroid at
 * the origin, in its resting orientation (y up). A free surface is the line
 * {p : n.p = c} with unit normal n = (cos phi, sin phi) pointing out of the
 * material; the material is the part of the shape with n.p <= c. */
#ifndef TUMBLER_GEOMETRY_H
#define TUMBLER_GEOMETRY_H

#include <stdbool.h>
#include <stddef.h>

typedef struct {
  double x, y;
} tm_vec2;

typedef enum { TM_SHAPE_CIRCLE, TM_SHAPE_POLYGON } tm_shape_kind;

#define TM_POLY_MAX 256

typedef struct {
  tm_shape_kind kind;
  double radius; /* circle radius; for polygons the circumradius about the centroid */
  int n;         /* polygon vertex count (counter-clockwise) */
  tm_vec2 v[TM_POLY_MAX];
  double area;     /* cached */
  double ymin, ymax, xmin, xmax; /* bounding box in the resting orientation */
  bool nonconvex; /* a simple polygon with a reflex corner (baffles, stars, any
                     non-convex outline): only tm_shape_outline_polygon sets it */
} tm_shape;

/* Builders. Each returns false (and leaves *s unusable) on a degenerate input;
 * polygon_from_vertices re-centres the vertices on their centroid and requires
 * them counter-clockwise, simple and convex (checked by tm_polygon_check). */
bool tm_shape_circle(tm_shape *s, double radius);
/* Regular polygon with `sides` vertices on circumradius R, resting on a flat
 * side (bottom edge horizontal). */
bool tm_shape_regular(tm_shape *s, int sides, double radius);
bool tm_shape_polygon(tm_shape *s, const tm_vec2 *v, int n);

/* Checks a vertex list: returns -1 if it is a simple, convex, counter-clockwise
 * polygon with positive area; otherwise the index of the vertex at fault and a
 * static reason in *why ("repeats the previous vertex", "makes the polygon
 * non-convex", "polygon is clockwise", "edges cross", "zero area"). */
int tm_polygon_check(const tm_vec2 *v, int n, const char **why);

/* Signed area and centroid of a polygon (counter-clockwise positive). */
double tm_polygon_area(const tm_vec2 *v, int n, tm_vec2 *centroid);

/* Clips polygon `in` to the half plane n.p <= c; writes up to n+1 vertices to
 * out and returns the count (0 if empty). Kernel: no allocation. */
int tm_polygon_clip(const tm_vec2 *in, int n, tm_vec2 nrm, double c,
                    tm_vec2 *out);

/* Is p inside the shape (closed)? */
bool tm_shape_contains(const tm_shape *s, tm_vec2 p);

/* Area of {p in shape : n.p <= c} for the unit normal n at angle phi. */
double tm_shape_area_below(const tm_shape *s, double phi, double c);

/* The c at which the area below the line of normal angle phi equals `area`
 * (0 <= area <= s->area), to 1e-13 relative; the support range is bisected
 * then refined. */
double tm_shape_cut_for_area(const tm_shape *s, double phi, double area);

/* Support of the shape along n(phi): min and max of n.p over the shape. */
void tm_shape_support(const tm_shape *s, double phi, double *lo, double *hi);

/* Fill level (height fraction of the bed in the resting orientation) <-> mass
 * (area) fraction. Both monotone; level_of inverts mass_fraction_of. */
double tm_fill_mass_fraction(const tm_shape *s, double level);
double tm_fill_level(const tm_shape *s, double mass_fraction);

/* Rotates a point by angle a (counter-clockwise). */
static inline tm_vec2 tm_vec2_rot(tm_vec2 p, double a) {
  double c = __builtin_cos(a), s = __builtin_sin(a);
  tm_vec2 r = {c * p.x - s * p.y, s * p.x + c * p.y};
  return r;
}

/* ---- the geometric core (added by the geometric engine; additive) -------- */

/* Writes `nv` vertices of the shape's boundary, counter-clockwise (a circle is
 * sampled at nv equally spaced points; a polygon copies its n vertices and
 * ignores nv). Returns the count written; out must hold max(nv, s->n). */
int tm_shape_outline(const tm_shape *s, int nv, tm_vec2 *out);

/* The geometric core at a mass (area) fraction: the intersection over all
 * surface orientations phi of the material half-planes {n(phi).p <= c(phi) -
 * offset}, c(phi) the cut holding mass_fraction of the area, offset >= 0 a
 * boundary-layer depth in metres (0 = the paper's bare core). Polygons are
 * clipped by `nphi` equally spaced orientations (area error O(nphi^-2); 1024
 * gives ~1e-6 relative); a circle's core is the exact disk of radius
 * c - offset. Returns the core area (0 when empty). If poly is non-NULL, up to
 * `cap` vertices of the core polygon are written there and *np set (0 when
 * empty). Allocates a scratch buffer; returns -1 when that fails.
 * Thread-safe. */
double tm_shape_core_area(const tm_shape *s, double mass_fraction,
                          double offset, int nphi, tm_vec2 *poly, int cap,
                          int *np);

/* The smallest mass fraction at which the geometric core (with `offset` as
 * above) has positive area, by bisection on the geometry to `tol` in mass
 * fraction (the core is empty at and below 1/2 for every shape). Writes the
 * fill level of that mass fraction to *level if non-NULL. Returns 1 when the
 * core never forms below a full container. Thread-safe. */
double tm_shape_core_onset(const tm_shape *s, double offset, int nphi,
                           double tol, double *level);

/* ---- exact area inside a convex polygon (added by drum3d; additive) ------ */

/* Area of the shape intersected with the convex, counter-clockwise polygon
 * poly (n vertices, 3 <= n <= TM_POLY_MAX), both in the shape's frame. Exact
 * for circles (no polygonal approximation) and polygons. Returns 0 for an
 * empty intersection or a degenerate polygon. Kernel: no allocation;
 * thread-safe. */
double tm_shape_area_in_convex(const tm_shape *s, const tm_vec2 *poly, int n);

/* ---- non-convex outlines (added by nonconvex; additive) ------------------
 * Every non-convex container (a polygon given by its vertices, a circle or
 * regular polygon with baffles, a bent star) becomes one outline polygon, a
 * tm_shape with kind TM_SHAPE_POLYGON and nonconvex set when it has a reflex
 * corner. tm_shape_contains then uses the crossing number; area_below,
 * cut_for_area, the fill conversions and area_in_convex clip the outline by
 * half planes, which is exact for any simple polygon (the clipped polygon may
 * have zero-width bridges along the cut, which add no area). Fill level is the
 * height of a flat bed in the resting orientation over the outline's height;
 * mass fraction the area below that line over the outline's area (pockets
 * below the line count as filled). */

/* Checks a vertex list like tm_polygon_check but accepts reflex corners:
 * returns -1 for a simple, counter-clockwise polygon of positive area,
 * otherwise the index of the vertex at fault and a static reason in *why.
 * Thread-safe. */
int tm_polygon_check_simple(const tm_vec2 *v, int n, const char **why);

/* Builds a shape from any vertex list that tm_polygon_check_simple accepts,
 * re-centred on its centroid; sets nonconvex if a corner is reflex. A convex
 * list gives exactly the shape tm_shape_polygon gives. Returns false (and
 * leaves *s unusable) when the list is refused. */
bool tm_shape_outline_polygon(tm_shape *s, const tm_vec2 *v, int n);

/* Does the shape have a reflex corner (so engines that assume a convex
 * cross-section must refuse it or take their non-convex path)? */
static inline bool tm_shape_is_nonconvex(const tm_shape *s) { return s->nonconvex; }

#define TM_BAFFLES_MAX 16

/* Baffles on a circle or regular polygon: `count` rectangular slots (out:
 * protruding beyond the wall, a pocket the bed can fill; in: plates intruding
 * into the container), `depth` radially and `width` across, both in metres;
 * centred at angles_deg[k] (degrees counter-clockwise from +x, container frame
 * before re-centring) when n_angles == count, else uniformly at
 * 90 + 360 k / count (the first one at the top). */
typedef struct {
  int count;
  double depth, width; /* m */
  bool inward;
  int n_angles;        /* 0 (uniform) or count */
  double angles_deg[TM_BAFFLES_MAX];
  int circle_points;   /* circle base sampling (0: 192); fewer for engines
                          with a smaller vertex budget */
} tm_baffles;

/* Writes the outline of a base (sides == 0: circle of radius `radius`, sampled
 * at up to 192 points; sides >= 3: the regular polygon of tm_shape_regular)
 * carrying the baffles, counter-clockwise, to out (cap >= TM_POLY_MAX).
 * Returns the vertex count, or -1 with a static reason in *why (and the index
 * of the baffle at fault in *bad, -1 when the whole set is) when the baffles
 * do not fit: a slot as wide as the base, an inward plate reaching past the
 * centre, or slots that overlap. */
int tm_baffle_outline(int sides, double radius, const tm_baffles *b, tm_vec2 *out,
                      int cap, int *bad, const char **why);

/* Writes the outline of a bent star: `arms` arms (3 to 12) whose tips lie on
 * `radius` and whose valleys lie on `inner_radius` (< radius); each side of an
 * arm is a polar spiral from its valley to its tip, the tip turned by
 * `bend_deg` from the arm's axis (positive: counter-clockwise, so the sign is
 * the handedness; 0 a straight star). Arm 0 points up (+y). Returns the
 * vertex count or -1 with a static reason in *why (self-intersecting for too
 * large a bend, inner_radius out of range). */
int tm_bent_star_outline(int arms, double radius, double inner_radius, double bend_deg,
                         tm_vec2 *out, int cap, const char **why);

/* ---- pools below a line (added by drum3d; additive) ----------------------- */

/* The connected pieces ("pools") of the part of a simple counter-clockwise
 * polygon v[n] (3 <= n <= TM_POLY_MAX, convex or not) below the line
 * {p : nrm.p = c}, nrm a unit normal pointing out of the material: a
 * V-shaped section with its apex up holds one pool in each leg. Writes the
 * areas of up to `cap` pools to areas (may be NULL; order: the outline's
 * order of their first crossing) and returns the number of pools of
 * positive area (0 when nothing lies below). A point of the outline exactly
 * on the line counts as above it; returns -1 when such touch points make the
 * crossings inconsistent, or n is out of range. Kernel: no allocation;
 * thread-safe. */
int tm_polygon_pools(const tm_vec2 *v, int n, tm_vec2 nrm, double c,
                     double *areas, int cap);

#endif
