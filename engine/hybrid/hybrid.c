/* The hybrid engine (paper section "Merging Geometrical and Dynamical
 * Approaches", MODEL.md section 4). The bed is a DEM packing filled and
 * settled as the dem engine does; between avalanches it turns with the
 * container as a solid body (only the container angle changes: positions are
 * kept in the container frame). When the measured free surface reaches the
 * dynamic angle, the particles above the static-angle surface that keeps the
 * bed's area (the wedge) and those within boundary_layer diameters below it or
 * below the present surface are released into a small DEM system, with a
 * shell of frozen neighbours as an infinitely massive boundary that turns with
 * the container; the avalanche ends when their kinetic energy relative to the
 * turning container falls below a threshold, and they rejoin the bulk.
 * Without material angles, a short full-DEM tilt test calibrates them. Every
 * call of step() is a bounded unit of work (cancellation between them). */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "tumbler/dem.h"
#include "tumbler/dem_observe.h"
#include "tumbler/dem_scene.h"
#include "tumbler/engine.h"
#include "tumbler/hybrid.h"
#include "tumbler/json.h"
#include "param.h"

/* ---- configuration -------------------------------------------------------- */



/* Default boundary layer (diameters): the paper's back-calculated 6
 * (MODEL.md section 1; its hybrid used 5-10); tests/bench/hybrid/bl.sh is
 * the convergence study that should confirm it. */
#define HY_BL_DEFAULT 6.0
/* Particle-steps per step() call: a few tenths of a second on one core. */
#define HY_BUDGET 1e6
/* Peak bytes per particle: the settling system of the dem engine (900, see
 * engine/dem/dem.c) plus the bed arrays. */
#define HY_BYTES_PER_PARTICLE 1000.0
/* Below this automatic time step (s) the stiffness drives the cost: 1 MPa
 * spheres of 1.5 mm step at 1.1e-5 s, 70 GPa glass at ~1e-7 s. */
#define HY_STIFF_DT 1e-6

typedef struct {
  tm_dem_scene d;
  int has_angles;
  double theta_d, theta_s;    /* rad */
  double bl;                  /* boundary layer, diameters */
  double ke_eps;              /* end: kinetic energy per mass < ke_eps g d */
  double t_min, t_max;        /* avalanche duration bounds, s */
  double max_tilt;            /* calibration: most it turns (rad) */
  /* derived */
  double dv;                  /* number-mean particle diameter */
} hy_cfg;

/* The scalar fields of the hybrid's own blocks, written once (engine/param.h);
 * the dem fields are the dem engine's rows (its set's base). A NAN default is
 * derived by the reader (the avalanche times) or a placeholder (the angles:
 * both or neither, then calibrated). */
enum { P_DYN, P_STAT, P_BL, P_KE, P_TMIN, P_TMAX, P_MAX_TURN, P_COUNT };
static const tm_param hy_params[P_COUNT] = {
    [P_DYN] = TM_PARAM_NUM_ROW("/material/dynamic_angle", NAN, 0, true, 90, true, "deg"),
    [P_STAT] = TM_PARAM_NUM_ROW("/material/static_angle", NAN, 0, false, 90, true, "deg"),
    [P_BL] = TM_PARAM_NUM_ROW("/hybrid/boundary_layer", HY_BL_DEFAULT, 0, false, 1000, false, ""),
    [P_KE] = TM_PARAM_NUM_ROW("/hybrid/ke_threshold", 1e-2, 0, true, 1, false, ""),
    [P_TMIN] = TM_PARAM_NUM_ROW("/hybrid/min_avalanche_time", NAN, 0, false, 1000, false, "s"),
    [P_TMAX] = TM_PARAM_NUM_ROW("/hybrid/max_avalanche_time", NAN, 0, true, 1000, false, "s"),
    [P_MAX_TURN] = TM_PARAM_NUM_ROW("/hybrid/calibration/max_turn", 60, 1, false, 360, false, "deg"),
};
const tm_param_set hy_param_set = {"hybrid", hy_params, P_COUNT, "dem",
                                   "{\"species\": [{\"radius\": 0.001, \"mass_fraction\": 1}]}"};

static tm_status hy_cfg_read(const cJSON *scene, hy_cfg *c, tm_errors *errs) {
  size_t before = errs->count;
  memset(c, 0, sizeof *c);
  tm_status st = tm_dem_scene_read(scene, &c->d, errs);
  if (c->d.nspecies == 0) return TM_EINVAL;
  /* a polygon, baffled or star outline: the measures below take their
   * non-convex path (dem's reader leaves the flag unset) */
  c->d.cross.nonconvex = tm_hybrid_shape_reflex(&c->d.cross);
  int hd = tm_json_has(scene, "/material/dynamic_angle"), hs = tm_json_has(scene, "/material/static_angle");
  if (hd != hs)
    tm_errors_add(errs, hd ? "/material/static_angle" : "/material/dynamic_angle",
                  "give both material angles (degrees), or neither to calibrate "
                  "them from a short full-DEM tilt test of the same bed");
  c->has_angles = hd && hs;
  double ad = tm_param_num(scene, &hy_params[P_DYN], 30, errs);
  double as = tm_param_num(scene, &hy_params[P_STAT], 25, errs);
  if (c->has_angles && !(as < ad))
    tm_errors_add(errs, "/material/static_angle",
                  "is %g; must be below dynamic_angle (%g degrees)", as, ad);
  c->theta_d = ad * M_PI / 180;
  c->theta_s = as * M_PI / 180;
  c->bl = tm_param_num(scene, &hy_params[P_BL], NAN, errs);
  c->ke_eps = tm_param_num(scene, &hy_params[P_KE], NAN, errs);
  /* the diameter unit: the number mean (the paper counts particles) */
  double sn = 0, snd = 0;
  for (int k = 0; k < c->d.nspecies; k++) {
    const tm_dem_species_cfg *s = &c->d.sp[k];
    sn += (double)s->count;
    snd += (double)s->count * 2 * s->radius;
  }
  c->dv = sn > 0 ? snd / sn : 2 * c->d.rmax_all;
  double g = c->d.gravity > 0 ? c->d.gravity : 9.81;
  double tmin_def = 4 * sqrt(c->dv / g), tmax_def = 20 * sqrt(2 * c->d.radius / g);
  if (tmax_def < 2 * tmin_def) tmax_def = 2 * tmin_def;
  c->t_min = tm_param_num(scene, &hy_params[P_TMIN], tmin_def, errs);
  c->t_max = tm_param_num(scene, &hy_params[P_TMAX], tmax_def, errs);
  if (c->t_max < c->t_min)
    tm_errors_add(errs, "/hybrid/max_avalanche_time",
                  "is %g s; must be at least min_avalanche_time (%g s)", c->t_max, c->t_min);
  c->max_tilt = tm_param_num(scene, &hy_params[P_MAX_TURN], NAN, errs) * M_PI / 180;
  /* initial.layout is dem's (the reader above checks it) */
  if (st != TM_OK || errs->count > before) return TM_EINVAL;
  return TM_OK;
}

/* ---- state ---------------------------------------------------------------- */

enum { PH_SETTLE, PH_CAL, PH_TURN, PH_AVAL, PH_DONE };
/* calibration: rigid pre-tilt, and the least rate it turns at (3 rpm: still
 * the avalanching regime of the drums here, Froude number ~1e-4) */
#define CAL_PRETILT (15 * M_PI / 180)
#define CAL_OMEGA (2 * M_PI * 3.0 / 60)

