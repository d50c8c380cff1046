/* Friction. (1) The contact law alone: a sphere held at a fixed overlap on a
 * wall and dragged tangentially; the tangential force follows the Mindlin
 * spring kt s (kt = 8 G* sqrt(R* alpha)) until it reaches mu fn, then stays at
 * mu fn, never above. (2) A sphere on a slope (gravity tilted by theta against a
 * plane wall): closed forms of rigid-body mechanics, rolling without slipping
 * a = 5/7 g sin(theta) while tan(theta) <= 7 mu / 2, sliding
 * a = g (sin(theta) - mu cos(theta)) beyond, each within 1 %. */
#include <gsl/gsl_errno.h>

#include "dem_test.h"

static void coulomb(void) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0.4, .wall_friction = 0.4, .restitution = 0.5};
  tm_dem_contact_coef c;
  tm_dem_coef_init(&c, &mat, NULL, TM_DEM_DAMP_CALIBRATED, 1);
  double a = 1e-3, alpha = 2e-6, dt = 1e-6, u = 0.01; /* drag speed, m/s */
  double d[3] = {0, -(a - alpha), 0};                 /* wall below */
  double vrel[3] = {u, 0, 0};                          /* wall moves +x relative */
  double s[3] = {0, 0, 0}, f[3], fn;
  double kt = 8 * c.gstar * sqrt(a * alpha);
  double fn0 = 4.0 / 3.0 * c.ystar * sqrt(a) * alpha * sqrt(alpha);
  int slipped = 0;
  double worst_over = 0, worst_lin = 0;
  for (int k = 1; k <= 400; k++) {
    tm_dem_contact(&c, TM_DEM_DAMP_CALIBRATED, a, 0, 1.0 / 1e-5, 0, d, vrel, s, dt, 1, f, &fn);
    double ft = hypot(f[0], f[2]);
    double lim = c.mu * fn;
    if (ft > lim) worst_over = fmax(worst_over, (ft - lim) / lim);
    double spring = kt * u * dt * k;
    if (spring < lim) {
      worst_lin = fmax(worst_lin, fabs(ft - spring) / spring);
    } else {
      slipped = 1;
      CHECK(fabs(ft - lim) < 1e-12 * lim, "sliding force %.15g != mu fn %.15g", ft, lim);
    }
    CHECK(f[0] > 0, "friction must drag the sphere along with the wall");
  }
  printf("Coulomb: fn = %.6g N (Hertz %.6g), kt = %.6g N/m, mu fn = %.6g N, spring "
         "phase max rel. dev %.2e, max excess over mu fn %.2e, slipped %d\n",
         fn, fn0, kt, c.mu * fn, worst_lin, worst_over, slipped);
  CHECK(fabs(fn - fn0) < 1e-12 * fn0, "normal force %.15g vs Hertz %.15g", fn, fn0);
  CHECK(worst_lin < 1e-12, "the spring phase must be linear in s");
  CHECK(worst_over < 1e-12, "tangential force above the Coulomb limit by %.3e", worst_over);
  CHECK(slipped, "the drag should have reached the Coulomb limit");
}

/* Acceleration along the slope of one sphere released at rest on a plane. */
static double slope(double theta_deg, double mu, double *omega_ratio) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = mu, .wall_friction = mu, .restitution = 0.3};
  tm_dem_model m;
  dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
  double th = theta_deg * M_PI / 180, g = 9.81;
  m.gravity[0] = g * sin(th);
  m.gravity[1] = -g * cos(th);
  m.nwalls = 1;
  m.walls[0].kind = TM_DEM_WALL_PLANE;
  m.walls[0].n[1] = 1; /* the floor y = 0 */
  for (int k = 0; k < 3; k++) m.lo[k] = -0.01, m.hi[k] = 1.0;
  double a = 1e-3, mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
  /* start at the static overlap under the normal load */
  double ys = m.wall[0].ystar;
  double alpha = pow(mass * g * cos(th) / (4.0 / 3.0 * ys * sqrt(a)), 2.0 / 3.0);
  tm_dem_system *s = tm_dem_create(1, 1);
  tm_dem_add(s, 0, a - alpha, 0.005, a, mat.density, 0);
  double tc = tm_dem_hertz_time(mass, a, ys, 0.1);
  double tr = tm_dem_rayleigh_time(a, mat.density, mat.youngs, mat.poisson);
  m.dt = tm_dem_auto_dt(tc, tr, INFINITY, 0.2, 32);
  m.v_bound = 100;
  tm_dem_forces(s, &m);
  /* least squares x(t) = x0 + v0 t + a t^2 / 2 over 0.02 .. 0.12 s */
  double T = 0.12, t0 = 0.02;
  long n = (long)(T / m.dt), every = n / 400;
  double S[5] = {0}, B[3] = {0};
  char why[256];
  for (long k = 0; k < n; k += every) {
    if (tm_dem_run(s, &m, every, why, sizeof why) != TM_OK) {
      printf("run failed: %s\n", why);
      return NAN;
    }
    double t = tm_dem_time(s), x = tm_dem_positions(s)[0];
    if (t < t0) continue;
    double p[3] = {1, t, 0.5 * t * t};
    for (int i = 0; i < 3; i++) B[i] += p[i] * x;
    S[0] += 1, S[1] += t, S[2] += t * t, S[3] += t * t * t, S[4] += t * t * t * t;
  }
  /* normal equations of the basis (1, t, t^2/2) */
  double M[3][3] = {{S[0], S[1], 0.5 * S[2]},
                    {S[1], S[2], 0.5 * S[3]},
                    {0.5 * S[2], 0.5 * S[3], 0.25 * S[4]}};
  /* Cramer's rule for the third unknown */
  double det = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
               M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
               M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  double det3 = M[0][0] * (M[1][1] * B[2] - B[1] * M[2][1]) -
                M[0][1] * (M[1][0] * B[2] - B[1] * M[2][0]) +
                B[0] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  double acc = det3 / det;
  /* rolling: -omega_z a = v_x */
  *omega_ratio = -tm_dem_spins(s)[2] * a / tm_dem_velocities(s)[0];
  tm_dem_destroy(s);
  return acc;
}

