/* A job's numerics in a process of their own, so that a crash, an abort or an
 * out-of-memory kill in an engine takes down that process only, never the
 * HTTP side, the store or the other jobs. The worker thread forks a child
 * that runs the shared pipeline (srv_scene_run) and streams its progress and
 * its result (document, artifacts, errors) back over a pipe; the worker
 * rebuilds the tm_result and stores it as if it had run the job itself, so
 * the numbers are the same. The child touches nothing of the parent but
 * that pipe (it closes every other descriptor, and dies with its parent). */
#ifndef SRV_ISOLATE_H
#define SRV_ISOLATE_H

#include <cjson/cJSON.h>

#include "tumbler/engine.h"

/* Runs the checked scene in a child process. opts->progress is called in the
 * caller's thread; opts->cancelled is polled there (at least every 100 ms)
 * and a cancelled run's child is killed: TM_ECANCELED. res must be
 * tm_result_init'ed. On return *died is 0, or the signal (or 128 + exit
 * status) that ended a child that gave no answer; then TM_EINTERNAL with a
 * message in errs. Thread-safe. */
tm_status srv_isolated_run(const cJSON *scene, const tm_run_opts *opts, tm_result *res,
                           tm_errors *errs, int *died);

#endif
