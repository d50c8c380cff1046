/* Shared helpers of the drum3d validation tests: run a scene given as JSON
 * text through tm_scene_check + tm_run (the CLI's and the daemon's path) and
 * read numbers from the result (the checks are tests/check.h's). */
#ifndef D3_TEST_H
#define D3_TEST_H

#include <cjson/cJSON.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

/* Passing checks are printed too: their numbers are worth reading. */
#define CHECK_VERBOSE 1
#include "../../check.h"
/* The old counter's name, for branches written before check.h. */
#define d3_failures check_failures

/* Runs the scene; returns the result document (caller frees) or NULL after
 * printing the errors. `threads` 0 = default. */
static inline cJSON *d3_run(const char *text, int threads, tm_result *keep) {
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  if (!scene) {
    printf("scene does not parse at byte %zu\n", off);
    return NULL;
  }
  tm_errors errs = {0};
  tm_limits lim = tm_limits_default();
  if (tm_scene_check(scene, &lim, NULL, &errs) != TM_OK) {
    for (size_t i = 0; i < errs.count; i++)
      printf("  invalid %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
    tm_errors_free(&errs);
    cJSON_Delete(scene);
    return NULL;
  }
  tm_result res;
  tm_result_init(&res);
  tm_run_opts opts = {.threads = threads};
  tm_status st = tm_run(scene, &opts, &res, &errs);
  cJSON_Delete(scene);
  if (st != TM_OK) {
    printf("run failed: %s\n", tm_status_message(st));
    for (size_t i = 0; i < errs.count; i++)
      printf("  %s: %s\n", errs.items[i].pointer, errs.items[i].detail);
    tm_errors_free(&errs);
    tm_result_free(&res);
    return NULL;
  }
  tm_errors_free(&errs);
  cJSON *doc = res.doc;
  res.doc = NULL;
  if (keep)
    *keep = res;
  else
    tm_result_free(&res);
  return doc;
}

/* Number at a JSON pointer, NAN if absent. */
static inline double d3_num(const cJSON *doc, const char *ptr) {
  const cJSON *n = tm_json_at(doc, ptr);
  return cJSON_IsNumber(n) ? n->valuedouble : NAN;
}

/* Collects the errors a scene gets from tm_scene_check. */
static inline size_t d3_check_errors(const char *text, tm_errors *errs) {
  size_t off = 0;
  cJSON *scene = tm_scene_parse(text, strlen(text), &off);
  if (!scene)
    return 0;
  tm_limits lim = tm_limits_default();
  tm_scene_check(scene, &lim, NULL, errs);
  cJSON_Delete(scene);
  return errs->count;
}

static inline bool d3_has_error_at(const tm_errors *e, const char *ptr) {
  for (size_t i = 0; i < e->count; i++)
    if (strcmp(e->items[i].pointer, ptr) == 0)
      return true;
  return false;
}

#endif
