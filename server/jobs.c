/* Queue + worker pool. The queue is an array sorted by (key, seq), where
 * the key is the job's own seq, or its parent's for a study's or sweep's
 * child, so children run in their parent's place, ahead of jobs submitted
 * after it (appends are the common case; recovered and concurrently
 * committed jobs are inserted in place). A worker's `cancel` is read by the engine loop between steps:
 * CANCEL_USER ends the job dismissed (the store already says so),
 * CANCEL_DRAIN puts it back to accepted for the next start. */
#include "jobs.h"

#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "children.h"
#include "isolate.h"
#include "metrics.h"
#include "pipeline.h"
#include "tumbler/study.h"
#include "sse.h"
#include "util.h"

enum { CANCEL_NONE = 0, CANCEL_USER = 1, CANCEL_DRAIN = 2 };

typedef struct {
  srv_jobs *owner;
  pthread_t thread;
  int64_t seq;        /* job being run, 0 when idle (guarded by owner->mu) */
  atomic_int cancel;
  double last_write;  /* monotonic time of the last progress write */
} worker;

struct srv_jobs {
  srv_jobs_config cfg;
  pthread_mutex_t mu;
  pthread_cond_t work_cv, idle_cv;
  int64_t *queue;
  int64_t *qkey; /* ordering key of queue[i] (see the top) */
  size_t head, len, cap; /* queue[head .. head+len) */
  long reserved;
  int busy;
  bool draining;
  bool hurry; /* skip the rest of the grace */
  worker *w;
  int n_started;
  srv_children *children; /* studies and sweeps in progress (children.c) */
};

static int is_cancelled(void *user) {
  worker *w = user;
  return atomic_load(&w->cancel) != CANCEL_NONE;
}

static void on_progress(void *user, double fraction) {
  worker *w = user;
  double t = srv_mono();
  /* At least once a second is the contract; twice leaves margin. */
  if (!isfinite(fraction)) return;
  if (fraction < 0) fraction = 0;
  if (fraction > 1) fraction = 1;
  srv_sse_progress(w->seq, 100.0 * fraction); /* watchers see every report */
  if (t - w->last_write < 0.5) return;
  w->last_write = t;
  srv_store_progress(w->owner->cfg.store, w->seq, 100.0 * fraction);
}

/* Retries a worker's final write while the store reports a write fault
 * (disk full, I/O error): the job keeps its result in memory and stays
 * `running` (true: its worker holds it) until the write goes through. A drain
 * stops the retries; the job is then still `running` in the file, and the
 * next start re-queues it. Returns the last write's outcome. */
static bool persist(worker *w, bool ok, bool (*again)(srv_store *, int64_t, const void *),
                    const void *arg) {
  srv_store *st = w->owner->cfg.store;
  double wait = 0.25;
  char why[256];
  while (!ok && srv_store_fault(st, why, sizeof why) && !srv_store_corrupt(st) &&
         atomic_load(&w->cancel) != CANCEL_DRAIN) {
    fprintf(stderr, "jobs: job %lld: the store refused its outcome (%s); retrying in %g s\n",
            (long long)w->seq, why, wait);
    struct timespec ts = {(time_t)wait, (long)((wait - (double)(time_t)wait) * 1e9)};
    nanosleep(&ts, NULL);
    if (wait < 4) wait *= 2;
    ok = again(st, w->seq, arg);
  }
  return ok;
}

static bool again_finish(srv_store *st, int64_t seq, const void *arg) {
  return srv_store_finish(st, seq, arg);
}

static bool again_fail(srv_store *st, int64_t seq, const void *arg) {
  return srv_store_fail(st, seq, arg);
}

static void on_checkpoint(void *user, const void *data, size_t len) {
  worker *w = user;
  srv_store_checkpoint_put(w->owner->cfg.store, w->seq, data, len);
}

static void on_point(void *user, const char *series, double x, double y) {
  worker *w = user;
  srv_sse_point(w->seq, series, x, y);
}

