/* Head-on impact of two equal spheres: the engine's step (velocity Verlet over
 * the contact law) against an independent GSL rk8pd integration of the same
 * law (tight tolerances, separation located by bisection), against the Hertz
 * contact time formula (no damping), the calibrated damping's target e at three
 * speeds, and the paper damping's speed dependence 1 - e ~ v^0.6. */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <stdlib.h>

#include "dem_test.h"

typedef struct {
  double mstar, kn, cpre; /* cpre: gamma sqrt(m* kn) or kd */
  int paper;
  double a0, v; /* scales */
} ode_par;

/* y0 = alpha / a0, y1 = alpha' / v; m* alpha'' = -max(0, kn a^1.5 + c(a) a'). */
static int rhs(double t, const double y[], double dy[], void *p) {
  (void)t;
  const ode_par *q = p;
  double a = y[0] * q->a0, ad = y[1] * q->v;
  double f = 0;
  if (a > 0) {
    double c = q->paper ? q->cpre * a : q->cpre * pow(a, 0.25);
    f = q->kn * pow(a, 1.5) + c * ad;
    if (f < 0) f = 0;
  }
  dy[0] = ad / q->a0;
  dy[1] = -f / q->mstar / q->v;
  return GSL_SUCCESS;
}

/* Restitution and duration of the reference integration. */
static void reference(const ode_par *q, double tc_guess, double *e, double *dur) {
  gsl_odeiv2_system sys = {rhs, NULL, 2, (void *)q};
  gsl_odeiv2_driver *d = gsl_odeiv2_driver_alloc_y_new(
      &sys, gsl_odeiv2_step_rk8pd, tc_guess * 1e-6, 1e-14, 1e-13);
  double t = 0, y[2] = {0, 1};
  double dtout = tc_guess / 400;
  double tprev = 0, yprev[2] = {0, 1};
  for (int k = 1; k < 4000000; k++) {
    tprev = t;
    yprev[0] = y[0], yprev[1] = y[1];
    if (gsl_odeiv2_driver_apply(d, &t, k * dtout, y) != GSL_SUCCESS) break;
    if (y[0] < 0 && y[1] < 0) break;
  }
  /* bisect the separation time inside (tprev, t] */
  double lo = tprev, hi = t, ylo[2] = {yprev[0], yprev[1]};
  for (int it = 0; it < 60; it++) {
    double mid = 0.5 * (lo + hi), tt = lo, yy[2] = {ylo[0], ylo[1]};
    gsl_odeiv2_driver_reset(d);
    gsl_odeiv2_driver_apply(d, &tt, mid, yy);
    if (yy[0] > 0) {
      lo = mid;
      ylo[0] = yy[0], ylo[1] = yy[1];
    } else {
      hi = mid;
    }
  }
  *e = -ylo[1];
  *dur = 0.5 * (lo + hi);
  gsl_odeiv2_driver_free(d);
}

/* The engine: two spheres approaching at relative speed v; e and duration
 * (contact start and end interpolated linearly in the overlap). */
static void engine_impact(const tm_dem_material *mat, tm_dem_damping model,
                          double a, double v, double dt, double *e,
                          double *dur) {
  tm_dem_model m;
  dem_test_model(&m, mat, model);
  m.dt = dt;
  tm_dem_system *s = tm_dem_create(2, 1);
  double gap = 3 * v * dt;
  tm_dem_add(s, -a - 0.5 * gap, 0, 0, a, mat->density, 0);
  tm_dem_add(s, a + 0.5 * gap, 0, 0, a, mat->density, 0);
  /* tags 0 and 1 survive reordering; find them each step */
  int i0 = 0, i1 = 1;
  tm_dem_set_velocity(s, 0, 0.5 * v, 0, 0);
  tm_dem_set_velocity(s, 1, -0.5 * v, 0, 0);
  char why[256];
  tm_dem_forces(s, &m);
  double aprev = -gap, t0 = -1, t1 = -1;
  for (long k = 0; k < 10000000 && t1 < 0; k++) {
    if (tm_dem_run(s, &m, 1, why, sizeof why) != TM_OK) break;
    i0 = tm_dem_index_of(s, 0);
    i1 = 1 - i0;
    const double *xr = tm_dem_positions(s);
    double al = 2 * a - (xr[4 * i1] - xr[4 * i0]);
    double t = tm_dem_time(s);
    if (t0 < 0 && al > 0) t0 = t - dt * al / (al - aprev);
    if (t0 >= 0 && al <= 0) t1 = t - dt * al / (al - aprev);
    aprev = al;
  }
  /* velocities now carry only the post-impact motion */
  *e = (tm_dem_velocities(s)[4 * i1] - tm_dem_velocities(s)[4 * i0]) / v;
  *dur = t1 - t0;
  tm_dem_destroy(s);
}


