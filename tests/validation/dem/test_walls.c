/* Polygon profile walls (tm_dem_profile) against closed forms, in a
 * non-convex outline: a V-shaped floor (edges at 30 and 60 degrees, a concave
 * corner of the material at the bottom) with a shelf whose inner end is a
 * vertex poking into the material (a reflex corner of the polygon):
 *
 *   (-0.02,0.02) +-----------------------------+ (0.02,0.02)
 *                |                             |
 *   (-0.02,yL)   +------+ L                    |
 *                        \  60 deg             + R (0.02, yR)
 *                         \              ___/   30 deg
 *                          V (0,-0.01) _/
 *
 * 1. A sphere resting in the concave corner V touches both edges at once:
 *    with mu = 0 the two normal forces N1, N2 balance gravity (statics: two
 *    equations, closed form) and each overlap is the Hertz overlap of its
 *    force; the same at a container angle of 0.7 rad with gravity turned
 *    with it (the wall turns with the container).
 * 2. Sliding along an edge: on the 30 degree edge with mu = 0.1 < (2/7) tan
 *    30 the sphere slides and spins up: a = g (sin 30 - mu cos 30) along the
 *    edge (Coulomb; tests/validation/dem/test_friction.c does the plane).
 * 3. Energy: e = 1, mu = 0 spheres bouncing in the outline under gravity
 *    (they hit the corner V, the edges and the reflex vertex L): kinetic +
 *    gravitational + elastic energy stays within 1e-4 of its start (the bound
 *    of test_energy.c for planes; 64 steps per contact, see energy()). */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_rng.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

#define A 1e-3

static double yL, yR;

static void outline(tm_dem_profile *p) {
  yR = -0.01 + 0.02 * tan(M_PI / 6);
  yL = -0.01 + 0.01 * tan(M_PI / 3);
  double xy[] = {0, -0.01, 0.02, yR, 0.02, 0.02, -0.02, 0.02, -0.02, yL, -0.01, yL};
  const char *why = NULL;
  int bad = tm_dem_profile_set(p, xy, 6, 1, &why);
  CHECK(bad == -1, "outline refused at vertex %d: %s", bad, why ? why : "");
}

static void model(tm_dem_model *m, const tm_dem_material *mat) {
  dem_test_model(m, mat, TM_DEM_DAMP_CALIBRATED);
  outline(&m->profile);
  /* end walls at z = 0 and z = 0.004 */
  m->nwalls = 2;
  m->walls[0] = (tm_dem_wall){.kind = TM_DEM_WALL_PLANE, .n = {0, 0, 1}, .d = 0, .rotates = 1};
  m->walls[1] = (tm_dem_wall){.kind = TM_DEM_WALL_PLANE, .n = {0, 0, -1}, .d = -0.004, .rotates = 1};
  m->skin = 0.5 * A;
  for (int k = 0; k < 2; k++) m->lo[k] = -0.04, m->hi[k] = 0.04;
  m->lo[2] = -0.01, m->hi[2] = 0.014;
}