/* Runs one started job to its end state in the store. */
static void run_job(worker *w, int64_t seq) {
  srv_jobs *j = w->owner;
  srv_store *st = j->cfg.store;
  double t0 = srv_mono();
  char *text = srv_store_scene(st, seq);
  if (!text) {
    srv_store_fail(st, seq, "the stored scene could not be read");
    return;
  }
  cJSON *problem = NULL;
  cJSON *scene = srv_scene_load(text, strlen(text), &j->cfg.limits, NULL, &problem);
  free(text);
  if (!scene) {
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(problem, "detail");
    srv_store_fail(st, seq, cJSON_IsString(d) ? d->valuestring : "invalid scene");
    cJSON_Delete(problem);
    return;
  }
  if (tm_study_present(scene)) { /* its children run as jobs: no worker held */
    srv_children_start(j->children, seq, scene);
    cJSON_Delete(scene);
    return;
  }
  tm_result res;
  tm_errors errs = {0};
  if (tm_result_init(&res) != TM_OK) {
    cJSON_Delete(scene);
    srv_store_fail(st, seq, "out of memory");
    return;
  }
  tm_run_opts opts = {.threads = j->cfg.threads_per_job,
                      .cancelled = is_cancelled,
                      .progress = on_progress,
                      .point = on_point,
                      .user = w,
                      .limits = j->cfg.limits};
  /* A job that ran before (crash, kill, drain) resumes from its last
   * checkpoint; the driver ignores one that does not fit. */
  size_t resume_len = 0;
  void *resume = j->cfg.checkpoint_interval > 0
                     ? srv_store_checkpoint_get(st, seq, &resume_len)
                     : NULL;
  opts.checkpoint_interval = j->cfg.checkpoint_interval;
  opts.checkpoint = on_checkpoint;
  opts.resume = resume;
  opts.resume_len = resume_len;
  w->last_write = srv_mono();
  int died = 0;
  tm_status rc = j->cfg.isolate ? srv_isolated_run(scene, &opts, &res, &errs, &died)
                                : srv_scene_run(scene, &opts, &res, &errs);
  cJSON_Delete(scene);
  free(resume);
  /* The checkpoint stays for a job that will run again (died, drained). */
  bool again = died || (rc == TM_ECANCELED && atomic_load(&w->cancel) == CANCEL_DRAIN);
  if (!again && j->cfg.checkpoint_interval > 0) srv_store_checkpoint_drop(st, seq);
  if (died) {
    /* The job took its worker process down (crash, abort, OOM kill): the
     * daemon is fine. Run it again unless it has had its attempts. */
    char *msg = srv_errors_text(rc, &errs);
    int att = srv_store_attempts(st, seq);
    fprintf(stderr, "jobs: job %lld: %s (attempt %d of %ld)\n", (long long)seq, msg, att,
            j->cfg.max_attempts);
    /* An attempt that saved a checkpoint was making progress: again. */
    bool progress = j->cfg.checkpoint_interval > 0 && srv_store_checkpoint_since_start(st, seq);
    if (att >= 0 && (att < j->cfg.max_attempts || progress) && srv_store_requeue(st, seq)) {
      srv_jobs_enqueue(j, seq, false);
    } else {
      char why[4200];
      snprintf(why, sizeof why, "poison job: its worker process died in each of %d attempts"
               " (max-attempts = %ld); last: %s", att, j->cfg.max_attempts, msg);
      if (persist(w, srv_store_fail(st, seq, why), again_fail, why))
        srv_sse_status(seq, "failed", NAN);
    }
    free(msg);
  } else if (rc == TM_OK) {
    srv_result_rows rr;
    if (!srv_result_rows_make(&rr, &res, true)) {
      const char *m = "out of memory while storing the result";
      persist(w, srv_store_fail(st, seq, m), again_fail, m);
    } else if (persist(w, srv_store_finish(st, seq, &rr.out), again_finish, &rr.out)) {
      srv_metrics_job_duration(srv_mono() - t0);
      srv_sse_status(seq, "successful", 100);
    }
    srv_result_rows_free(&rr);
  } else if (rc == TM_ECANCELED) {
    if (atomic_load(&w->cancel) == CANCEL_DRAIN && srv_store_requeue(st, seq))
      srv_sse_status(seq, "accepted", 0);
    /* CANCEL_USER: the store already says dismissed. */
  } else {
    char *msg = srv_errors_text(rc, &errs);
    if (persist(w, srv_store_fail(st, seq, msg), again_fail, msg)) {
      srv_metrics_job_duration(srv_mono() - t0);
      srv_sse_status(seq, "failed", NAN);
    }
    fprintf(stderr, "jobs: job %lld failed: %s\n", (long long)seq, msg);
    free(msg);
  }
  tm_errors_free(&errs);
  tm_result_free(&res);
}