int main(void) {
  gsl_set_error_handler_off();
  /* glass-like spheres, a = 1 mm (the reference drum's material) */
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0.5, .wall_friction = 0.5,
                         .restitution = 0.5, .kd = 0};
  double a = 1e-3;
  double mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
  double mstar = 0.5 * mass, rstar = 0.5 * a;
  tm_dem_contact_coef c;
  tm_dem_coef_init(&c, &mat, &mat, TM_DEM_DAMP_CALIBRATED, 0);
  double kn = 4.0 / 3.0 * c.ystar * sqrt(rstar);
  double speeds[3] = {0.1, 1.0, 5.0};
  const int steps_per_contact = 1000;

  /* 1. calibrated damping, e = 0.5 at three speeds */
  for (int k = 0; k < 3; k++) {
    double v = speeds[k];
    double tc = tm_dem_hertz_time(mstar, rstar, c.ystar, v);
    ode_par q = {mstar, kn, c.damp * sqrt(mstar * kn), 0,
                 pow(mstar * v * v / kn, 0.4), v};
    double er, dr, ee, de;
    reference(&q, tc, &er, &dr);
    engine_impact(&mat, TM_DEM_DAMP_CALIBRATED, a, v, tc / steps_per_contact, &ee, &de);
    printf("calibrated e=0.5 v=%.2f: engine e=%.6f t=%.6e | rk8pd e=%.6f t=%.6e\n",
           v, ee, de, er, dr);
    CHECK(fabs(ee - er) < 1e-3, "restitution engine %.6f vs rk8pd %.6f", ee, er);
    CHECK(fabs(de - dr) < 1e-3 * dr, "duration engine %.6e vs rk8pd %.6e", de, dr);
    CHECK(fabs(ee - 0.5) < 1e-3, "calibrated e %.6f, requested 0.5 (v=%g)", ee, v);
    CHECK(fabs(er - 0.5) < 1e-3, "rk8pd e %.6f for the calibrated gamma, requested 0.5", er);
  }

  /* 2. no damping: duration = Hertz t_c to 1 %, e = 1 */
  {
    tm_dem_material el = mat;
    el.restitution = 1;
    for (int k = 0; k < 3; k++) {
      double v = speeds[k];
      double tc = tm_dem_hertz_time(mstar, rstar, c.ystar, v);
      double ee, de;
      engine_impact(&el, TM_DEM_DAMP_CALIBRATED, a, v, tc / steps_per_contact, &ee, &de);
      printf("elastic v=%.2f: engine e=%.6f t=%.6e | Hertz t_c=%.6e\n", v, ee, de, tc);
      CHECK(fabs(de - tc) < 0.01 * tc, "duration %.6e vs Hertz t_c %.6e", de, tc);
      CHECK(fabs(ee - 1) < 1e-3, "elastic restitution %.6f", ee);
    }
  }

  /* 3. paper damping kd: e falls with speed, 1 - e ~ v^0.6 for weak damping,
   * and each point agrees with rk8pd */
  {
    tm_dem_material pm = mat;
    double v_ref = 1.0;
    pm.kd = tm_dem_kd_for_restitution(0.9, v_ref, mstar, rstar, c.ystar);
    printf("paper kd = %.6g kg/(m s) (e = 0.9 at 1 m/s)\n", pm.kd);
    double pv[3] = {0.1, 0.5, 2.0}, pe[3];
    for (int k = 0; k < 3; k++) {
      double v = pv[k];
      double tc = tm_dem_hertz_time(mstar, rstar, c.ystar, v);
      ode_par q = {mstar, kn, pm.kd, 1, pow(mstar * v * v / kn, 0.4), v};
      double er, dr, ee, de;
      reference(&q, tc, &er, &dr);
      engine_impact(&pm, TM_DEM_DAMP_PAPER, a, v, tc / steps_per_contact, &ee, &de);
      pe[k] = ee;
      printf("paper v=%.2f: engine e=%.6f t=%.6e | rk8pd e=%.6f t=%.6e\n", v,
             ee, de, er, dr);
      CHECK(fabs(ee - er) < 1e-3, "paper restitution engine %.6f vs rk8pd %.6f", ee, er);
      CHECK(fabs(de - dr) < 1e-3 * dr, "paper duration engine %.6e vs rk8pd %.6e", de, dr);
    }
    CHECK(pe[0] > pe[1] && pe[1] > pe[2], "paper e must fall with speed: %g %g %g",
          pe[0], pe[1], pe[2]);
    /* weak damping: slope of log(1-e) vs log v -> 0.6 (dimensional analysis:
     * damping/elastic ~ kd alpha^0.5 / (kn t) ~ v^(3/5)) */
    pm.kd = tm_dem_kd_for_restitution(0.99, v_ref, mstar, rstar, c.ystar);
    double lv[2] = {0.2, 2.0}, le[2];
    for (int k = 0; k < 2; k++) {
      double v = lv[k];
      double tc = tm_dem_hertz_time(mstar, rstar, c.ystar, v);
      double ee, de;
      engine_impact(&pm, TM_DEM_DAMP_PAPER, a, v, tc / steps_per_contact, &ee, &de);
      le[k] = ee;
    }
    double slope = log((1 - le[1]) / (1 - le[0])) / log(lv[1] / lv[0]);
    printf("paper weak damping: e(0.2)=%.6f e(2.0)=%.6f slope of log(1-e) = %.4f (theory 0.6)\n",
           le[0], le[1], slope);
    CHECK(fabs(slope - 0.6) < 0.02, "1-e ~ v^%.4f, expected v^0.6", slope);
  }
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
