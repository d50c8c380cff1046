/* The one path from scene to result, shared by `tumbler run` and the daemon:
 * parse, check (schema, engine, sweep or study, cost limits), then hand the
 * run to the step driver (driver.c) or, for a sweep or a study, to the study
 * layer (engine/study/), which stands on the same driver. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"
#include "tumbler/schema.h"
#include "tumbler/study.h"
#include "tumbler/sweep.h"

tm_limits tm_limits_default(void) {
  tm_limits l = {
      .max_elements = 2e8,   /* cells or particles */
      .max_steps = 1e9,
      .max_bytes = 4e9,      /* 4 GB of the machine's 24 */
      .max_seconds = 3600.0, /* estimated single-core wall time */
  };
  return l;
}

cJSON *tm_scene_parse(const char *text, size_t len, size_t *error_offset) {
  const char *end = NULL;
  cJSON *doc = cJSON_ParseWithLengthOpts(text, len, &end, 0);
  if (!doc) {
    /* cJSON sets `end` to the failure point; cJSON_GetErrorPtr() is a
     * process-wide global that concurrent parses overwrite. */
    const char *at = end;
    if (error_offset)
      *error_offset = (at && at >= text && at <= text + len) ? (size_t)(at - text) : 0;
    return NULL;
  }
  /* A \u0000 escape would be cut short in cJSON's C strings (a label would
   * lose its tail silently): refuse it at its offset. Backslashes only occur
   * in strings; an odd run of them makes the last one an escape. */
  for (const char *p = text; p + 6 <= end; p++) {
    if (*p != '\\') continue;
    const char *q = p;
    while (q < end && *q == '\\') q++;
    if ((q - p) % 2 == 1 && end - q >= 5 && memcmp(q, "u0000", 5) == 0) {
      if (error_offset) *error_offset = (size_t)(q - 1 - text);
      cJSON_Delete(doc);
      return NULL;
    }
    p = q - 1;
  }
  /* Only white space may follow the document. */
  for (const char *p = end; p && p < text + len; p++) {
    if (*p != ' ' && *p != '\n' && *p != '\r' && *p != '\t') {
      if (error_offset) *error_offset = (size_t)(p - text);
      cJSON_Delete(doc);
      return NULL;
    }
  }
  return doc;
}

/* Refuses a run over one limit, naming the scene field that drives it. */
static void check_limit(tm_errors *errs, const char *pointer, double value,
                        double limit, const char *what, const char *name,
                        const char *unit) {
  if (limit > 0 && value > limit)
    tm_errors_add(errs, pointer,
                  "estimated %s %.3g%s exceeds the limit %s = %.3g%s; reduce "
                  "this field or ask the operator to raise the limit",
                  what, value, unit, name, limit, unit);
}

tm_status tm_scene_check(const cJSON *scene, const tm_limits *limits,
                         tm_estimate *est_out, tm_errors *errs) {
  if (!cJSON_IsObject(scene))
    return tm_errors_add(errs, "", "a scene must be a JSON object");
  if (cJSON_GetObjectItemCaseSensitive(scene, "study"))
    return tm_study_check(scene, limits, est_out, errs);
  size_t before = errs->count;
  tm_schema_validate(scene, errs);
  const cJSON *en = tm_json_at(scene, "/engine");
  const tm_engine_ops *eng =
      cJSON_IsString(en) ? tm_engine_find(en->valuestring) : NULL;
  if (!eng) {
    char list[256] = "";
    size_t k = 0;
    const tm_engine_ops *const *all = tm_engines();
    for (int i = 0; all[i] && k < sizeof list - 1; i++)
      k += (size_t)snprintf(list + k, sizeof list - k, "%s\"%s\"", i ? ", " : "",
                            all[i]->name);
    if (errs->count == before)
      tm_errors_add(errs, "/engine", "must be one of %s", list);
    return TM_EINVAL;
  }
  if (errs->count > before) return TM_EINVAL;
  tm_estimate est = {0};
  if (tm_sweep_present(scene)) {
    if (tm_sweep_check(eng, scene, &est, errs) != TM_OK) return TM_EINVAL;
  } else {
    if (eng->validate(scene, errs) != TM_OK || errs->count > before)
      return TM_EINVAL;
    if (eng->estimate(scene, &est) != TM_OK)
      return tm_errors_add(errs, "", "the engine could not estimate the cost");
  }
  if (limits) {
    const char *size_ptr = est.driver_size[0] ? est.driver_size : est.driver;
    const char *steps_ptr = est.driver_steps[0] ? est.driver_steps : est.driver;
    check_limit(errs, size_ptr, est.elements, limits->max_elements, "size",
                "max_elements", " cells/particles");
    check_limit(errs, steps_ptr, est.steps, limits->max_steps, "step count",
                "max_steps", "");
    check_limit(errs, size_ptr, est.bytes, limits->max_bytes, "memory",
                "max_bytes", " bytes");
    check_limit(errs, est.driver, est.seconds, limits->max_seconds, "run time",
                "max_seconds", " s");
    if (errs->count > before) return TM_ELIMIT;
  }
  if (est_out) *est_out = est;
  return TM_OK;
}

tm_status tm_run(const cJSON *scene, const tm_run_opts *opts, tm_result *out,
                 tm_errors *errs) {
  if (opts && opts->threads > 0) omp_set_num_threads(opts->threads);
  if (!tm_study_present(scene)) return tm_run_leaf(NULL, scene, opts, out, errs);
  const cJSON *base = tm_study_scene(scene);
  const cJSON *en = tm_json_at(base, "/engine");
  const tm_engine_ops *eng =
      cJSON_IsString(en) ? tm_engine_find(en->valuestring) : NULL;
  if (!eng) return tm_errors_add(errs, "/engine", "unknown engine");
  double w0 = tm_clock_wall(), c0 = tm_clock_cpu();
  tm_status st = tm_study_run(NULL, scene, opts, out, errs);
  tm_run_decorate(out, eng->name, cJSON_GetObjectItemCaseSensitive(scene, "study") ? scene
                                  : base, st, opts, w0, c0);
  return st;
}
