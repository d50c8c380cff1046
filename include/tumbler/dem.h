/* Soft-sphere particle dynamics kernels (MODEL.md §3): Hertz normal contact with
 * either the paper's damping (kd vn alpha) or a restitution-calibrated damping
 * (c ~ alpha^(1/4), speed-independent e), Mindlin tangential spring with a
 * Coulomb cap and history kept across neighbour-list rebuilds, analytic walls
 * rotating about the z axis, cell list + Verlet skin, velocity Verlet.
 *
 * The kernels work on any subset of particles: a particle flagged frozen moves
 * as a rigid body with the container (x rotated by omega dt about z) and acts on
 * mobile particles as a moving boundary; pairs of two frozen particles are
 * skipped. This is what the hybrid engine reuses.
 *
 * Units: SI. The container axis is z through the origin, positive omega is
 * counter-clockwise seen from +z. Not thread-safe per system; each step uses
 * OpenMP internally (thread count fixed at tm_dem_create). */
#ifndef TUMBLER_DEM_H
#define TUMBLER_DEM_H

#include <stddef.h>
#include <stdint.h>

#include "tumbler/error.h"

#define TM_DEM_MAX_SPECIES 8
#define TM_DEM_MAX_WALLS 16
#define TM_DEM_WALL_SLOTS 3 /* walls a particle can touch at once (history) */

typedef enum {
  TM_DEM_DAMP_CALIBRATED = 0, /* c = gamma sqrt(m* kn) alpha^(1/4): e fixed */
  TM_DEM_DAMP_PAPER = 1       /* c = kd alpha (paper): e falls with speed */
} tm_dem_damping;

/* One material (a species); the wall is given the particle's material. */
typedef struct {
  double density;       /* kg/m^3 */
  double youngs;        /* Young's modulus Y, Pa */
  double poisson;       /* Poisson ratio sigma */
  double friction;      /* particle-particle Coulomb coefficient */
  double wall_friction; /* particle-wall Coulomb coefficient */
  double restitution;   /* requested e (calibrated model) */
  double kd;            /* paper damping constant kd, kg/(m s) (paper model) */
} tm_dem_material;

/* Coefficients of one contact type (species pair or species-wall). */
typedef struct {
  double ystar; /* effective modulus Y*, 1/Y* = (1-si^2)/Yi + (1-sj^2)/Yj */
  double gstar; /* effective shear modulus G*, 1/G* = 2(2-si)(1+si)/Yi + ... */
  double mu;    /* Coulomb coefficient */
  double damp;  /* calibrated: gamma (dimensionless); paper: kd */
  double e;     /* restitution the calibration targets (informative) */
} tm_dem_contact_coef;

typedef enum { TM_DEM_WALL_PLANE = 0, TM_DEM_WALL_CYLINDER = 1 } tm_dem_wall_kind;

/* Analytic wall, given in the container frame. Plane: material side is
 * n.x >= d (unit n pointing into the material). Cylinder: axis z, material
 * inside r <= radius. A rotating wall turns with the container angle and moves
 * at omega x r at the contact point; a fixed one does neither. */
typedef struct {
  tm_dem_wall_kind kind;
  double n[3], d; /* plane */
  double radius;  /* cylinder */
  int rotates;
} tm_dem_wall;

/* The model: contact coefficients, walls, gravity, container motion, step. */
typedef struct {
  tm_dem_damping damping;
  int nspecies;
  tm_dem_contact_coef pair[TM_DEM_MAX_SPECIES][TM_DEM_MAX_SPECIES];
  tm_dem_contact_coef wall[TM_DEM_MAX_SPECIES];
  int nwalls;
  tm_dem_wall walls[TM_DEM_MAX_WALLS];
  double gravity[3]; /* m/s^2 */
  double omega;      /* container angular velocity about z, rad/s */
  double angle;      /* container angle, rad (advanced by the step) */
  double dt;         /* s */
  double skin;       /* Verlet skin, m */
  double lo[3], hi[3]; /* box of the cell grid (particles outside are clamped) */
  double v_bound;    /* any speed above this is a blow-up (m/s); 0 = no check */
} tm_dem_model;