/* Tangential history across neighbour-list rebuilds and reordering: two
 * overlapping spheres sheared at constant speed, once with the list built
 * once and once rebuilt (and re-sorted: the spheres are added out of cell
 * order) before every step; the tangential forces must agree to round-off. */
static void history_rebuilds(void) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0.5, .wall_friction = 0.5, .restitution = 0.5};
  double a = 1e-3, f[2][3];
  for (int run = 0; run < 2; run++) {
    tm_dem_model m;
    dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
    m.dt = 1e-6;
    /* run 0: a skin wide enough that the first list serves throughout; run 1:
     * a rebuild before every step */
    m.skin = run == 0 ? 1e-3 : 1e-9;
    tm_dem_system *s = tm_dem_create(2, 1);
    tm_dem_add(s, 0.02, 0, 0, a, mat.density, 0);          /* tag 0: far cell */
    tm_dem_add(s, 0.02 - 2 * a + 2e-6, 0, 0, a, mat.density, 0); /* tag 1 */
    tm_dem_forces(s, &m);
    char why[256];
    for (int k = 0; k < 50; k++) {
      /* keep the overlap, shear along z at 1 cm/s (stays below mu fn) */
      for (int i = 0; i < 2; i++) {
        int t0 = tm_dem_tags(s)[i] == 0;
        tm_dem_set_velocity(s, i, 0, 0, t0 ? 0.01 : 0);
        tm_dem_set_spin(s, i, 0, 0, 0);
        tm_dem_set_position(s, i, t0 ? 0.02 : 0.02 - 2 * a + 2e-6, 0, tm_dem_positions(s)[4 * i + 2]);
      }
      if (run == 1) tm_dem_rebuild(s, &m);
      tm_dem_run(s, &m, 1, why, sizeof why);
    }
    int i0 = tm_dem_index_of(s, 0);
    for (int q = 0; q < 3; q++) f[run][q] = tm_dem_forces_now(s)[8 * i0 + q];
    printf("history %s: %ld rebuilds, force on tag 0 (%.9g, %.9g, %.9g) N, first index %d\n",
           run ? "rebuilt every step" : "built once", tm_dem_rebuilds(s), f[run][0], f[run][1],
           f[run][2], tm_dem_tags(s)[0]);
    CHECK(run == 0 ? tm_dem_rebuilds(s) == 1 : tm_dem_rebuilds(s) >= 50, "rebuild count %ld",
          tm_dem_rebuilds(s));
    tm_dem_destroy(s);
  }
  /* the spring holds the whole shear: kt u dt steps (kt = 8 G* sqrt(R* alpha)) */
  tm_dem_contact_coef c;
  tm_dem_coef_init(&c, &mat, &mat, TM_DEM_DAMP_CALIBRATED, 0);
  double kt = 8 * c.gstar * sqrt(0.5 * a * 2e-6);
  printf("history: spring force %.9g N expected (kt u dt steps)\n", kt * 0.01 * 1e-6 * 50);
  CHECK(fabs(fabs(f[0][2]) - kt * 0.01 * 1e-6 * 50) < 0.02 * kt * 0.01 * 1e-6 * 50,
        "the shear should load the tangential spring to kt u t (%g N)", f[0][2]);
  CHECK(fabs(f[1][2] - f[0][2]) <= 1e-9 * fabs(f[0][2]),
        "tangential force with rebuilds %.12g vs without %.12g", f[1][2], f[0][2]);
}