/* Makes the calling worker thread yield the CPU to the HTTP threads. Linux
 * niceness and scheduling policy are per thread and inherited by the OpenMP
 * threads this one creates (glibc's default is PTHREAD_INHERIT_SCHED).
 * - nice 10 gives a worker ~1/10 of the CPU weight of an HTTP thread when
 *   both are runnable on one core;
 * - SCHED_BATCH (default) marks the thread CPU-bound: the scheduler never
 *   lets it preempt a running HTTP thread when it wakes, and gives it no
 *   wakeup bonus; a cheap, safe hint on top of nice (its effect on the POST
 *   p99 was within the noise of the shared machine, tests/bench/README.md);
 * - SCHED_IDLE runs the worker only when nothing else wants the core (weight
 *   3 against 1024), and any waking normal thread preempts it at once. Best
 *   for latency in principle, but on a machine shared with other
 *   CPU-bound work the simulations crawl, so it is opt-in. Niceness is
 *   ignored under SCHED_IDLE. */
static void worker_lower_priority(const srv_jobs_config *cfg) {
  if (cfg->nice > 0 && setpriority(PRIO_PROCESS, (id_t)gettid(), cfg->nice) != 0)
    fprintf(stderr, "jobs: cannot lower the worker priority\n");
  int policy = -1;
  if (cfg->sched && strcmp(cfg->sched, "batch") == 0) policy = SCHED_BATCH;
  if (cfg->sched && strcmp(cfg->sched, "idle") == 0) policy = SCHED_IDLE;
  if (policy < 0) return;
  struct sched_param sp = {.sched_priority = 0};
  int rc = pthread_setschedparam(pthread_self(), policy, &sp);
  if (rc != 0)
    fprintf(stderr, "jobs: cannot set the worker scheduling policy %s: %s\n", cfg->sched,
            strerror(rc));
}

static void *worker_main(void *arg) {
  worker *w = arg;
  srv_jobs *j = w->owner;
  pthread_setname_np(pthread_self(), "tm-worker");
  worker_lower_priority(&j->cfg);
  pthread_mutex_lock(&j->mu);
  for (;;) {
    while (!j->draining && j->len == 0) pthread_cond_wait(&j->work_cv, &j->mu);
    if (j->draining) break;
    int64_t seq = j->queue[j->head++];
    j->len--;
    if (j->len == 0) j->head = 0;
    w->seq = seq;
    atomic_store(&w->cancel, CANCEL_NONE);
    j->busy++;
    pthread_mutex_unlock(&j->mu);

    if (srv_store_start(j->cfg.store, seq)) {
      srv_sse_status(seq, "running", 0);
      run_job(w, seq);
    } else {
      char why[256];
      if (srv_store_fault(j->cfg.store, why, sizeof why) && !srv_store_corrupt(j->cfg.store)) {
        /* It could not be marked running (disk full): it is still accepted
         * in the store, so back in the queue it goes, after a pause. */
        struct timespec ts = {0, 500 * 1000000L};
        nanosleep(&ts, NULL);
        srv_jobs_enqueue(j, seq, false);
      }
    }
    srv_children_job_ended(j->children, seq); /* a child advances its study */

    pthread_mutex_lock(&j->mu);
    w->seq = 0;
    j->busy--;
    pthread_cond_broadcast(&j->idle_cv);
  }
  pthread_mutex_unlock(&j->mu);
  return NULL;
}

/* The dispatcher of a non-local executor: takes one job, or a run of
 * children of one parent (queued together by children.c, so they go as one
 * batch: a Slurm job array), and hands them over. */
#define DISPATCH_BATCH 1000

