/* Studies: a family of child runs whose analysis is the result (a sweep, the
 * optimum of a metric over a parameter, ...). A study is an iterative
 * algorithm in the GSL manner, driven by the caller:
 *
 *   tm_study_create(body)                     initialize
 *   loop: tm_study_iterate(&first, &count)    the next batch of child scenes
 *         run children first .. first+count-1 anyhow (in process, as jobs)
 *         tm_study_put(i, status, result)     hand each result in, any order
 *         until tm_study_test()               no more children wanted
 *   tm_study_finish(out)                      the analysis under out.study
 *
 * The children asked for depend only on the body and on the results handed
 * in, so replaying the same results gives the same children and the same
 * answer: the daemon runs children as ordinary jobs and rebuilds a study
 * after a restart by replaying its stored children, and `tumbler run` runs
 * the same study in process (tm_study_run) with identical numbers.
 *
 * Body forms: a scene with "sweep" (tumbler/sweep.h), or
 * {"study": KIND, "scene": {...}, ...options} with KIND one of
 * tm_study_kinds(). Not thread-safe on one study; distinct studies are
 * independent. */
#ifndef TUMBLER_STUDY_H
#define TUMBLER_STUDY_H

#include <cjson/cJSON.h>
#include <stdbool.h>

#include "tumbler/engine.h"

typedef struct tm_study tm_study;

/* Hard cap on the children of one study. */
#define TM_STUDY_MAX_CHILDREN 20000

/* NULL-terminated names of the study kinds ("sweep" included). Static. */
const char *const *tm_study_kinds(void);
/* True if body is a study: it has a "study" member or a "sweep" block. */
bool tm_study_present(const cJSON *body);
/* The kind name ("sweep" for a scene with a sweep block), NULL if none. */
const char *tm_study_kind(const cJSON *body);
/* The scene the children derive from: body.scene, or body itself for a sweep
 * (or a plain scene). Owned by body. */
const cJSON *tm_study_scene(const cJSON *body);

/* Checks a {"study": ...} body: its options (errors name them by pointer)
 * and its scene (errors under /scene), then estimates the cost of all the
 * children it may run against limits. Returns TM_OK, TM_EINVAL or
 * TM_ELIMIT; *est (if non-NULL) gets the whole study's estimate. */
tm_status tm_study_check(const cJSON *body, const tm_limits *limits,
                         tm_estimate *est, tm_errors *errs);

/* Creates a study for a checked body (copied). `eng` overrides the engine of
 * every child (NULL: each child scene's own); used by tests with engines
 * outside the registry. NULL on failure with errs set. Free with
 * tm_study_destroy. */
tm_study *tm_study_create(const cJSON *body, const tm_engine_ops *eng,
                          tm_errors *errs);
/* Asks for the next batch: on return children *first .. *first + *count - 1
 * exist (their scenes from tm_study_child). *count is 0 while children of the
 * previous batch are still out, and 0 with tm_study_test() true when the
 * study needs no more. Returns TM_OK or TM_ENOMEM. */
tm_status tm_study_iterate(tm_study *s, int *first, int *count);
/* Scene of child i (a complete single-run scene, owned by the study), or
 * NULL for an index not issued. */
const cJSON *tm_study_child(const tm_study *s, int i);
/* Hands in the outcome of child i: its status and result document (read,
 * not kept: the study copies what it needs; series are ignored) and, on a
 * failure, a message. A second put for the same child is ignored. Returns
 * TM_OK, or TM_EINVAL for an index not issued. */
tm_status tm_study_put(tm_study *s, int i, tm_status st, const cJSON *doc,
                       const char *message);
/* True when no more children are wanted (after the last batch came back, or
 * after a child failed). */
bool tm_study_test(const tm_study *s);
/* Children issued so far, and handed back. */
int tm_study_issued(const tm_study *s);
int tm_study_received(const tm_study *s);
/* Share of the study done in [0, 1]: children back over the children it
 * expects to run in all (known for a sweep, an upper bound otherwise). */
double tm_study_progress(const tm_study *s);
/* The analysis: out.doc.study (and for a sweep out.doc.sweep), summary, cost
 * totals over the children, outputs. Returns TM_OK, or the first child's
 * failure (errs name the child). */
tm_status tm_study_finish(tm_study *s, tm_result *out, tm_errors *errs);
/* Frees; NULL ok. */
void tm_study_destroy(tm_study *s);

/* Runs a checked study body in process: batches of children through
 * tm_run_batch (parallel over opts->threads), progress = share of children
 * done, cancellation between children. Fills out (tm_result_init'ed) like
 * tm_study_finish plus the decoration of tm_run_decorate. Returns TM_OK,
 * TM_ECANCELED or the failure. */
tm_status tm_study_run(const tm_engine_ops *eng, const cJSON *body,
                       const tm_run_opts *opts, tm_result *out,
                       tm_errors *errs);

/* The precession study's fit (exposed for its closed-form test): the least
 * squares line through the n points (x[i], y[i]) with x >= from and y
 * finite (gsl_fit_linear). Returns the points used; *slope, its standard
 * error *se = sqrt(cov11) (scatter about the line, n - 2 degrees of
 * freedom) and *intercept, NAN below 3 points. */
int tm_study_precession_fit(const double *x, const double *y, int n, double from, double *slope,
                            double *se, double *intercept);

#endif
