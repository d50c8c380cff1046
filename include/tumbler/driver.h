/* The step driver every run stands on: one engine over one (non-sweep,
 * non-study) scene, with the clocks for `cost`, and the batch runner that
 * runs independent child scenes in parallel. tm_run (engine/run.c), the sweep
 * and the studies (engine/study/) all call down into this layer and never
 * into each other's drivers. Included by tumbler/engine.h. */
#ifndef TUMBLER_DRIVER_H
#define TUMBLER_DRIVER_H

#include "tumbler/engine.h"

/* Runs one engine on one (non-sweep) scene: init, step loop with
 * cancellation and progress between steps, observe, finish, destroy; fills
 * out->doc.cost {wall_seconds, cpu_seconds, engine_steps}. `opts` may be
 * NULL. Returns TM_OK, TM_ECANCELED or the failure (errs says why).
 * Thread-safe for distinct scenes. */
tm_status tm_run_single(const tm_engine_ops *eng, const cJSON *scene,
                        const tm_run_opts *opts, tm_result *out,
                        tm_errors *errs);

/* One leaf run as tm_run does it for a plain scene: `eng`, or when NULL the
 * scene's own engine from the registry, through tm_run_single, then
 * tm_run_decorate. Thread-safe. */
tm_status tm_run_leaf(const tm_engine_ops *eng, const cJSON *scene, const tm_run_opts *opts,
                      tm_result *out, tm_errors *errs);

/* The parts of a result every run has, whatever produced it: engine, label
 * (when the scene has one), status from st, cost {wall_seconds, cpu_seconds
 * since w0/c0, threads}, `outputs` (empty when none was marked) and the
 * artifacts list (name, type, size). */
void tm_run_decorate(tm_result *out, const char *engine, const cJSON *scene,
                     tm_status st, const tm_run_opts *opts, double w0,
                     double c0);

/* Runs n independent scenes (each a complete single-run scene with its own
 * "engine") through tm_run_leaf(eng, ...), in parallel with OpenMP over
 * opts->threads threads, each run single-threaded and writing only its own slot, so the
 * outcome does not depend on the thread count. res[i] must be
 * tm_result_init'ed and errs[i] zeroed by the caller; st[i] receives each
 * run's status (TM_ECANCELED for runs not started once opts->cancelled says
 * stop). opts->progress, if set, is called with (done + k) / total after each
 * finished run (k runs finished in this batch). Returns TM_OK (the per-run
 * outcomes are in st[]). */
tm_status tm_run_batch(const tm_engine_ops *eng, cJSON *const *scenes, int n,
                       const tm_run_opts *opts, int done, int total,
                       tm_result *res, tm_status *st, tm_errors *errs);

/* Seconds of the monotonic wall clock and of the process's CPU time (for the
 * `cost` every engine reports). Thread-safe. */
double tm_clock_wall(void);
double tm_clock_cpu(void);

#endif