typedef struct {
  hy_cfg c;
  tm_dem_model m0;     /* template model (walls, coefficients, dt) */
  tm_dem_model m;      /* model of the running DEM system */
  tm_dem_system *s;    /* running DEM system (settle, probe, avalanche), or NULL */
  gsl_rng *rng;
  int phase;
  int sense;           /* +1 ccw, -1 cw */
  double omega;        /* signed rad/s */
  /* the bed, container frame, by particle id (the settle system's tag) */
  int n;
  double *xr;          /* 4n */
  int32_t *sp;
  uint8_t *cls;
  int32_t *bed_of;     /* DEM system tag -> bed id */
  double *lab;         /* lab-frame buffer (only with outputs needing it) */
  double area;         /* bed area of the cross-section (m^2) */
  double theta;        /* container angle, signed rad */
  double alpha_end;    /* |theta| at the end */
  double trigger;      /* |theta| of the next avalanche */
  double beta_before;  /* measured inclination at the trigger */
  double beta_last;    /* after the last avalanche (or settling) */
  /* settling */
  tm_dem_settle settle;
  long settle_steps;
  long work_seen;      /* tm_dem_work of the running system already counted */
  int settled;
  double fill_level, fill_mass;
  /* DEM run in progress */
  long run_steps;
  double run_time, ke_peak;
  int n_mob, n_shell;
  /* calibration */
  double cal_angle;    /* container angle at its start */
  int cal_state, cal_found;
  double cal_max, cal_min;
  double cal_theta_d, cal_theta_s;
  long cal_psteps;
  double cal_seconds;
  /* per avalanche (emitted by observe) */
  int aval_due;
  double aval_rev, aval_frac, aval_shell, aval_steps, aval_wedge, aval_time;
  long avalanches, cut, clamped;
  double frac_sum, frac_max, shell_sum, wedge_sum;
  int wedge_n;
  /* observations */
  double obs_every;    /* radians between observation points */
  int obs_next, obs_due, snap_due[TM_DEM_MAX_SNAP], snap_done[TM_DEM_MAX_SNAP];
  tm_dem_observer *obs; /* the series and snapshots (shared with dem) */
  /* the guard: bulk particles (not in the running system) binned in the
   * container frame, so that a mobile particle that works its way through the
   * shell meets them as frozen neighbours instead of empty space */
  int32_t *bg_head, *bg_next;
  int bg_n;            /* cells per side */
  double bg_lo, bg_inv, bg_gap; /* grid origin, 1/cell size, join distance beyond contact */
  long guard_steps;    /* steps the next chunk may run before the guard looks again */
  long joins, joins_aval;
  /* cost */
  long steps_total;
  double psteps_total, psteps_settle, psteps_rot;
  double step_wall, rot_wall, rot_cpu; /* rot_cpu: process CPU s while turning */
  double bytes_sys_max;
} hy_state;

/* ---- helpers -------------------------------------------------------------- */

/* TUMBLER_HYBRID_TRACE: 1 = a line per avalanche, 2 = also its kinetic energy */
static int hy_trace(void) {
  const char *e = getenv("TUMBLER_HYBRID_TRACE");
  return e ? atoi(e) : 0;
}

static double rot_x(double c, double s, const double *p) { return c * p[0] - s * p[1]; }
static double rot_y(double c, double s, const double *p) { return s * p[0] + c * p[1]; }

static double col_width(const hy_cfg *c) {
  double w = 2 * c->dv;
  return w > 2 * c->d.rmax_all ? w : 2 * c->d.rmax_all;
}

/* Non-convex outlines: the free surface from the column tops, outliers
 * dropped (a pocket's contents carried above the surface, or a void under
 * the surface, move the bed's centroid by degrees where a straight cut of
 * the outline has them full). */
static double nc_reject(const hy_cfg *c) { return 1.5 * col_width(c); }

static double measure_incl(const hy_state *st) {
  if (st->c.d.cross.nonconvex)
    return tm_hybrid_surface_fit_robust(st->n, st->xr, st->theta, st->sense, col_width(&st->c),
                                        nc_reject(&st->c), NULL);
  return tm_hybrid_surface_centroid(&st->c.d.cross, st->area, st->n, st->xr, st->theta,
                                    st->sense);
}

/* ---- the guard -----------------------------------------------------------
 * The shell is a few particles thick, and a small particle can work its way
 * through it (between large frozen ones, along the flat end walls of a slab).
 * Beyond the shell the bulk is not in the DEM system, so such a particle would
 * fall through empty space and come to rest inside bulk particles; the next
 * avalanche that holds both blows up (3:1 Figure 18 bed, f = 0.4, avalanche
 * 11). The guard bins the bulk in the container frame at the start of each
 * avalanche and, between chunks of steps, enters as frozen every bulk
 * particle within contact + skin + gap of a mobile one, the chunk kept short
 * enough that no mobile particle moves by more than the gap relative to the
 * container. */

static void guard_free(hy_state *st) {
  free(st->bg_head);
  free(st->bg_next);
  st->bg_head = st->bg_next = NULL;
}

static int guard_cell(const hy_state *st, double v) {
  int q = (int)((v - st->bg_lo) * st->bg_inv);
  return q < 0 ? 0 : q >= st->bg_n ? st->bg_n - 1 : q;
}

/* Bins the bulk (cls BULK) in the container frame; none: no guard. */
static tm_status guard_build(hy_state *st) {
  guard_free(st);
  const hy_cfg *c = &st->c;
  st->bg_gap = c->d.rmax_all + c->d.skin;
  st->guard_steps = LONG_MAX;
  st->joins_aval = 0;
  double half = 0;
  int nb = 0;
  for (int i = 0; i < st->n; i++)
    if (st->cls[i] == TM_HYBRID_BULK) {
      nb++;
      half = fmax(half, fmax(fabs(st->xr[4 * i]), fabs(st->xr[4 * i + 1])));
    }
  if (nb == 0) return TM_OK;
  double cell = 3 * c->d.rmax_all + 2 * c->d.skin;
  half += cell;
  int m = (int)ceil(2 * half / cell);
  if ((double)m * m > 2.0 * nb + 4096) m = (int)sqrt(2.0 * nb + 4096);
  if (m < 1) m = 1;
  st->bg_n = m;
  st->bg_lo = -half;
  st->bg_inv = m / (2 * half);
  st->bg_head = malloc(sizeof(int32_t) * (size_t)m * (size_t)m);
  st->bg_next = malloc(sizeof(int32_t) * (size_t)st->n);
  if (!st->bg_head || !st->bg_next) {
    guard_free(st);
    return TM_ENOMEM;
  }
  memset(st->bg_head, 0xff, sizeof(int32_t) * (size_t)m * (size_t)m);
  for (int i = 0; i < st->n; i++) {
    if (st->cls[i] != TM_HYBRID_BULK) continue;
    int q = guard_cell(st, st->xr[4 * i + 1]) * m + guard_cell(st, st->xr[4 * i]);
    st->bg_next[i] = st->bg_head[q];
    st->bg_head[q] = i;
  }
  return TM_OK;
}

/* Enters bulk particle j into the running system, frozen, at its place in the
 * turning container. */
