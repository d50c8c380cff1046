/* The kernels on a subset (what the hybrid engine needs):
 * 1. Far frozen particles cost nothing: a bed with 1/15 of its particles
 *    mobile processes (tm_dem_work) the mobile ones plus the frozen ones
 *    within reach, and its step time is about that fraction of the all-mobile
 *    step (printed; checked loosely because the machine is shared).
 * 2. They are invisible to the physics: the same mobile particles and the
 *    frozen ones near them, with and without a large far frozen bulk, turning
 *    container (the far ones turn lazily and force rebuilds by the turn
 *    bound only), give the same trajectories to 1e-12; the far ones end where
 *    the rotation puts them.
 * 3. Particles switch between mobile and frozen between runs without a
 *    rebuild from scratch: release a second patch, freeze the first; the
 *    work per step follows the new subset.
 * 4. A dem job of 1e5 particles through tm_run stops within 1 s of a cancel
 *    request (a unit of work is bounded by particle-steps, dem.c).
 * 5. The step hook: a hook adding m g to every particle moves a bed exactly
 *    as gravity does (to 1e-12 m: m g / m is not g to the last bit), and a
 *    hook returning non-zero ends the run at that step, on one thread and on
 *    a team of two. */
#include <gsl/gsl_errno.h>
#include <stdlib.h>
#include <time.h>

#include "dem_test.h"
#include "tumbler/engine.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static const tm_dem_material MAT = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                                    .friction = 0.5, .wall_friction = 0.5,
                                    .restitution = 0.5};
#define A 1e-3 /* radius */

/* An fcc-like bed of side x side x depth sites at spacing 2.02 A, centred on
 * the axis, the sites with x < -far_from left out when far is 0 (so a bed
 * with and one without the far bulk share the tags of the rest). */
static int bed_threads = 1;
static tm_dem_system *bed(int side, int depth, int with_far, double far_x, int *nmob,
                          double mob_x0, double mob_x1) {
  tm_dem_system *s = tm_dem_create(side * side * depth, bed_threads);
  double sp = 2.02 * A, h = 0.5 * (side - 1) * sp;
  /* first the ones that are not far (mobile or near), then the far ones */
  for (int pass = 0; pass < 2; pass++)
    for (int i = 0; i < side; i++)
      for (int j = 0; j < side; j++)
        for (int k = 0; k < depth; k++) {
          double x = -h + i * sp, y = -h + j * sp, z = A + k * sp;
          int far = x < far_x;
          if (far != pass || (far && !with_far)) continue;
          tm_dem_add(s, x, y, z, A, MAT.density, 0);
        }
  /* mobile: the band mob_x0 <= x < mob_x1 (tags are their indices now) */
  int nm = 0;
  const double *xr = tm_dem_positions(s);
  for (int i = 0; i < tm_dem_count(s); i++) {
    int mob = xr[4 * i] >= mob_x0 && xr[4 * i] < mob_x1;
    tm_dem_set_frozen(s, i, !mob);
    nm += mob;
  }
  *nmob = nm;
  return s;
}

static void model(tm_dem_model *m, double half) {
  dem_test_model(m, &MAT, TM_DEM_DAMP_CALIBRATED);
  m->skin = 0.5 * A;
  m->gravity[1] = -9.81;
  for (int k = 0; k < 2; k++) m->lo[k] = -1.5 * half, m->hi[k] = 1.5 * half;
  m->lo[2] = -0.01, m->hi[2] = 0.05;
  double mass = MAT.density * 4.0 / 3.0 * M_PI * A * A * A;
  double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * A, m->pair[0][0].ystar, 0.5);
  m->dt = tc / 20;
  m->v_bound = 50;
}

/* Seconds per step over `steps` steps (after a warm-up). */
static double step_time(tm_dem_system *s, tm_dem_model *m, long steps) {
  char why[256];
  tm_dem_run(s, m, 20, why, sizeof why);
  double t0 = now();
  tm_status st = tm_dem_run(s, m, steps, why, sizeof why);
  CHECK(st == TM_OK, "run failed: %s", why);
  return (now() - t0) / steps;
}