static void corner(double angle) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .friction = 0,
                         .wall_friction = 0, .restitution = 0.3};
  tm_dem_model m;
  model(&m, &mat);
  double g = 9.81, c = cos(angle), sn = sin(angle);
  m.gravity[0] = -g * -sn, m.gravity[1] = -g * c; /* (0, -g) turned by angle */
  m.angle = angle;
  double mass = mat.density * 4.0 / 3.0 * M_PI * A * A * A;
  double tc = tm_dem_hertz_time(mass, A, m.wall[0].ystar, 0.05);
  m.dt = tc / 40;
  m.v_bound = 10;
  /* start near the corner, in the container frame, then turned */
  double n1[2] = {-sin(M_PI / 6), cos(M_PI / 6)};  /* inward normal of V->R */
  double n2[2] = {sin(M_PI / 3), cos(M_PI / 3)};   /* inward normal of L->V */
  /* centre at distance A from both lines: V + A (n1 + n2) / (1 + n1.n2) */
  double dd = 1 + n1[0] * n2[0] + n1[1] * n2[1];
  double q[2] = {A * (n1[0] + n2[0]) / dd, -0.01 + A * (n1[1] + n2[1]) / dd};
  tm_dem_system *s = tm_dem_create(1, 1);
  tm_dem_add(s, c * q[0] - sn * q[1], sn * q[0] + c * q[1], 0.002, A, mat.density, 0);
  char why[256];
  tm_dem_forces(s, &m);
  tm_status st = tm_dem_run(s, &m, (long)(0.1 / m.dt), why, sizeof why);
  CHECK(st == TM_OK, "corner run failed: %s", why);
  const double *p = tm_dem_positions(s), *v = tm_dem_velocities(s);
  /* back in the container frame */
  double x = c * p[0] + sn * p[1], y = -sn * p[0] + c * p[1];
  /* statics: N1 n1 + N2 n2 = m g (0, 1) */
  double det = n1[0] * n2[1] - n1[1] * n2[0];
  double N1 = (0 * n2[1] - mass * g * n2[0]) / det, N2 = (n1[0] * mass * g - n1[1] * 0) / det;
  double kn = 4.0 / 3.0 * m.wall[0].ystar * sqrt(A);
  double a1 = A - ((x - 0) * n1[0] + (y + 0.01) * n1[1]);
  double a2 = A - ((x - 0) * n2[0] + (y + 0.01) * n2[1]);
  double F1 = a1 > 0 ? kn * pow(a1, 1.5) : 0, F2 = a2 > 0 ? kn * pow(a2, 1.5) : 0;
  printf("corner at %.2f rad: N1 %.6g N (closed form %.6g), N2 %.6g N (%.6g), speed %.2g m/s\n",
         angle, F1, N1, F2, N2, hypot(v[0], v[1]));
  /* 1e-3: the damped rest state after 0.1 s (speed printed, ~0) */
  CHECK(fabs(F1 - N1) < 1e-3 * N1 && fabs(F2 - N2) < 1e-3 * N2,
        "corner forces (%g, %g), closed form (%g, %g)", F1, F2, N1, N2);
  /* the kernel's own wall force on the sphere must balance gravity */
  const double *f = tm_dem_forces_now(s);
  CHECK(fabs(f[0] + mass * m.gravity[0]) < 1e-3 * mass * g &&
            fabs(f[1] + mass * m.gravity[1]) < 1e-3 * mass * g,
        "wall force (%g, %g) vs weight %g", f[0], f[1], mass * g);
  tm_dem_destroy(s);
}

static void slide(void) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .friction = 0.1,
                         .wall_friction = 0.1, .restitution = 0.5};
  tm_dem_model m;
  model(&m, &mat);
  double g = 9.81, th = M_PI / 6;
  m.gravity[1] = -g;
  double mass = mat.density * 4.0 / 3.0 * M_PI * A * A * A;
  double kn = 4.0 / 3.0 * m.wall[0].ystar * sqrt(A);
  double alpha = pow(mass * g * cos(th) / kn, 2.0 / 3.0);
  double tc = tm_dem_hertz_time(mass, A, m.wall[0].ystar, 0.1);
  double tr = tm_dem_rayleigh_time(A, mat.density, mat.youngs, mat.poisson);
  m.dt = tm_dem_auto_dt(tc, tr, INFINITY, 0.2, 32);
  m.v_bound = 100;
  /* on the edge V->R, 0.018 m along it from V, at the static overlap */
  double e[2] = {cos(th), sin(th)}, n1[2] = {-sin(th), cos(th)};
  double s0 = 0.018, h = A - alpha;
  tm_dem_system *s = tm_dem_create(1, 1);
  tm_dem_add(s, s0 * e[0] + h * n1[0], -0.01 + s0 * e[1] + h * n1[1], 0.002, A, mat.density, 0);
  tm_dem_forces(s, &m);
  char why[256];
  double t1 = 0.01, t2 = 0.05, u1 = 0, u2 = 0;
  long n1s = (long)(t1 / m.dt), n2s = (long)(t2 / m.dt);
  tm_status st = tm_dem_run(s, &m, n1s, why, sizeof why);
  const double *v = tm_dem_velocities(s);
  u1 = v[0] * e[0] + v[1] * e[1];
  st = st == TM_OK ? tm_dem_run(s, &m, n2s - n1s, why, sizeof why) : st;
  CHECK(st == TM_OK, "slide run failed: %s", why);
  v = tm_dem_velocities(s);
  u2 = v[0] * e[0] + v[1] * e[1];
  double acc = (u2 - u1) / ((n2s - n1s) * m.dt);
  double want = -g * (sin(th) - 0.1 * cos(th)); /* down the edge: -e */
  printf("slide on the 30 degree edge, mu 0.1: a = %.5f m/s^2 (closed form %.5f)\n", acc, want);
  /* 1 %: the start-up transient of the tangential spring (test_friction.c) */
  CHECK(fabs(acc - want) < 0.01 * fabs(want), "sliding acceleration %.5f, expected %.5f", acc,
        want);
  tm_dem_destroy(s);
}