/* The particle system: opaque; read and change it through the accessors
 * below (engine/dem/dem_kernel.h holds the layout). */
typedef struct tm_dem_system tm_dem_system;

/* ---- reading and changing a system ---------------------------------------- */
/* Indices change at every neighbour rebuild (particles are sorted by cell);
 * tags (0..n-1 in the order of tm_dem_add) never do. The arrays returned stay
 * valid until the next tm_dem_run, tm_dem_forces or tm_dem_rebuild. */

int tm_dem_count(const tm_dem_system *s);
int tm_dem_capacity(const tm_dem_system *s);
/* 4n doubles: x, y, z, radius. */
const double *tm_dem_positions(const tm_dem_system *s);
/* 4n doubles: vx, vy, vz, 1/mass (1/mass is 0 while frozen). */
const double *tm_dem_velocities(const tm_dem_system *s);
/* 4n doubles: wx, wy, wz, 1/moment of inertia. */
const double *tm_dem_spins(const tm_dem_system *s);
/* 8n doubles: fx, fy, fz, tx, ty, tz, -, - of the last force evaluation. */
const double *tm_dem_forces_now(const tm_dem_system *s);
const double *tm_dem_masses(const tm_dem_system *s);
const int32_t *tm_dem_species(const tm_dem_system *s);
const int32_t *tm_dem_tags(const tm_dem_system *s);
/* n flags: 1 frozen (tm_dem_set_frozen). */
const uint8_t *tm_dem_frozen_flags(const tm_dem_system *s);
/* Current index of a tag, -1 if none. */
int tm_dem_index_of(const tm_dem_system *s, int tag);

/* Moves particle i (a jump, not a step: its contacts' histories stay; the
 * next step's skin test rebuilds the neighbour list if it moved more than
 * skin/2 from where the list was built). */
void tm_dem_set_position(tm_dem_system *s, int i, double x, double y, double z);
void tm_dem_set_velocity(tm_dem_system *s, int i, double vx, double vy, double vz);
void tm_dem_set_spin(tm_dem_system *s, int i, double wx, double wy, double wz);
/* Rigid rotation by `angle` (rad, counter-clockwise from +z) about the z axis
 * of the particles idx[0..count) (idx NULL: all of them). Positions,
 * velocities and spins turn. Turning all particles keeps the neighbour list
 * (distances are unchanged; reference positions and tangential histories
 * turn with them); a turned subset is caught by the next step's skin test. */
void tm_dem_rotate(tm_dem_system *s, double angle, const int *idx, int count);
/* Sets every particle's velocity and spin to zero. */
void tm_dem_stop(tm_dem_system *s);
/* Kinetic energy (J, translational + rotational) of the mobile particles
 * only (frozen ones move with the container). */
double tm_dem_kinetic_mobile(const tm_dem_system *s);
/* Forces a neighbour rebuild at the next step. */
void tm_dem_invalidate(tm_dem_system *s);
/* Called at each reordering so a caller can permute arrays of its own (new
 * index k holds what old index perm[k] held); NULL removes it. */
void tm_dem_set_perm_callback(tm_dem_system *s,
                              void (*fn)(void *user, const int32_t *perm, int n), void *user);

/* Counters. */
long tm_dem_steps(const tm_dem_system *s);       /* steps taken */
long tm_dem_team_steps(const tm_dem_system *s);  /* of which by a team of threads */
long tm_dem_rebuilds(const tm_dem_system *s);    /* neighbour-list rebuilds */
double tm_dem_time(const tm_dem_system *s);      /* simulated time, s */
long tm_dem_pairs(const tm_dem_system *s);       /* pairs in the neighbour list */
long tm_dem_contacts(const tm_dem_system *s);    /* of which touching now */
int tm_dem_threads(const tm_dem_system *s);
/* Particle-steps the force loop has processed (mobile particles plus the
 * frozen ones it visited), the measure of a step's cost. */