static tm_status guard_join(hy_state *st, int j, double ca, double sa) {
  const hy_cfg *c = &st->c;
  tm_dem_system *s = st->s;
  if (tm_dem_count(s) >= tm_dem_capacity(s)) return TM_EUNSTABLE;
  const double *p = st->xr + 4 * j;
  double x = rot_x(ca, sa, p), y = rot_y(ca, sa, p), w = st->m.omega;
  int k = tm_dem_add(s, x, y, p[2], p[3], c->d.sp[st->sp[j]].mat.density, st->sp[j]);
  if (k < 0) return TM_EINTERNAL;
  st->bed_of[k] = j;
  tm_dem_set_velocity(s, k, -w * y, w * x, 0);
  tm_dem_set_spin(s, k, 0, 0, w);
  tm_dem_set_frozen(s, k, 1);
  st->cls[j] = TM_HYBRID_SHELL;
  st->joins++;
  st->joins_aval++;
  return TM_OK;
}

/* Joins the bulk particles a mobile one may reach within the next chunk and
 * sets how many steps that chunk may have. */
static tm_status guard_check(hy_state *st, tm_errors *errs) {
  if (!st->bg_head) return TM_OK;
  const hy_cfg *c = &st->c;
  tm_dem_system *s = st->s;
  const double *X = tm_dem_positions(s), *V = tm_dem_velocities(s);
  const uint8_t *F = tm_dem_frozen_flags(s);
  double ca = cos(st->m.angle), sa = sin(st->m.angle), w = st->m.omega;
  double vmax = 0, rb = c->d.rmax_all + c->d.skin + st->bg_gap;
  for (int k = 0, n0 = tm_dem_count(s); k < n0; k++) {
    if (F[k]) continue;
    const double *p = X + 4 * k, *v = V + 4 * k;
    double vx = v[0] + w * p[1], vy = v[1] - w * p[0]; /* relative to the container */
    double sp = sqrt(vx * vx + vy * vy + v[2] * v[2]);
    if (sp > vmax) vmax = sp;
    double x = ca * p[0] + sa * p[1], y = -sa * p[0] + ca * p[1]; /* container frame */
    double reach = p[3] + rb;
    int x0 = guard_cell(st, x - reach), x1 = guard_cell(st, x + reach);
    int y0 = guard_cell(st, y - reach), y1 = guard_cell(st, y + reach);
    for (int b = y0; b <= y1; b++)
      for (int a = x0; a <= x1; a++)
        for (int j = st->bg_head[b * st->bg_n + a]; j >= 0; j = st->bg_next[j]) {
          if (st->cls[j] != TM_HYBRID_BULK) continue; /* joined already */
          const double *q = st->xr + 4 * j;
          double dx = q[0] - x, dy = q[1] - y, dz = q[2] - p[2];
          double rc = p[3] + q[3] + c->d.skin + st->bg_gap;
          if (dx * dx + dy * dy + dz * dz >= rc * rc) continue;
          tm_status r = guard_join(st, j, ca, sa);
          if (r == TM_EUNSTABLE) {
            tm_errors_add(errs, "/hybrid/boundary_layer",
                          "more than %d bulk particles were reached by flowing ones in one "
                          "avalanche (the frozen shell does not hold them): raise "
                          "hybrid.boundary_layer",
                          tm_dem_capacity(s) - st->n_mob - st->n_shell);
            return TM_EUNSTABLE;
          }
          if (r != TM_OK) return r;
          X = tm_dem_positions(s); /* same arrays; re-read after the add */
        }
  }
  double dt = st->m.dt;
  st->guard_steps = vmax > 0 ? (long)fmax(1, floor(st->bg_gap / (vmax * dt))) : LONG_MAX;
  return TM_OK;
}

/* Builds the DEM system of the particles with cls >= TM_HYBRID_SHELL (shell
 * frozen) at container angle theta, moving with the container; room for the
 * guard's joins (at most the bulk, at least 256, up to the system's size). */
static tm_status build_system(hy_state *st, const double *src, int count) {
  const hy_cfg *c = &st->c;
  tm_dem_destroy(st->s);
  int bulk = st->n - count, extra = count > 256 ? count : 256;
  if (extra > bulk) extra = bulk;
  if (st->phase != PH_AVAL) extra = 0;
  st->s = tm_dem_create(count + extra > 0 ? count + extra : 1, 0);
  if (!st->s) return TM_ENOMEM;
  double ca = cos(st->theta), sa = sin(st->theta);
  double w = st->omega;
  for (int i = 0; i < st->n; i++) {
    if (st->cls[i] < TM_HYBRID_SHELL) continue;
    const double *p = src + 4 * i;
    double x = rot_x(ca, sa, p), y = rot_y(ca, sa, p);
    int k = tm_dem_add(st->s, x, y, p[2], p[3], c->d.sp[st->sp[i]].mat.density, st->sp[i]);
    if (k < 0) return TM_EINTERNAL;
    st->bed_of[k] = i;
    /* at the solid-body velocity of the turning bed */
    tm_dem_set_velocity(st->s, k, -w * y, w * x, 0);
    tm_dem_set_spin(st->s, k, 0, 0, w);
    if (st->cls[i] == TM_HYBRID_SHELL) tm_dem_set_frozen(st->s, k, 1);
  }
  st->m = st->m0;
  st->work_seen = 0;
  st->m.angle = st->theta;
  st->m.omega = st->omega;
  double b;
  st->run_steps = 0;
  st->run_time = 0;
  st->ke_peak = 0;
  tm_status r = tm_dem_forces(st->s, &st->m);
  b = tm_dem_bytes_per_particle(st->s) * tm_dem_count(st->s);
  if (b > st->bytes_sys_max) st->bytes_sys_max = b;
  return r;
}

/* Kinetic energy per unit mass of the mobile particles relative to the
 * turning container (J/kg). */
static double ke_rel(const tm_dem_system *s, double w) {
  double e = 0, mass = 0;
  const double *X = tm_dem_positions(s), *V = tm_dem_velocities(s), *W = tm_dem_spins(s);
  const double *M = tm_dem_masses(s);
  const uint8_t *F = tm_dem_frozen_flags(s);
  for (int i = 0, n = tm_dem_count(s); i < n; i++) {
    if (F[i]) continue;
    const double *p = X + 4 * i, *v = V + 4 * i, *o = W + 4 * i;
    double vx = v[0] + w * p[1], vy = v[1] - w * p[0], vz = v[2];
    double m = M[i], I = 1.0 / o[3];
    double oz = o[2] - w;
    e += 0.5 * m * (vx * vx + vy * vy + vz * vz) + 0.5 * I * (o[0] * o[0] + o[1] * o[1] + oz * oz);
    mass += m;
  }
  return mass > 0 ? e / mass : 0;
}

/* Runs up to `budget` steps of the DEM system in chunks of `check` steps,
 * stopping early when done(st) says so after a chunk. The container stops
 * turning when it reaches alpha_end. Returns TM_OK or the failure. */
