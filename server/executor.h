/* Where accepted jobs run. The pool (jobs.c) keeps the queue in submission
 * order (a study's children in their parent's place) and its dispatcher
 * hands jobs to an executor. Two exist: the local pool's own worker threads
 * (jobs.c, the default: no srv_executor at all) and a Slurm cluster
 * (slurm.c, `--executor slurm`). An executor owns the jobs it has taken:
 * it moves them to their end state in the store and tells the pool's
 * studies (srv_children_job_ended) when one ends. Thread-safe. */
#ifndef SRV_EXECUTOR_H
#define SRV_EXECUTOR_H

#include <cjson/cJSON.h>
#include <stddef.h>
#include <stdint.h>

#include "util.h"

struct srv_jobs;
typedef struct srv_executor srv_executor;

typedef struct {
  const char *name; /* "slurm" */
  /* Called once by srv_jobs_create, before any submit: starts the tracking. */
  int (*start)(srv_executor *x, struct srv_jobs *jobs);
  /* Takes queued jobs: one, or consecutive children of one parent (a sweep's
   * points, in index order) that may go as one batch. Blocks the pool's
   * dispatcher while it submits; returns when they are handed over. */
  void (*submit)(srv_executor *x, const int64_t *seqs, size_t n);
  /* The store already says dismissed: stop the job wherever it runs. */
  void (*cancel)(srv_executor *x, int64_t seq);
  /* One tracking round now (its own thread also runs them periodically). */
  void (*poll)(srv_executor *x);
  /* Adds the executor's facts to GET /health, and its Prometheus lines. */
  void (*health)(srv_executor *x, cJSON *o);
  void (*metrics)(srv_executor *x, srv_buf *b);
  /* Stops the tracking thread (the cluster's jobs go on: the next start
   * re-attaches to them). */
  void (*stop)(srv_executor *x);
  void (*destroy)(srv_executor *x);
} srv_executor_ops;

struct srv_executor {
  const srv_executor_ops *ops;
};

#endif