/* A frozen particle is a boundary of infinite mass that turns with the
 * container: a mobile sphere bouncing on it gets the calibrated restitution,
 * and the frozen one stays on its circle. */
static void frozen_subset(void) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                         .friction = 0.5, .wall_friction = 0.5, .restitution = 0.6};
  tm_dem_model m;
  dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
  double a = 1e-3, mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a, v = 0.5;
  double tc = tm_dem_hertz_time(mass, 0.5 * a, m.pair[0][0].ystar, v);
  m.dt = tc / 2000;
  tm_dem_system *s = tm_dem_create(3, 1);
  int f = tm_dem_add(s, 0, 0, 0, a, mat.density, 0);
  tm_dem_add(s, -2 * a - 1e-5, 0, 0, a, mat.density, 0);
  tm_dem_set_frozen(s, f, 1);
  int r = tm_dem_add(s, 0.03, 0, 0, a, mat.density, 0); /* frozen, turning */
  tm_dem_set_frozen(s, r, 1);
  tm_dem_set_velocity(s, 1, v, 0, 0);
  m.omega = 0; /* the impact first, without rotation */
  char why[256];
  tm_dem_forces(s, &m);
  tm_dem_run(s, &m, 4 * (long)(tc / m.dt), why, sizeof why);
  double vm = 0, x0 = 0;
  for (int i = 0; i < 3; i++) {
    if (tm_dem_tags(s)[i] == 1) vm = tm_dem_velocities(s)[4 * i];
    if (tm_dem_tags(s)[i] == 0) x0 = tm_dem_positions(s)[4 * i];
  }
  printf("frozen partner: rebound %.6f m/s of %.3f (e = %.6f, calibrated %.3f), frozen x %.3g\n",
         -vm, v, -vm / v, mat.restitution, x0);
  CHECK(fabs(-vm / v - mat.restitution) < 2e-3, "e on a frozen sphere %.6f, want %.3f", -vm / v,
        mat.restitution);
  CHECK(x0 == 0, "the frozen sphere moved (x = %g)", x0);
  /* now turn a quarter revolution: the frozen sphere at (0.03, 0) goes to (0, 0.03) */
  for (int i = 0; i < 3; i++)
    if (!tm_dem_frozen_flags(s)[i]) tm_dem_set_velocity(s, i, 0, 0, 0); /* park it */
  m.omega = 2 * M_PI;
  m.dt = 1e-4;
  tm_status st = tm_dem_run(s, &m, 2500, why, sizeof why);
  CHECK(st == TM_OK, "turning run failed: %s", why);
  for (int i = 0; i < 3; i++)
    if (tm_dem_tags(s)[i] == 2) {
      const double *xr = tm_dem_positions(s);
      printf("frozen sphere after a quarter turn: (%.9f, %.9f)\n", xr[4 * i], xr[4 * i + 1]);
      CHECK(fabs(xr[4 * i]) < 1e-9 && fabs(xr[4 * i + 1] - 0.03) < 1e-9,
            "frozen sphere not on its circle");
    }
  tm_dem_destroy(s);
}

int main(void) {
  gsl_set_error_handler_off();
  coulomb();
  history_rebuilds();
  frozen_subset();
  double mu = 0.4; /* rolling while tan(theta) <= 7 mu / 2 = 1.4: theta <= 54.46 deg */
  double th[6] = {20, 45, 52, 57, 60, 75};
  for (int k = 0; k < 6; k++) {
    double t = th[k] * M_PI / 180, g = 9.81, ratio;
    int rolls = tan(t) <= 3.5 * mu;
    double want = rolls ? 5.0 / 7.0 * g * sin(t) : g * (sin(t) - mu * cos(t));
    double acc = slope(th[k], mu, &ratio);
    printf("slope %g deg (tan %.3f, 7mu/2 = %.2f): a = %.6f m/s^2, %s %.6f (%.3f %%), "
           "omega a / v = %.4f\n",
           th[k], tan(t), 3.5 * mu, acc, rolls ? "rolling 5/7 g sin" : "sliding g(sin - mu cos)",
           want, 100 * (acc - want) / want, ratio);
    CHECK(fabs(acc - want) < 0.01 * want, "slope %g: a = %.6f, expected %.6f", th[k], acc, want);
    if (rolls)
      CHECK(fabs(ratio - 1) < 0.01, "rolling without slipping needs omega a = v (got %.4f)", ratio);
    else
      CHECK(ratio < 0.95, "a sliding sphere spins slower than rolling (got %.4f)", ratio);
  }
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
