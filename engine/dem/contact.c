/* The contact law's coefficients: effective moduli, the damping calibration
 * (restitution <-> gamma or kd through the dimensionless head-on ODE), and the
 * time scales (Hertz, Rayleigh, dashpot) that bound the step. */
#include <math.h>

#include "dem_kernel.h"

/* Dimensionless head-on impact, alpha = alpha0 x, t = (alpha0/v) tau, with
 * alpha0 = (m* v^2 / kn)^(2/5): x'' = -max(0, x^1.5 + g D(x) x'), D = x^0.25
 * (calibrated) or x (paper), x(0) = 0, x'(0) = 1. Classical RK4; the step is
 * kept below the damping relaxation time 1/g. Returns e = -x' at separation. */
static double accel(int paper, double g, double x, double v) {
  if (x <= 0) return 0;
  double f = x * sqrt(x) + g * (paper ? x : sqrt(sqrt(x))) * v;
  return f > 0 ? -f : 0;
}

double tm_dem_restitution_dimless(tm_dem_damping model, double g, double *tau) {
  int paper = model == TM_DEM_DAMP_PAPER;
  double h = 1e-4;
  if (g * h > 0.05) h = 0.05 / g;
  double x = 0, v = 1, t = 0;
  for (long it = 0; it < 100000000L; it++) {
    double k1x = v, k1v = accel(paper, g, x, v);
    double k2x = v + 0.5 * h * k1v, k2v = accel(paper, g, x + 0.5 * h * k1x, k2x);
    double k3x = v + 0.5 * h * k2v, k3v = accel(paper, g, x + 0.5 * h * k2x, k3x);
    double k4x = v + h * k3v, k4v = accel(paper, g, x + h * k3x, k4x);
    double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (xn <= 0 && vn < 0) {
      /* separation inside this step: the force is tiny there, so the speed is
       * nearly constant and the crossing time linear */
      double fr = x / (x - xn);
      if (tau) *tau = t + fr * h;
      return -(v + fr * (vn - v));
    }
    x = xn;
    v = vn;
    t += h;
  }
  if (tau) *tau = t;
  return -v;
}

static double solve_g(tm_dem_damping model, double e) {
  if (e >= 1) return 0;
  if (e < 1e-6) e = 1e-6;
  double lo = 0, hi = 1;
  while (tm_dem_restitution_dimless(model, hi, NULL) > e && hi < 1e6) {
    lo = hi;
    hi *= 2;
  }
  for (int i = 0; i < 50 && hi - lo > 1e-12 * hi; i++) {
    double mid = 0.5 * (lo + hi);
    if (tm_dem_restitution_dimless(model, mid, NULL) > e)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double tm_dem_gamma_for_restitution(double e) {
  return solve_g(TM_DEM_DAMP_CALIBRATED, e);
}

static double alpha0(double v, double mstar, double rstar, double ystar) {
  double kn = (4.0 / 3.0) * ystar * sqrt(rstar);
  return pow(mstar * v * v / kn, 0.4);
}

double tm_dem_kd_for_restitution(double e, double v, double mstar,
                                 double rstar, double ystar) {
  double kappa = solve_g(TM_DEM_DAMP_PAPER, e);
  double a0 = alpha0(v, mstar, rstar, ystar);
  return kappa * mstar * v / (a0 * a0);
}

void tm_dem_coef_init(tm_dem_contact_coef *c, const tm_dem_material *a,
                      const tm_dem_material *b, tm_dem_damping model,
                      int wall) {
  const tm_dem_material *bb = b ? b : a;
  double sa = a->poisson, sb = bb->poisson;
  c->ystar = 1.0 / ((1 - sa * sa) / a->youngs + (1 - sb * sb) / bb->youngs);
  c->gstar = 1.0 / (2 * (2 - sa) * (1 + sa) / a->youngs +
                    2 * (2 - sb) * (1 + sb) / bb->youngs);
  c->mu = wall ? a->wall_friction : sqrt(a->friction * bb->friction);
  c->e = sqrt(a->restitution * bb->restitution);
  if (model == TM_DEM_DAMP_CALIBRATED)
    c->damp = tm_dem_gamma_for_restitution(c->e);
  else
    c->damp = wall ? a->kd : sqrt(a->kd * bb->kd);
}

double tm_dem_hertz_time(double mstar, double rstar, double ystar, double v) {
  return 2.868 * pow(mstar * mstar / (rstar * ystar * ystar * v), 0.2);
}

double tm_dem_rayleigh_time(double radius, double density, double youngs,
                            double poisson) {
  double g = youngs / (2 * (1 + poisson));
  return M_PI * radius * sqrt(density / g) / (0.1631 * poisson + 0.8766);
}

double tm_dem_damping_time(const tm_dem_contact_coef *c, tm_dem_damping model,
                           double mstar, double rstar, double v) {
  /* largest overlap of an undamped impact: 2/5 kn a^2.5 = m* v^2 / 2 */
  double amax = pow(1.25, 0.4) * alpha0(v, mstar, rstar, c->ystar);
  double cd = model == TM_DEM_DAMP_PAPER
                  ? c->damp * amax
                  : c->damp * sqrt((4.0 / 3.0) * c->ystar * mstar *
                                   sqrt(rstar * amax));
  return cd > 0 ? 2 * mstar / cd : INFINITY;
}

double tm_dem_auto_dt(double t_contact, double t_rayleigh, double t_damp,
                      double dt_fraction, double contact_steps) {
  double dt = dt_fraction * t_rayleigh;
  if (contact_steps > 0 && t_contact / contact_steps < dt) dt = t_contact / contact_steps;
  if (0.5 * t_damp < dt) dt = 0.5 * t_damp;
  return dt;
}

double tm_dem_dt_limit(double t_contact, double t_rayleigh, double t_damp) {
  double base = t_contact < t_rayleigh ? t_contact : t_rayleigh;
  return fmin(0.5 * base, t_damp);
}

double tm_dem_contact(const tm_dem_contact_coef *c, tm_dem_damping model,
                      double ri, double rj, double mi_inv, double mj_inv,
                      const double d[3], const double vrel[3], double s[3],
                      double dt, int wall, double f[3], double *fn) {
  double dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  double alpha = wall ? ri - dist : ri + rj - dist;
  f[0] = f[1] = f[2] = 0;
  if (fn) *fn = 0;
  if (alpha <= 0 || dist <= 0) {
    s[0] = s[1] = s[2] = 0;
    return alpha;
  }
  double n[3] = {d[0] / dist, d[1] / dist, d[2] / dist};
  double rstar = wall ? ri : ri * rj / (ri + rj);
  double mstar = 1.0 / (mi_inv + (wall ? 0 : mj_inv));
  double fnv = dem_law(c, model == TM_DEM_DAMP_PAPER, rstar, mstar, alpha, n,
                       vrel, s, dt, f);
  if (fn) *fn = fnv;
  return alpha;
}