long tm_dem_work(const tm_dem_system *s);

/* ---- set-up ------------------------------------------------------------- */

/* Allocates a system for up to cap particles using nthreads OpenMP threads
 * (0 = omp_get_max_threads()). NULL on allocation failure. */
tm_dem_system *tm_dem_create(int cap, int nthreads);
/* Frees; accepts NULL. */
void tm_dem_destroy(tm_dem_system *s);
/* Appends a sphere at rest; returns its index or -1 when full. Radius and
 * density give mass and inertia 2/5 m a^2. */
int tm_dem_add(tm_dem_system *s, double x, double y, double z, double radius,
               double density, int species);

/* Freezes (1) or releases (0) particle i: a frozen particle turns with the
 * container and acts on mobile ones as a moving boundary of infinite mass.
 * The next step rebuilds the neighbour list (pairs of two frozen ones are
 * dropped). */
void tm_dem_set_frozen(tm_dem_system *s, int i, int frozen);
/* tm_dem_set_frozen for idx[0..count) (idx NULL: every particle). */
void tm_dem_set_frozen_many(tm_dem_system *s, const int *idx, int count, int frozen);

/* Dimensionless damping gamma giving restitution e (0 < e <= 1) for the
 * calibrated model; exact for Hertz + alpha^(1/4) damping (independent of
 * speed), computed once per call by bisection on the dimensionless ODE
 * x'' = -max(0, x^1.5 + gamma x^0.25 x'). */
double tm_dem_gamma_for_restitution(double e);
/* Restitution of the dimensionless contact ODE for the calibrated model
 * (gamma) or the paper model (kappa = kd alpha0^2 / (m* v), see dem.c);
 * optionally the dimensionless duration (units alpha0/v). */
double tm_dem_restitution_dimless(tm_dem_damping model, double g, double *tau);
/* kd of the paper model giving restitution e at impact speed v for the pair
 * (m*, R*, Y*). */
double tm_dem_kd_for_restitution(double e, double v, double mstar,
                                 double rstar, double ystar);

/* Fills a contact coefficient set for materials a and b (b NULL: a wall of
 * a's material). mu and e are combined as geometric means. */
void tm_dem_coef_init(tm_dem_contact_coef *c, const tm_dem_material *a,
                      const tm_dem_material *b, tm_dem_damping model,
                      int wall);

/* ---- time scales --------------------------------------------------------- */

/* Hertz contact duration t_c = 2.868 (m*^2/(R* Y*^2 v))^(1/5). */
double tm_dem_hertz_time(double mstar, double rstar, double ystar, double v);
/* Rayleigh time pi a sqrt(rho/G) / (0.1631 sigma + 0.8766). */
double tm_dem_rayleigh_time(double radius, double density, double youngs,
                            double poisson);
/* Dashpot bound 2 m* / c at the largest overlap reached at speed v. */
double tm_dem_damping_time(const tm_dem_contact_coef *c, tm_dem_damping model,
                           double mstar, double rstar, double v);

/* The automatic step: the smallest of dt_fraction x Rayleigh time (stability
 * of dense packings), t_c / contact_steps (accuracy: the contact law is
 * resolved by that many steps at the largest impact speed; 32 keeps the
 * restitution error near 1e-3) and half the damping bound. */
double tm_dem_auto_dt(double t_contact, double t_rayleigh, double t_damp,
                      double dt_fraction, double contact_steps);
/* The stable limit a user step must not exceed: half of min(t_c, Rayleigh
 * time), and the damping bound. */
double tm_dem_dt_limit(double t_contact, double t_rayleigh, double t_damp);

/* ---- the contact law ------------------------------------------------------ */