static void energy(void) {
  tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .friction = 0,
                         .wall_friction = 0, .restitution = 1};
  tm_dem_model m;
  model(&m, &mat);
  m.gravity[1] = -9.81;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 5);
  tm_dem_system *s = tm_dem_create(200, 1);
  /* 45 spheres on a jittered lattice above the V and the shelf, falling in */
  double vmax = 0;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 15; c++) {
      double x = -0.0175 + 0.0025 * c + 2e-4 * (2 * gsl_rng_uniform(rng) - 1);
      double y = 0.0115 + 0.0025 * r + 2e-4 * (2 * gsl_rng_uniform(rng) - 1);
      int id = tm_dem_add(s, x, y, 0.002, A, mat.density, 0);
      double u = 0.3 * (2 * gsl_rng_uniform(rng) - 1), w = 0.3 * (2 * gsl_rng_uniform(rng) - 1);
      tm_dem_set_velocity(s, id, u, w, 0);
      vmax = fmax(vmax, hypot(u, w));
    }
  /* and one thrown at the shelf's vertex L from where L is the closest point
   * of both its edges (it must bounce off the vertex as off a point) */
  int thrown = tm_dem_add(s, -0.01 + 2.2 * A * cos(M_PI / 3), yL + 2.2 * A * sin(M_PI / 3), 0.002,
                          A, mat.density, 0);
  tm_dem_set_velocity(s, thrown, -0.3 * cos(M_PI / 3), -0.3 * sin(M_PI / 3), 0);
  double mass = mat.density * 4.0 / 3.0 * M_PI * A * A * A;
  double vimp = 2 * (vmax + sqrt(2 * 9.81 * 0.03));
  double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * A, m.pair[0][0].ystar, vimp);
  double tr = tm_dem_rayleigh_time(A, mat.density, mat.youngs, mat.poisson);
  /* 64 steps per contact: the drift is integration error (measured: 8.8e-5
   * at 32, 2.5e-5 at 64, the dt^2 of velocity Verlet), and these spheres hit
   * faster than the ones of test_energy.c */
  m.dt = tm_dem_auto_dt(tc, tr, INFINITY, 0.2, 64);
  m.v_bound = 20;
  tm_dem_forces(s, &m);
  double ke, pg, pe;
  tm_dem_energy(s, &m, &ke, &pg, &pe);
  /* reference the potential at the lowest point so the total is positive */
  double e0 = ke + pg + pe + 46 * mass * 9.81 * 0.01, worst = 0;
  char why[256];
  long nsteps = 60000, chunk = 10;
  int vertex_hits = 0;
  for (long k = 0; k < nsteps; k += chunk) {
    tm_status st = tm_dem_run(s, &m, chunk, why, sizeof why);
    CHECK(st == TM_OK, "energy run failed: %s", why);
    if (st != TM_OK) break;
    tm_dem_energy(s, &m, &ke, &pg, &pe);
    double rel = fabs(ke + pg + pe + 46 * mass * 9.81 * 0.01 - e0) / e0;
    worst = fmax(worst, rel);
    const double *xr = tm_dem_positions(s);
    for (int i = 0; i < tm_dem_count(s); i++)
      if (hypot(xr[4 * i] + 0.01, xr[4 * i + 1] - yL) < A) vertex_hits++; /* touching L */
  }
  printf("energy: 46 elastic spheres in the outline, %ld steps (dt %.3g s): largest relative "
         "change %.3e; near the reflex vertex L at %d samples\n",
         nsteps, m.dt, worst, vertex_hits);
  CHECK(worst < 1e-4, "relative energy change %.3e >= 1e-4", worst);
  CHECK(vertex_hits > 0, "no sphere touched the reflex vertex");
  tm_dem_destroy(s);
  gsl_rng_free(rng);
}

