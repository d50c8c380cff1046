/* The store's single writer thread (group commit) and its checkpointer. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "metrics.h"
#include "store_impl.h"
#include "util.h"


/* Group commit. Whatever is queued when the writer comes round goes into one
 * transaction with one commit (one WAL fsync with synchronous=FULL), and only
 * after that commit is every waiting caller answered. While a commit (and its
 * fsync) is in progress the HTTP threads keep queueing inserts: POST /jobs does
 * not hold an HTTP thread while it waits (http.c suspends the connection), so
 * the next batch holds every POST that arrived meanwhile — as many as there
 * are clients, not as many as there are HTTP threads. On top of that, when the
 * last commit was a large group (the sign of a steady stream of POSTs), the
 * writer lingers up to GROUP_WINDOW_US for stragglers before it commits a
 * small group, because one fsync costs ~4 ms here and a lone insert would pay
 * it alone. The window is bounded and adds at most that much to a POST. */
#define GROUP_WINDOW_US 1000
#define GROUP_BUSY 8 /* a previous group at least this large means "streaming" */

void *store_writer_main(void *arg) {
  srv_store *s = arg;
  pthread_setname_np(pthread_self(), "tm-writer"); /* for top -H and perf */
  size_t last_group = 0;
  pthread_mutex_lock(&s->mu);
  for (;;) {
    while (!s->head && !s->stopping) pthread_cond_wait(&s->work_cv, &s->mu);
    if (!s->head && s->stopping) break;
    if (s->sync_full && last_group >= GROUP_BUSY && s->queued < last_group / 2 &&
        !s->stopping) {
      struct timespec until;
      clock_gettime(CLOCK_REALTIME, &until);
      until.tv_nsec += GROUP_WINDOW_US * 1000L;
      if (until.tv_nsec >= 1000000000L) {
        until.tv_sec++;
        until.tv_nsec -= 1000000000L;
      }
      while (s->queued < last_group / 2 && !s->stopping)
        if (pthread_cond_timedwait(&s->work_cv, &s->mu, &until) != 0) break;
    }
    write_op *batch = s->head;
    last_group = s->queued;
    s->head = s->tail = NULL;
    s->queued = 0;
    pthread_mutex_unlock(&s->mu);

    /* One transaction for the whole batch, one savepoint per operation. */
    double t0 = srv_mono();
    bool began = store_step_once(s->w, "BEGIN IMMEDIATE");
    bool ok = began;
    for (write_op *op = batch; op; op = op->next) {
      if (!ok) {
        op->rc = -1;
        continue;
      }
      store_step_once(s->w, "SAVEPOINT op");
      op->rc = op->fn(s, op->arg);
      if (op->rc != 0) store_step_once(s->w, "ROLLBACK TO op");
      store_step_once(s->w, "RELEASE op");
      /* A full disk or an I/O error makes SQLite roll back the whole
       * transaction by itself: the earlier ops are gone too, and what
       * follows would run in autocommit. Fail the whole batch. */
      if (sqlite3_get_autocommit(s->w->db)) ok = false;
    }
    if (ok && !store_step_once(s->w, "COMMIT")) ok = false;
    if (!ok) {
      if (!sqlite3_get_autocommit(s->w->db)) store_exec(s->w->db, "ROLLBACK");
      for (write_op *op = batch; op; op = op->next) op->rc = -1;
      store_fault_write("writes failing: %s", sqlite3_errmsg(s->w->db));
    } else {
      store_fault_write_clear();
    }
    srv_metrics_commit((unsigned long)last_group, srv_mono() - t0);

    /* Completions first, outside the lock: they resume HTTP connections. */
    for (write_op *op = batch, *next; op; op = next) {
      next = op->next;
      if (op->async && op->complete) {
        op->complete(op->arg, op->rc);
        op->arg = NULL;
      }
    }
    pthread_mutex_lock(&s->mu);
    for (write_op *op = batch, *next; op; op = next) {
      next = op->next;
      if (op->async) {
        free(op->arg);
        free(op);
      } else {
        op->done = true;
      }
    }
    pthread_cond_broadcast(&s->done_cv);
  }
  pthread_mutex_unlock(&s->mu);
  return NULL;
}

void store_enqueue(srv_store *s, write_op *op) {
  op->next = NULL;
  if (s->tail)
    s->tail->next = op;
  else
    s->head = op;
  s->tail = op;
  s->queued++;
  pthread_cond_signal(&s->work_cv);
}

