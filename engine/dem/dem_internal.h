/* Private to engine/dem: the inline contact law used by the pair and wall loops
 * (tm_dem_contact in contact.c wraps it for tests), and shared helpers of the
 * engine files. */
#ifndef TUMBLER_DEM_INTERNAL_H
#define TUMBLER_DEM_INTERNAL_H

#include <math.h>
#include <stdatomic.h>

#include "tumbler/dem.h"

/* The kernels' square roots (of non-negative numbers; a NaN from a blow-up
 * passes through and is caught by the speed check). Plain sqrt: an SSE2
 * intrinsic version without libm's errno branch measured 10 % slower. */
static inline __attribute__((always_inline)) double dem_sqrt(double x) { return sqrt(x); }

/* Hertz + damping normal force, Mindlin spring with Coulomb cap. alpha > 0 is
 * the overlap, n the unit normal from i towards j (or the wall), vr the
 * velocity of j's surface minus i's at the contact. The history s is projected
 * onto the current tangent plane, advanced by vt dt and
 * capped so that kt|s| <= mu fn. Writes the force on i; returns fn. */
static inline __attribute__((always_inline)) double dem_law(const tm_dem_contact_coef *c, int paper,
                             double rstar, double mstar, double alpha,
                             const double n[3], const double vr[3], double *s,
                             double dt, double f[3]) {
  double sra = dem_sqrt(rstar * alpha);
  double ys = c->ystar;
  double fel = (4.0 / 3.0) * ys * sra * alpha;
  double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  /* calibrated: gamma dem_sqrt(m* kn) alpha^(1/4) with kn = 4/3 Y* dem_sqrt(R*) */
  double cd = paper ? c->damp * alpha
                    : c->damp * dem_sqrt((4.0 / 3.0) * ys * mstar * sra);
  double fn = fel - cd * vn;
  if (fn < 0) fn = 0; /* no attraction: the dashpot cannot pull */
  double vt0 = vr[0] - vn * n[0], vt1 = vr[1] - vn * n[1],
         vt2 = vr[2] - vn * n[2];
  double s0 = s[0], s1 = s[1], s2 = s[2];
  /* the contact plane turns: project the spring back onto it. The length
   * lost per step is (angle turned)^2 / 2 of it, negligible at DEM steps, so
   * it is not restored (saves a square root and a division per contact). */
  double sn = s0 * n[0] + s1 * n[1] + s2 * n[2];
  s0 -= sn * n[0];
  s1 -= sn * n[1];
  s2 -= sn * n[2];
  s0 += vt0 * dt;
  s1 += vt1 * dt;
  s2 += vt2 * dt;
  double kt = 8.0 * c->gstar * sra;
  double t2 = kt * kt * (s0 * s0 + s1 * s1 + s2 * s2);
  double lim = c->mu * fn;
  if (t2 > lim * lim) {
    /* sliding: the spring stretches no further than the Coulomb limit */
    double k = lim / dem_sqrt(t2);
    s0 *= k;
    s1 *= k;
    s2 *= k;
  }
  s[0] = s0;
  s[1] = s1;
  s[2] = s2;
  f[0] = -fn * n[0] + kt * s0;
  f[1] = -fn * n[1] + kt * s1;
  f[2] = -fn * n[2] + kt * s2;
  return fn;
}

/* tm_dem_rebuild for a team: called by every thread of the enclosing parallel
 * region (all must call it), which share its passes; outside a region it runs
 * on the caller. Same result for any team size (neighbor.c). */
tm_status tm_dem_rebuild_team(tm_dem_system *s, const tm_dem_model *m);

/* ---- engine side (dem.c, fill.c, output.c) ------------------------------- */

#include <cjson/cJSON.h>
#include <gsl/gsl_rng.h>

#include "tumbler/engine.h"
#include "tumbler/geometry.h"

