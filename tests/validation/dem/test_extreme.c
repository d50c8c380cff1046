/* Stiff and extreme scenes through tm_scene_check + tm_run: 200 GPa steel
 * spheres of 1 mm, an overdamped contact (e = 0.01), a 10:1 size ratio, a
 * single particle and an empty drum each run stably (status successful, every
 * particle still inside, finite energy) at the automatic step; a user step
 * above the stable limit is refused naming /dem/dt and the limit; and a run
 * forced past the limit through the kernels stops with TM_EUNSTABLE and a
 * message instead of returning numbers. */
#include <gsl/gsl_errno.h>
#include <stdlib.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static cJSON *parse(const char *text) {
  size_t off;
  cJSON *s = tm_scene_parse(text, strlen(text), &off);
  if (!s) printf("bad JSON at %zu: %s\n", off, text);
  return s;
}

/* Checks and runs; returns the result doc (caller frees) or NULL. */
static cJSON *run(const char *label, const char *text, long want_particles) {
  cJSON *scene = parse(text);
  if (!scene) {
    CHECK(0, "%s: scene does not parse", label);
    return NULL;
  }
  tm_errors errs = {0};
  tm_limits lim = tm_limits_default();
  tm_status st = tm_scene_check(scene, &lim, NULL, &errs);
  for (size_t i = 0; i < errs.count; i++)
    printf("  %s: refused %s: %s\n", label, errs.items[i].pointer, errs.items[i].detail);
  CHECK(st == TM_OK, "%s: scene refused", label);
  cJSON *doc = NULL;
  if (st == TM_OK) {
    tm_run_opts o = {0};
    o.threads = 1;
    tm_result r;
    tm_result_init(&r);
    st = tm_run(scene, &o, &r, &errs);
    for (size_t i = 0; i < errs.count; i++)
      printf("  %s: %s: %s\n", label, errs.items[i].pointer, errs.items[i].detail);
    CHECK(st == TM_OK, "%s: run failed (%s)", label, tm_status_name(st));
    double n = cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/particles"));
    double ke = cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/kinetic_energy_final"));
    double dt = cJSON_GetNumberValue(tm_json_at(r.doc, "/summary/dt"));
    double wall = cJSON_GetNumberValue(tm_json_at(r.doc, "/cost/wall_seconds"));
    double steps = cJSON_GetNumberValue(tm_json_at(r.doc, "/cost/steps"));
    printf("%-22s %s: %g particles, dt %.3g s, %g steps, KE %.3g J, %.1f s\n", label,
           st == TM_OK ? "ok" : "FAILED", n, dt, steps, ke, wall);
    CHECK(n == (double)want_particles, "%s: %g particles at the end, want %ld", label, n,
          want_particles);
    CHECK(isfinite(ke) && ke >= 0, "%s: kinetic energy %g", label, ke);
    doc = cJSON_Duplicate(r.doc, 1);
    tm_result_free(&r);
  }
  tm_errors_free(&errs);
  cJSON_Delete(scene);
  return doc;
}

