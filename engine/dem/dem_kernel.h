/* Private to engine/dem, no JSON: the layout of the particle system, the
 * inline contact law used by the pair and wall loops (tm_dem_contact in
 * contact.c wraps it for tests), the team rebuild and the step barrier. The
 * scene side (cJSON, the engine's configuration) is tumbler/dem_scene.h. */
#ifndef TUMBLER_DEM_KERNEL_H
#define TUMBLER_DEM_KERNEL_H

#include <math.h>
#include <stdatomic.h>

#include "tumbler/dem.h"

/* Particle data. Packed small records (x,y,z,radius), (v, 1/m), (w, 1/I) so
 * the pair loop gathers one cache line per partner and array. */
struct tm_dem_system {
  int n, cap;
  double *xr;     /* 4n: x, y, z, radius */
  double *vm;     /* 4n: vx, vy, vz, 1/mass (0 while frozen) */
  double *wi;     /* 4n: wx, wy, wz, 1/moment of inertia */
  double *ft;     /* 8n: fx, fy, fz, tx, ty, tz, -, - (last force evaluation) */
  double *mass;   /* n: kg */
  int32_t *species;
  int32_t *tag;   /* persistent id, 0..n-1; survives reordering */
  uint8_t *frozen;/* 1: moves with the container (tm_dem_set_frozen) */
  int8_t *wslot;  /* TM_DEM_WALL_SLOTS n: wall id of each history slot, -1 free */
  double *whist;  /* 3 TM_DEM_WALL_SLOTS n: tangential displacement per slot */
  double *x0;     /* 3n: positions at the last neighbour build */

  /* neighbour list (half list; a pair is stored under its lower tag) */
  int32_t *nb_start; /* n+1 */
  int32_t *nb_j;
  double *nb_s;      /* 3 per pair: tangential displacement history */
  size_t nb_cap;
  int32_t *old_start, *old_tag; /* previous list, for history transfer */
  double *old_s;
  size_t old_cap;
  int32_t *old_of_tag;          /* tag -> index before the last reordering */
  int32_t *index_of_tag;        /* tag -> current index */
  int32_t *old_owner;           /* old list owner tags (during a rebuild) */

  /* the active prefix [0, na): every mobile particle and the frozen ones
   * within reach of one; [na, n) are frozen ones out of reach, which the
   * step does not visit (they turn lazily: passive_turn, dem_sync) */
  int na, na_next, nfrozen, join_scan;
  double passive_turn;  /* rotation not yet applied to [na, n) */
  double omega_last;    /* container angular velocity of the last run */
  double turn_left;     /* rotation allowed before the next rebuild (rad) */
  int32_t *mv_dst;      /* rebuild move list: slot mv_dst[k] <- slot perm[k] */
  int mv_n;
  int32_t *mark, *joiners; /* by tag: rebuild epoch; slots joining the prefix */
  int epoch;
  /* frozen grid, container frame: lab = R(fz_angle) fg_x (neighbor.c) */
  int fg_valid, fg_n[3], fg_npending;
  double fg_lo[3], fg_inv[3], fg_size, fg_rho, fg_rmax, fz_angle;
  size_t fg_cells;
  int32_t *fg_head, *fg_next, *fg_cell; /* next and cell by tag */
  double *fg_x;         /* 3 per tag */
  int32_t *fg_pending;  /* tags frozen since the last rebuild */
  int old_n;                    /* particle count of the previous list */
  /* optional: called at each reordering so a caller can permute arrays of its
   * own (new index k holds what old index perm[k] held) */
  void (*user_perm)(void *user, const int32_t *perm, int n);
  void *user;

  /* cell list */
  int ncell[3], ncells;
  double cell_size;
  int32_t *cell_start; /* ncells + 1 */
  int32_t *cell_of;    /* n */
  int32_t *perm;       /* n */
  unsigned char *scratch; /* reordering buffer, the largest record per particle */

  /* threads: per-thread force buffers over the index span each one writes */
  int nthreads;
  long barrier_spin_ns; /* the step barrier's spin bound, kept across calls */
  double **fbuf;       /* nthreads buffers of 8 cap (buffer 0 is unused) */
  int *span_lo, *span_hi;

  /* counters (team_steps: those taken by a team of nthreads threads) */
  long steps, rebuilds, team_steps;
  long work; /* particle-steps of the force loop (tm_dem_work) */
  double time;
  int need_rebuild;
  size_t bytes; /* memory held (reported per particle) */
};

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

/* Applies the passive particles' pending rotation (neighbor.c). */
void dem_sync(tm_dem_system *s);

/* tm_dem_rebuild for a team: called by every thread of the enclosing parallel
 * region (all must call it), which share its passes; outside a region it runs
 * on the caller. Same result for any team size (neighbor.c). */
tm_status tm_dem_rebuild_team(tm_dem_system *s, const tm_dem_model *m);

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