enum { DEM_CYLINDER = 0, DEM_POLYGON = 1, DEM_SLAB = 2 };
enum { DEM_RADIUS_FIXED = 0, DEM_RADIUS_UNIFORM = 1, DEM_RADIUS_NORMAL = 2 };
enum { DEM_FILL_NONE = 0, DEM_FILL_LEVEL = 1, DEM_FILL_MASS = 2 };
#define DEM_MAX_SNAP 64
#define DEM_PACKING 0.58 /* solid fraction of a settled random bed */

typedef struct {
  char name[64];
  int dist;                  /* DEM_RADIUS_* */
  double radius;             /* fixed radius or distribution mean */
  double rmin, rmax, rstd;   /* distribution bounds / spread */
  tm_dem_material mat;
  int has_kd;                /* damping_kd given */
  long count;                /* particles (given or from the fill) */
  double mass_fraction;      /* of the bed mass, when counts are not given */
} dem_species;

/* Everything the engine reads from a scene, with defaults applied. */
typedef struct {
  int nspecies;
  dem_species sp[TM_DEM_MAX_SPECIES];
  int by_count;              /* species amounts are counts */
  int shape;                 /* DEM_* */
  double radius, length;     /* m: circumradius, axial length */
  int sides;
  int end_walls_rotate;
  tm_shape cross;            /* cross-section (centroid at the origin) */
  int fill_kind;             /* DEM_FILL_* */
  double fill_value;
  int lattice;               /* fill.method lattice (else pour) */
  double rpm, revolutions;
  int ccw;
  double gravity;
  int dt_auto;
  double dt_user, dt_fraction, contact_steps, skin, impact_speed;
  tm_dem_damping damping;
  double settle_max_time, settle_speed;
  int out_lacey, out_seg, out_repose, out_ke, out_snap, out_vtk;
  int nsnap;
  double snap_rev[DEM_MAX_SNAP];
  int pixels;
  int series_points;
  long seed;
  /* derived */
  long n;                    /* total particles */
  double rmax_all, rmin_all;
  double t_contact, t_rayleigh, t_damp, dt_limit, dt_auto_value, dt;
} dem_cfg;

/* Reads and checks a scene (dem.c). Adds errors; returns TM_OK or TM_EINVAL. */
tm_status dem_cfg_read(const cJSON *scene, dem_cfg *c, tm_errors *errs);

/* Builds the contact coefficients and walls of the model (dem.c). */
void dem_model_build(const dem_cfg *c, tm_dem_model *m);

/* Places c->n particles (fill.c): lattice from the bottom or a jittered
 * sparse lattice (pour) with small random velocities. TM_EINVAL with a message
 * if they do not fit. */
tm_status dem_fill_place(const dem_cfg *c, tm_dem_system *s, gsl_rng *rng,
                         tm_errors *errs);
/* Height of the free surface (m, container frame at angle 0) from the top of
 * the particles in the central columns; NAN when empty. */
double dem_surface_height(const dem_cfg *c, const tm_dem_system *s);

/* Metrics (output.c). */
double dem_lacey(const dem_cfg *c, const tm_dem_system *s);
double dem_segregation(const dem_cfg *c, const tm_dem_system *s);
double dem_repose_deg(const dem_cfg *c, const tm_dem_system *s);
tm_status dem_snapshot_png(const dem_cfg *c, const tm_dem_system *s,
                           double angle, unsigned char **png, size_t *size);
tm_status dem_vtk(const tm_dem_system *s, unsigned char **out, size_t *size);

/* Barrier of the step loop's team (barrier.c): spins for an adaptive, bounded
 * time, then sleeps on a futex. */
typedef struct {
  _Atomic int arrived, phase, sleepers;
  _Atomic long spin_ns; /* current spin bound */
  int nthreads;
} dem_barrier;
/* spin_ns: the bound to start from (0: the default) */
void dem_barrier_init(dem_barrier *b, int nthreads, long spin_ns);
void dem_barrier_wait(dem_barrier *b);

#endif
