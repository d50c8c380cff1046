/* The step driver (tumbler/driver.h): the one loop over an engine's steps,
 * the clocks, the decoration every result gets, and the parallel batch of
 * independent runs that sweeps and studies use for their children. Nothing
 * here knows an engine's keys or a study's kind. */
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
    bool done = false;
    st = eng->step(state, &progress, &done, errs);
    steps++;
    if (st != TM_OK) break;
    if (eng->observe) st = eng->observe(state, out);
    double t = tm_clock_wall();
    if (opts && opts->progress && (t - last_report > 0.2 || done)) {
      opts->progress(opts->user, progress);
      last_report = t;
    }
    if (done) break;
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

void tm_run_decorate(tm_result *out, const char *engine, const cJSON *scene,
                     tm_status st, const tm_run_opts *opts, double w0,
                     double c0) {
  cJSON_DeleteItemFromObjectCaseSensitive(out->doc, "engine");
  if (engine) cJSON_AddStringToObject(out->doc, "engine", engine);
  const cJSON *label = tm_json_at(scene, "/label");
  cJSON_DeleteItemFromObjectCaseSensitive(out->doc, "label");
  if (cJSON_IsString(label)) cJSON_AddStringToObject(out->doc, "label", label->valuestring);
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
  cJSON_DeleteItemFromObjectCaseSensitive(out->doc, "artifacts");
  cJSON *arts = cJSON_AddArrayToObject(out->doc, "artifacts");
  for (size_t i = 0; i < out->n_artifacts; i++) {
    cJSON *a = cJSON_CreateObject();
    cJSON_AddStringToObject(a, "name", out->artifacts[i].name);
    cJSON_AddStringToObject(a, "type", out->artifacts[i].type);
    cJSON_AddNumberToObject(a, "size", (double)out->artifacts[i].size);
    cJSON_AddItemToArray(arts, a);
  }
}

tm_status tm_run_leaf(const tm_engine_ops *eng, const cJSON *scene,
                      const tm_run_opts *opts, tm_result *out, tm_errors *errs) {
  if (!eng) {
    const cJSON *en = tm_json_at(scene, "/engine");
    eng = cJSON_IsString(en) ? tm_engine_find(en->valuestring) : NULL;
  }
  if (!eng) return tm_errors_add(errs, "/engine", "unknown engine");
  if (opts && opts->threads > 0) omp_set_num_threads(opts->threads);
  double w0 = tm_clock_wall(), c0 = tm_clock_cpu();
  tm_status st = tm_run_single(eng, scene, opts, out, errs);
  tm_run_decorate(out, eng->name, scene, st, opts, w0, c0);
  return st;
}

tm_status tm_run_batch(const tm_engine_ops *eng, cJSON *const *scenes, int n,
                       const tm_run_opts *opts, int done, int total,
                       tm_result *res, tm_status *st, tm_errors *errs) {
  tm_run_opts po = {0};
  if (opts) po = *opts;
  po.threads = 1;
  po.progress = NULL; /* the batch reports progress per finished run */
  /* Checkpoints are for single runs; a sweep's or study's children run from
   * the start. */
  po.checkpoint_interval = 0;
  po.checkpoint = NULL;
  po.resume = NULL;
  po.resume_len = 0;
  po.resumed_steps = NULL;
  int finished = 0;
  int threads = opts && opts->threads > 0 ? opts->threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (int k = 0; k < n; k++) {
    if (!scenes[k] || !res[k].doc) {
      st[k] = TM_ENOMEM;
      continue;
    }
    if (opts && opts->cancelled && opts->cancelled(opts->user)) {
      st[k] = TM_ECANCELED;
      continue;
    }
    st[k] = tm_run_leaf(eng, scenes[k], &po, &res[k], &errs[k]);
#pragma omp critical(tm_batch_progress)
    {
      finished++;
      if (opts && opts->progress && total > 0)
        opts->progress(opts->user, fmin(1.0, (double)(done + finished) / total));
    }
  }
  return TM_OK;
}