static void *dispatch_main(void *arg) {
  srv_jobs *j = ((worker *)arg)->owner;
  srv_executor *x = j->cfg.executor;
  int64_t *batch = malloc(DISPATCH_BATCH * sizeof *batch);
  pthread_setname_np(pthread_self(), "tm-dispatch");
  pthread_mutex_lock(&j->mu);
  while (batch) {
    while (!j->draining && j->len == 0) pthread_cond_wait(&j->work_cv, &j->mu);
    if (j->draining) break;
    if (j->qkey[j->head] != j->queue[j->head]) {
      /* A child: let its siblings, enqueued one by one, join it. */
      pthread_mutex_unlock(&j->mu);
      struct timespec ts = {0, 30 * 1000000L};
      nanosleep(&ts, NULL);
      pthread_mutex_lock(&j->mu);
      if (j->draining || j->len == 0) continue;
    }
    int64_t key = j->qkey[j->head];
    size_t n = 0;
    do {
      batch[n++] = j->queue[j->head++];
      j->len--;
    } while (j->len > 0 && n < DISPATCH_BATCH && key != batch[0] && j->qkey[j->head] == key);
    if (j->len == 0) j->head = 0;
    j->busy++;
    pthread_mutex_unlock(&j->mu);
    x->ops->submit(x, batch, n);
    pthread_mutex_lock(&j->mu);
    j->busy--;
    pthread_cond_broadcast(&j->idle_cv);
  }
  pthread_mutex_unlock(&j->mu);
  free(batch);
  return NULL;
}

srv_executor *srv_jobs_executor(srv_jobs *j) { return j->cfg.executor; }

srv_jobs *srv_jobs_create(const srv_jobs_config *cfg) {
  srv_jobs *j = calloc(1, sizeof *j);
  if (!j) return NULL;
  j->cfg = *cfg;
  pthread_mutex_init(&j->mu, NULL);
  pthread_cond_init(&j->work_cv, NULL);
  pthread_cond_init(&j->idle_cv, NULL);
  j->w = calloc((size_t)cfg->workers, sizeof *j->w);
  j->children = srv_children_create(cfg->store, j);
  if (!j->w || !j->children) {
    srv_children_destroy(j->children);
    free(j->w);
    free(j);
    return NULL;
  }
  if (cfg->executor && cfg->executor->ops->start(cfg->executor, j) != 0) {
    srv_children_destroy(j->children);
    free(j->w);
    free(j);
    return NULL;
  }
  int n_threads = cfg->executor ? 1 : cfg->workers;
  for (int i = 0; i < n_threads; i++) {
    j->w[i].owner = j;
    if (pthread_create(&j->w[i].thread, NULL, cfg->executor ? dispatch_main : worker_main,
                       &j->w[i]) != 0)
      break;
    j->n_started++;
  }
  if (j->n_started == 0) {
    srv_children_destroy(j->children);
    free(j->w);
    free(j);
    return NULL;
  }
  return j;
}

bool srv_jobs_reserve(srv_jobs *j) {
  pthread_mutex_lock(&j->mu);
  bool ok = !j->draining && (long)j->len + j->reserved < j->cfg.max_queue;
  if (ok) j->reserved++;
  pthread_mutex_unlock(&j->mu);
  return ok;
}

void srv_jobs_release(srv_jobs *j) {
  pthread_mutex_lock(&j->mu);
  if (j->reserved > 0) j->reserved--;
  pthread_mutex_unlock(&j->mu);
}

void srv_jobs_enqueue(srv_jobs *j, int64_t seq, bool reserved) {
  srv_jobs_enqueue_keyed(j, seq, seq, reserved);
}

void srv_jobs_enqueue_keyed(srv_jobs *j, int64_t seq, int64_t key, bool reserved) {
  pthread_mutex_lock(&j->mu);
  if (reserved && j->reserved > 0) j->reserved--;
  if (j->head + j->len == j->cap) {
    if (j->head > 0) {
      memmove(j->queue, j->queue + j->head, j->len * sizeof *j->queue);
      memmove(j->qkey, j->qkey + j->head, j->len * sizeof *j->qkey);
      j->head = 0;
    }
    if (j->len == j->cap) {
      size_t cap = j->cap ? j->cap * 2 : 256;
      /* bounded: max-queue's own bound, beyond which a job waits for a restart */
      int64_t *q = cap <= 2 * (size_t)10000000 ? realloc(j->queue, cap * sizeof *q) : NULL;
      if (q) j->queue = q;
      int64_t *k = q ? realloc(j->qkey, cap * sizeof *k) : NULL;
      if (k) j->qkey = k;
      if (!q || !k) {
        pthread_mutex_unlock(&j->mu);
        fprintf(stderr, "jobs: queue full or out of memory; job %lld stays accepted until restart\n",
                (long long)seq);
        return;
      }
      j->cap = cap;
    }
  }
  /* Insert in (key, seq) order, scanning from the tail (usually zero steps). */
  size_t pos = j->len;
  while (pos > 0 && (j->qkey[j->head + pos - 1] > key ||
                     (j->qkey[j->head + pos - 1] == key && j->queue[j->head + pos - 1] > seq)))
    pos--;
  memmove(j->queue + j->head + pos + 1, j->queue + j->head + pos,
          (j->len - pos) * sizeof *j->queue);
  memmove(j->qkey + j->head + pos + 1, j->qkey + j->head + pos,
          (j->len - pos) * sizeof *j->qkey);
  j->queue[j->head + pos] = seq;
  j->qkey[j->head + pos] = key;
  j->len++;
  pthread_cond_signal(&j->work_cv);
  pthread_mutex_unlock(&j->mu);
}