static void cost(void) {
  /* 60 x 60 x 4 = 14,400 particles; mobile: a band of 4 columns of 60 = 1/15 */
  int side = 60, depth = 4, nm;
  double sp = 2.02 * A, h = 0.5 * (side - 1) * sp;
  tm_dem_model m;
  model(&m, h + sp);
  m.gravity[1] = 0; /* a lattice at rest: no motion, no rebuilds, pure step cost */
  tm_dem_system *all = bed(side, depth, 1, -1e9, &nm, -1e9, 1e9);
  tm_dem_system *sub = bed(side, depth, 1, -1e9, &nm, -0.5 * sp, 3.5 * sp);
  int n = tm_dem_count(all);
  tm_dem_forces(all, &m);
  tm_dem_forces(sub, &m);
  long w0a = tm_dem_work(all), w0s = tm_dem_work(sub);
  double ta = 0, ts = 0;
  for (int rep = 0; rep < 3; rep++) { /* alternate: both see the same machine */
    ta += step_time(all, &m, 200);
    ts += step_time(sub, &m, 200 * 10);
  }
  double wa = (double)(tm_dem_work(all) - w0a) / (3 * 220);
  double ws = (double)(tm_dem_work(sub) - w0s) / (3 * 2020);
  printf("cost: %d particles, %d mobile (1/%.1f): work per step %.0f vs %.0f (ratio %.4f), "
         "time per step %.3g s vs %.3g s: ratio %.4f (ideal %.4f)\n",
         n, nm, (double)n / nm, ws, wa, ws / wa, ts / 3, ta / 3, ts / ta, (double)nm / n);
  /* the frozen ones within reach: one layer of sites (about 2 columns) each
   * side of the band, so the work is (4 + 2 x 2) / 60 of the bed */
  CHECK(ws / wa < 1.1 * 8.0 / 60, "work ratio %.4f, expected <= %.4f", ws / wa, 1.1 * 8.0 / 60);
  CHECK(ts / ta < 0.3, "time ratio %.4f: the far frozen ones still cost", ts / ta);
  tm_dem_destroy(all);
  tm_dem_destroy(sub);
}

/* side 30, one thread: the serial loop; side 64 with the system that has
 * the far bulk on two threads: the team loop, whose ranges follow the active
 * prefix as frozen ones join it (results are the same at any thread count,
 * test_threads.c, so the comparison stays exact). */