static tm_status run_dem(hy_state *st, long budget, long check, int (*done)(hy_state *),
                        int *finished, tm_errors *errs) {
  long left = budget;
  *finished = 0;
  while (left > 0) {
    long n = check < left ? check : left;
    if (st->phase == PH_AVAL && st->bg_head) {
      tm_status g = guard_check(st, errs);
      if (g != TM_OK) return g;
      if (st->guard_steps < n) n = st->guard_steps;
    }
    if (st->m.omega != 0) {
      double rem = st->alpha_end - st->sense * st->m.angle;
      long to_end = (long)ceil(rem / (fabs(st->m.omega) * st->m.dt) - 1e-9);
      if (to_end <= 0) {
        st->m.omega = 0;
      } else if (to_end < n) {
        n = to_end;
      }
    }
    char why[320] = "";
    double t0 = tm_clock_wall();
    if (st->work_seen == 0) st->work_seen = tm_dem_work(st->s);
    tm_status r = tm_dem_run(st->s, &st->m, n, why, sizeof why);
    double wt = tm_clock_wall() - t0;
    st->step_wall += wt;
    long w1 = tm_dem_work(st->s);
    double ps = (double)(w1 - st->work_seen);
    st->work_seen = w1;
    st->psteps_total += ps;
    if (st->phase == PH_AVAL) st->psteps_rot += ps;
    if (st->phase == PH_SETTLE) st->psteps_settle += ps;
    if (st->phase == PH_CAL) st->cal_psteps += (long)ps;
    st->steps_total += n;
    st->run_steps += n;
    st->run_time += n * st->m.dt;
    if (r != TM_OK) {
      tm_errors_add(errs, "", "%s", why[0] ? why : tm_status_message(r));
      return r;
    }
    left -= n;
    if (done && done(st)) {
      *finished = 1;
      return TM_OK;
    }
  }
  return TM_OK;
}

static long budget_steps(const hy_state *st) {
  int n = st->s ? tm_dem_count(st->s) : 1;
  long b = (long)(HY_BUDGET / (n > 0 ? n : 1));
  return b < 1 ? 1 : b;
}

static long check_steps(const hy_state *st) {
  long k = (long)ceil(0.002 / st->c.d.dt);
  return k < 1 ? 1 : k;
}

/* End of an avalanche (or of the calibration's): settled relative to the
 * container after the minimum time, or cut at the maximum. */
static int aval_done(hy_state *st) {
  double e = ke_rel(st->s, st->m.omega);
  if (e > st->ke_peak) st->ke_peak = e;
  double g = st->c.d.gravity > 0 ? st->c.d.gravity : 9.81;
  if (st->phase == PH_AVAL && hy_trace() > 1)
    fprintf(stderr, "hybrid:   t %.4f ke %.3g\n", st->run_time, e);
  if (st->run_time >= st->c.t_min && e < st->c.ke_eps * g * st->c.dv) return 1;
  return st->run_time >= st->c.t_max;
}

/* Copies the mobile particles of the DEM system back into the bed (container
 * frame at the system's angle). */
static void write_back(hy_state *st) {
  double ca = cos(-st->m.angle), sa = sin(-st->m.angle);
  const tm_dem_system *s = st->s;
  const double *X = tm_dem_positions(s);
  const int32_t *T = tm_dem_tags(s);
  const uint8_t *F = tm_dem_frozen_flags(s);
  for (int k = 0, n = tm_dem_count(s); k < n; k++) {
    if (F[k]) continue;
    int i = st->bed_of[T[k]];
    const double *p = X + 4 * k;
    st->xr[4 * i] = rot_x(ca, sa, p);
    st->xr[4 * i + 1] = rot_y(ca, sa, p);
    st->xr[4 * i + 2] = p[2];
  }
}

/* ---- engine ops ------------------------------------------------------------ */

static const char *const OUTPUTS[] = {"lacey", "segregation", "repose_angle",
                                      "kinetic_energy", "snapshots", "vtk",
                                      "core", "interface_angle", NULL};

static cJSON *describe(void) {
  cJSON *d = cJSON_CreateObject();
  cJSON_AddStringToObject(d, "schema", "engines/hybrid.schema.json");
  cJSON *o = cJSON_AddArrayToObject(d, "outputs");
  for (int i = 0; OUTPUTS[i]; i++) cJSON_AddItemToArray(o, cJSON_CreateString(OUTPUTS[i]));
  cJSON *s = cJSON_AddArrayToObject(d, "containers");
  cJSON_AddItemToArray(s, cJSON_CreateString("cylinder"));
  cJSON_AddItemToArray(s, cJSON_CreateString("regular_polygon"));
  cJSON_AddItemToArray(s, cJSON_CreateString("slab"));
  /* non-convex: dem's outlines (and baffles on the three above) */
  cJSON_AddItemToArray(s, cJSON_CreateString("polygon"));
  cJSON_AddItemToArray(s, cJSON_CreateString("bent_star"));
  cJSON_AddBoolToObject(d, "baffles", 1);
  cJSON_AddStringToObject(d, "method",
                          "geometry turns the bed as a solid body and finds the avalanching "
                          "wedge; DEM (the dem engine's kernels) runs only the wedge plus a "
                          "boundary layer, with frozen neighbours as a moving boundary");
  cJSON_AddNumberToObject(d, "boundary_layer_default", HY_BL_DEFAULT);
  return d;
}

static tm_status validate(const cJSON *scene, tm_errors *errs) {
  hy_cfg *c = malloc(sizeof *c);
  if (!c) return TM_ENOMEM;
  tm_status st = hy_cfg_read(scene, c, errs);
  if (st == TM_OK) st = tm_dem_scene_fits(&c->d, errs); /* dem's fill refuses it later */
  free(c);
  return st;
}

/* The geometric mobile fraction at the default orientation (used by the
 * estimate): wedge + boundary layer + shell over the bed. */
static void geo_fractions(const hy_cfg *c, double *mob, double *shell) {
  const tm_shape *sh = &c->d.cross;
  double level = c->d.fill_kind == TM_DEM_FILL_MASS ? tm_fill_level(sh, c->d.fill_value)
                 : c->d.fill_kind == TM_DEM_FILL_LEVEL ? c->d.fill_value : 0.4;
  double h = sh->ymin + level * (sh->ymax - sh->ymin);
  double A = tm_shape_area_below(sh, M_PI / 2, h);
  double td = c->has_angles ? c->theta_d : 30 * M_PI / 180;
  double ts = c->has_angles ? c->theta_s : 24 * M_PI / 180;
  tm_hybrid_line ld = tm_hybrid_surface_line(sh, td, 1, td, A);
  tm_hybrid_line ls = tm_hybrid_surface_line(sh, td, 1, ts, A);
  double depth = c->bl * c->dv, reach = 2.5 * c->d.rmax_all + c->d.skin;
  double am = tm_hybrid_mobile_area(sh, &ld, &ls, depth);
  double ar = tm_hybrid_mobile_area(sh, &ld, &ls, depth + reach);
  *mob = A > 0 ? fmin(1, am / A) : 1;
  *shell = A > 0 ? fmin(1, (ar - am) / A) : 0;
}

