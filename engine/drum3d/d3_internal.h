/* Private interface of the drum3d engine: slice cross-sections (unions of up
 * to two convex parts in the rotating container frame), sampling regions cut
 * by two straight lines, the particle kernels, the centroid fit and outputs.
 * Nothing here is public API; drum3d.c holds the engine ops table. */
#ifndef TUMBLER_D3_INTERNAL_H
#define TUMBLER_D3_INTERNAL_H

#include <gsl/gsl_rng.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "tumbler/engine.h"
#include "tumbler/geometry.h"

/* ---- cross-sections ------------------------------------------------------ */

/* One convex part of a cross-section: a shared tm_shape (centred on its own
 * centroid) placed at `off` in the container frame, whose origin is the axis
 * of rotation. */
typedef struct {
  tm_shape shape;
  tm_vec2 off;
} d3_part;

/* A slice's cross-section: a union of np convex parts with disjoint
 * interiors (one circle for cylinder, cone and sphere; two half-arms for the
 * V-blender). */
typedef struct {
  int np;
  d3_part part[2];
  double area;                   /* m^2 */
  double xmin, xmax, ymin, ymax; /* bounding box in the container frame */
} d3_section;

bool d3_section_circle(d3_section *s, double r);
/* A regular polygon of `sides` sides on circumradius r, resting on a flat
 * side (the prism's slice). */
bool d3_section_polygon(d3_section *s, int sides, double r);
/* The V-blender slice: two arms of width w and length len leaving the
 * junction (the origin) at +-half_angle from the vertical. */
bool d3_section_vee(d3_section *s, double w, double len, double half_angle);
double d3_section_area_below(const d3_section *s, double phi, double c);
/* The offset c whose half plane {n(phi).p <= c} holds `area` of the section. */
double d3_section_cut(const d3_section *s, double phi, double area);
void d3_section_support(const d3_section *s, double phi, double *lo,
                        double *hi);
bool d3_section_contains(const d3_section *s, tm_vec2 p);
/* Area of the section inside a convex counter-clockwise polygon. */
double d3_section_area_in_convex(const d3_section *s, const tm_vec2 *poly,
                                 int n);

/* The region {p in section : n1.p <= c1 and n2.p > c2} (a wedge between two
 * free surfaces, or a layer between two parallel ones) with its exact area and
 * a bounding box in the frame (eu, ev) for rejection sampling. */
typedef struct {
  tm_vec2 n1, n2;
  double c1, c2;
  tm_vec2 eu, ev;
  double u0, u1, v0, v1;
  double area;
} d3_region;

void d3_region_build(d3_region *g, const d3_section *s, tm_vec2 n1, double c1,
                     tm_vec2 n2, double c2);
/* Uniform point of the region by rejection; false if none was found in
 * a bounded number of tries (degenerate region). */
bool d3_region_sample(const d3_region *g, const d3_section *s, gsl_rng *r,
                      tm_vec2 *out);

/* ---- particle kernels ---------------------------------------------------- */

/* Per-block accumulators: changes of the marker's sum z and sum z^2 and the
 * number of particle moves, summed over blocks in block order afterwards so
 * that results do not depend on the thread count. */
typedef struct {
  double dsum, dsum2; /* marker */
  double dall;        /* every particle: change of sum z */
  long moves, fails;
} d3_acc;

/* Everything one rotational avalanche needs, per slice. */
typedef struct {
  int ns;
  double dz, L, sigma;
  tm_vec2 n_new;
  const double *c_new;    /* ns: new (static) surface offsets */
  const double *w;        /* ns: upper-wedge areas (Metropolis weights) */
  const d3_region *lower; /* ns: lower wedges */
  const d3_section *sec;  /* ns */
} d3_avalanche;

/* One rotational avalanche for particles [i0, i1): every particle above the
 * new surface of its slice steps along the axis by a Gaussian step (reflected
 * at the end walls, accepted with probability min(1, w[s']/w[s]) so that the
 * particle density follows the bed's cross-section) and lands uniformly in
 * the lower wedge of its (new) slice. z may be NULL (no axial state). */
void d3_kernel_avalanche(const d3_avalanche *a, size_t i0, size_t i1, double *x,
                         double *y, double *z, const uint8_t *sp, gsl_rng *r,
                         d3_acc *acc);

/* One wobbling avalanche: particles above their slice's target surface
 * (offsets c_to[s] < c_from[s]) land uniformly in the gained layers of the
 * other slices, chosen by the cumulative gained volume cdf[ns]. */
typedef struct {
  int ns;
  double dz;
  tm_vec2 n;
  const double *c_to;
  const double *cdf;     /* ns, cumulative gained area (m^2) */
  const d3_region *gain; /* ns */
  const d3_section *sec;
} d3_wobble;

