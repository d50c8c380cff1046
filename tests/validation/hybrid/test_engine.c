/* The hybrid engine through tm_scene_check and tm_run: a dem scene with
 * engine "hybrid" is a valid hybrid scene; bad hybrid fields are refused by
 * JSON pointer; a small run (about 500 particles, a few avalanches) has the
 * dem result keys, the per-avalanche series and a DEM work below what full
 * DEM would do over the same rotation; the same scene gives the same result
 * twice (determinism). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

static int failures;
#define CHECK(c, ...)                                  \
  do {                                                 \
    if (!(c)) {                                        \
      failures++;                                      \
      printf("FAIL %s:%d: ", __FILE__, __LINE__);      \
      printf(__VA_ARGS__);                             \
      printf("\n");                                    \
    }                                                  \
  } while (0)

static cJSON *read_json(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  static char buf[1 << 16];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = 0;
  return cJSON_Parse(buf);
}

static const char *SMALL =
    "{\"engine\": \"hybrid\","
    " \"species\": ["
    "  {\"name\": \"a\", \"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5},"
    "  {\"name\": \"b\", \"radius\": 0.00075, \"density\": 2500, \"youngs_modulus\": 1e6,"
    "   \"restitution\": 0.5, \"friction\": 0.5, \"mass_fraction\": 0.5}],"
    " \"container\": {\"shape\": \"slab\", \"radius\": 0.02, \"length\": 0.005},"
    " \"fill\": {\"level\": 0.4}, \"rotation\": {\"rpm\": 1, \"revolutions\": 0.1},"
    " \"material\": {\"dynamic_angle\": 29, \"static_angle\": 24},"
    " \"initial\": {\"layout\": \"side_by_side\"},"
    " \"hybrid\": {\"boundary_layer\": 4},"
    " \"dem\": {\"settle\": {\"max_time\": 0.2}},"
    " \"outputs\": [\"segregation\", \"lacey\", \"repose_angle\", \"kinetic_energy\"], \"seed\": 3}";

/* Expects tm_scene_check to refuse `patch` applied to SMALL at `pointer`. */
static void refused(const char *pointer, const char *json_value, const char *want_ptr) {
  cJSON *sc = cJSON_Parse(SMALL), *v = cJSON_Parse(json_value);
  tm_json_put(sc, pointer, v);
  tm_errors e = {0};
  tm_limits lim = tm_limits_default();
  tm_status st = tm_scene_check(sc, &lim, NULL, &e);
  int found = 0;
  for (size_t i = 0; i < e.count; i++)
    if (!strcmp(e.items[i].pointer, want_ptr)) found = 1;
  CHECK(st == TM_EINVAL && found, "%s = %s: status %d, want an error at %s (first: %s %s)", pointer,
        json_value, st, want_ptr, e.count ? e.items[0].pointer : "-",
        e.count ? e.items[0].detail : "-");
  tm_errors_free(&e);
  cJSON_Delete(v);
  cJSON_Delete(sc);
}

static tm_status run(const cJSON *sc, tm_result *res) {
  tm_errors e = {0};
  tm_run_opts o = {0};
  o.threads = 1;
  o.limits = tm_limits_default();
  tm_result_init(res);
  tm_status st = tm_run(sc, &o, res, &e);
  if (st != TM_OK) printf("run: %s %s\n", e.count ? e.items[0].pointer : "", e.count ? e.items[0].detail : "");
  tm_errors_free(&e);
  return st;
}