static void invisible(int side, int threads) {
  int depth = 2, nm1, nm2;
  double sp = 2.02 * A, h = 0.5 * (side - 1) * sp;
  tm_dem_model m1, m2;
  model(&m1, h + sp);
  model(&m2, h + sp);
  m1.omega = m2.omega = 3.0; /* rad/s: the frozen ones turn, several rebuilds */
  /* mobile: a band near x = 0.01; far: x < -0.005, well beyond reach */
  double far_x = -0.005, x0 = 0.008, x1 = 0.014;
  if (side > 30) x0 = 0.0, x1 = 0.03; /* about 2,900 mobile: the team path */
  bed_threads = threads;
  tm_dem_system *a = bed(side, depth, 1, far_x, &nm1, x0, x1);
  bed_threads = 1;
  tm_dem_system *b = bed(side, depth, 0, far_x, &nm2, x0, x1);
  int na = tm_dem_count(a), nb = tm_dem_count(b);
  /* the far ones' start, to check where they end */
  double *start = malloc(sizeof(double) * 4 * (size_t)na);
  memcpy(start, tm_dem_positions(a), sizeof(double) * 4 * (size_t)na);
  char why[256];
  tm_dem_forces(a, &m1);
  tm_dem_forces(b, &m2);
  long steps = 4000;
  tm_status s1 = TM_OK, s2 = TM_OK;
  for (long k = 0; k < steps && s1 == TM_OK && s2 == TM_OK; k += 500) {
    s1 = tm_dem_run(a, &m1, 500, why, sizeof why);
    s2 = tm_dem_run(b, &m2, 500, why, sizeof why);
  }
  CHECK(s1 == TM_OK && s2 == TM_OK, "runs failed: %s", why);
  double worst = 0, worst_far = 0;
  const double *xa = tm_dem_positions(a), *xb = tm_dem_positions(b);
  for (int t = 0; t < nb; t++) {
    int i = tm_dem_index_of(a, t), j = tm_dem_index_of(b, t);
    for (int q = 0; q < 3; q++) worst = fmax(worst, fabs(xa[4 * i + q] - xb[4 * j + q]));
  }
  double ang = m1.angle, c = cos(ang), sn = sin(ang);
  for (int t = nb; t < na; t++) {
    int i = tm_dem_index_of(a, t);
    const double *p = start + 4 * t;
    double x = c * p[0] - sn * p[1], y = sn * p[0] + c * p[1];
    worst_far = fmax(worst_far, fmax(fabs(xa[4 * i] - x), fabs(xa[4 * i + 1] - y)));
  }
  printf("invisible (%d threads): %d particles with the far bulk, %d without, %d mobile; after %ld steps "
         "(%.3f rad) max position difference %.3g m; far ones off their rotation by %.3g m; "
         "rebuilds %ld and %ld; work %ld and %ld\n",
         tm_dem_threads(a), na, nb, nm1, steps, ang, worst, worst_far, tm_dem_rebuilds(a), tm_dem_rebuilds(b),
         tm_dem_work(a), tm_dem_work(b));
  CHECK(nm1 == nm2 && nm1 > 0, "mobile sets differ");
  CHECK(worst <= 1e-12, "the far frozen bulk changed the trajectories by %.3g m", worst);
  CHECK(worst_far <= 1e-12, "far frozen particles off their circle by %.3g m", worst_far);
  CHECK(tm_dem_work(a) == tm_dem_work(b), "work with the far bulk %ld, without %ld",
        tm_dem_work(a), tm_dem_work(b));
  if (threads > 1)
    CHECK(tm_dem_team_steps(a) == tm_dem_steps(a), "the team took %ld of %ld steps",
          tm_dem_team_steps(a), tm_dem_steps(a));
  if (side > 30) {
    free(start);
    tm_dem_destroy(a);
    tm_dem_destroy(b);
    return;
  }

  /* 3: switch: release a band at the other side, freeze the first one */
  long w0 = tm_dem_work(a), st0 = tm_dem_steps(a);
  const double *xr = tm_dem_positions(a);
  int nrel = 0;
  for (int i = 0; i < na; i++) {
    double x = xr[4 * i];
    if (x >= x0 && x < x1) tm_dem_set_frozen(a, i, 1);
  }
  xr = tm_dem_positions(a);
  /* the band now at the far side (x < far_x after the turn: take by tag) */
  for (int t = nb; t < na; t++) {
    int i = tm_dem_index_of(a, t);
    if (start[4 * t] >= -h + 2 * sp && start[4 * t] < -h + 5 * sp) {
      tm_dem_set_frozen(a, i, 0);
      nrel++;
    }
  }
  long rb0 = tm_dem_rebuilds(a);
  s1 = tm_dem_run(a, &m1, 200, why, sizeof why);
  CHECK(s1 == TM_OK, "run after the switch failed: %s", why);
  double wps = (double)(tm_dem_work(a) - w0) / (double)(tm_dem_steps(a) - st0);
  printf("switch: %d released, band frozen again: %.0f particles per step (%d mobile), %ld "
         "rebuilds for 200 steps\n",
         nrel, wps, nrel, tm_dem_rebuilds(a) - rb0);
  CHECK(wps > nrel && wps < 3.5 * nrel, "work per step %.0f for %d mobile", wps, nrel);
  free(start);
  tm_dem_destroy(a);
  tm_dem_destroy(b);
}

/* The driver asks between units of work; the first question comes after the
 * set-up (placement, first neighbour list). Cancel 1.5 s into the steps. */
static double t_first = 0, t_asked = 0, t_last = 0, gap = 0;
static int cancel_after(void *user) {
  (void)user;
  double t = now();
  if (t_first == 0) t_first = t;
  if (t_last > 0 && t - t_last > gap) gap = t - t_last; /* the longest unit */
  t_last = t;
  if (t_asked == 0 && t > t_first + 1.5) t_asked = t;
  return t_asked > 0;
}

static void cancel(void) {
  const char *text =
      "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":100000}],"
      "\"container\":{\"shape\":\"cylinder\",\"radius\":0.1,\"length\":0.05},"
      "\"rotation\":{\"rpm\":10,\"revolutions\":1},\"dem\":{\"dt\":2e-5},"
      "\"outputs\":[\"kinetic_energy\"]}";
  size_t off;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  tm_status st = tm_scene_check(scene, NULL, NULL, &errs);
  CHECK(st == TM_OK, "1e5 scene refused");
  tm_run_opts o = {0};
  o.threads = 1;
  o.cancelled = cancel_after;
  tm_result r;
  tm_result_init(&r);
  double t0 = now();
  st = tm_run(scene, &o, &r, &errs);
  double t1 = now();
  printf("cancel: 1e5 particles, set-up %.2f s, longest unit of work %.3f s, asked at %.2f s, "
         "stopped %.3f s later (%s)\n",
         t_first - t0, gap, t_asked - t0, t1 - t_asked, tm_status_name(st));
  CHECK(st == TM_ECANCELED, "expected a cancelled run, got %s", tm_status_name(st));
  /* a request waits at most one unit of work */
  CHECK(t_asked > 0 && t1 - t_asked < 1.0, "stopped %.3f s after the request", t1 - t_asked);
  CHECK(gap > 0 && gap < 1.0, "a unit of work took %.3f s: cancel would wait that long", gap);
  tm_result_free(&r);
  tm_errors_free(&errs);
  cJSON_Delete(scene);
}

