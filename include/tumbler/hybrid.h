/* Geometry of the hybrid engine (paper section "Merging Geometrical and
 * Dynamical Approaches", MODEL.md section 4): the free surface of a particle
 * bed, the dynamic- and static-angle surfaces that cut the bed's area, and the
 * split of the bed into the avalanching wedge plus its boundary layer (run by
 * DEM), a shell of frozen neighbours the mobile ones can touch, and the frozen
 * bulk that only turns with the container.
 *
 * Frames: particles are stored in the container frame (resting orientation,
 * axis z through the origin = the shape's centroid); the lab frame is the
 * container frame turned counter-clockwise by the container angle theta, with
 * gravity along -y. An inclination is measured in the sense of rotation
 * (sense +1 counter-clockwise, -1 clockwise): a bed dragged up by the turning
 * wall has a positive inclination. Plain functions over plain arrays: no
 * allocation except where stated, thread-safe. */
#ifndef TUMBLER_HYBRID_H
#define TUMBLER_HYBRID_H

#include <stdbool.h>
#include <stdint.h>

#include "tumbler/geometry.h"

/* A straight free surface in the container frame: material is n.p <= c with
 * n = (cos phi, sin phi). */
typedef struct {
  double phi, c;
} tm_hybrid_line;

/* Fits the free surface of n particles (xr: x, y, z, radius per particle, in
 * the container frame) seen at container angle theta: the tops (y + r, lab
 * frame) of vertical columns col_width wide, least squares over the columns
 * of the central 60 % of the occupied width. Returns the inclination in
 * radians in the sense of rotation (see above) and, if line is non-NULL, the
 * fitted line through the tops in the container frame. NAN when fewer than 3
 * columns are occupied or on allocation failure (allocates one array of
 * columns). */
double tm_hybrid_surface_fit(int n, const double *xr, double theta, int sense,
                             double col_width, tm_hybrid_line *line);

/* As tm_hybrid_surface_fit, for a non-convex cross-section (pockets, baffles,
 * stars): after the first fit, the column farthest from the line is dropped
 * while it lies more than `reject` (m) above or below it, at most half of the
 * columns, and the line refitted. A pocket carried above the surface by the
 * turning wall, or a column whose top is under an overhang, is then not
 * taken for the free surface. reject <= 0 gives tm_hybrid_surface_fit.
 * Allocates two arrays of columns. */
double tm_hybrid_surface_fit_robust(int n, const double *xr, double theta, int sense,
                                    double col_width, double reject, tm_hybrid_line *line);

/* Does the cross-section have a reflex corner (the dem reader's outlines do
 * not set tm_shape.nonconvex)? Circles and convex polygons: false. */
bool tm_hybrid_shape_reflex(const tm_shape *s);

/* The inclination (rad, sense of rotation) of the bed's free surface from
 * the bed's centroid: the straight surface that keeps `area` of the
 * cross-section s below it and whose region has its centroid in the same
 * direction from the axis as the particles' volume-weighted centroid (lab
 * frame, container angle theta). Uses every particle, so its noise falls as
 * 1/sqrt(n) where a fit of the tops sees one particle per column; exact for
 * a straight surface in a circle. Bisection over (-89, 89) degrees; NAN for
 * an empty bed. */
double tm_hybrid_surface_centroid(const tm_shape *s, double area, int n,
                                  const double *xr, double theta, int sense);

/* The surface of inclination incl (rad, sense of rotation) at container angle
 * theta that leaves `area` of the cross-section s below it. */
tm_hybrid_line tm_hybrid_surface_line(const tm_shape *s, double theta, int sense,
                                      double incl, double area);

/* Classes of a particle for one avalanche. */
enum { TM_HYBRID_BULK = 0, TM_HYBRID_SHELL = 1, TM_HYBRID_MOBILE = 2 };

/* Splits the bed: a particle whose centre lies less than `depth` below the
 * static-angle surface ls, or less than `depth` below the present surface
 * ld (the boundary layer under the wedge and downslope of it), or above
 * either, is mobile; one within a further `reach` of that boundary is shell;
 * the rest is bulk. Writes cls[i]; returns the mobile count and, if n_shell
 * is non-NULL, the shell count. */
int tm_hybrid_classify(int n, const double *xr, const tm_hybrid_line *ld,
                       const tm_hybrid_line *ls, double depth, double reach,
                       uint8_t *cls, int *n_shell);

/* Area of the cross-section within `depth` below the lower of the two
 * surfaces or above it (the mobile region of tm_hybrid_classify), inside the
 * bed {n_d.p <= c_d}; used by the cost estimate. Exact for polygons, a fine
 * polygon for circles (allocates nothing). */
double tm_hybrid_mobile_area(const tm_shape *s, const tm_hybrid_line *ld,
                             const tm_hybrid_line *ls, double depth);

#endif