/* Force of one contact on particle i, from j (or a wall when mj_inv == 0 and
 * rj is ignored: R* = ri). d = xj - xi (centre to centre, or centre to the
 * wall contact point scaled so that |d| = ri - overlap for a wall), vrel =
 * velocity of j's surface minus i's surface at the contact, s = tangential
 * history (updated in place), dt the step. Outputs the force on i (f) and the
 * normal force magnitude fn. Returns the overlap (<= 0: no contact, s reset). */
double tm_dem_contact(const tm_dem_contact_coef *c, tm_dem_damping model,
                      double ri, double rj, double mi_inv, double mj_inv,
                      const double d[3], const double vrel[3], double s[3],
                      double dt, int wall, double f[3], double *fn);

/* ---- running -------------------------------------------------------------- */

/* Rebuilds the cell list and neighbour list now: reorders particles by cell
 * (tags are kept) and carries the tangential history of touching pairs over.
 * Returns TM_OK or TM_ENOMEM. */
tm_status tm_dem_rebuild(tm_dem_system *s, const tm_dem_model *m);
/* Advances nsteps velocity-Verlet steps (rebuilding when a particle moved more
 * than skin/2). Forces must be current (call tm_dem_forces once after set-up).
 * Returns TM_OK, TM_ENOMEM, or TM_EUNSTABLE with a message in why (a speed
 * above m->v_bound, a NaN, or a particle outside the grid box). */
tm_status tm_dem_run(tm_dem_system *s, tm_dem_model *m, long nsteps,
                     char *why, size_t why_len);
/* Evaluates forces and torques for the current state (rebuilds first if
 * needed). */
tm_status tm_dem_forces(tm_dem_system *s, const tm_dem_model *m);

/* Energies: kinetic (translational + rotational), gravitational (-m g.x) and
 * elastic (2/5 kn alpha^(5/2) per contact + tangential kt s^2/2). */
void tm_dem_energy(const tm_dem_system *s, const tm_dem_model *m, double *ke,
                   double *pe_grav, double *pe_elastic);
/* Bytes held by the system, divided by its particle count (or capacity). */
double tm_dem_bytes_per_particle(const tm_dem_system *s);


/* ---- mixing measures on a plain particle array ---------------------------- */
/* These take n particles as records of 4 doubles (x, y, z, radius), e.g. a
 * system's tm_dem_positions, or any engine's own array, and species ids; no system
 * or scene is needed. */

/* What tm_dem_lacey_index measured (for reports and tests). */
typedef struct {
  int cells;                  /* sampled cells */
  double mean;                /* volume fraction of species a over them */
  double variance;            /* volume-weighted variance of that fraction */
  double variance_segregated; /* mean (1 - mean) */
  double variance_random;     /* random mixture of these sizes */
  double cell;                /* cell side, m */
} tm_dem_lacey_info;

/* The default sample cell side: 3 volume-weighted mean diameters. NAN when
 * n == 0. */
double tm_dem_lacey_cell(int n, const double *xr);
/* Lacey index of species a against the others in cubic cells of side `cell`
 * tiling the box [lo, hi] (one layer through z when the box is less than two
 * cells deep). Volume fractions, volume weights, the mean over the sampled
 * cells and the random-mixture variance for unequal sizes (output.c gives
 * the formula and its source): about 0 when segregated, 1 for a random
 * mixture. Cells with less than a quarter of the fullest cell's solid volume
 * are not sampled. NAN when fewer than two cells are sampled or one
 * component is missing. info may be NULL. */
double tm_dem_lacey_index(int n, const double *xr, const int32_t *species, int a,
                          double cell, const double lo[3], const double hi[3],
                          tm_dem_lacey_info *info);
/* Radial segregation index: (mean distance of the other species from the
 * bed's centroid in x-y - that of species `small`) / mean distance of all.
 * 0 mixed, > 0 when the small ones gather in the core. NAN if one is
 * missing. */
double tm_dem_segregation_index(int n, const double *xr, const int32_t *species, int small);

#endif