static tm_status estimate(const cJSON *scene, tm_estimate *est) {
  hy_cfg *c = malloc(sizeof *c);
  if (!c) return TM_ENOMEM;
  tm_errors e = {0};
  tm_status st = hy_cfg_read(scene, c, &e);
  tm_errors_free(&e);
  if (st == TM_OK) {
    double N = (double)c->d.n, dt = c->d.dt;
    double settle = c->d.settle_max_time / dt;
    double wcal = fmax(2 * M_PI * c->d.rpm / 60, CAL_OMEGA);
    double cal = c->has_angles ? 0 : (fmax(c->theta_d - CAL_PRETILT, 0) / wcal + c->t_max) / dt;
    double delta = c->has_angles ? c->theta_d - c->theta_s : 6 * M_PI / 180;
    double navals = c->d.revolutions * 2 * M_PI / delta;
    double mob, shell;
    geo_fractions(c, &mob, &shell);
    /* an avalanche lasts a few times the free-fall time across the drum:
     * 0.40 s mean = 4.4 sqrt(2R/g) over a revolution of the R = 4 cm,
     * f = 0.6 bench (tests/bench/README.md, hybrid), at least 5 t_min */
    double g = c->d.gravity > 0 ? c->d.gravity : 9.81;
    double per = fmin(c->t_max, fmax(5 * c->t_min, 4.4 * sqrt(2 * c->d.radius / g))) / dt;
    double psteps = N * (settle + cal) + navals * per * N * (mob + shell);
    est->elements = N;
    est->steps = settle + cal + navals * per;
    est->bytes = HY_BYTES_PER_PARTICLE * N + 1e6;
    est->seconds = psteps / 5e6;
    snprintf(est->driver, sizeof est->driver, "%s", c->d.by_count ? "/species" : "/fill/level");
    /* a stiff material (glass: Y = 70 GPa, dt near 1e-7 s) makes the time
     * step, not the particle count, the cost: name the stiffest species'
     * modulus, the field to change (dt falls as Y^-0.4 to Y^-0.5: the Hertz
     * contact and Rayleigh times) */
    if (c->d.dt_auto && c->d.dt < HY_STIFF_DT) {
      int k = 0;
      for (int q = 1; q < c->d.nspecies; q++)
        if (c->d.sp[q].mat.youngs > c->d.sp[k].mat.youngs) k = q;
      snprintf(est->driver, sizeof est->driver, "/species/%d/youngs_modulus", k);
    }
    snprintf(est->driver_steps, sizeof est->driver_steps, "%s",
             c->has_angles ? "/rotation/revolutions" : "/material");
  }
  free(c);
  return st;
}

static void destroy(void *p) {
  hy_state *st = p;
  if (!st) return;
  tm_dem_destroy(st->s);
  if (st->rng) gsl_rng_free(st->rng);
  free(st->xr);
  free(st->sp);
  free(st->cls);
  free(st->bed_of);
  free(st->lab);
  guard_free(st);
  tm_dem_observer_destroy(st->obs);
  free(st);
}

static double obs_ke(void *p);
static double obs_repose(void *p);

static tm_status init(const cJSON *scene, void **out, tm_errors *errs) {
  hy_state *st = calloc(1, sizeof *st);
  *out = st;
  if (!st) return TM_ENOMEM;
  tm_status r = hy_cfg_read(scene, &st->c, errs);
  if (r != TM_OK) return r;
  const tm_dem_scene *d = &st->c.d;
  st->rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!st->rng) return TM_ENOMEM;
  gsl_rng_set(st->rng, (unsigned long)d->seed);
  st->n = (int)d->n;
  size_t n = (size_t)(st->n > 0 ? st->n : 1);
  st->xr = malloc(sizeof(double) * 4 * n);
  st->sp = malloc(sizeof(int32_t) * n);
  st->cls = malloc(n);
  st->bed_of = malloc(sizeof(int32_t) * n);
  if (!st->xr || !st->sp || !st->cls || !st->bed_of) return TM_ENOMEM;
  if (d->out_lacey || d->out_repose || d->out_snap || d->out_vtk || d->out_core || d->out_iface) {
    st->lab = malloc(sizeof(double) * 4 * n);
    if (!st->lab) return TM_ENOMEM;
  }
  for (size_t i = 0; i < n; i++) st->bed_of[i] = (int32_t)i;
  st->sense = d->ccw ? 1 : -1;
  st->omega = st->sense * 2 * M_PI * d->rpm / 60;
  st->alpha_end = d->revolutions * 2 * M_PI;
  st->obs_every = st->alpha_end / d->series_points;
  tm_dem_observer_hooks h = {.kinetic_energy = obs_ke, .repose_deg = obs_repose};
  st->obs = tm_dem_observer_create(d, "hybrid", &h);
  if (!st->obs) return TM_ENOMEM;
  st->phase = PH_SETTLE;
  return TM_OK;
}

/* After settling: the bed arrays, fill, layout, area and first trigger. */
static tm_status settle_finish(hy_state *st) {
  const hy_cfg *c = &st->c;
  const tm_dem_system *s = st->s;
  double h = tm_dem_scene_surface_height(&c->d, s);
  st->fill_level = st->settle.fill_level;
  st->fill_mass = st->settle.fill_mass;
  st->settled = st->settle.settled;
  st->settle_steps = st->settle.steps;
  const double *X = tm_dem_positions(s);
  const int32_t *T = tm_dem_tags(s), *S = tm_dem_species(s);
  for (int k = 0, n = tm_dem_count(s); k < n; k++) {
    int i = T[k];
    memcpy(st->xr + 4 * i, X + 4 * k, 4 * sizeof(double));
    st->sp[i] = S[k];
  }
  tm_dem_destroy(st->s);
  st->s = NULL;
  /* initial.layout: the dem engine's recolouring of the same settled bed */
  tm_status lr = tm_dem_scene_layout(&c->d, st->n, st->xr, st->sp);
  if (lr != TM_OK) return lr;
  tm_hybrid_line l;
  double b = tm_hybrid_surface_fit(st->n, st->xr, 0, st->sense, col_width(c), &l);
  double rv = 0.5 * c->dv;
  st->area = isfinite(b) ? tm_shape_area_below(&c->d.cross, l.phi, l.c - rv)
                         : tm_shape_area_below(&c->d.cross, M_PI / 2, h - rv);
  st->beta_last = isfinite(b) ? b : 0;
  st->theta = 0;
  return TM_OK;
}

static void next_trigger(hy_state *st) {
  const hy_cfg *c = &st->c;
  double delta = c->theta_d - c->theta_s;
  double dmin = fmax(0.25 * delta, 0.5 * M_PI / 180);
  double b = st->beta_last;
  double turn = isfinite(b) ? c->theta_d - b : delta;
  if (turn < dmin) {
    turn = dmin;
    st->clamped++;
  }
  st->trigger = st->sense * st->theta + turn;
}

/* The running system's bed in the container frame (malloc'd, by bed id). */
static double *system_bed(const hy_state *st) {
  const tm_dem_system *s = st->s;
  double *b = malloc(sizeof(double) * 4 * (size_t)(st->n > 0 ? st->n : 1));
  if (!b) return NULL;
  double ca = cos(st->m.angle), sa = sin(st->m.angle);
  const double *X = tm_dem_positions(s);
  const int32_t *T = tm_dem_tags(s);
  for (int k = 0, n = tm_dem_count(s); k < n; k++) {
    const double *q = X + 4 * k;
    double *p = b + 4 * st->bed_of[T[k]];
    p[0] = ca * q[0] + sa * q[1];
    p[1] = -sa * q[0] + ca * q[1];
    p[2] = q[2];
    p[3] = q[3];
  }
  return b;
}

/* The surface inclination of the running (calibration) system. */
static double system_incl(const hy_state *st) {
  double *b = system_bed(st);
  if (!b) return NAN;
  double r = st->c.d.cross.nonconvex
                 ? tm_hybrid_surface_fit_robust(st->n, b, st->m.angle, st->sense,
                                                col_width(&st->c), nc_reject(&st->c), NULL)
                 : tm_hybrid_surface_centroid(&st->c.d.cross, st->area, st->n, b, st->m.angle,
                                              st->sense);
  free(b);
  return r;
}

static double revs_now(const hy_state *st) { return st->sense * st->theta / (2 * M_PI); }

/* Marks observation and snapshot points passed at |theta| = a. */
static void mark_events(hy_state *st, double a) {
  while (st->obs_next <= st->c.d.series_points && st->obs_next * st->obs_every <= a + 1e-12) {
    st->obs_due = 1;
    st->obs_next++;
  }
  for (int k = 0; k < st->c.d.nsnap; k++)
    if (!st->snap_done[k] && st->c.d.snap_rev[k] * 2 * M_PI <= a + 1e-12) st->snap_due[k] = 1;
}

