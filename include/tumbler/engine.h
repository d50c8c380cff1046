/* The engine interface, the registry, results, and the one run driver that the
 * CLI and the daemon share (scene -> result). An engine is a table of ops plus
 * private state; the driver supplies fallbacks for optional ops and loops over
 * step(), checking cancellation and reporting progress between steps.
 *
 * Required ops: name, validate, estimate, init, step, finish, destroy.
 * Optional ops: describe (NULL -> {}), observe (NULL -> nothing). */
#ifndef TUMBLER_ENGINE_H
#define TUMBLER_ENGINE_H

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stddef.h>

#include "tumbler/error.h"

/* ---- results ------------------------------------------------------------ */

/* A binary output (PNG snapshot, VTK file). `data` is malloc'd and owned. */
typedef struct {
  char name[96]; /* file-like name, unique within a result: "snapshot-rev2.png" */
  char type[48]; /* media type: "image/png" */
  unsigned char *data;
  size_t size;
} tm_artifact;

/* What a run produces. `doc` is the result document (DESIGN.md "Result"): the
 * driver fills engine, label, status, cost, outputs and artifacts[]; engines
 * fill fill, summary, series, error and anything else they add. Series live at
 * doc.series.NAME = {"x": label, "y": label, "points": [[x, y], ...]}. */
typedef struct {
  cJSON *doc;
  tm_artifact *artifacts;
  size_t n_artifacts, cap_artifacts;
} tm_result;

/* Initialises an empty result (doc = {}). Returns TM_ENOMEM on failure. */
tm_status tm_result_init(tm_result *r);
/* Frees everything; accepts a zeroed or partially initialised result. */
void tm_result_free(tm_result *r);
/* Returns the points array of series `name`, creating the series with the
 * given axis labels on first use. NULL on allocation failure. */
cJSON *tm_result_series(tm_result *r, const char *name, const char *x_label,
                        const char *y_label);
/* Appends [x, y] to a points array from tm_result_series. */
void tm_series_add(cJSON *points, double x, double y);
/* Adds an artifact, taking ownership of `data` (malloc'd) in all cases. */
tm_status tm_result_add_artifact(tm_result *r, const char *name,
                                 const char *type, unsigned char *data,
                                 size_t size);
/* Records that an output listed in the scene's `outputs` was computed. */
void tm_result_mark_output(tm_result *r, const char *name);

/* ---- cost estimate and limits ------------------------------------------- */

typedef struct {
  double elements; /* grid cells or particles */
  double steps;    /* avalanches / revolutions / DEM steps */
  double bytes;    /* peak memory of the run */
  double seconds;  /* wall time on one core, rough */
  char driver[64]; /* JSON pointer of the field that drives the cost most
                      ("/resolution/cells"), named in a limit refusal */
  char driver_size[64];  /* optional: field driving elements and bytes
                            (falls back to driver when empty) */
  char driver_steps[64]; /* optional: field driving the step count */
} tm_estimate;

/* Limits a run must fit in; 0 means "no limit". The server fills these from its
 * configuration; tm_limits_default() gives the safe defaults. */
typedef struct {
  double max_elements;
  double max_steps;
  double max_bytes;
  double max_seconds;
} tm_limits;
tm_limits tm_limits_default(void);

/* ---- engine ops --------------------------------------------------------- */

