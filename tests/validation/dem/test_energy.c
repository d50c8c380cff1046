/* Energy conservation: 1,000 elastic (e = 1), frictionless (mu = 0) spheres
 * with random velocities in a closed box (square prism with end walls, not
 * turning, no gravity). Kinetic + elastic (Hertz 8/15 Y* sqrt(R*) alpha^2.5 per
 * contact, pairs and walls) must stay within 1e-4 of its start over 1e5 steps
 * at the automatic step (tm_dem_auto_dt with the engine's defaults: 0.2
 * Rayleigh times, 32 steps per contact at the largest impact speed). Closed
 * form of the energy; no reference run needed. */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>

#include "dem_test.h"

int main(void) {
  gsl_set_error_handler_off();
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0, .wall_friction = 0, .restitution = 1};
  tm_dem_model m;
  dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
  double a = 1e-3, half = 0.014; /* box 28 mm wide: solid fraction ~ 0.19 */
  double len = 2 * half;
  /* four side planes and two end planes, material inside */
  double nx[4] = {1, -1, 0, 0}, ny[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; k++) {
    tm_dem_wall *w = &m.walls[m.nwalls++];
    w->kind = TM_DEM_WALL_PLANE;
    w->n[0] = nx[k], w->n[1] = ny[k], w->n[2] = 0;
    w->d = -half;
  }
  tm_dem_wall *e0 = &m.walls[m.nwalls++], *e1 = &m.walls[m.nwalls++];
  e0->kind = e1->kind = TM_DEM_WALL_PLANE;
  e0->n[2] = 1, e0->d = 0;
  e1->n[2] = -1, e1->d = -len;
  for (int k = 0; k < 2; k++) m.lo[k] = -half - 2 * a, m.hi[k] = half + 2 * a;
  m.lo[2] = -2 * a, m.hi[2] = len + 2 * a;
  m.skin = 0.5 * a;

  /* 10 x 10 x 10 lattice with random velocities of rms 0.3 m/s */
  tm_dem_system *s = tm_dem_create(1000, 1);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 42);
  double sp = 2 * half / 10;
  double vmax = 0;
  for (int i = 0; i < 10; i++)
    for (int j = 0; j < 10; j++)
      for (int k = 0; k < 10; k++) {
        int id = tm_dem_add(s, -half + (i + 0.5) * sp, -half + (j + 0.5) * sp,
                            (k + 0.5) * sp, a, mat.density, 0);
        double u[3];
        for (int q = 0; q < 3; q++) u[q] = 0.3 * (2 * gsl_rng_uniform(rng) - 1) * sqrt(3.0);
        tm_dem_set_velocity(s, id, u[0], u[1], u[2]);
        double v2 = 0;
        for (int q = 0; q < 3; q++) v2 += u[q] * u[q];
        if (sqrt(v2) > vmax) vmax = sqrt(v2);
      }
  /* automatic step, as the engine picks it: largest impact speed = twice the
   * fastest particle (head-on) */
  double mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
  double vimp = 2 * vmax;
  double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * a, m.pair[0][0].ystar, vimp);
  double tr = tm_dem_rayleigh_time(a, mat.density, mat.youngs, mat.poisson);
  m.dt = tm_dem_auto_dt(tc, tr, INFINITY, 0.2, 32);
  m.v_bound = 10;
  printf("dt = %.4g s (t_c %.4g s at %.3g m/s, Rayleigh %.4g s)\n", m.dt, tc, vimp, tr);

  tm_dem_forces(s, &m);
  double ke, pg, pe;
  tm_dem_energy(s, &m, &ke, &pg, &pe);
  double e0v = ke + pe, worst = 0;
  char why[320];
  long nsteps = 100000, chunk = 5000;
  for (long k = 0; k < nsteps; k += chunk) {
    tm_status st = tm_dem_run(s, &m, chunk, why, sizeof why);
    CHECK(st == TM_OK, "run failed: %s", why);
    if (st != TM_OK) break;
    tm_dem_energy(s, &m, &ke, &pg, &pe);
    double rel = fabs(ke + pe - e0v) / e0v;
    if (rel > worst) worst = rel;
  }
  printf("1e5 steps, %ld rebuilds: largest relative energy change %.3e\n",
         tm_dem_rebuilds(s), worst);
  CHECK(worst < 1e-4, "relative energy drift %.3e >= 1e-4", worst);
  CHECK(tm_dem_rebuilds(s) > 10, "the neighbour list should have been rebuilt (got %ld)",
        tm_dem_rebuilds(s));
  tm_dem_destroy(s);
  gsl_rng_free(rng);
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