static int add_weight(void *user, tm_dem_system *s, const tm_dem_model *m, long step) {
  (void)m, (void)step;
  const double g = *(const double *)user;
  const double *mass = tm_dem_masses(s);
  for (int i = 0; i < tm_dem_count(s); i++) {
    double f[3] = {0, -mass[i] * g, 0};
    tm_dem_add_force(s, i, f, NULL);
  }
  return 0;
}

static int stop_at(void *user, tm_dem_system *s, const tm_dem_model *m, long step) {
  (void)s, (void)m;
  return step >= *(const long *)user;
}

static void hooks(void) {
  int nm;
  tm_dem_model m1, m2;
  double sp = 2.02 * A, h = 0.5 * 29 * sp, g = 9.81;
  model(&m1, h + sp);
  model(&m2, h + sp);
  m1.gravity[1] = 0;
  m2.gravity[1] = -g;
  /* every particle mobile, lifted a little so the bed falls and collides */
  tm_dem_system *a = bed(30, 2, 1, -1e9, &nm, -1e9, 1e9);
  tm_dem_system *b = bed(30, 2, 1, -1e9, &nm, -1e9, 1e9);
  tm_dem_set_step_hook(a, add_weight, &g);
  char why[256];
  tm_dem_forces(a, &m1);
  tm_dem_forces(b, &m2);
  /* the hook acts from the first step's forces on; so that both start the
   * same, give a its first weight by hand (tm_dem_forces runs no hook) */
  add_weight(&g, a, &m1, 0);
  tm_dem_run(a, &m1, 3000, why, sizeof why);
  tm_dem_run(b, &m2, 3000, why, sizeof why);
  double worst = 0;
  const double *xa = tm_dem_positions(a), *xb = tm_dem_positions(b);
  for (int t = 0; t < tm_dem_count(a); t++) {
    int i = tm_dem_index_of(a, t), j = tm_dem_index_of(b, t);
    worst = fmax(worst, fabs(xa[4 * i + 1] - xb[4 * j + 1]));
  }
  double fall = xb[4 * tm_dem_index_of(b, 0) + 1] - (-0.5 * 29 * sp);
  printf("hook: weight by hook against gravity, 3000 steps: max difference %.3g m (particle 0 moved %.3g m in y)\n",
         worst, fall);
  CHECK(worst < 1e-12, "the weight hook differs from gravity by %.3g m", worst);
  tm_dem_destroy(a);
  tm_dem_destroy(b);
  /* stop: serial (900 particles) and a team of two (14,400) */
  for (int pass = 0; pass < 2; pass++) {
    int side = pass ? 60 : 30;
    tm_dem_system *s = tm_dem_create(side * side * 4, pass ? 2 : 1);
    double hh = 0.5 * (side - 1) * sp;
    for (int i = 0; i < side; i++)
      for (int j = 0; j < side; j++)
        for (int k = 0; k < 4; k++)
          tm_dem_add(s, -hh + i * sp, -hh + j * sp, A + k * sp, A, MAT.density, 0);
    tm_dem_model m;
    model(&m, hh + sp);
    tm_dem_forces(s, &m);
    long at = 37;
    tm_dem_set_step_hook(s, stop_at, &at);
    tm_status st = tm_dem_run(s, &m, 500, why, sizeof why);
    printf("hook: stop at step %ld, %d threads: stopped at %ld (%ld by the team), angle %.6g\n",
           at, tm_dem_threads(s), tm_dem_steps(s), tm_dem_team_steps(s), m.angle);
    CHECK(st == TM_OK && tm_dem_steps(s) == at, "stopped at %ld, expected %ld", tm_dem_steps(s),
          at);
    CHECK(fabs(tm_dem_time(s) - at * m.dt) < 1e-15, "time %.17g after %ld steps", tm_dem_time(s),
          at);
    tm_dem_destroy(s);
  }
}

int main(void) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  gsl_set_error_handler_off();
  cost();
  invisible(30, 1);
  invisible(64, 2);
  cancel();
  hooks();
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