/* The next point the rigid turn must stop at after |theta| = a. */
static double next_event(const hy_state *st, double a) {
  double e = st->alpha_end;
  double o = st->obs_next * st->obs_every;
  if (o > a + 1e-12 && o < e) e = o;
  for (int k = 0; k < st->c.d.nsnap; k++) {
    double q = st->c.d.snap_rev[k] * 2 * M_PI;
    if (!st->snap_done[k] && q > a + 1e-12 && q < e) e = q;
  }
  return e;
}

static tm_status aval_start(hy_state *st) {
  const hy_cfg *c = &st->c;
  const tm_shape *sh = &c->d.cross;
  st->beta_before = measure_incl(st);
  tm_hybrid_line ld = tm_hybrid_surface_line(sh, st->theta, st->sense, c->theta_d, st->area);
  tm_hybrid_line ls = tm_hybrid_surface_line(sh, st->theta, st->sense, c->theta_s, st->area);
  tm_hybrid_line lf;
  if (sh->nonconvex && isfinite(tm_hybrid_surface_fit_robust(st->n, st->xr, st->theta, st->sense,
                                                             col_width(c), nc_reject(c), &lf))) {
    /* the measured surface (half a diameter below the tops) and the static
     * one that keeps the outline's area below it: pockets that hold more or
     * less than a straight cut says do not shift the split */
    lf.c -= 0.5 * c->dv;
    ld = lf;
    ls = tm_hybrid_surface_line(sh, st->theta, st->sense, c->theta_s,
                                tm_shape_area_below(sh, lf.phi, lf.c));
  }
  double depth = c->bl * c->dv, reach = 2.5 * c->d.rmax_all + c->d.skin;
  st->n_mob = tm_hybrid_classify(st->n, st->xr, &ld, &ls, depth, reach, st->cls, &st->n_shell);
  st->aval_rev = revs_now(st);
  if (st->n_mob == 0) return TM_OK;
  st->phase = PH_AVAL;
  tm_status r = guard_build(st);
  if (r != TM_OK) return r;
  return build_system(st, st->xr, st->n_mob + st->n_shell);
}

static void aval_end(hy_state *st) {
  write_back(st);
  st->theta = st->m.angle;
  double frac = st->n > 0 ? (double)st->n_mob / st->n : 0;
  double shell = st->n > 0 ? (double)st->n_shell / st->n : 0;
  st->avalanches++;
  st->frac_sum += frac;
  st->shell_sum += shell;
  if (frac > st->frac_max) st->frac_max = frac;
  if (st->run_time >= st->c.t_max) st->cut++;
  st->beta_last = measure_incl(st);
  st->aval_due = 1;
  st->aval_frac = frac;
  st->aval_shell = shell;
  st->aval_steps = (double)st->run_steps;
  st->aval_time = st->run_time;
  st->aval_wedge = (st->beta_before - st->beta_last) * 180 / M_PI;
  if (isfinite(st->aval_wedge)) st->wedge_sum += st->aval_wedge, st->wedge_n++;
  /* calibrated angles keep learning from the avalanches that flowed (a
   * surface drop of a degree or more): the first avalanche of a freshly
   * settled bed comes early */
  if (!st->c.has_angles && isfinite(st->aval_wedge) && st->aval_wedge >= 1.0 &&
      isfinite(st->beta_before) && isfinite(st->beta_last)) {
    st->c.theta_d = 0.5 * (st->c.theta_d + st->beta_before);
    st->c.theta_s = 0.5 * (st->c.theta_s + st->beta_last);
    if (st->c.theta_s > st->c.theta_d - 0.5 * M_PI / 180)
      st->c.theta_s = st->c.theta_d - 0.5 * M_PI / 180;
  }
  if (hy_trace())
    fprintf(stderr, "hybrid: avalanche %ld at rev %.4f: mobile %d shell %d of %d, %ld steps "
            "(%.3f s), peak ke %.3g J/kg, surface %.2f -> %.2f deg\n",
            st->avalanches, st->aval_rev, st->n_mob, st->n_shell, st->n, st->run_steps,
            st->run_time, st->ke_peak, st->beta_before * 180 / M_PI, st->beta_last * 180 / M_PI);
  if (hy_trace() && st->joins_aval)
    fprintf(stderr, "hybrid:   the guard entered %ld bulk particles (frozen)\n", st->joins_aval);
  /* joined bulk particles never moved in the container frame: back to bulk */
  for (int i = 0; i < st->n; i++)
    if (st->cls[i] == TM_HYBRID_SHELL) st->cls[i] = TM_HYBRID_BULK;
  guard_free(st);
  tm_dem_destroy(st->s);
  st->s = NULL;
  st->phase = PH_TURN;
  mark_events(st, st->sense * st->theta);
  next_trigger(st);
}

static tm_status step_inner(hy_state *st, double *progress, bool *done, tm_errors *errs);

/* The rotation's wall time counts everything after the calibration: rigid
 * turns, the split, building the DEM systems, the avalanches. */
static tm_status step(void *p, double *progress, bool *done, tm_errors *errs) {
  hy_state *st = p;
  int rot = st->phase == PH_TURN || st->phase == PH_AVAL;
  double t0 = tm_clock_wall(), c0 = tm_clock_cpu();
  tm_status r = step_inner(st, progress, done, errs);
  if (rot) st->rot_wall += tm_clock_wall() - t0, st->rot_cpu += tm_clock_cpu() - c0;
  return r;
}