void srv_jobs_cancel(srv_jobs *j, int64_t seq) {
  pthread_mutex_lock(&j->mu);
  for (size_t i = 0; i < j->len; i++) {
    if (j->queue[j->head + i] != seq) continue;
    memmove(j->queue + j->head + i, j->queue + j->head + i + 1,
            (j->len - i - 1) * sizeof *j->queue);
    memmove(j->qkey + j->head + i, j->qkey + j->head + i + 1,
            (j->len - i - 1) * sizeof *j->qkey);
    j->len--;
    break;
  }
  for (int i = 0; i < j->n_started; i++)
    if (j->w[i].seq == seq) atomic_store(&j->w[i].cancel, CANCEL_USER);
  pthread_mutex_unlock(&j->mu);
  if (j->cfg.executor) j->cfg.executor->ops->cancel(j->cfg.executor, seq);
}

int srv_jobs_queue_depth(srv_jobs *j) {
  pthread_mutex_lock(&j->mu);
  int n = (int)j->len;
  pthread_mutex_unlock(&j->mu);
  return n;
}

int srv_jobs_busy(srv_jobs *j) {
  pthread_mutex_lock(&j->mu);
  int n = j->busy;
  pthread_mutex_unlock(&j->mu);
  return n;
}

int srv_jobs_workers(srv_jobs *j) { return j->n_started; }

static void deadline_in(struct timespec *ts, double seconds) {
  clock_gettime(CLOCK_REALTIME, ts);
  double s = (double)ts->tv_sec + 1e-9 * (double)ts->tv_nsec + seconds;
  ts->tv_sec = (time_t)s;
  ts->tv_nsec = (long)((s - (double)ts->tv_sec) * 1e9);
}

void srv_jobs_drain(srv_jobs *j, double grace) {
  pthread_mutex_lock(&j->mu);
  j->draining = true;
  pthread_cond_broadcast(&j->work_cv);
  if (j->busy > 0)
    fprintf(stderr, "jobs: draining: waiting up to %g s for %d running job(s)\n", grace,
            j->busy);
  struct timespec until;
  deadline_in(&until, grace);
  while (j->busy > 0 && !j->hurry)
    if (pthread_cond_timedwait(&j->idle_cv, &j->mu, &until) != 0) break;
  if (j->busy > 0) {
    fprintf(stderr, "jobs: grace over: cancelling %d job(s); they stay accepted\n", j->busy);
    for (int i = 0; i < j->n_started; i++)
      if (j->w[i].seq) atomic_store(&j->w[i].cancel, CANCEL_DRAIN);
    while (j->busy > 0) pthread_cond_wait(&j->idle_cv, &j->mu);
  }
  pthread_mutex_unlock(&j->mu);
  for (int i = 0; i < j->n_started; i++) pthread_join(j->w[i].thread, NULL);
  j->n_started = 0;
  if (j->cfg.executor) j->cfg.executor->ops->stop(j->cfg.executor);
}

void srv_jobs_hurry(srv_jobs *j) {
  pthread_mutex_lock(&j->mu);
  j->hurry = true;
  pthread_cond_broadcast(&j->idle_cv);
  pthread_mutex_unlock(&j->mu);
}

void srv_jobs_destroy(srv_jobs *j) {
  if (!j) return;
  pthread_mutex_destroy(&j->mu);
  pthread_cond_destroy(&j->work_cv);
  pthread_cond_destroy(&j->idle_cv);
  srv_children_destroy(j->children);
  free(j->queue);
  free(j->qkey);
  free(j->w);
  free(j);
}

srv_children *srv_jobs_children(srv_jobs *j) { return j->children; }
