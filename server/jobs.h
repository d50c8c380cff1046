/* The job queue and the fixed pool of worker threads. Jobs are taken in
 * submission order (seq); each worker runs the shared scene -> result path
 * (pipeline.h), records progress, checks for cancellation between engine
 * steps, and commits the outcome through the store. HTTP threads only enqueue
 * and cancel; they never run simulations. Thread-safe. */
#ifndef SRV_JOBS_H
#define SRV_JOBS_H

#include <stdbool.h>
#include <stdint.h>

#include "executor.h"
#include "store.h"
#include "tumbler/engine.h"

typedef struct srv_jobs srv_jobs;

typedef struct {
  srv_store *store;
  int workers;
  int threads_per_job;
  int nice; /* niceness of the worker threads (and their OpenMP threads) */
  /* Linux scheduling policy of the worker threads (inherited by their OpenMP
   * threads): "batch" (SCHED_BATCH), "idle" (SCHED_IDLE) or "other". */
  const char *sched;
  long max_queue; /* accepted jobs before refusing */
  bool isolate;   /* run each job in a process of its own (isolate.h) */
  long max_attempts; /* starts of a job whose worker process died, at most */
  double checkpoint_interval; /* seconds between a job's checkpoints; 0 = off */
  tm_limits limits;
  /* NULL: the jobs run on the worker threads above (the local pool). Else
   * one dispatcher thread hands them to this executor (executor.h). */
  srv_executor *executor;
} srv_jobs_config;

/* Starts the workers. NULL on failure. */
srv_jobs *srv_jobs_create(const srv_jobs_config *cfg);
/* Reserves a queue slot for a job about to be committed; false when the queue
 * is full (or draining). Pair with srv_jobs_enqueue(reserved=true) or
 * srv_jobs_release. */
bool srv_jobs_reserve(srv_jobs *j);
void srv_jobs_release(srv_jobs *j);
/* Queues a committed job (kept in seq order). */
void srv_jobs_enqueue(srv_jobs *j, int64_t seq, bool reserved);
/* The same, ordered by `key` before seq: a child passes its parent's seq so
 * that it runs in its parent's place in the queue. */
void srv_jobs_enqueue_keyed(srv_jobs *j, int64_t seq, int64_t key, bool reserved);
/* Removes a queued job, or asks its worker to stop between steps (the store
 * already says dismissed). */
void srv_jobs_cancel(srv_jobs *j, int64_t seq);
int srv_jobs_queue_depth(srv_jobs *j);
int srv_jobs_busy(srv_jobs *j);
int srv_jobs_workers(srv_jobs *j);
/* Stops taking jobs, waits up to grace seconds for the running ones, cancels
 * the rest and puts them back to accepted, then joins the workers. */
void srv_jobs_drain(srv_jobs *j, double grace);
/* Ends a drain now (a second SIGTERM): the running jobs are cancelled and
 * put back to accepted without waiting for the rest of the grace. */
void srv_jobs_hurry(srv_jobs *j);
/* The studies in progress (children.h), owned by the pool. */
struct srv_children *srv_jobs_children(srv_jobs *j);
/* The executor jobs are handed to, NULL for the local pool. */
srv_executor *srv_jobs_executor(srv_jobs *j);
/* Frees (after srv_jobs_drain). NULL ok. */
void srv_jobs_destroy(srv_jobs *j);

#endif