static tm_status step_inner(hy_state *st, double *progress, bool *done, tm_errors *errs) {
  const hy_cfg *c = &st->c;
  const tm_dem_scene *d = &c->d;
  int fin = 0;
  tm_status r = TM_OK;
  tm_status rs;
  switch (st->phase) {
  case PH_SETTLE: {
    if (!st->s) {
      /* the first unit: fill as the dem engine does (same placement, same
       * generator); a step of its own so a cancel need not wait for it */
      tm_status br = tm_dem_scene_build(d, 0, st->rng, &st->m0, &st->s, errs);
      if (br != TM_OK) return br;
      st->m = st->m0;
      st->bytes_sys_max = tm_dem_bytes_per_particle(st->s) * tm_dem_count(st->s);
      *progress = 0;
      return TM_OK;
    }
    /* the dem engine's settling, in bounded units */
    char why[320] = "";
    double t0 = tm_clock_wall();
    long w0 = tm_dem_work(st->s), s0 = st->settle.steps;
    tm_status sr = tm_dem_scene_settle_step(d, st->s, &st->m, &st->settle, (long)HY_BUDGET, why,
                                            sizeof why);
    st->step_wall += tm_clock_wall() - t0;
    double ps = (double)(tm_dem_work(st->s) - w0);
    st->psteps_total += ps;
    st->psteps_settle += ps;
    st->steps_total += st->settle.steps - s0;
    if (sr != TM_OK) {
      tm_errors_add(errs, "", "%s", why[0] ? why : tm_status_message(sr));
      return sr;
    }
    *progress = 0.1 * fmin(1.0, st->settle.steps * d->dt / fmax(d->settle_max_time, 1e-30));
    if (!st->settle.done) return TM_OK;
    rs = settle_finish(st);
    if (rs != TM_OK) return rs;
    st->obs_due = 1;
    st->obs_next = 1;
    mark_events(st, 0);
    if (!c->has_angles) {
      memset(st->cls, TM_HYBRID_MOBILE, (size_t)st->n);
      double th = st->theta, w = st->omega;
      st->theta = st->sense * CAL_PRETILT;
      st->omega = st->sense * fmax(fabs(w), CAL_OMEGA);
      rs = build_system(st, st->xr, st->n);
      st->theta = th;
      st->omega = w;
      st->cal_angle = st->m.angle;
      st->cal_max = -INFINITY;
      st->phase = PH_CAL;
      if (rs != TM_OK) return rs;
    } else {
      st->phase = PH_TURN;
      next_trigger(st);
    }
    return TM_OK;
  }
  case PH_CAL: {
    /* calibration: full DEM of the settled bed in the turning container,
     * from a rigid pre-tilt, until the surface falls (an avalanche: the
     * highest angle before it is the dynamic angle) and rises again (the
     * lowest angle is the static one) */
    double w0 = tm_clock_wall();
    long left = budget_steps(st), chk = check_steps(st);
    while (left > 0 && !fin) {
      long n = chk < left ? chk : left;
      r = run_dem(st, n, n, NULL, &fin, errs);
      if (r != TM_OK) break;
      left -= n;
      double b = system_incl(st);
      if (!isfinite(b)) continue;
      if (st->cal_state == 0) {
        if (b > st->cal_max) st->cal_max = b;
        if (b < st->cal_max - 1.5 * M_PI / 180) st->cal_state = 1, st->cal_min = b;
      } else {
        if (b < st->cal_min) st->cal_min = b;
        if (b > st->cal_min + 0.5 * M_PI / 180 && aval_done(st)) fin = 1;
      }
      if (st->sense * (st->m.angle - st->cal_angle) > c->max_tilt) fin = 1;
    }
    st->cal_seconds += tm_clock_wall() - w0;
    if (r != TM_OK) return r;
    *progress = 0.1 + 0.1 * fmin(1.0, st->sense * (st->m.angle - st->cal_angle) / fmax(c->max_tilt, 1e-9));
    if (!fin) return TM_OK;
    st->cal_found = st->cal_state == 1;
    st->cal_theta_d = st->cal_found ? st->cal_max : c->theta_d;
    st->cal_theta_s = st->cal_found ? st->cal_min : c->theta_s;
    if (st->cal_theta_s > st->cal_theta_d - 0.5 * M_PI / 180)
      st->cal_theta_s = st->cal_theta_d - 0.5 * M_PI / 180;
    st->c.theta_d = st->cal_theta_d;
    st->c.theta_s = st->cal_theta_s;
    tm_dem_destroy(st->s);
    st->s = NULL;
    st->phase = PH_TURN;
    next_trigger(st);
    return TM_OK;
  }
  case PH_TURN: {
    double a = st->sense * st->theta;
    double e = next_event(st, a);
    double to = st->trigger < e ? st->trigger : e;
    st->theta = st->sense * to;
    mark_events(st, to);
    if (to >= st->alpha_end - 1e-12) {
      st->theta = st->sense * st->alpha_end;
      st->phase = PH_DONE;
      *progress = 1;
      *done = true;
      return TM_OK;
    }
    if (to >= st->trigger - 1e-12) {
      rs = aval_start(st);
      if (rs != TM_OK) return rs;
      if (st->phase != PH_AVAL) next_trigger(st); /* nothing to release */
    }
    *progress = 0.2 + 0.8 * to / st->alpha_end;
    return TM_OK;
  }
  case PH_AVAL: {
    double w0 = tm_clock_wall();
    r = run_dem(st, budget_steps(st), check_steps(st), aval_done, &fin, errs);
    (void)w0;
    if (r != TM_OK) return r;
    if (fin) aval_end(st);
    *progress = 0.2 + 0.8 * fmin(1.0, st->sense * st->m.angle / st->alpha_end);
    return TM_OK;
  }
  default:
    *progress = 1;
    *done = true;
    return TM_OK;
  }
}

/* The bed in the lab frame (st->lab, or the container-frame array when no
 * output needs the lab frame: the segregation index does not). */
static const double *lab_xr(hy_state *st) {
  if (!st->lab) return st->xr;
  double ca = cos(st->theta), sa = sin(st->theta);
  for (int i = 0; i < st->n; i++) {
    const double *p = st->xr + 4 * i;
    st->lab[4 * i] = rot_x(ca, sa, p);
    st->lab[4 * i + 1] = rot_y(ca, sa, p);
    st->lab[4 * i + 2] = p[2];
    st->lab[4 * i + 3] = p[3];
  }
  return st->lab;
}

/* Kinetic energy of the bed turning as a solid body (J). */
static double ke_rigid(const hy_state *st) {
  double e = 0, w = st->omega;
  for (int i = 0; i < st->n; i++) {
    const double *p = st->xr + 4 * i;
    double r = p[3], m = st->c.d.sp[st->sp[i]].mat.density * 4.0 / 3.0 * M_PI * r * r * r;
    e += 0.5 * m * w * w * (p[0] * p[0] + p[1] * p[1]) + 0.5 * 0.4 * m * r * r * w * w;
  }
  return e;
}

static double obs_ke(void *p) { return ke_rigid(p); }

/* The free surface fitted through the column tops in the container frame. */
static double obs_repose(void *p) {
  hy_state *st = p;
  double b = st->c.d.cross.nonconvex ? measure_incl(st)
                                      : tm_hybrid_surface_fit(st->n, st->xr, st->theta, st->sense,
                                                              col_width(&st->c), NULL);
  return fabs(b) * 180 / M_PI;
}

static tm_status observe(void *p, tm_result *res) {
  hy_state *st = p;
  const tm_dem_scene *c = &st->c.d;
  if (st->aval_due) {
    st->aval_due = 0;
    double x = st->aval_rev;
    tm_series_add(tm_result_series(res, "dem_fraction", "revolutions",
                                   "fraction of particles in DEM (mobile)"), x, st->aval_frac);
    tm_series_add(tm_result_series(res, "dem_steps", "revolutions", "DEM steps of the avalanche"),
                  x, st->aval_steps);
    if (isfinite(st->aval_wedge))
      tm_series_add(tm_result_series(res, "wedge_angle", "revolutions",
                                     "surface angle before minus after the avalanche (deg)"),
                    x, st->aval_wedge);
  }
  if (st->phase == PH_SETTLE) return TM_OK; /* no bed arrays yet */
  int snap = 0;
  for (int k = 0; k < c->nsnap; k++) snap |= st->snap_due[k];
  if (!st->obs_due && !snap) return TM_OK;
  /* the bed by id in the lab frame, at rest relative to the container */
  tm_dem_bed b = {.n = st->n, .xr = lab_xr(st), .species = st->sp, .angle = st->theta,
                  .revolutions = revs_now(st), .fill_mass = st->fill_mass};
  if (st->obs_due) {
    st->obs_due = 0;
    tm_status r = tm_dem_observer_sample(st->obs, &b, st, res);
    if (r != TM_OK) return r;
  }
  for (int k = 0; k < c->nsnap; k++) {
    if (!st->snap_due[k]) continue;
    st->snap_due[k] = 0;
    st->snap_done[k] = 1;
    tm_dem_observer_snapshot(st->obs, &b, k, res);
  }
  return TM_OK;
}