void d3_kernel_wobble(const d3_wobble *w, size_t i0, size_t i1, double *x,
                      double *y, double *z, const uint8_t *sp, gsl_rng *r,
                      d3_acc *acc);

/* ---- V-blender legs (issue #10) ------------------------------------------
 * A V-blender slice is two convex legs (part 0 at x >= 0, part 1 at x <= 0)
 * that touch along the junction segment on x = 0. Below a surface that
 * misses that segment the bed is two pools, one per leg (the section is
 * non-convex exactly there; tm_polygon_pools on its outline counts them). */

/* Region and sampling restricted to part k of the section. */
void d3_region_build_part(d3_region *g, const d3_section *s, int k, tm_vec2 n1,
                          double c1, tm_vec2 n2, double c2);
bool d3_region_sample_part(const d3_region *g, const d3_section *s, int k,
                           gsl_rng *r, tm_vec2 *out);
/* Area of part k below {n(phi).p <= c}, and the c holding `area` of it
 * (container frame). */
double d3_part_area_below(const d3_section *s, int k, double phi, double c);
double d3_part_cut(const d3_section *s, int k, double phi, double area);
/* The junction segment's two ends (container frame); false unless the
 * section is a V of two legs. */
bool d3_section_join(const d3_section *s, tm_vec2 j[2]);

static inline int d3_leg_of(double x) { return x >= 0 ? 0 : 1; }

/* One slice's plan of a V-blender event, per leg k. */
typedef struct {
  double c[2];       /* rotational: the legs' new surface offsets; wobbling:
                        a particle above c[k] leaves (INFINITY: none) */
  double w[2];       /* rotational: area leaving leg k (Metropolis weight);
                        wobbling: cumulative gained area (see d3_vee_event) */
  d3_region gain[2]; /* where particles land in leg k */
  int across;        /* rotational: the avalanche flows over the junction, so
                        a particle lands in either leg (by gained area) */
  int split, spill;  /* rotational: the slice holds two piles after it; a
                        pile spilled over the junction into the other leg */
} d3_vee_plan;

typedef struct {
  int ns;
  double dz, L, sigma;
  tm_vec2 n;  /* new surface normal (rotational) or the surface normal */
  int wobble; /* 0 rotational; 1 wobbling, one pool: w cumulative over
                 (slice, leg) in the order 2s + k; 2 wobbling, one pool per
                 leg: w[k] cumulative over the slices of leg k */
  const d3_vee_plan *plan; /* ns */
  const d3_section *sec;   /* ns */
} d3_vee_event;

/* A V-blender event for particles [i0, i1): as d3_kernel_avalanche and
 * d3_kernel_wobble, with a surface per leg; a particle keeps its leg unless
 * the plan lets it flow over the junction. */
void d3_kernel_vee(const d3_vee_event *e, size_t i0, size_t i1, double *x,
                   double *y, double *z, const uint8_t *sp, gsl_rng *r,
                   d3_acc *acc);

static inline int d3_slice_of(double z, double dz, int ns) {
  int s = (int)(z / dz);
  return s < 0 ? 0 : s >= ns ? ns - 1 : s;
}

/* ---- centroid model and fit ---------------------------------------------- */

/* The analytic centroid of MODEL.md §2 as a fraction of L, marker initially in
 * 0 < x < L/2, at dimensionless time tau = D t / L^2 (series to 1e-15). */
double d3_centroid_series(double tau);

/* Centroid (fraction of L) of the marker under d(A c)/dt = d/dz(D K dc/dz)
 * on ns equal cells of capacity A = cap[] (the bed's cross-section) and
 * conductance K = cond[] (cond = cap for plain diffusion in a varying
 * section), marker initially in the cells below L/2, tabulated once on a
 * tau = D t / L^2 grid: fills tab[0..nt) at tau_k = k * dtau. Crank-Nicolson,
 * no-flux ends, face conductance the harmonic mean. Returns false on
 * allocation failure. */
bool d3_fd_table(const double *cap, const double *cond, int ns, double dtau,
                 int nt, double *tab);

typedef struct {
  double d;       /* fitted D in m^2 per revolution */
  double r2;      /* coefficient of determination of the centroid fit */
  double rms;     /* rms residual as a fraction of L/2 */
  double max_dev; /* largest |residual| as a fraction of L/2 */
  int points;
  bool ok;
} d3_fit;

/* Fits D (m^2/rev) to centroid samples y[i] (fraction of L) at times t[i]
 * (revolutions, already shifted to the diffusion time origin). `model` maps
 * tau to the centroid fraction (the series, or an FD table lookup). Only the
 * first nfit points enter the least squares (the informative rise; the
 * plateau holds noise only); r2 and the deviations cover all n points. */
d3_fit d3_fit_centroid(const double *t, const double *y, int n, int nfit,
                       double L, double (*model)(double tau, const void *ctx),
                       const void *ctx);

#endif