int store_write_sync(srv_store *s, write_fn fn, void *arg) {
  write_op op = {.fn = fn, .arg = arg};
  pthread_mutex_lock(&s->mu);
  if (s->stopping) {
    pthread_mutex_unlock(&s->mu);
    return -1;
  }
  store_enqueue(s, &op);
  while (!op.done) pthread_cond_wait(&s->done_cv, &s->mu);
  pthread_mutex_unlock(&s->mu);
  return op.rc;
}

void store_write_async(srv_store *s, write_fn fn, void *arg) {
  write_op *op = calloc(1, sizeof *op);
  if (!op) {
    free(arg);
    return;
  }
  op->fn = fn;
  op->arg = arg;
  op->async = true;
  pthread_mutex_lock(&s->mu);
  if (s->stopping) {
    pthread_mutex_unlock(&s->mu);
    free(arg);
    free(op);
    return;
  }
  store_enqueue(s, op);
  pthread_mutex_unlock(&s->mu);
}

/* Checkpoints off the writer thread. SQLite's automatic checkpoint runs
 * inside the COMMIT that crosses 1000 WAL pages, on the committing thread:
 * that commit then copies the WAL into the database file and (FULL) fsyncs
 * both, and every POST of that group — and of the groups queued behind it —
 * waits tens of milliseconds. Here the writer's WAL hook only signals, and a
 * thread of its own runs PASSIVE checkpoints (the same kind SQLite would run:
 * they never block the writer or the readers) on its own connection. */
#define CKPT_PAGES 1000

static int wal_hook(void *arg, sqlite3 *db, const char *name, int pages) {
  (void)db;
  (void)name;
  srv_store *s = arg;
  if (pages >= CKPT_PAGES) {
    pthread_mutex_lock(&s->ckpt_mu);
    s->ckpt_due = true;
    pthread_cond_signal(&s->ckpt_cv);
    pthread_mutex_unlock(&s->ckpt_mu);
  }
  return SQLITE_OK;
}

static void *ckpt_main(void *arg) {
  srv_store *s = arg;
  pthread_setname_np(pthread_self(), "tm-checkpoint");
  pthread_mutex_lock(&s->ckpt_mu);
  for (;;) {
    while (!s->ckpt_due && !s->ckpt_stop) pthread_cond_wait(&s->ckpt_cv, &s->ckpt_mu);
    if (s->ckpt_stop) break;
    s->ckpt_due = false;
    pthread_mutex_unlock(&s->ckpt_mu);
    int log = 0, done = 0;
    int rc = sqlite3_wal_checkpoint_v2(s->ckpt_db, NULL, SQLITE_CHECKPOINT_PASSIVE, &log,
                                       &done);
    if (rc != SQLITE_OK && rc != SQLITE_BUSY)
      fprintf(stderr, "store: checkpoint failed: %s\n", sqlite3_errmsg(s->ckpt_db));
    pthread_mutex_lock(&s->ckpt_mu);
  }
  pthread_mutex_unlock(&s->ckpt_mu);
  return NULL;
}

void store_ckpt_start(srv_store *s, bool sync_full) {
  pthread_mutex_init(&s->ckpt_mu, NULL);
  pthread_cond_init(&s->ckpt_cv, NULL);
  if (sqlite3_open_v2(s->path, &s->ckpt_db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX,
                      NULL) != SQLITE_OK ||
      store_exec(s->ckpt_db, sync_full ? "PRAGMA synchronous = FULL"
                                 : "PRAGMA synchronous = NORMAL") != SQLITE_OK ||
      pthread_create(&s->ckpt, NULL, ckpt_main, s) != 0) {
    fprintf(stderr, "store: no checkpoint thread; checkpoints run in the commits\n");
    sqlite3_close(s->ckpt_db);
    s->ckpt_db = NULL;
    return;
  }
  s->ckpt_started = true;
  sqlite3_wal_hook(s->w->db, wal_hook, s); /* replaces the automatic checkpoint */
}

void store_ckpt_stop(srv_store *s) {
  if (s->ckpt_started) {
    pthread_mutex_lock(&s->ckpt_mu);
    s->ckpt_stop = true;
    pthread_cond_signal(&s->ckpt_cv);
    pthread_mutex_unlock(&s->ckpt_mu);
    pthread_join(s->ckpt, NULL);
    s->ckpt_started = false;
  }
  sqlite3_close(s->ckpt_db);
  s->ckpt_db = NULL;
  pthread_mutex_destroy(&s->ckpt_mu);
  pthread_cond_destroy(&s->ckpt_cv);
}
