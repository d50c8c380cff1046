/* The one path from scene to result, shared by `tumbler run` and the daemon:
 * parse, check (schema, engine, sweep, cost limits), then drive the engine's
 * step loop with cancellation and progress between steps. */
#include <math.h>
#include <omp.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tumbler/checkpoint.h"
#include "tumbler/engine.h"
#include "tumbler/json.h"
#include "tumbler/schema.h"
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

double tm_clock_wall(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

double tm_clock_cpu(void) {
  struct timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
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

tm_status tm_run_single(const tm_engine_ops *eng, const cJSON *scene,
                        const tm_run_opts *opts, tm_result *out,
                        tm_errors *errs) {
  double w0 = tm_clock_wall(), c0 = tm_clock_cpu();
  void *state = NULL;
  tm_status st = eng->init(scene, &state, errs);
  long steps = 0;
  double last_report = w0;
  /* Checkpoints (checkpoint.h): resume from saved bytes, save every
   * checkpoint_interval seconds. Bytes that do not fit are ignored. */
  bool ckpt = opts && eng->save && eng->restore;
  if (ckpt && st == TM_OK && opts->resume && opts->resume_len &&
      tm_checkpoint_unpack(eng, state, scene, opts->resume, opts->resume_len, out, &steps) ==
          TM_OK &&
      opts->resumed_steps)
    *opts->resumed_steps = steps;
  long resumed_at = steps;
  double last_ckpt = tm_clock_wall();
  while (st == TM_OK) {
    if (opts && opts->cancelled && opts->cancelled(opts->user)) {
      st = TM_ECANCELED;
      break;
    }
    double progress = 0;
    int r = eng->step(state, &progress, errs);
    steps++;
    if (r < 0) {
      st = (tm_status)(-r);
      break;
    }
    if (eng->observe) st = eng->observe(state, out);
    double t = tm_clock_wall();
    if (opts && opts->progress && (t - last_report > 0.2 || r == TM_STEP_DONE)) {
      opts->progress(opts->user, progress);
      last_report = t;
    }
    if (r == TM_STEP_DONE) break;
    if (ckpt && opts->checkpoint && opts->checkpoint_interval > 0 && st == TM_OK &&
        t - last_ckpt >= opts->checkpoint_interval) {
      unsigned char *b = NULL;
      size_t n = 0;
      if (tm_checkpoint_pack(eng, state, scene, steps, out, &b, &n) == TM_OK)
        opts->checkpoint(opts->user, b, n);
      free(b);
      last_ckpt = tm_clock_wall();
    }
  }
  if (st == TM_OK) st = eng->finish(state, out, errs);
  eng->destroy(state);
  cJSON *cost = tm_json_obj(out->doc, "cost");
  tm_json_set_num(cost, "wall_seconds", tm_clock_wall() - w0);
  tm_json_set_num(cost, "cpu_seconds", tm_clock_cpu() - c0);
  tm_json_set_num(cost, "engine_steps", (double)steps);
  if (resumed_at > 0) tm_json_set_num(cost, "resumed_from_step", (double)resumed_at);
  return st;
}

tm_status tm_run(const cJSON *scene, const tm_run_opts *opts, tm_result *out,
                 tm_errors *errs) {
  const cJSON *en = tm_json_at(scene, "/engine");
  const tm_engine_ops *eng =
      cJSON_IsString(en) ? tm_engine_find(en->valuestring) : NULL;
  if (!eng) return tm_errors_add(errs, "/engine", "unknown engine");
  if (opts && opts->threads > 0) omp_set_num_threads(opts->threads);
  double w0 = tm_clock_wall(), c0 = tm_clock_cpu();
  /* Checkpoints are for single runs; a sweep's points run from the start. */
  tm_run_opts plain;
  if (opts && tm_sweep_present(scene)) {
    plain = *opts;
    plain.checkpoint_interval = 0;
    plain.checkpoint = NULL;
    plain.resume = NULL;
    plain.resume_len = 0;
    opts = &plain;
  }
  tm_status st = tm_sweep_present(scene)
                     ? tm_sweep_run(eng, scene, opts, out, errs)
                     : tm_run_single(eng, scene, opts, out, errs);
  cJSON_DeleteItemFromObjectCaseSensitive(out->doc, "engine");
  cJSON_AddStringToObject(out->doc, "engine", eng->name);
  const cJSON *label = tm_json_at(scene, "/label");
  if (cJSON_IsString(label))
    cJSON_AddStringToObject(out->doc, "label", label->valuestring);
  cJSON_DeleteItemFromObjectCaseSensitive(out->doc, "status");
  cJSON_AddStringToObject(out->doc, "status",
                          st == TM_OK ? "successful"
                          : st == TM_ECANCELED ? "dismissed"
                                               : "failed");
  cJSON *cost = tm_json_obj(out->doc, "cost");
  tm_json_set_num(cost, "wall_seconds", tm_clock_wall() - w0);
  tm_json_set_num(cost, "cpu_seconds", tm_clock_cpu() - c0);
  tm_json_set_num(cost, "threads",
                  opts && opts->threads > 0 ? opts->threads : omp_get_max_threads());
  /* An empty `outputs` list computes none, and the result says so. */
  if (!cJSON_GetObjectItemCaseSensitive(out->doc, "outputs"))
    cJSON_AddArrayToObject(out->doc, "outputs");
  cJSON *arts = cJSON_AddArrayToObject(out->doc, "artifacts");
  for (size_t i = 0; i < out->n_artifacts; i++) {
    cJSON *a = cJSON_CreateObject();
    cJSON_AddStringToObject(a, "name", out->artifacts[i].name);
    cJSON_AddStringToObject(a, "type", out->artifacts[i].type);
    cJSON_AddNumberToObject(a, "size", (double)out->artifacts[i].size);
    cJSON_AddItemToArray(arts, a);
  }
  return st;
}