/* The outline checks: a self-crossing one and a clockwise one are refused. */
static void refusals(void) {
  tm_dem_profile p;
  const char *why = NULL;
  double bow[] = {0, 0, 1, 1, 1, 0, 0, 1}; /* edges cross */
  CHECK(tm_dem_profile_set(&p, bow, 4, 1, &why) >= 0, "a bow tie must be refused");
  printf("bow tie refused: %s\n", why);
  double cw[] = {0, 0, 0, 1, 1, 1, 1, 0};
  CHECK(tm_dem_profile_set(&p, cw, 4, 1, &why) >= 0, "a clockwise square must be refused");
  printf("clockwise refused: %s\n", why);
  double sq[] = {-1, -1, 1, -1, 1, 1, -1, 1};
  CHECK(tm_dem_profile_set(&p, sq, 4, 1, &why) == -1, "a square must be accepted");
  CHECK(fabs(tm_dem_profile_distance(&p, 0.5, 0) - 0.5) < 1e-15 &&
            fabs(tm_dem_profile_distance(&p, 2, 0) + 1) < 1e-15,
        "signed distance to the square");
}

/* The scene side: container.shape "polygon" with vertices (a square with an
 * inward baffle, non-convex) runs through tm_scene_check + tm_run (a particle
 * leaving would fail the run) and settles; a bow tie is refused naming its
 * vertex. */
#define BAFFLED                                                                         \
  "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":300,"            \
  "\"youngs_modulus\":1e6}],\"container\":{\"shape\":\"polygon\",\"length\":0.006," \
  "\"vertices\":%s},\"rotation\":{\"rpm\":30,\"revolutions\":0.1},"                 \
  "\"dem\":{\"settle\":{\"max_time\":0.15},\"contact_steps\":10},"                  \
  "\"outputs\":[\"kinetic_energy\"],\"snapshots\":{\"revolutions\":[]}}"
static void scene(void) {
  char text[2048];
  snprintf(text, sizeof text, BAFFLED,
           "[[-0.02,-0.02],[0.02,-0.02],[0.02,0.02],[0.002,0.02],[0.002,0.008],"
           "[-0.002,0.008],[-0.002,0.02],[-0.02,0.02]]");
  size_t off;
  cJSON *sc = tm_scene_parse(text, strlen(text), &off);
  tm_errors errs = {0};
  tm_status st = tm_scene_check(sc, NULL, NULL, &errs);
  tm_result r;
  tm_result_init(&r);
  if (st == TM_OK) {
    tm_run_opts o = {0};
    o.threads = 1;
    st = tm_run(sc, &o, &r, &errs);
  }
  for (size_t i = 0; i < errs.count; i++)
    printf("  error %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  CHECK(st == TM_OK, "baffled polygon scene failed");
  double lv = cJSON_GetNumberValue(tm_json_at(r.doc, "/fill/level"));
  CHECK(lv > 0.1 && lv < 0.9, "fill level %.3f of the baffled polygon", lv);
  printf("baffled polygon: %g particles, fill level %.3f, final kinetic energy %.3g J\n",
         cJSON_GetNumberValue(tm_json_at(r.doc, "/cost/particles")),
         cJSON_GetNumberValue(tm_json_at(r.doc, "/fill/level")),
         cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/kinetic_energy_final")));
  tm_result_free(&r);
  tm_errors_free(&errs);
  cJSON_Delete(sc);
  snprintf(text, sizeof text, BAFFLED, "[[-0.02,-0.02],[0.02,0.02],[0.02,-0.02],[-0.02,0.02]]");
  sc = tm_scene_parse(text, strlen(text), &off);
  errs = (tm_errors){0};
  st = tm_scene_check(sc, NULL, NULL, &errs);
  int named = 0;
  for (size_t i = 0; i < errs.count; i++) {
    printf("  bow tie: %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
    named |= strncmp(errs.items[i].pointer, "/container/vertices", 19) == 0;
  }
  CHECK(st == TM_EINVAL && named, "a bow-tie outline must be refused at /container/vertices");
  tm_errors_free(&errs);
  cJSON_Delete(sc);
}

int main(void) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  gsl_set_error_handler_off();
  refusals();
  corner(0);
  corner(0.7);
  slide();
  energy();
  scene();
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