int main(void) {
  gsl_set_error_handler_off();
  cJSON *d;
  /* steel: Y = 200 GPa, 1 mm spheres: Rayleigh time ~1 us */
  d = run("steel 200 GPa",
          "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"density\":7800,"
          "\"youngs_modulus\":2e11,\"poisson\":0.3,\"restitution\":0.9,\"friction\":0.3,"
          "\"count\":150}],\"container\":{\"radius\":0.012,\"length\":0.008},"
          "\"fill\":{\"method\":\"pour\"},"
          "\"rotation\":{\"rpm\":30,\"revolutions\":0.004},\"dem\":{\"settle\":{\"max_time\":0.006}},"
          "\"outputs\":[\"kinetic_energy\"]}",
          150);
  if (d) {
    double dt = cJSON_GetNumberValue(tm_json_at(d, "/summary/dt"));
    double tr = cJSON_GetNumberValue(tm_json_at(d, "/summary/t_rayleigh"));
    CHECK(dt <= 0.2 * tr * (1 + 1e-12), "steel: dt %g above 0.2 Rayleigh %g", dt, tr);
  }
  cJSON_Delete(d);
  /* overdamped: e = 0.01 (the damping bound limits the step) */
  d = run("overdamped e=0.01",
          "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"restitution\":0.01,"
          "\"count\":300}],\"container\":{\"radius\":0.015,\"length\":0.008},"
          "\"rotation\":{\"rpm\":30,\"revolutions\":0.03},\"dem\":{\"settle\":{\"max_time\":0.08}},"
          "\"outputs\":[\"kinetic_energy\"]}",
          300);
  if (d) {
    const cJSON *g = tm_json_at(d, "/summary/species/0/damping_gamma");
    printf("  overdamped gamma = %.4g, t_damping %.3g s\n", cJSON_GetNumberValue(g),
           cJSON_GetNumberValue(tm_json_at(d, "/summary/t_damping")));
    double err = cJSON_GetNumberValue(tm_json_at(d, "/error/estimate"));
    CHECK(err < 0.01, "overdamped: restitution error %g at the automatic step", err);
  }
  cJSON_Delete(d);
  /* 10:1 size ratio */
  d = run("size ratio 10:1",
          "{\"engine\":\"dem\",\"species\":[{\"name\":\"big\",\"radius\":0.004,\"count\":3},"
          "{\"name\":\"small\",\"radius\":0.0004,\"count\":1200}],"
          "\"container\":{\"radius\":0.026,\"length\":0.0095},"
          "\"rotation\":{\"rpm\":30,\"revolutions\":0.02},\"dem\":{\"settle\":{\"max_time\":0.04}},"
          "\"outputs\":[\"kinetic_energy\",\"segregation\"]}",
          1203);
  cJSON_Delete(d);
  d = run("single particle",
          "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":1}],"
          "\"container\":{\"radius\":0.01,\"length\":0.005},"
          "\"rotation\":{\"rpm\":30,\"revolutions\":0.1},\"dem\":{\"settle\":{\"max_time\":0.1}}}",
          1);
  cJSON_Delete(d);
  d = run("empty drum",
          "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":0}],"
          "\"container\":{\"radius\":0.01,\"length\":0.005},"
          "\"rotation\":{\"rpm\":30,\"revolutions\":0.1},\"dem\":{\"settle\":{\"max_time\":0.01}}}",
          0);
  cJSON_Delete(d);

  /* a user step above the stable limit is refused with the limit */
  {
    cJSON *scene = parse("{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":10}],"
                         "\"dem\":{\"dt\":1e-4}}");
    tm_errors errs = {0};
    tm_status st = tm_scene_check(scene, NULL, NULL, &errs);
    int found = 0;
    for (size_t i = 0; i < errs.count; i++) {
      printf("  dt refusal: %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
      if (strcmp(errs.items[i].pointer, "/dem/dt") == 0 &&
          strstr(errs.items[i].detail, "stable limit"))
        found = 1;
    }
    CHECK(st == TM_EINVAL && found, "dt above the limit must be refused at /dem/dt");
    tm_errors_free(&errs);
    cJSON_Delete(scene);
  }

  /* blow-up: the kernels driven at 3 contact times per step */
  {
    tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3,
                           .friction = 0.5, .wall_friction = 0.5, .restitution = 0.9};
    tm_dem_model m;
    dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
    double a = 1e-3, mass = mat.density * 4.0 / 3.0 * M_PI * a * a * a;
    double tc = tm_dem_hertz_time(0.5 * mass, 0.5 * a, m.pair[0][0].ystar, 1.0);
    m.dt = 3 * tc;
    m.v_bound = 4 * (1.0 + 1.0);
    tm_dem_system *s = tm_dem_create(2, 1);
    tm_dem_add(s, -1.2 * a, 0, 0, a, mat.density, 0);
    tm_dem_add(s, 1.2 * a, 0, 0, a, mat.density, 0);
    tm_dem_set_velocity(s, 0, 0.5, 0, 0);
    tm_dem_set_velocity(s, 1, -0.5, 0, 0);
    char why[320] = "";
    tm_status st = tm_dem_run(s, &m, 100, why, sizeof why);
    printf("  blow-up at dt = 3 t_c: %s: %s\n", tm_status_name(st), why);
    CHECK(st == TM_EUNSTABLE && strstr(why, "kinetic energy grew"),
          "a step of 3 t_c must be stopped as unstable");
    tm_dem_destroy(s);
  }
  printf("%s (%d failures)\n", dem_failures ? "FAILED" : "passed", dem_failures);
  return dem_failures ? 1 : 0;
}
