/* The generic sweep driver: one scene, one numeric parameter, many values, run
 * over any engine; points run in parallel with OpenMP. Scene form:
 *   "sweep": {"parameter": "fill.level", "values": [...]}  or
 *   "sweep": {"parameter": "fill.level", "from": a, "to": b, "step": s}
 * optional "metric" (default "efficiency"): the summary key whose optimum,
 * maxima and minima are reported. The parameter is a dotted path into the
 * scene ("fill.level", "material.dynamic_angle"). Optional "replicates" R
 * (default 1): every point runs R times with seeds seed, seed+1, ..., and its
 * summary holds the replicate mean of every numeric value plus
 * "<key>_stderr"; the extrema rule then uses those standard errors. */
#ifndef TUMBLER_SWEEP_H
#define TUMBLER_SWEEP_H

#include <cjson/cJSON.h>
#include <stdbool.h>

#include "tumbler/engine.h"

/* Hard cap on the number of points of one sweep. */
#define TM_SWEEP_MAX_POINTS 1000
/* Hard cap on sweep.replicates, and on points x replicates. */
#define TM_SWEEP_MAX_REPLICATES 64
#define TM_SWEEP_MAX_RUNS 20000

bool tm_sweep_present(const cJSON *scene);

/* Checks the sweep block and that every point is a valid scene for `eng`
 * (errors on a point are reported at the point's parameter pointer with its
 * value). Sums the estimates of all points into *est. */
tm_status tm_sweep_check(const tm_engine_ops *eng, const cJSON *scene,
                         tm_estimate *est, tm_errors *errs);

/* Returns a new scene: `scene` without "sweep", with the parameter set to
 * value. Caller frees. NULL on allocation failure or bad parameter path. */
cJSON *tm_sweep_point_scene(const cJSON *scene, double value);

/* Runs every point and fills out->doc.sweep (DESIGN.md "Result"). */
tm_status tm_sweep_run(const tm_engine_ops *eng, const cJSON *scene,
                       const tm_run_opts *opts, tm_result *out,
                       tm_errors *errs);

#endif
