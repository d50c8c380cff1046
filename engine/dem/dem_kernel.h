/* Private to engine/dem, no JSON: the layout of the particle system, the
 * inline contact law used by the pair and wall loops (tm_dem_contact in
 * contact.c wraps it for tests), the team rebuild and the step barrier. The
 * scene side (cJSON, the engine's configuration) is tumbler/dem_scene.h. */
#ifndef TUMBLER_DEM_KERNEL_H
#define TUMBLER_DEM_KERNEL_H

#include <math.h>
#include <stdatomic.h>

#include "tumbler/dem.h"

#define DEM_PROFILE_ID TM_DEM_MAX_WALLS /* first slot id of profile features */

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
  int16_t *wslot; /* TM_DEM_WALL_SLOTS n: wall feature of each history slot, -1 free
                     (walls 0.., profile edges DEM_PROFILE_ID + k, vertices + n + k) */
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
  /* step hook (tm_dem_set_step_hook) */
  int (*hook)(void *user, tm_dem_system *s, const tm_dem_model *m, long step);
  void *hook_user;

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

/* Scalar lanes for law_core.h (also the portable batch loop in step.c). */
#define V_ADD(a, b) ((a) + (b))
#define V_SUB(a, b) ((a) - (b))
#define V_MUL(a, b) ((a) * (b))
#define V_DIV(a, b) ((a) / (b))
#define V_SQRT(a) dem_sqrt(a)
#define V_SET1(x) ((double)(x))
#define V_LT(a, b) ((a) < (b))
#define V_GT(a, b) ((a) > (b))
#define V_SELECT(m, a, b) ((m) ? (a) : (b))
#define V_T double

/* The contact law (law_core.h) for one contact. alpha > 0 is the overlap, n
 * the unit normal from i towards j (or the wall), vr the velocity of j's
 * surface minus i's at the contact, s the tangential history (updated).
 * Writes the force on i; returns fn. */
static inline __attribute__((always_inline)) double dem_law(const tm_dem_contact_coef *c, int paper,
                             double rstar_, double mstar_, double alpha_,
                             const double n[3], const double vr[3], double *s,
                             double dt, double f[3]) {
  V_T alpha = alpha_, rstar = rstar_, mstar = mstar_, vdt = dt;
  V_T n0 = n[0], n1 = n[1], n2 = n[2], vr0 = vr[0], vr1 = vr[1], vr2 = vr[2];
  V_T ys = c->ystar, gs = c->gstar, mu = c->mu, dmp = c->damp;
  V_T s0 = s[0], s1 = s[1], s2 = s[2];
#include "law_core.h"
  (void)kt;
  s[0] = s0, s[1] = s1, s[2] = s2;
  f[0] = f0, f[1] = f1, f[2] = f2;
  return fn;
}
#undef V_ADD
#undef V_SUB
#undef V_MUL
#undef V_DIV
#undef V_SQRT
#undef V_SET1
#undef V_LT
#undef V_GT
#undef V_SELECT
#undef V_T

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
