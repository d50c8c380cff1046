/* The multi-threaded step (engine/dem/step.c run_parallel and the adaptive
 * barrier of barrier.c) against the one-thread step: 4,096 frictional,
 * inelastic spheres thrown about a closed box under gravity, above the
 * 2,000-particle threshold where the team takes over. After each thread count
 * (1, 2, 3 and 4 threads; 3 and 4 oversubscribe a 2-core machine, so threads
 * are preempted at barriers and take the futex path) every particle, found
 * by tag, must sit where the one-thread run put it, and every step must have
 * been taken by the team (not the serial fallback). The teams sum the forces
 * on particles at a range boundary in another order, so the runs could differ
 * in the last bits; the tolerance is 1e-9 of a radius after 400 steps
 * (measured: 0, the runs are identical). A longer run on 3 threads must
 * conserve the particle count and keep every particle in the box. */
#include <gsl/gsl_rng.h>
#include <omp.h>
#include <stdlib.h>

#include "dem_test.h"

#define SIDE 16
#define N (SIDE * SIDE * SIDE)

static const double a = 1e-3, half = 0.02;

static void model(tm_dem_model *m) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0.5, .wall_friction = 0.5, .restitution = 0.5};
  dem_test_model(m, &mat, TM_DEM_DAMP_CALIBRATED);
  double nx[4] = {1, -1, 0, 0}, ny[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; k++) {
    tm_dem_wall *w = &m->walls[m->nwalls++];
    w->kind = TM_DEM_WALL_PLANE;
    w->n[0] = nx[k], w->n[1] = ny[k], w->n[2] = 0;
    w->d = -half;
  }
  tm_dem_wall *e0 = &m->walls[m->nwalls++], *e1 = &m->walls[m->nwalls++];
  e0->kind = e1->kind = TM_DEM_WALL_PLANE;
  e0->n[2] = 1, e0->d = 0;
  e1->n[2] = -1, e1->d = -2 * half;
  for (int k = 0; k < 2; k++) m->lo[k] = -half - 2 * a, m->hi[k] = half + 2 * a;
  m->lo[2] = -2 * a, m->hi[2] = 2 * half + 2 * a;
  m->gravity[1] = -9.81;
  m->skin = 0.5 * a;
  m->v_bound = 10;
  double mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
  double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * a, m->pair[0][0].ystar, 2.0);
  double tr = tm_dem_rayleigh_time(a, mat.density, mat.youngs, mat.poisson);
  m->dt = tm_dem_auto_dt(tc, tr, INFINITY, 0.2, 32);
}

static tm_dem_system *bed(int threads) {
  tm_dem_system *s = tm_dem_create(N, threads);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7);
  double sp = 2 * half / SIDE;
  for (int i = 0; i < SIDE; i++)
    for (int j = 0; j < SIDE; j++)
      for (int k = 0; k < SIDE; k++) {
        int id = tm_dem_add(s, -half + (i + 0.5) * sp, -half + (j + 0.5) * sp,
                            (k + 0.5) * sp, a * (0.9 + 0.1 * gsl_rng_uniform(rng)), 2500, 0);
        double u[3];
        for (int q = 0; q < 3; q++) u[q] = 0.5 * (2 * gsl_rng_uniform(rng) - 1);
        tm_dem_set_velocity(s, id, u[0], u[1], u[2]);
      }
  gsl_rng_free(rng);
  return s;
}

/* positions by tag after `steps` steps, in chunks as the engine calls it */
static int run(int threads, long steps, double *pos) {
  tm_dem_model m;
  model(&m);
  tm_dem_system *s = bed(threads);
  char why[320] = "";
  tm_status st = tm_dem_forces(s, &m);
  for (long done = 0; st == TM_OK && done < steps; done += 100)
    st = tm_dem_run(s, &m, 100, why, sizeof why);
  CHECK(st == TM_OK, "%d threads: run failed: %s", threads, why);
  int n = tm_dem_count(s);
  CHECK(n == N, "%d threads: %d particles left of %d", threads, n, N);
  if (threads > 1)
    CHECK(tm_dem_team_steps(s) == tm_dem_steps(s), "%d threads: %ld of %ld steps taken by the team",
          threads, tm_dem_team_steps(s), tm_dem_steps(s));
  const double *xr = tm_dem_positions(s);
  const int32_t *tag = tm_dem_tags(s);
  for (int i = 0; i < n; i++)
    for (int q = 0; q < 3; q++) pos[3 * tag[i] + q] = xr[4 * i + q];
  long rebuilds = tm_dem_rebuilds(s);
  tm_dem_destroy(s);
  return (int)rebuilds;
}

int main(void) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  static double ref[3 * N], got[3 * N];
  const long steps = 400;
  int rb = run(1, steps, ref);
  printf("1 thread: %ld steps, %d rebuilds\n", steps, rb);
  CHECK(rb > 2, "the list should have been rebuilt during the run (got %d)", rb);
  for (int threads = 2; threads <= 4; threads++) {
    /* the engine falls back to one thread when a region gets fewer threads
     * than it planned; make sure this environment gives the full team */
    int team = 0;
#pragma omp parallel num_threads(threads)
    {
#pragma omp single
      team = omp_get_num_threads();
    }
    CHECK(team == threads, "a team of %d threads is needed, got %d", threads, team);
    run(threads, steps, got);
    double worst = 0;
    for (int i = 0; i < 3 * N; i++) {
      double d = fabs(got[i] - ref[i]);
      if (!(d <= worst)) worst = d; /* NaN wins */
    }
    printf("%d threads: largest position difference %.3e m (%.3e radii)\n", threads, worst,
           worst / a);
    CHECK(worst <= 1e-9 * a, "%d threads differ from one thread by %.3e m", threads, worst);
  }
  /* a longer run on more threads than cores: nothing lost, all inside */
  run(3, 4000, got);
  int outside = 0;
  for (int i = 0; i < N; i++)
    for (int q = 0; q < 3; q++)
      if (!(q < 2 ? fabs(got[3 * i + q]) <= half : got[3 * i + q] >= 0 && got[3 * i + q] <= 2 * half))
        outside++;
  printf("3 threads, 4000 steps: %d coordinates outside the box\n", outside);
  CHECK(outside == 0, "%d coordinates left the box", outside);
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
