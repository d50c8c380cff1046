/* Shared helpers of the geometric engine's validation tests: running a scene
 * through the library's one path (tm_scene_check + tm_run) and reading numbers
 * out of results (the checks are tests/check.h's; CLOSE is a CHECK). */
#ifndef GEO_TEST_H
#define GEO_TEST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"
#include "tumbler/json.h"

#include "../../check.h"
/* The old counter's name, for branches written before check.h. */
#define g_failures check_failures

#define CLOSE(a, b, tol, what)                                                 \
  CHECK(fabs((a) - (b)) <= (tol), "%s: %.6g vs %.6g (tol %.3g)", what,         \
        (double)(a), (double)(b), (double)(tol))

/* Checks and runs a scene given as JSON text; returns the status, fills res
 * (caller frees) and errs. threads 0 = default. */
static inline tm_status geo_run_text(const char *text, int threads, tm_result *res,
                              tm_errors *errs) {
  cJSON *sc = cJSON_Parse(text);
  if (!sc) {
    printf("FAIL: bad JSON in test: %s\n", text);
    g_failures++;
    return TM_EINVAL;
  }
  tm_limits lim = tm_limits_default();
  tm_result_init(res);
  tm_status st = tm_scene_check(sc, &lim, NULL, errs);
  if (st == TM_OK) {
    tm_run_opts o = {0};
    o.threads = threads;
    o.limits = lim;
    st = tm_run(sc, &o, res, errs);
  }
  cJSON_Delete(sc);
  return st;
}

static inline double geo_num(const tm_result *r, const char *ptr) {
  const cJSON *n = tm_json_at(r->doc, ptr);
  return cJSON_IsNumber(n) ? n->valuedouble : NAN;
}

static inline void geo_print_errors(const tm_errors *e) {
  for (size_t i = 0; i < e->count; i++)
    printf("  error %s: %s\n", e->items[i].pointer, e->items[i].detail);
}

/* The result text without its timings (wall/cpu seconds, thread count), the
 * only parts allowed to differ between two runs of the same scene. */
static inline char *geo_text_without_timing(const tm_result *r) {
  cJSON *d = cJSON_Duplicate(r->doc, 1);
  cJSON *cost = cJSON_GetObjectItemCaseSensitive(d, "cost");
  const char *drop[] = {"wall_seconds", "cpu_seconds", "threads", "points_cpu_seconds"};
  for (int i = 0; i < 4; i++) cJSON_DeleteItemFromObjectCaseSensitive(cost, drop[i]);
  cJSON *sw = cJSON_GetObjectItemCaseSensitive(d, "sweep");
  cJSON *pts = sw ? cJSON_GetObjectItemCaseSensitive(sw, "points") : NULL;
  (void)pts;
  char *t = cJSON_PrintUnformatted(d);
  cJSON_Delete(d);
  return t;
}

#endif