int main(void) {
  /* every dem example is a valid hybrid scene once its engine is hybrid */
  const char *ex[] = {"dem-segregation-slab.json", "dem-drum.json", "dem-hexagon-paper-damping.json"};
  for (int k = 0; k < 3; k++) {
    char path[512];
    snprintf(path, sizeof path, "%s/schema/examples/%s", TUMBLER_SOURCE_DIR, ex[k]);
    cJSON *sc = read_json(path);
    CHECK(sc != NULL, "read %s", path);
    if (!sc) continue;
    cJSON_ReplaceItemInObject(sc, "engine", cJSON_CreateString("hybrid"));
    tm_errors e = {0};
    tm_limits lim = {0};
    tm_status st = tm_scene_check(sc, &lim, NULL, &e);
    CHECK(st == TM_OK, "%s as hybrid: status %d (%s: %s)", ex[k], st, e.count ? e.items[0].pointer : "",
          e.count ? e.items[0].detail : "");
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }
  refused("/material/static_angle", "35", "/material/static_angle");
  refused("/hybrid/boundary_layer", "-1", "/hybrid/boundary_layer");
  refused("/hybrid/no_such_field", "1", "/hybrid/no_such_field");
  refused("/species", "[{\"radius\": 0.00075, \"mass_fraction\": 0.5}, "
                      "{\"radius\": 0.00075, \"density\": 7500, \"mass_fraction\": 0.5}]",
          "/initial/layout");
  refused("/hybrid/max_avalanche_time", "0.001", "/hybrid/max_avalanche_time");
  {
    /* one angle alone is refused at the missing one */
    cJSON *sc = cJSON_Parse(SMALL);
    cJSON_DeleteItemFromObject(cJSON_GetObjectItem(sc, "material"), "static_angle");
    tm_errors e = {0};
    tm_limits lim = tm_limits_default();
    tm_status st = tm_scene_check(sc, &lim, NULL, &e);
    CHECK(st == TM_EINVAL && e.count && !strcmp(e.items[0].pointer, "/material/static_angle"),
          "dynamic_angle alone: refused at /material/static_angle (got %s)",
          e.count ? e.items[0].pointer : "-");
    tm_errors_free(&e);
    cJSON_Delete(sc);
  }

  {
    /* glass beads (Y = 70 GPa): the Figure 18 mix, ~3,000 particles, one
     * revolution at 1 rpm is refused at the default limit, the message
     * giving the estimated run time and pointing at the modulus to change;
     * with Y = 1 MPa (the benches' soft spheres) the same scene passes the
     * time limit (tests/bench/README.md, hybrid: 3.29e4 s against 3600 s) */
    char path[512];
    snprintf(path, sizeof path, "%s/schema/examples/hybrid-segregation-slab.json", TUMBLER_SOURCE_DIR);
    cJSON *gl = read_json(path);
    CHECK(gl != NULL, "read %s", path);
    if (gl) {
      cJSON *sp = cJSON_GetObjectItem(gl, "species");
      for (int k = 0; k < cJSON_GetArraySize(sp); k++)
        cJSON_ReplaceItemInObject(cJSON_GetArrayItem(sp, k), "youngs_modulus", cJSON_CreateNumber(7e10));
      cJSON *one = cJSON_CreateNumber(1), *lv = cJSON_CreateNumber(0.35),
            *mat = cJSON_Parse("{\"dynamic_angle\": 29, \"static_angle\": 24}");
      tm_json_put(gl, "/rotation/revolutions", one);
      tm_json_put(gl, "/fill/level", lv);
      tm_json_put(gl, "/material", mat);
      cJSON_Delete(one);
      cJSON_Delete(lv);
      cJSON_Delete(mat);
      tm_errors e = {0};
      tm_limits lim = tm_limits_default();
      tm_estimate est = {0};
      tm_status st = tm_scene_check(gl, &lim, &est, &e);
      int named = 0;
      for (size_t i = 0; i < e.count; i++)
        if (strstr(e.items[i].pointer, "youngs_modulus") && strstr(e.items[i].detail, "estimated run time") &&
            strstr(e.items[i].detail, "max_seconds"))
          named = 1;
      CHECK(st == TM_ELIMIT && named, "glass beads refused naming the run time and youngs_modulus "
            "(status %d, first: %s %s)", st, e.count ? e.items[0].pointer : "-",
            e.count ? e.items[0].detail : "-");
      if (e.count) printf("glass beads: %s: %s\n", e.items[0].pointer, e.items[0].detail);
      tm_errors_free(&e);
      cJSON_Delete(gl);
    }
  }

  cJSON *sc = cJSON_Parse(SMALL);
  tm_result a, b;
  tm_status sa = run(sc, &a), sb = run(sc, &b);
  CHECK(sa == TM_OK && sb == TM_OK, "runs succeed (%d, %d)", sa, sb);
  const cJSON *sm = cJSON_GetObjectItem(a.doc, "summary");
  const cJSON *h = cJSON_GetObjectItem(sm, "hybrid");
  const cJSON *ser = cJSON_GetObjectItem(a.doc, "series"), *cost = cJSON_GetObjectItem(a.doc, "cost");
  CHECK(cJSON_IsNumber(cJSON_GetObjectItem(sm, "segregation_final")) &&
            cJSON_IsNumber(cJSON_GetObjectItem(sm, "lacey_final")),
        "summary.segregation_final and lacey_final");
  double lacey0 = NAN;
  const cJSON *lp = cJSON_GetObjectItem(cJSON_GetObjectItem(ser, "lacey"), "points");
  if (cJSON_GetArraySize(lp) > 0) lacey0 = cJSON_GetArrayItem(cJSON_GetArrayItem(lp, 0), 1)->valuedouble;
  /* side by side: far from a random mixture at the start (reference: a
   * fully segregated bed gives about 0, tests/validation/dem/test_lacey) */
  CHECK(lacey0 < 0.4, "initial Lacey index %g of a side-by-side bed < 0.4", lacey0);
  double av = cJSON_GetObjectItem(h, "avalanches") ? cJSON_GetObjectItem(h, "avalanches")->valuedouble : 0;
  CHECK(av >= 1, "avalanches %g >= 1 in 0.1 revolution", av);
  double fr = cJSON_GetObjectItem(h, "dem_fraction_mean")->valuedouble;
  CHECK(fr > 0 && fr < 1, "dem_fraction_mean %g in (0, 1)", fr);
  const char *names[] = {"dem_fraction", "dem_steps", "wedge_angle", "segregation", "lacey",
                         "repose_angle", "kinetic_energy"};
  for (int k = 0; k < 7; k++)
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(ser, names[k]), "points")) >= 1,
          "series %s has points", names[k]);
  double work = cJSON_GetObjectItem(cost, "rotation_particle_steps")->valuedouble;
  double full = cJSON_GetObjectItem(cost, "full_dem_rotation_particle_steps")->valuedouble;
  CHECK(work > 0 && work < full, "DEM work of the rotation %.3g below full DEM's %.3g", work, full);
  const cJSON *rc = cJSON_GetObjectItem(cost, "rotation_cpu_seconds");
  CHECK(cJSON_IsNumber(rc) && rc->valuedouble >= 0, "cost.rotation_cpu_seconds (the benches' load-independent time)");
  CHECK(cJSON_GetObjectItem(cost, "dem_particle_steps")->valuedouble >= work,
        "cost.dem_particle_steps counts settling and rotation");
  /* determinism: the same scene, the same numbers */
  CHECK(cJSON_Compare(ser, cJSON_GetObjectItem(b.doc, "series"), 1), "two runs give the same series");
  CHECK(cJSON_Compare(cJSON_GetObjectItem(sm, "segregation_final"),
                      cJSON_GetObjectItem(cJSON_GetObjectItem(b.doc, "summary"), "segregation_final"), 1),
        "two runs give the same segregation_final");
  tm_result_free(&a);
  tm_result_free(&b);
  cJSON_Delete(sc);
  printf("hybrid_engine: %d failures\n", failures);
  return failures ? 1 : 0;
}
