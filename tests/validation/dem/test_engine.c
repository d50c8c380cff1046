/* The dem engine as a whole: examples pass tm_scene_check; misspelt and
 * contradictory fields are refused naming the field; a small run returns the
 * agreed result keys and only the outputs asked for (PNG and VTK artifacts
 * when asked); the same scene gives the same numbers twice; the fill reached
 * is reported; and a system of 1e6 particles with its neighbour list fits in
 * 1 GiB. */
#include <dirent.h>
#include <gsl/gsl_errno.h>
#include <stdlib.h>

#include "dem_test.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"

static cJSON *parse(const char *text) {
  size_t off;
  return tm_scene_parse(text, strlen(text), &off);
}

/* Refusal of `text` must name `pointer` (prefix match). */
static void refused(const char *text, const char *pointer) {
  cJSON *s = parse(text);
  tm_errors errs = {0};
  tm_status st = s ? tm_scene_check(s, NULL, NULL, &errs) : TM_EINVAL;
  int found = 0;
  for (size_t i = 0; i < errs.count; i++)
    if (strncmp(errs.items[i].pointer, pointer, strlen(pointer)) == 0) {
      found = 1;
      printf("  refused %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
    }
  CHECK(st == TM_EINVAL && found, "scene must be refused at %s: %s", pointer, text);
  tm_errors_free(&errs);
  cJSON_Delete(s);
}

static tm_status run(const char *text, tm_result *r) {
  cJSON *s = parse(text);
  tm_errors errs = {0};
  tm_status st = tm_scene_check(s, NULL, NULL, &errs);
  tm_result_init(r);
  if (st == TM_OK) {
    tm_run_opts o = {0};
    o.threads = 1;
    st = tm_run(s, &o, r, &errs);
  }
  for (size_t i = 0; i < errs.count; i++)
    printf("  error %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
  tm_errors_free(&errs);
  cJSON_Delete(s);
  return st;
}

static void examples(void) {
  DIR *d = opendir(TUMBLER_SOURCE_DIR "/schema/examples");
  struct dirent *e;
  int n = 0;
  while (d && (e = readdir(d))) {
    if (strncmp(e->d_name, "dem-", 4) != 0) continue;
    char path[512];
    snprintf(path, sizeof path, "%s/schema/examples/%s", TUMBLER_SOURCE_DIR, e->d_name);
    FILE *f = fopen(path, "rb");
    static char buf[1 << 16];
    size_t len = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
    if (f) fclose(f);
    buf[len] = 0;
    cJSON *s = parse(buf);
    tm_errors errs = {0};
    tm_estimate est = {0};
    tm_status st = s ? tm_scene_check(s, NULL, &est, &errs) : TM_EINVAL;
    for (size_t i = 0; i < errs.count; i++)
      printf("  %s: %s: %s\n", e->d_name, errs.items[i].pointer, errs.items[i].detail);
    printf("example %s: %s, %.0f particles, %.3g steps\n", e->d_name, tm_status_name(st),
           est.elements, est.steps);
    CHECK(st == TM_OK, "example %s must be valid", e->d_name);
    tm_errors_free(&errs);
    cJSON_Delete(s);
    n++;
  }
  if (d) closedir(d);
  CHECK(n >= 2, "expected dem examples in schema/examples (found %d)", n);
}

#define ONE "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":50}]"

int main(void) {
  gsl_set_error_handler_off();
  examples();
  refused(ONE ",\"container\":{\"radus\":0.05}}", "/container");
  refused(ONE ",\"dem\":{\"dt\":\"fast\"}}", "/dem/dt");
  refused(ONE ",\"fill\":{\"level\":0.3}}", "/fill");
  refused(ONE ",\"outputs\":[\"lacey\"]}", "/outputs/0");
  refused(ONE ",\"outputs\":[\"interface\"]}", "/outputs/0");
  refused("{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"count\":5,\"damping_kd\":3}]}",
          "/species/0/damping_kd");
  refused("{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"mass_fraction\":0.5},"
          "{\"radius\":0.001,\"mass_fraction\":0.4}]}",
          "/species");
  refused("{\"engine\":\"dem\",\"species\":[{\"count\":5}]}", "/species/0/radius");
  refused("{\"engine\":\"dem\",\"species\":[{\"radius\":0.02,\"count\":5}]}", "/container/radius");

  /* result keys; only the asked-for outputs */
  const char *small = "{\"engine\":\"dem\",\"species\":[{\"radius\":0.001,\"mass_fraction\":1}],"
                      "\"container\":{\"radius\":0.012,\"length\":0.006},\"fill\":{\"level\":0.3},"
                      "\"rotation\":{\"rpm\":30,\"revolutions\":0.05},"
                      "\"dem\":{\"settle\":{\"max_time\":0.3}},\"outputs\":[\"kinetic_energy\"]}";
  tm_result r1, r2;
  tm_status st = run(small, &r1);
  CHECK(st == TM_OK, "small run failed");
  const char *keys[] = {"/fill/level", "/fill/mass_fraction", "/summary/dt", "/summary/dt_auto",
                        "/summary/t_contact", "/summary/t_rayleigh",
                        "/cost/memory_bytes_per_particle", "/summary/particles",
                        "/summary/kinetic_energy_final", "/summary/damping_model",
                        "/cost/particles", "/cost/steps", "/cost/particle_steps_per_second",
                        "/cost/wall_seconds", "/error/estimate", "/error/method",
                        "/series/kinetic_energy/points", NULL};
  for (int i = 0; keys[i]; i++) CHECK(tm_json_has(r1.doc, keys[i]), "result lacks %s", keys[i]);
  CHECK(!tm_json_has(r1.doc, "/series/lacey") && !tm_json_has(r1.doc, "/series/repose_angle") &&
            r1.n_artifacts == 0,
        "outputs not asked for were computed");
  double lv = cJSON_GetNumberValue(tm_json_at(r1.doc, "/fill/level"));
  double mf = cJSON_GetNumberValue(tm_json_at(r1.doc, "/fill/mass_fraction"));
  printf("fill asked 0.3, reached level %.3f (mass fraction %.3f), %g particles, error %.3g\n",
         lv, mf, cJSON_GetNumberValue(tm_json_at(r1.doc, "/summary/particles")),
         cJSON_GetNumberValue(tm_json_at(r1.doc, "/error/estimate")));
  CHECK(fabs(lv - 0.3) < 0.08, "settled fill level %.3f far from the requested 0.3", lv);
  CHECK(mf > 0 && mf < lv, "a circle's mass fraction is below its level at low fill");
  /* determinism: same scene, same numbers */
  st = run(small, &r2);
  double k1 = cJSON_GetNumberValue(tm_json_at(r1.doc, "/summary/kinetic_energy_final"));
  double k2 = cJSON_GetNumberValue(tm_json_at(r2.doc, "/summary/kinetic_energy_final"));
  CHECK(st == TM_OK && k1 == k2, "same scene, different results: %.17g vs %.17g", k1, k2);
  tm_result_free(&r1);
  tm_result_free(&r2);

  /* artifacts */
  st = run("{\"engine\":\"dem\",\"species\":[{\"name\":\"a\",\"radius\":0.001,\"count\":40},"
           "{\"name\":\"b\",\"radius\":0.001,\"count\":40}],"
           "\"container\":{\"shape\":\"regular_polygon\",\"sides\":5,\"radius\":0.012,\"length\":0.006},"
           "\"rotation\":{\"rpm\":30,\"revolutions\":0.02},\"dem\":{\"settle\":{\"max_time\":0.05}},"
           "\"snapshots\":{\"revolutions\":[0.02],\"pixels\":64},"
           "\"outputs\":[\"snapshots\",\"vtk\",\"lacey\"]}",
           &r1);
  CHECK(st == TM_OK, "artifact run failed");
  int png = 0, vtk = 0;
  for (size_t i = 0; i < r1.n_artifacts; i++) {
    tm_artifact *a = &r1.artifacts[i];
    printf("artifact %s (%s, %zu bytes)\n", a->name, a->type, a->size);
    if (strstr(a->name, ".png") && a->size > 8 && memcmp(a->data, "\x89PNG", 4) == 0) png++;
    if (strstr(a->name, ".vtk") && a->size > 30 && memcmp(a->data, "# vtk DataFile", 14) == 0) vtk++;
  }
  CHECK(png == 1 && vtk == 1, "expected one PNG and one VTK artifact, got %d and %d", png, vtk);
  CHECK(tm_json_has(r1.doc, "/series/lacey/points"), "lacey series missing");
  tm_result_free(&r1);

  /* 1e6 particles (fcc at contact: 12 neighbours each) fit in 1 GiB */
  {
    tm_dem_material mat = {.density = 2500, .youngs = 1e7, .poisson = 0.3, .friction = 0.5,
                           .wall_friction = 0.5, .restitution = 0.5};
    tm_dem_model m;
    dem_test_model(&m, &mat, TM_DEM_DAMP_CALIBRATED);
    double a = 1e-3, sp = 2 * a * sqrt(2.0); /* fcc cube edge for touching spheres */
    int nc = 63;
    m.skin = 0.5 * a;
    for (int k = 0; k < 3; k++) m.lo[k] = -2 * a, m.hi[k] = nc * sp + 2 * a;
    tm_dem_system *s = tm_dem_create(4 * nc * nc * nc, 1);
    CHECK(s != NULL, "cannot allocate 1e6 particles");
    if (s) {
      double off[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
      for (int i = 0; i < nc; i++)
        for (int j = 0; j < nc; j++)
          for (int k = 0; k < nc; k++)
            for (int q = 0; q < 4; q++)
              tm_dem_add(s, (i + off[q][0]) * sp, (j + off[q][1]) * sp, (k + off[q][2]) * sp, a,
                         mat.density, 0);
      CHECK(tm_dem_rebuild(s, &m) == TM_OK, "rebuild of 1e6 failed");
      double bpp = tm_dem_bytes_per_particle(s);
      double pairs = (double)tm_dem_pairs(s) / tm_dem_count(s);
      printf("1e6 test: %d particles, %.2f pairs per particle, %.0f bytes per particle, "
             "%.3f GiB for 1e6\n",
             tm_dem_count(s), pairs, bpp, bpp * 1e6 / 1073741824.0);
      CHECK(bpp * 1e6 < 1073741824.0, "1e6 particles need %.0f bytes each: above 1 GiB", bpp);
      tm_dem_destroy(s);
    }
  }
  printf("%s (%d failures)\n", check_failures ? "FAILED" : "passed", check_failures);
  return check_failures ? 1 : 0;
}
