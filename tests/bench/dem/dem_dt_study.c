/* Error against run time for the dem step: head-on impacts of two 1 mm glass
 * spheres at 1 m/s with the time step as a fraction of the Hertz contact time
 * (restitution error against the exact calibration e = 0.5 and e = 1, contact
 * duration error against Hertz t_c for e = 1), and the relative energy drift
 * of 1,000 elastic frictionless spheres in a closed box over a fixed simulated
 * time, with its wall time. Prints a Markdown table.
 * usage: dem_dt_study [box_time_s=0.5] */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tumbler/dem.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void model1(tm_dem_model *m, const tm_dem_material *mat) {
  memset(m, 0, sizeof *m);
  m->nspecies = 1;
  tm_dem_coef_init(&m->pair[0][0], mat, mat, TM_DEM_DAMP_CALIBRATED, 0);
  tm_dem_coef_init(&m->wall[0], mat, NULL, TM_DEM_DAMP_CALIBRATED, 1);
  m->skin = 5e-4;
  for (int k = 0; k < 3; k++) m->lo[k] = -0.05, m->hi[k] = 0.05;
}

static void impact(const tm_dem_material *mat, double a, double v, double dt,
                   double *e, double *dur) {
  tm_dem_model m;
  model1(&m, mat);
  m.dt = dt;
  tm_dem_system *s = tm_dem_create(2, 1);
  double gap = 3 * v * dt;
  tm_dem_add(s, -a - 0.5 * gap, 0, 0, a, mat->density, 0);
  tm_dem_add(s, a + 0.5 * gap, 0, 0, a, mat->density, 0);
  tm_dem_set_velocity(s, 0, 0.5 * v, 0, 0);
  tm_dem_set_velocity(s, 1, -0.5 * v, 0, 0);
  char why[256];
  tm_dem_forces(s, &m);
  double aprev = -gap, t0 = -1, t1 = -1;
  int i0 = 0, i1 = 1;
  for (long k = 0; k < 10000000 && t1 < 0; k++) {
    if (tm_dem_run(s, &m, 1, why, sizeof why) != TM_OK) break;
    i0 = tm_dem_index_of(s, 0);
    i1 = 1 - i0;
    const double *xr = tm_dem_positions(s);
    double al = 2 * a - (xr[4 * i1] - xr[4 * i0]);
    if (t0 < 0 && al > 0) t0 = tm_dem_time(s) - dt * al / (al - aprev);
    if (t0 >= 0 && al <= 0) t1 = tm_dem_time(s) - dt * al / (al - aprev);
    aprev = al;
  }
  *e = (tm_dem_velocities(s)[4 * i1] - tm_dem_velocities(s)[4 * i0]) / v;
  *dur = t1 - t0;
  tm_dem_destroy(s);
}

/* Largest relative energy change of the elastic box over `tsim` seconds. */
static double box(double dt, double tsim, double *wall, long *steps) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .restitution = 1};
  tm_dem_model m;
  model1(&m, &mat);
  double a = 1e-3, half = 0.014, len = 2 * half;
  double nx[4] = {1, -1, 0, 0}, ny[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; k++) {
    tm_dem_wall *w = &m.walls[m.nwalls++];
    w->kind = TM_DEM_WALL_PLANE;
    w->n[0] = nx[k], w->n[1] = ny[k];
    w->d = -half;
  }
  tm_dem_wall *e0 = &m.walls[m.nwalls++], *e1 = &m.walls[m.nwalls++];
  e0->n[2] = 1, e0->d = 0;
  e1->n[2] = -1, e1->d = -len;
  for (int k = 0; k < 2; k++) m.lo[k] = -half - 2 * a, m.hi[k] = half + 2 * a;
  m.lo[2] = -2 * a, m.hi[2] = len + 2 * a;
  m.dt = dt;
  tm_dem_system *s = tm_dem_create(1000, 1);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 42);
  double sp = 2 * half / 10;
  for (int i = 0; i < 10; i++)
    for (int j = 0; j < 10; j++)
      for (int k = 0; k < 10; k++) {
        int id = tm_dem_add(s, -half + (i + 0.5) * sp, -half + (j + 0.5) * sp, (k + 0.5) * sp,
                            a, mat.density, 0);
        double u[3];
        for (int q = 0; q < 3; q++) u[q] = 0.3 * (2 * gsl_rng_uniform(rng) - 1) * sqrt(3.0);
        tm_dem_set_velocity(s, id, u[0], u[1], u[2]);
      }
  tm_dem_forces(s, &m);
  double ke, pg, pe;
  tm_dem_energy(s, &m, &ke, &pg, &pe);
  double e0v = ke + pe, worst = 0;
  long n = (long)(tsim / dt), chunk = n / 20 > 0 ? n / 20 : 1;
  char why[256];
  double t0 = now();
  for (long k = 0; k < n; k += chunk) {
    if (tm_dem_run(s, &m, chunk, why, sizeof why) != TM_OK) {
      worst = INFINITY;
      break;
    }
    tm_dem_energy(s, &m, &ke, &pg, &pe);
    double rel = fabs(ke + pe - e0v) / e0v;
    if (rel > worst) worst = rel;
  }
  *wall = now() - t0;
  *steps = n;
  tm_dem_destroy(s);
  gsl_rng_free(rng);
  return worst;
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  double tsim = argc > 1 ? atof(argv[1]) : 0.5;
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .restitution = 0.5};
  tm_dem_material el = mat;
  el.restitution = 1;
  double a = 1e-3, v = 1.0;
  double mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
  tm_dem_contact_coef c;
  tm_dem_coef_init(&c, &el, &el, TM_DEM_DAMP_CALIBRATED, 0);
  double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * a, c.ystar, v);
  printf("Hertz t_c = %.4g s at %g m/s; box: 1000 spheres, %.2g s simulated\n\n", tc, v, tsim);
  printf("| dt / t_c | steps per contact | e error (e=0.5) | e error (e=1) | duration error (e=1) | box energy drift | box wall s | box particle-steps/s |\n");
  printf("|---|---|---|---|---|---|---|---|\n");
  double fr[] = {0.2, 0.1, 0.05, 0.025, 0.0125, 0.00625};
  for (size_t k = 0; k < sizeof fr / sizeof fr[0]; k++) {
    double dt = fr[k] * tc, e, d, e1, d1;
    impact(&mat, a, v, dt, &e, &d);
    impact(&el, a, v, dt, &e1, &d1);
    double wall = 0;
    long steps = 0;
    double drift = k < 4 ? box(dt, tsim, &wall, &steps) : NAN;
    printf("| %.4g | %.0f | %.2e | %.2e | %.2e | %.2e | %.2f | %.3g |\n", fr[k], 1 / fr[k],
           fabs(e - 0.5), fabs(e1 - 1), fabs(d1 - tc) / tc, drift, wall,
           wall > 0 ? 1000.0 * steps / wall : NAN);
    fflush(stdout);
  }
  return 0;
}