static tm_status finish(void *p, tm_result *res, tm_errors *errs) {
  (void)errs;
  hy_state *st = p;
  const hy_cfg *hc = &st->c;
  const tm_dem_scene *c = &hc->d;
  cJSON *doc = res->doc;
  tm_json_set_num(doc, "fill.level", st->fill_level);
  tm_json_set_num(doc, "fill.mass_fraction", st->fill_mass);
  cJSON *fill = tm_json_obj(doc, "fill");
  cJSON_AddBoolToObject(fill, "settled", st->settled);
  tm_json_set_num(doc, "fill.settle_seconds", st->settle_steps * c->dt);
  cJSON *sm = tm_json_obj(doc, "summary");
  tm_dem_observer_summary(st->obs, sm);
  tm_json_set_num(sm, "dt", c->dt);
  tm_json_set_num(sm, "dt_auto", c->dt_auto_value);
  tm_json_set_num(sm, "dt_limit", c->dt_limit);
  tm_json_set_num(sm, "t_contact", c->t_contact);
  tm_json_set_num(sm, "t_rayleigh", c->t_rayleigh);
  tm_json_set_num(sm, "particles", (double)st->n);
  cJSON_AddStringToObject(sm, "damping_model",
                          c->damping == TM_DEM_DAMP_PAPER ? "paper" : "calibrated");
  /* the method's own numbers */
  cJSON *h = tm_json_obj(sm, "hybrid");
  tm_json_set_num(h, "avalanches", (double)st->avalanches);
  tm_json_set_num(h, "dem_fraction_mean", st->avalanches ? st->frac_sum / st->avalanches : 0);
  tm_json_set_num(h, "dem_fraction_max", st->frac_max);
  tm_json_set_num(h, "shell_fraction_mean", st->avalanches ? st->shell_sum / st->avalanches : 0);
  if (st->wedge_n) tm_json_set_num(h, "wedge_angle_mean_deg", st->wedge_sum / st->wedge_n);
  tm_json_set_num(h, "avalanches_cut_at_max_time", (double)st->cut);
  tm_json_set_num(h, "turns_clamped", (double)st->clamped);
  tm_json_set_num(h, "guard_joins", (double)st->joins);
  tm_json_set_num(h, "boundary_layer_diameters", hc->bl);
  tm_json_set_num(h, "boundary_layer_m", hc->bl * hc->dv);
  tm_json_set_num(h, "mean_diameter_m", hc->dv);
  tm_json_set_num(h, "ke_threshold", hc->ke_eps);
  tm_json_set_num(h, "min_avalanche_time", hc->t_min);
  tm_json_set_num(h, "max_avalanche_time", hc->t_max);
  tm_json_set_num(h, "bed_area_m2", st->area);
  tm_json_set_num(h, "dynamic_angle", hc->theta_d * 180 / M_PI);
  tm_json_set_num(h, "static_angle", hc->theta_s * 180 / M_PI);
  cJSON_AddStringToObject(h, "angles", hc->has_angles ? "material" : "calibrated, then learnt from the avalanches that flowed (mean with each)");
  if (!hc->has_angles) {
    cJSON *cal = tm_json_obj(h, "calibration");
    cJSON_AddStringToObject(cal, "method",
                            "a short full-DEM run of the settled bed in the turning container "
                            "(rigidly pre-tilted by pre_tilt, at the scene's rpm or 3 rpm if "
                            "slower): the highest surface angle before the first avalanche "
                            "(surface from the bed centroid) is the dynamic angle, the lowest "
                            "after it the static angle; without an avalanche within "
                            "max_turn of turning, the defaults 30 and 25 degrees");
    tm_json_set_num(cal, "dynamic_angle", st->cal_theta_d * 180 / M_PI);
    tm_json_set_num(cal, "static_angle", st->cal_theta_s * 180 / M_PI);
    cJSON_AddBoolToObject(cal, "avalanche_found", st->cal_found);
    tm_json_set_num(cal, "pre_tilt", CAL_PRETILT * 180 / M_PI);
    tm_json_set_num(cal, "rpm", fmax(fabs(st->omega), CAL_OMEGA) * 60 / (2 * M_PI));
    tm_json_set_num(cal, "particle_steps", (double)st->cal_psteps);
    tm_json_set_num(cal, "seconds", st->cal_seconds);
  }
  cJSON *spa = cJSON_AddArrayToObject(sm, "species");
  for (int k = 0; k < c->nspecies; k++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", c->sp[k].name);
    cJSON_AddNumberToObject(o, "count", (double)c->sp[k].count);
    cJSON_AddItemToArray(spa, o);
  }
  double bed_bytes = 4 * sizeof(double) + sizeof(int32_t) * 2 + 1 +
                     (st->lab ? 4 * sizeof(double) : 0);
  tm_json_set_num(sm, "memory_bytes_per_particle", bed_bytes);
  tm_json_set_num(h, "dem_system_bytes_max", st->bytes_sys_max);
  cJSON *cost = tm_json_obj(doc, "cost");
  tm_json_set_num(cost, "particles", (double)st->n);
  tm_json_set_num(cost, "steps", (double)st->steps_total);
  tm_json_set_num(cost, "dem_particle_steps", st->psteps_total);
  tm_json_set_num(cost, "settle_particle_steps", st->psteps_settle);
  tm_json_set_num(cost, "calibration_particle_steps", (double)st->cal_psteps);
  tm_json_set_num(cost, "rotation_particle_steps", st->psteps_rot);
  double full = (double)st->n * (st->sense * st->theta / fabs(st->omega)) / c->dt;
  tm_json_set_num(cost, "full_dem_rotation_particle_steps", full);
  if (st->psteps_rot > 0) tm_json_set_num(cost, "rotation_work_ratio", full / st->psteps_rot);
  tm_json_set_num(cost, "step_seconds", st->step_wall);
  tm_json_set_num(cost, "rotation_seconds", st->rot_wall);
  tm_json_set_num(cost, "rotation_cpu_seconds", st->rot_cpu);
  cJSON *eo = tm_json_obj(doc, "error");
  cJSON_AddStringToObject(eo, "method",
                          "boundary-layer convergence (tests/bench/hybrid/bl.sh, Figure 18 "
                          "mix, 3587 particles, f = 0.6, 2 seeds, 0.25 revolution): the mean "
                          "final segregation index at 2/4/6/8 diameters differs from the "
                          "12-diameter one by -0.124/-0.045/-0.006/+0.002 (seed spread "
                          "0.06); reported per run is the fraction of avalanches cut at "
                          "max_avalanche_time");
  /* the study's change of the mean at this width against 12 diameters
   * (interpolated between the widths measured; beyond 12: 0) */
  {
    static const double w[] = {2, 4, 6, 8, 12}, e[] = {0.124, 0.045, 0.006, 0.002, 0};
    double bl = hc->bl, err = bl <= w[0] ? e[0] : 0;
    for (int k = 0; k < 4; k++)
      if (bl > w[k] && bl <= w[k + 1]) err = e[k] + (e[k + 1] - e[k]) * (bl - w[k]) / (w[k + 1] - w[k]);
    tm_json_set_num(eo, "segregation_bl_error_estimate", err);
  }
  tm_json_set_num(eo, "avalanches_cut_fraction",
                  st->avalanches ? (double)st->cut / st->avalanches : 0);
  tm_dem_observer_mark(st->obs, res);
  return TM_OK;
}

const tm_engine_ops tm_engine_hybrid = {
    .name = "hybrid",
    .title = "hybrid: geometry turns the bed, DEM resolves only the avalanching wedge "
             "and its boundary layer",
    .describe = describe,
    .validate = validate,
    .estimate = estimate,
    .init = init,
    .step = step,
    .observe = observe,
    .finish = finish,
    .destroy = destroy,
};
