/* Any bytes as a scene: parse, check against the schema, the engine's rules
 * and tight cost limits, and run what passes. The contract under test is the
 * one the service relies on: bad input is refused with errors (never a
 * crash, a sanitizer report or a hang), and a scene the check accepts runs to
 * a result or fails with an error (never "invalid": that would be a 201
 * followed by a failed job). The limits keep each accepted run under
 * about a second (estimated 0.5 s), so the fuzzer explores inputs rather than
 * long runs. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "tumbler/engine.h"

/* FUZZ_REPORT=1: one line per input on stderr (parsed, checked, ran), to see
 * how deep a corpus reaches. */
static void report(const char *stage, tm_status st, const tm_errors *e) {
  static int on = -1;
  if (on < 0) on = getenv("FUZZ_REPORT") != NULL;
  if (!on) return;
  fprintf(stderr, "fuzz_scene: %s %s\n", stage, tm_status_name(st));
  if (st != TM_OK && e && e->count)
    fprintf(stderr, "  %s: %s\n", e->items[0].pointer, e->items[0].detail);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  size_t off = 0;
  cJSON *scene = tm_scene_parse((const char *)data, size, &off);
  if (!scene) {
    report("parse", TM_EINVAL, NULL);
    if (off > size) abort(); /* the offset must point into the input */
    return 0;
  }
  tm_limits lim = {.max_elements = 20000, .max_steps = 1e5, .max_bytes = 64e6,
                   .max_seconds = 0.5};
  tm_errors errs = {0};
  tm_estimate est = {0};
  tm_status st = tm_scene_check(scene, &lim, &est, &errs);
  if (st != TM_OK && errs.count == 0) abort(); /* a refusal always says why */
  for (size_t i = 0; i < errs.count; i++)
    if (errs.items[i].pointer[0] && errs.items[i].pointer[0] != '/') abort();
  report("check", st, &errs);
  tm_errors_free(&errs);
  if (st == TM_OK) {
    tm_result res;
    tm_result_init(&res);
    /* one or two threads, by the input's length, so the parallel paths (the
     * dem team and its barrier, drum3d's blocks, sweep points) are fuzzed too */
    tm_run_opts opts = {.threads = 1 + (int)(size & 1), .limits = lim};
    tm_errors rerr = {0};
    tm_status rs = tm_run(scene, &opts, &res, &rerr);
    if (rs != TM_OK && rerr.count == 0) abort(); /* a failed run says why */
    /* what the check accepted must not turn out invalid once it runs: that
     * would be a 201 followed by a failed job */
    if (rs == TM_EINVAL) {
      fprintf(stderr, "fuzz_scene: accepted, then invalid at run: %s: %s\n",
              rerr.count ? rerr.items[0].pointer : "", rerr.count ? rerr.items[0].detail : "");
      abort();
    }
    report("run", rs, &rerr);
    tm_errors_free(&rerr);
    tm_result_free(&res);
  }
  cJSON_Delete(scene);
  return 0;
}
