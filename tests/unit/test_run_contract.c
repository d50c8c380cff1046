/* engine/run.c end to end: tm_scene_check and tm_run on a small geometric
 * scene, single and as a sweep, and the result document checked against
 * schema/result.schema.json and the driver's contract (engine, label, status,
 * cost, outputs within those asked for, artifacts listed). Uses the real
 * geometric engine at 32 cells and one revolution (well under a second). */
#include <gsl/gsl_errno.h>
#include <stdlib.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"
#include "tumbler/schema.h"
#include "../check.h"

static void dump(const tm_errors *e) {
  for (size_t i = 0; i < e->count; i++)
    fprintf(stderr, "    \"%s\": %s\n", e->items[i].pointer, e->items[i].detail);
}

static void run_one(const char *text, bool sweep) {
  cJSON *scene = cJSON_Parse(text);
  CHECK(scene != NULL);
  tm_errors e = {0};
  tm_limits lim = tm_limits_default();
  tm_estimate est;
  tm_status st = tm_scene_check(scene, &lim, &est, &e);
  CHECK(st == TM_OK);
  if (st != TM_OK) {
    fprintf(stderr, "  scene %s refused:\n", text);
    dump(&e);
    cJSON_Delete(scene);
    tm_errors_free(&e);
    return;
  }
  CHECK(est.elements > 0 && est.steps > 0);
  tm_result r;
  CHECK(tm_result_init(&r) == TM_OK);
  tm_run_opts opts = {.threads = 1, .limits = lim};
  st = tm_run(scene, &opts, &r, &e);
  CHECK(st == TM_OK);
  if (st != TM_OK) dump(&e);

  tm_errors v = {0};
  CHECK(tm_schema_validate_ref("result.schema.json", r.doc, &v) == TM_OK);
  if (v.count) dump(&v);
  CHECK_STR(tm_json_str(r.doc, "/engine", "", NULL), "geometric");
  CHECK_STR(tm_json_str(r.doc, "/status", "", NULL), "successful");
  CHECK_STR(tm_json_str(r.doc, "/label", "", NULL), "contract");
  CHECK(tm_json_num(r.doc, "/cost/wall_seconds", -1, NULL) >= 0);
  CHECK(cJSON_IsArray(tm_json_at(r.doc, "/artifacts")));
  CHECK(cJSON_GetArraySize(tm_json_at(r.doc, "/artifacts")) == (int)r.n_artifacts);
  /* Only outputs the scene asked for are reported as computed. */
  const cJSON *o;
  cJSON_ArrayForEach(o, tm_json_at(r.doc, "/outputs")) CHECK(tm_scene_wants(scene, o->valuestring));
  /* ...and the result always says which were computed: here every one asked
   * for (a sweep: its points'), an empty list when none was. */
  CHECK(cJSON_IsArray(tm_json_at(r.doc, "/outputs")));
  CHECK(cJSON_GetArraySize(tm_json_at(r.doc, "/outputs")) ==
        cJSON_GetArraySize(tm_json_at(scene, "/outputs")));
  if (sweep) {
    CHECK_STR(tm_json_str(r.doc, "/sweep/parameter", "", NULL), "fill.level");
    CHECK(cJSON_GetArraySize(tm_json_at(r.doc, "/sweep/points")) == 2);
    CHECK_NEAR(tm_json_num(r.doc, "/sweep/points/1/value", 0, NULL), 0.3, 1e-15);
  } else {
    /* The result reports both forms of the fill (DESIGN.md): level 0.25 of a
     * circle is mass fraction 0.1955 (circular segment). */
    CHECK_NEAR(tm_json_num(r.doc, "/fill/level", 0, NULL), 0.25, 1e-12);
    CHECK_NEAR(tm_json_num(r.doc, "/fill/mass_fraction", 0, NULL), 0.1955, 5e-5);
    if (tm_scene_wants(scene, "efficiency"))
      CHECK(cJSON_IsNumber(tm_json_at(r.doc, "/summary/efficiency")) ||
            cJSON_IsNull(tm_json_at(r.doc, "/summary/efficiency")));
  }
  tm_result_free(&r);
  tm_errors_free(&v);
  tm_errors_free(&e);
  cJSON_Delete(scene);
}

int main(void) {
  gsl_set_error_handler_off();
  run_one(
      "{\"engine\": \"geometric\", \"label\": \"contract\", \"container\": {\"shape\": \"circle\"},"
      " \"fill\": {\"level\": 0.25}, \"resolution\": {\"cells\": 32},"
      " \"rotation\": {\"revolutions\": 1}, \"outputs\": [\"interface\", \"efficiency\"]}",
      false);
  run_one("{\"engine\": \"geometric\", \"label\": \"contract\", \"resolution\": {\"cells\": 32},"
          " \"rotation\": {\"revolutions\": 1}, \"outputs\": [\"efficiency\"],"
          " \"sweep\": {\"parameter\": \"fill.level\", \"values\": [0.2, 0.3]}}",
          true);
  run_one("{\"engine\": \"geometric\", \"label\": \"contract\", \"resolution\": {\"cells\": 32},"
          " \"rotation\": {\"revolutions\": 1}, \"outputs\": []}",
          false);
  /* A scene the schema refuses never reaches the engine, and the refusal
   * names the field. */
  cJSON *bad = cJSON_Parse("{\"engine\": \"geometric\", \"fill\": {\"level\": 2}}");
  tm_errors e = {0};
  CHECK(tm_scene_check(bad, NULL, NULL, &e) == TM_EINVAL);
  CHECK(e.count == 1);
  if (e.count) CHECK_STR(e.items[0].pointer, "/fill/level");
  tm_errors_free(&e);
  cJSON_Delete(bad);
  return check_report("unit_run_contract");
}