typedef struct tm_engine_ops {
  const char *name;
  const char *title; /* one line for GET /engines */
  /* What the engine accepts: outputs, containers, defaults, limits. Caller
   * frees. */
  cJSON *(*describe)(void);
  /* Checks the scene; adds one error per invalid field. No allocation of the
   * run. Returns TM_OK or TM_EINVAL. */
  tm_status (*validate)(const cJSON *scene, tm_errors *errs);
  /* Cost of a valid scene. */
  tm_status (*estimate)(const cJSON *scene, tm_estimate *est);
  /* Allocates the run for a valid scene; *state may be partially filled on
   * failure and is then passed to destroy. */
  tm_status (*init)(const cJSON *scene, void **state, tm_errors *errs);
  /* Advances one unit of work; *progress in [0, 1] afterwards. The caller
   * sets *done = false; the engine sets it true on the last unit. Returns
   * TM_OK, or a failure with a message in errs (*done is then ignored). */
  tm_status (*step)(void *state, double *progress, bool *done, tm_errors *errs);
  /* Optional: emit intermediate observations (called after every step). */
  tm_status (*observe)(void *state, tm_result *res);
  /* Final metrics, fits, artifacts. */
  tm_status (*finish)(void *state, tm_result *res, tm_errors *errs);
  /* Frees state; accepts NULL and partially initialised state. */
  void (*destroy)(void *state);
  /* Optional pair, for checkpoints of long runs (both or neither). save
   * serialises everything a state holds between two steps that init does not
   * rebuild from the scene (grid contents, generator state, series so far)
   * into malloc'd bytes (*data, *len; caller frees): TM_OK or TM_ENOMEM.
   * restore overwrites a state freshly init'ed from the SAME scene with such
   * bytes: TM_OK, or TM_EINVAL when they do not fit (the caller then starts
   * over). Restored, the run continues bit for bit as if never stopped. */
  tm_status (*save)(const void *state, unsigned char **data, size_t *len);
  tm_status (*restore)(void *state, const unsigned char *data, size_t len);
} tm_engine_ops;

/* Registry: NULL-terminated list of every engine, and lookup by name (NULL if
 * unknown). Static data; thread-safe. */
const tm_engine_ops *const *tm_engines(void);
const tm_engine_ops *tm_engine_find(const char *name);

/* ---- the run driver ------------------------------------------------------ */

typedef struct {
  int threads;                  /* OpenMP threads for this run; 0 = default */
  int (*cancelled)(void *user); /* non-zero stops the run between steps */
  void (*progress)(void *user, double fraction); /* 0..1, between steps */
  void *user;
  tm_limits limits;
  /* Checkpoints (optional; single runs of engines with save/restore). Every
   * checkpoint_interval seconds of wall time (0 = never), between steps, the
   * driver packs the engine's state with the partial result and calls
   * checkpoint(user, data, len) (the bytes are the driver's, valid during the
   * call). resume (resume_len bytes, from such a call for the same scene)
   * makes the run continue from there; bytes that do not fit the scene or
   * the engine are ignored, and the run starts over. */
  double checkpoint_interval;
  void (*checkpoint)(void *user, const void *data, size_t len);
  const void *resume;
  size_t resume_len;
  /* Set by the driver: how many steps the resume skipped (0 = none). */
  long *resumed_steps;
  /* Optional: a new point of a series while the run goes on (the sweep
   * driver: its metric at one parameter value, once per finished run, from
   * the run's own summary; replicates each report). Called from any of the
   * run's threads, one call at a time. */
  void (*point)(void *user, const char *series, double x, double y);
} tm_run_opts;

/* Full validation of a scene document: generic schema checks, the engine's own
 * validate, the sweep's values, and the cost estimate against `limits` (a
 * refusal names the limit). On success *est (if non-NULL) holds the estimate
 * of the whole run (all sweep points). Returns TM_OK, TM_EINVAL or TM_ELIMIT. */
tm_status tm_scene_check(const cJSON *scene, const tm_limits *limits,
                         tm_estimate *est, tm_errors *errs);

/* Parses JSON text into a scene. On a syntax error returns NULL and sets
 * *error_offset to the byte offset of the problem; a string holding the
 * escape \u0000 (which C strings cannot carry) is refused the same way, the
 * offset at its backslash. Caller frees with cJSON_Delete. */
cJSON *tm_scene_parse(const char *text, size_t len, size_t *error_offset);

/* Runs a checked scene to completion (a sweep runs all its points, a study
 * body {"study": KIND, "scene": ...} all its children: tumbler/study.h). Fills
 * `out` (which the caller has tm_result_init'ed). Returns TM_OK, TM_ECANCELED,
 * or a failure with errs describing it. Thread-safe for distinct scenes. */
tm_status tm_run(const cJSON *scene, const tm_run_opts *opts, tm_result *out,
                 tm_errors *errs);

/* Library version string "MAJOR.MINOR.PATCH". */
const char *tm_version(void);

/* The step driver (tm_run_single, tm_run_batch, the clocks). */
#include "tumbler/driver.h"

#endif
