/* SQLite store: migrations, the single writer thread with group commit, and
 * per-thread read-only connections with cached statements.
 *
 * Durability (what a 201 from POST /jobs promises), the database being in WAL
 * mode:
 * - synchronous=FULL (the default, --synchronous full): every commit fsyncs
 *   the WAL before the writer reports it, so an acknowledged job survives the
 *   death of the process, an OS crash and a power loss (as far as the disk
 *   honours fsync). The group commit pays one fsync (~4 ms here) per batch,
 *   not per POST: 3 500-6 000 POST/s measured (tests/bench/README.md).
 * - synchronous=NORMAL (--synchronous normal): the commit is written to the
 *   WAL (the OS page cache) but fsync'ed only at checkpoints, so it survives
 *   a killed process (kill -9) — "no accepted job lost" when only the daemon
 *   dies — but the last commits before an OS crash or a power loss may roll
 *   back: a 201 then does not mean "on disk". Never corrupts the database.
 * Checkpoints run on a thread of their own (see ckpt_main), not inside a
 * group commit. */
#include "store.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <time.h>

#include "store_ext.h"
#include "metrics.h"
#include "tumbler/embedded.h"
#include "util.h"

/* The SQLite migrations (schema/db/), embedded by cmake into the binary. */
extern const tm_embedded_file tm_migration_files[];
/* ---- faults ------------------------------------------------------------------- */

/* Storage faults, for /health and for answers that must not pretend a job is
 * missing: corruption is sticky (it needs an operator), a failed write is
 * cleared by the next commit that succeeds. SQLite reports every corruption
 * it detects through its error log, whichever connection meets it, so one
 * hook catches them all. */
static atomic_bool fault_corrupt;
static atomic_bool fault_write;
static pthread_mutex_t fault_mu = PTHREAD_MUTEX_INITIALIZER;
static char fault_text[256];

static void fault_set(atomic_bool *which, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void fault_set(atomic_bool *which, const char *fmt, ...) {
  pthread_mutex_lock(&fault_mu);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(fault_text, sizeof fault_text, fmt, ap);
  va_end(ap);
  atomic_store(which, true);
  pthread_mutex_unlock(&fault_mu);
}

static void sqlite_log(void *arg, int code, const char *msg) {
  (void)arg;
  int prim = code & 0xff;
  if (prim == SQLITE_CORRUPT || prim == SQLITE_NOTADB) {
    if (!atomic_load(&fault_corrupt))
      fprintf(stderr, "store: DATABASE CORRUPT: %s\n", msg ? msg : "");
    fault_set(&fault_corrupt, "database corrupt: %s", msg ? msg : "");
  }
}

const char *srv_store_fault(srv_store *s, char *buf, size_t cap) {
  (void)s;
  if (!atomic_load(&fault_corrupt) && !atomic_load(&fault_write)) return NULL;
  pthread_mutex_lock(&fault_mu);
  snprintf(buf, cap, "%s", fault_text);
  pthread_mutex_unlock(&fault_mu);
  return buf;
}

bool srv_store_corrupt(srv_store *s) {
  (void)s;
  return atomic_load(&fault_corrupt);
}

/* ---- statement cache -------------------------------------------------------- */

#define CACHE_SIZE 64

typedef struct {
  char *sql;
  uint64_t hash; /* of sql: most statements share a long prefix */
  sqlite3_stmt *st;
} cached_stmt;

typedef struct {
  sqlite3 *db;
  cached_stmt c[CACHE_SIZE];
  int n, next_evict;
} conn;

static uint64_t sql_hash(const char *s) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (; *s; s++) h = (h ^ (unsigned char)*s) * 0x100000001b3ULL;
  return h;
}

static sqlite3_stmt *prep(conn *c, const char *sql) {
  uint64_t h = sql_hash(sql);
  for (int i = 0; i < c->n; i++)
    if (c->c[i].hash == h && strcmp(c->c[i].sql, sql) == 0) {
      sqlite3_reset(c->c[i].st);
      sqlite3_clear_bindings(c->c[i].st);
      return c->c[i].st;
    }
  sqlite3_stmt *st = NULL;
  if (sqlite3_prepare_v3(c->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &st, NULL) !=
      SQLITE_OK) {
    fprintf(stderr, "store: prepare failed: %s\n  %s\n", sqlite3_errmsg(c->db), sql);
    return NULL;
  }
  char *copy = strdup(sql);
  if (!copy) {
    sqlite3_finalize(st);
    return NULL;
  }
  /* Callers finish (reset) one statement before preparing the next, so the
   * entry evicted here is never in use. */
  int slot;
  if (c->n < CACHE_SIZE) {
    slot = c->n++;
  } else {
    slot = c->next_evict;
    c->next_evict = (c->next_evict + 1) % CACHE_SIZE;
    sqlite3_finalize(c->c[slot].st);
    free(c->c[slot].sql);
  }
  c->c[slot].sql = copy;
  c->c[slot].hash = h;
  c->c[slot].st = st;
  return st;
}

static void conn_close(conn *c) {
  if (!c) return;
  for (int i = 0; i < c->n; i++) {
    sqlite3_finalize(c->c[i].st);
    free(c->c[i].sql);
  }
  sqlite3_close(c->db);
  free(c);
}

/* ---- the store ----------------------------------------------------------------- */

typedef int (*write_fn)(srv_store *s, void *arg);

typedef struct write_op {
  write_fn fn;
  void *arg;
  int rc;
  bool done;
  bool async; /* the writer frees op and arg */
  /* Async ops only: called on the writer thread after the commit (or its
   * failure), outside the queue lock, with the op's rc; it owns arg then. */
  void (*complete)(void *arg, int rc);
  struct write_op *next;
} write_op;

struct srv_store {
  char path[1024];
  int lock_fd; /* flock held on the database file: one daemon per database */
  conn *w; /* the writer's connection, used by the writer thread only */
  pthread_t writer;
  pthread_mutex_t mu;
  pthread_cond_t work_cv, done_cv;
  write_op *head, *tail;
  bool stopping;
  bool sync_full;
  size_t queued; /* ops in head..tail */
  pthread_key_t reader_key;
  /* The checkpointer: its own connection and thread, woken by the writer's
   * WAL hook (under ckpt_mu). */
  sqlite3 *ckpt_db;
  pthread_t ckpt;
  bool ckpt_started, ckpt_due, ckpt_stop;
  pthread_mutex_t ckpt_mu;
  pthread_cond_t ckpt_cv;
  int64_t last_id; /* id generator: ms * 4096 + counter, strictly increasing */
};

static void reader_free(void *p) { conn_close(p); }

static conn *reader(srv_store *s) {
  conn *c = pthread_getspecific(s->reader_key);
  if (c) return c;
  c = calloc(1, sizeof *c);
  if (!c) return NULL;
  if (sqlite3_open_v2(s->path, &c->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX,
                      NULL) != SQLITE_OK) {
    fprintf(stderr, "store: cannot open reader: %s\n", sqlite3_errmsg(c->db));
    conn_close(c);
    return NULL;
  }
  sqlite3_busy_timeout(c->db, 5000);
  pthread_setspecific(s->reader_key, c);
  return c;
}

static int exec(sqlite3 *db, const char *sql) {
  char *msg = NULL;
  int rc = sqlite3_exec(db, sql, NULL, NULL, &msg);
  if (rc != SQLITE_OK) {
    fprintf(stderr, "store: %s\n  in: %.200s\n", msg ? msg : sqlite3_errstr(rc), sql);
    sqlite3_free(msg);
  }
  return rc;
}

static int migrate(sqlite3 *db, char *err, size_t errlen) {
  sqlite3_stmt *st = NULL;
  int version = 0;
  if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL) == SQLITE_OK &&
      sqlite3_step(st) == SQLITE_ROW)
    version = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  int latest = 0;
  for (const tm_embedded_file *f = tm_migration_files; f->path; f++) {
    int n = atoi(f->path);
    if (n <= 0) continue;
    if (n > latest) latest = n;
    if (n <= version) continue;
    if (exec(db, "BEGIN IMMEDIATE") != SQLITE_OK) goto fail;
    char setv[64];
    snprintf(setv, sizeof setv, "PRAGMA user_version = %d", n);
    if (exec(db, f->text) != SQLITE_OK || exec(db, setv) != SQLITE_OK) {
      exec(db, "ROLLBACK");
      snprintf(err, errlen, "migration %s failed", f->path);
      return -1;
    }
    if (exec(db, "COMMIT") != SQLITE_OK) goto fail;
    fprintf(stderr, "store: applied migration %s\n", f->path);
    version = n;
  }
  if (version > latest) {
    snprintf(err, errlen, "database schema version %d is newer than this binary (%d)",
             version, latest);
    return -1;
  }
  return 0;
fail:
  snprintf(err, errlen, "migration failed: %s", sqlite3_errmsg(db));
  return -1;
}

/* Runs a cached statement without results (BEGIN, SAVEPOINT, ...). */
static bool step_once(conn *c, const char *sql) {
  sqlite3_stmt *st = prep(c, sql);
  if (!st) return false;
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) {
    fprintf(stderr, "store: %s: %s\n", sql, sqlite3_errmsg(c->db));
    return false;
  }
  return true;
}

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

static void *writer_main(void *arg) {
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
    bool began = step_once(s->w, "BEGIN IMMEDIATE");
    bool ok = began;
    for (write_op *op = batch; op; op = op->next) {
      if (!ok) {
        op->rc = -1;
        continue;
      }
      step_once(s->w, "SAVEPOINT op");
      op->rc = op->fn(s, op->arg);
      if (op->rc != 0) step_once(s->w, "ROLLBACK TO op");
      step_once(s->w, "RELEASE op");
      /* A full disk or an I/O error makes SQLite roll back the whole
       * transaction by itself: the earlier ops are gone too, and what
       * follows would run in autocommit. Fail the whole batch. */
      if (sqlite3_get_autocommit(s->w->db)) ok = false;
    }
    if (ok && !step_once(s->w, "COMMIT")) ok = false;
    if (!ok) {
      if (!sqlite3_get_autocommit(s->w->db)) exec(s->w->db, "ROLLBACK");
      for (write_op *op = batch; op; op = op->next) op->rc = -1;
      fault_set(&fault_write, "writes failing: %s", sqlite3_errmsg(s->w->db));
    } else {
      atomic_store(&fault_write, false);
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

static void enqueue(srv_store *s, write_op *op) {
  op->next = NULL;
  if (s->tail)
    s->tail->next = op;
  else
    s->head = op;
  s->tail = op;
  s->queued++;
  pthread_cond_signal(&s->work_cv);
}

/* Runs fn(s, arg) inside the next group transaction; returns its rc (or -1 if
 * the commit failed). */
static int write_sync(srv_store *s, write_fn fn, void *arg) {
  write_op op = {.fn = fn, .arg = arg};
  pthread_mutex_lock(&s->mu);
  if (s->stopping) {
    pthread_mutex_unlock(&s->mu);
    return -1;
  }
  enqueue(s, &op);
  while (!op.done) pthread_cond_wait(&s->done_cv, &s->mu);
  pthread_mutex_unlock(&s->mu);
  return op.rc;
}

static void write_async(srv_store *s, write_fn fn, void *arg) {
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
  enqueue(s, op);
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

/* Starts the checkpointer; on failure SQLite's automatic checkpoint stays. */
static void ckpt_start(srv_store *s, bool sync_full) {
  pthread_mutex_init(&s->ckpt_mu, NULL);
  pthread_cond_init(&s->ckpt_cv, NULL);
  if (sqlite3_open_v2(s->path, &s->ckpt_db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX,
                      NULL) != SQLITE_OK ||
      exec(s->ckpt_db, sync_full ? "PRAGMA synchronous = FULL"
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

static void ckpt_stop(srv_store *s) {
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

static int mkdirs_for(const char *path) {
  char dir[1024];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (!slash || slash == dir) return 0;
  *slash = 0;
  for (char *p = dir + 1; *p; p++) {
    if (*p != '/') continue;
    *p = 0;
    if (mkdir(dir, 0755) != 0 && errno != EEXIST) return -1;
    *p = '/';
  }
  if (mkdir(dir, 0755) != 0 && errno != EEXIST) return -1;
  return 0;
}

static double check_seconds = 10;

void srv_store_set_check_seconds(double seconds) { check_seconds = seconds; }

static int check_deadline(void *arg) { return srv_mono() > *(double *)arg; }

/* PRAGMA quick_check under a time bound (a progress handler interrupts it):
 * 0 ok or not finished in time (said on stderr), -1 corrupt (message in err). */
static int quick_check(sqlite3 *db, const char *path, char *err, size_t errlen) {
  if (check_seconds <= 0) return 0;
  double t0 = srv_mono(), until = t0 + check_seconds;
  sqlite3_progress_handler(db, 10000, check_deadline, &until);
  sqlite3_stmt *st = NULL;
  int rc = sqlite3_prepare_v2(db, "PRAGMA quick_check(5)", -1, &st, NULL);
  srv_buf found = {.limit = 4096};
  bool ok = true;
  if (rc == SQLITE_OK) {
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      const char *t = (const char *)sqlite3_column_text(st, 0);
      if (t && strcmp(t, "ok") == 0) continue;
      ok = false;
      srv_buf_printf(&found, "%s%s", found.len ? "; " : "", t ? t : "?");
    }
    if (rc == SQLITE_DONE) rc = SQLITE_OK;
  }
  sqlite3_finalize(st);
  sqlite3_progress_handler(db, 0, NULL, NULL);
  int out = 0;
  if (rc == SQLITE_INTERRUPT) {
    fprintf(stderr, "store: quick_check of %s did not finish within %g s; started without it\n",
            path, check_seconds);
  } else if (!ok || rc != SQLITE_OK) {
    snprintf(err, errlen,
             "%s is corrupt (quick_check: %.300s); refusing to start. Restore a backup"
             " (README: Backups) or move the file aside",
             path, found.p ? found.p : sqlite3_errstr(rc));
    out = -1;
  } else {
    fprintf(stderr, "store: quick_check ok (%.3f s)\n", srv_mono() - t0);
  }
  srv_buf_free(&found);
  return out;
}

srv_store *srv_store_open(const char *path, bool sync_full, char *err,
                          size_t errlen) {
  /* Only possible before SQLite's first use in the process (then it fails
   * harmlessly and corruption is still seen by the checks below). */
  sqlite3_config(SQLITE_CONFIG_LOG, sqlite_log, NULL);
  atomic_store(&fault_corrupt, false);
  atomic_store(&fault_write, false);
  srv_store *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  snprintf(s->path, sizeof s->path, "%s", path);
  s->sync_full = sync_full;
  if (mkdirs_for(path) != 0) {
    snprintf(err, errlen, "cannot create the directory of %s: %s", path, strerror(errno));
    free(s);
    return NULL;
  }
  /* An exclusive flock on the database file for the store's life, taken
   * before SQLite reads it: a second daemon on the same file must not run
   * crash recovery on the jobs the first one is running. flock locks are
   * separate from the POSIX record locks SQLite takes, and this descriptor is
   * closed only after SQLite closed its connections (closing any descriptor
   * of the file would drop the process's POSIX locks on it). */
  s->lock_fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  /* A killed daemon's job processes (isolate.c) share its lock until the
   * kernel has delivered their death signal: a few milliseconds. Wait that
   * long before calling the file busy. */
  int locked = s->lock_fd >= 0 ? flock(s->lock_fd, LOCK_EX | LOCK_NB) : -1;
  for (int i = 0; locked != 0 && s->lock_fd >= 0 && errno == EWOULDBLOCK && i < 40; i++) {
    usleep(50000);
    locked = flock(s->lock_fd, LOCK_EX | LOCK_NB);
  }
  if (s->lock_fd < 0 || locked != 0) {
    snprintf(err, errlen, "%s: %s", path,
             s->lock_fd >= 0 && errno == EWOULDBLOCK
                 ? "in use by another tumbler serve; stop it or give another --db"
                 : strerror(errno));
    if (s->lock_fd >= 0) close(s->lock_fd);
    free(s);
    return NULL;
  }
  s->w = calloc(1, sizeof *s->w);
  if (!s->w ||
      sqlite3_open_v2(path, &s->w->db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      NULL) != SQLITE_OK) {
    snprintf(err, errlen, "cannot open %s: %s", path,
             s->w ? sqlite3_errmsg(s->w->db) : "out of memory");
    conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  sqlite3 *db = s->w->db;
  sqlite3_busy_timeout(db, 5000);
  if (quick_check(db, path, err, errlen) != 0) {
    conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  if (exec(db, "PRAGMA journal_mode = WAL") != SQLITE_OK ||
      exec(db, sync_full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL") !=
          SQLITE_OK ||
      exec(db, "PRAGMA foreign_keys = ON") != SQLITE_OK) {
    snprintf(err, errlen, "cannot configure %s: %s", path, sqlite3_errmsg(db));
    conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  if (migrate(db, err, errlen) != 0) {
    conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  sqlite3_stmt *st = NULL;
  if (sqlite3_prepare_v2(db, "SELECT max(id) FROM jobs", -1, &st, NULL) == SQLITE_OK &&
      sqlite3_step(st) == SQLITE_ROW && sqlite3_column_type(st, 0) == SQLITE_TEXT)
    s->last_id = (int64_t)strtoull((const char *)sqlite3_column_text(st, 0), NULL, 16);
  sqlite3_finalize(st);
  pthread_mutex_init(&s->mu, NULL);
  pthread_cond_init(&s->work_cv, NULL);
  pthread_cond_init(&s->done_cv, NULL);
  pthread_key_create(&s->reader_key, reader_free);
  ckpt_start(s, sync_full);
  if (pthread_create(&s->writer, NULL, writer_main, s) != 0) {
    snprintf(err, errlen, "cannot start the writer thread");
    ckpt_stop(s);
    conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  return s;
}

void srv_store_close(srv_store *s) {
  if (!s) return;
  pthread_mutex_lock(&s->mu);
  s->stopping = true;
  pthread_cond_broadcast(&s->work_cv);
  pthread_mutex_unlock(&s->mu);
  pthread_join(s->writer, NULL);
  ckpt_stop(s);
  conn *r = pthread_getspecific(s->reader_key);
  if (r) {
    pthread_setspecific(s->reader_key, NULL);
    conn_close(r);
  }
  /* Readers of threads still alive are closed by their thread's exit; the key
   * stays allocated because those destructors still refer to it. */
  exec(s->w->db, "PRAGMA wal_checkpoint(TRUNCATE)");
  conn_close(s->w);
  close(s->lock_fd);
  pthread_mutex_destroy(&s->mu);
  pthread_cond_destroy(&s->work_cv);
  pthread_cond_destroy(&s->done_cv);
  free(s);
}

/* ---- write operations (run on the writer thread) -------------------------- */

static void bind_text_or_null(sqlite3_stmt *st, int i, const char *v) {
  if (v)
    sqlite3_bind_text(st, i, v, -1, SQLITE_TRANSIENT);
  else
    sqlite3_bind_null(st, i);
}

static void bind_real_or_null(sqlite3_stmt *st, int i, double v) {
  if (isfinite(v))
    sqlite3_bind_double(st, i, v);
  else
    sqlite3_bind_null(st, i);
}

typedef struct {
  const srv_new_job *job;
  srv_ins_rc rc;
  char id[32];
  int64_t seq, created_ms;
} insert_arg;

static int op_insert(srv_store *s, void *a) {
  insert_arg *ia = a;
  const srv_new_job *j = ia->job;
  ia->rc = SRV_INS_ERROR;
  sqlite3_stmt *st;
  if (j->idem_key) {
    st = prep(s->w, "SELECT id, seq, body_hash FROM jobs WHERE idem_key = ?1");
    if (!st) return -1;
    sqlite3_bind_text(st, 1, j->idem_key, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(st) == SQLITE_ROW) {
      snprintf(ia->id, sizeof ia->id, "%s", (const char *)sqlite3_column_text(st, 0));
      ia->seq = sqlite3_column_int64(st, 1);
      const char *h = (const char *)sqlite3_column_text(st, 2);
      ia->rc = h && j->body_hash && strcmp(h, j->body_hash) == 0 ? SRV_INS_EXISTING
                                                                 : SRV_INS_CONFLICT;
      sqlite3_reset(st);
      return 0;
    }
    sqlite3_reset(st);
  }
  int64_t now = srv_now_ms();
  int64_t id = now * 4096;
  if (id <= s->last_id) id = s->last_id + 1;
  char idtxt[32];
  snprintf(idtxt, sizeof idtxt, "%016llx", (unsigned long long)id);
  st = prep(s->w,
            "INSERT INTO jobs (id, scene, engine, label, shape, shape_name, fill_level,"
            " state, created_ms, idem_key, body_hash, kind)"
            " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, 'accepted', ?8, ?9, ?10, ?11)");
  if (!st) return -1;
  sqlite3_bind_text(st, 1, idtxt, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, j->scene, (int)j->scene_len, SQLITE_STATIC);
  sqlite3_bind_text(st, 3, j->engine, -1, SQLITE_STATIC);
  bind_text_or_null(st, 4, j->label);
  bind_text_or_null(st, 5, j->shape);
  bind_text_or_null(st, 6, j->shape_name);
  bind_real_or_null(st, 7, j->fill_level);
  sqlite3_bind_int64(st, 8, now);
  bind_text_or_null(st, 9, j->idem_key);
  bind_text_or_null(st, 10, j->idem_key ? j->body_hash : NULL);
  bind_text_or_null(st, 11, j->kind);
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) {
    fprintf(stderr, "store: insert failed: %s\n", sqlite3_errmsg(s->w->db));
    return -1;
  }
  s->last_id = id;
  ia->created_ms = now;
  snprintf(ia->id, sizeof ia->id, "%s", idtxt);
  ia->seq = sqlite3_last_insert_rowid(s->w->db);
  ia->rc = SRV_INS_CREATED;
  return 0;
}

srv_ins_rc srv_store_insert(srv_store *s, const srv_new_job *job, char id[32],
                            int64_t *seq, int64_t *created_ms) {
  insert_arg a = {.job = job, .rc = SRV_INS_ERROR};
  if (write_sync(s, op_insert, &a) != 0) return SRV_INS_ERROR;
  if (a.rc != SRV_INS_ERROR) {
    snprintf(id, 32, "%s", a.id);
    *seq = a.seq;
    if (created_ms) *created_ms = a.created_ms;
  }
  return a.rc;
}

typedef struct {
  insert_arg a;
  srv_insert_cb cb;
  void *user;
} insert_async_arg;

static int op_insert_async(srv_store *s, void *arg) {
  return op_insert(s, &((insert_async_arg *)arg)->a);
}

static void insert_complete(void *arg, int rc) {
  insert_async_arg *x = arg;
  srv_ins_rc r = rc != 0 ? SRV_INS_ERROR : x->a.rc;
  x->cb(x->user, r, x->a.id, x->a.seq, x->a.created_ms);
  free(x);
}

bool srv_store_insert_async(srv_store *s, const srv_new_job *job, srv_insert_cb cb,
                            void *user) {
  insert_async_arg *x = calloc(1, sizeof *x);
  write_op *op = calloc(1, sizeof *op);
  if (!x || !op) {
    free(x);
    free(op);
    return false;
  }
  x->a = (insert_arg){.job = job, .rc = SRV_INS_ERROR};
  x->cb = cb;
  x->user = user;
  *op = (write_op){.fn = op_insert_async, .arg = x, .async = true, .complete = insert_complete};
  pthread_mutex_lock(&s->mu);
  bool ok = !s->stopping;
  if (ok) enqueue(s, op);
  pthread_mutex_unlock(&s->mu);
  if (!ok) {
    free(x);
    free(op);
  }
  return ok;
}

typedef struct {
  int64_t seq;
  double value;
  const char *text;
  const srv_job_output *out;
  int changed;
} seq_arg;

/* Runs a one-row UPDATE bound with (?1 = seq, ?2 = now, ?3 = value/text);
 * returns 0 if it changed a row, 1 if none. */
static int update_one(srv_store *s, const char *sql, seq_arg *a) {
  sqlite3_stmt *st = prep(s->w, sql);
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_int64(st, 2, srv_now_ms());
  if (a->text)
    sqlite3_bind_text(st, 3, a->text, -1, SQLITE_STATIC);
  else
    bind_real_or_null(st, 3, a->value);
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) return -1;
  a->changed = sqlite3_changes(s->w->db);
  return a->changed ? 0 : 1;
}

static int op_start(srv_store *s, void *a) {
  return update_one(s,
                    "UPDATE jobs SET state = 'running', started_ms = ?2, progress = 0,"
                    " attempts = attempts + 1, message = NULL"
                    " WHERE seq = ?1 AND state = 'accepted'",
                    a);
}

bool srv_store_start(srv_store *s, int64_t seq) {
  seq_arg a = {.seq = seq, .value = NAN};
  return write_sync(s, op_start, &a) == 0 && a.changed;
}

static int op_progress(srv_store *s, void *a) {
  update_one(s,
             "UPDATE jobs SET progress = ?3 WHERE seq = ?1 AND state = 'running'"
             "",
             a);
  return 0;
}

void srv_store_progress(srv_store *s, int64_t seq, double percent) {
  seq_arg *a = calloc(1, sizeof *a);
  if (!a) return;
  a->seq = seq;
  a->value = percent;
  write_async(s, op_progress, a);
}

static int op_finish(srv_store *s, void *arg) {
  seq_arg *a = arg;
  const srv_job_output *o = a->out;
  seq_arg u = {.seq = a->seq, .value = o->fill_level};
  int rc = update_one(s,
                      "UPDATE jobs SET state = 'successful', progress = 100, finished_ms = ?2,"
                      " fill_level = coalesce(fill_level, ?3)"
                      " WHERE seq = ?1 AND state = 'running'",
                      &u);
  if (rc != 0) return rc;
  sqlite3_stmt *st = prep(s->w, "INSERT OR REPLACE INTO results (seq, summary, doc) VALUES (?1, ?2, ?3)");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_text(st, 2, o->summary, -1, SQLITE_STATIC);
  sqlite3_bind_text(st, 3, o->doc, -1, SQLITE_STATIC);
  rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) return -1;
  for (size_t i = 0; i < o->n_series; i++) {
    st = prep(s->w, "INSERT OR REPLACE INTO series (seq, pos, name, data) VALUES (?1, ?2, ?3, ?4)");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->seq);
    sqlite3_bind_int64(st, 2, (sqlite3_int64)i);
    sqlite3_bind_text(st, 3, o->series[i].name, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, o->series[i].data, -1, SQLITE_STATIC);
    rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return -1;
  }
  for (size_t i = 0; i < o->n_artifacts; i++) {
    const tm_artifact *ar = &o->artifacts[i];
    st = prep(s->w, "INSERT OR REPLACE INTO artifacts (seq, name, type, data) VALUES (?1, ?2, ?3, ?4)");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->seq);
    sqlite3_bind_text(st, 2, ar->name, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, ar->type, -1, SQLITE_STATIC);
    sqlite3_bind_blob64(st, 4, ar->data ? (const void *)ar->data : (const void *)"",
                        ar->size, SQLITE_STATIC);
    rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return -1;
  }
  return 0;
}

bool srv_store_finish(srv_store *s, int64_t seq, const srv_job_output *out) {
  seq_arg a = {.seq = seq, .out = out};
  return write_sync(s, op_finish, &a) == 0;
}

static int op_fail(srv_store *s, void *a) {
  return update_one(s,
                    "UPDATE jobs SET state = 'failed', finished_ms = ?2, message = ?3"
                    " WHERE seq = ?1 AND state = 'running'",
                    a);
}

bool srv_store_fail(srv_store *s, int64_t seq, const char *message) {
  seq_arg a = {.seq = seq, .text = message ? message : "failed"};
  return write_sync(s, op_fail, &a) == 0;
}

static int op_requeue(srv_store *s, void *a) {
  return update_one(s,
                    "UPDATE jobs SET state = 'accepted', progress = 0, started_ms = NULL"
                    " WHERE seq = ?1 AND state = 'running'",
                    a);
}

bool srv_store_requeue(srv_store *s, int64_t seq) {
  seq_arg a = {.seq = seq, .value = NAN};
  return write_sync(s, op_requeue, &a) == 0;
}

typedef struct {
  const char *id;
  int64_t seq;
  char prev[16];
  int found;
} dismiss_arg;

static int op_dismiss(srv_store *s, void *arg) {
  dismiss_arg *a = arg;
  sqlite3_stmt *st = prep(s->w, "SELECT seq, state FROM jobs WHERE id = ?1");
  if (!st) return -1;
  sqlite3_bind_text(st, 1, a->id, -1, SQLITE_STATIC);
  if (sqlite3_step(st) != SQLITE_ROW) {
    sqlite3_reset(st);
    a->found = 0;
    return 0;
  }
  a->found = 1;
  a->seq = sqlite3_column_int64(st, 0);
  snprintf(a->prev, sizeof a->prev, "%s", (const char *)sqlite3_column_text(st, 1));
  sqlite3_reset(st);
  static const char *const sql[] = {
      "UPDATE jobs SET state = 'dismissed', finished_ms = coalesce(finished_ms, ?2)"
      " WHERE seq = ?1",
      "DELETE FROM results WHERE seq = ?1",
      "DELETE FROM series WHERE seq = ?1",
      "DELETE FROM artifacts WHERE seq = ?1",
  };
  for (size_t i = 0; i < sizeof sql / sizeof sql[0]; i++) {
    st = prep(s->w, sql[i]);
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->seq);
    sqlite3_bind_int64(st, 2, srv_now_ms());
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return -1;
  }
  return 0;
}

int srv_store_dismiss(srv_store *s, const char *id, int64_t *seq,
                      char prev_state[16]) {
  dismiss_arg a = {.id = id};
  if (write_sync(s, op_dismiss, &a) != 0) return -1;
  if (!a.found) return 0;
  *seq = a.seq;
  snprintf(prev_state, 16, "%s", a.prev);
  return 1;
}

typedef struct {
  int64_t *seqs;
  size_t n, cap;
} recover_arg;

static int op_recover(srv_store *s, void *arg) {
  recover_arg *a = arg;
  if (exec(s->w->db, "UPDATE jobs SET state = 'accepted', progress = 0, started_ms = NULL"
                     " WHERE state = 'running'") != SQLITE_OK)
    return -1;
  int n = sqlite3_changes(s->w->db);
  if (n) fprintf(stderr, "store: %d job(s) left running by a previous process re-queued\n", n);
  sqlite3_stmt *st = prep(s->w, "SELECT seq FROM jobs WHERE state = 'accepted' ORDER BY seq");
  if (!st) return -1;
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (a->n == a->cap) {
      size_t cap = a->cap ? a->cap * 2 : 64;
      int64_t *p = realloc(a->seqs, cap * sizeof *p);
      if (!p) {
        sqlite3_reset(st);
        return -1;
      }
      a->seqs = p;
      a->cap = cap;
    }
    a->seqs[a->n++] = sqlite3_column_int64(st, 0);
  }
  sqlite3_reset(st);
  return 0;
}

static int op_fail_poison(srv_store *s, void *arg) {
  long max = *(long *)arg;
  sqlite3_stmt *st = prep(s->w,
                          "UPDATE jobs SET state = 'failed', finished_ms = ?2, message ="
                          " printf('poison job: started %d times (max-attempts = %d) and"
                          " each time its process died before it ended; not retried',"
                          " attempts, ?1) WHERE state = 'running' AND attempts >= ?1"
                          /* an attempt that saved a checkpoint made progress:
                           * that job is long, not poison */
                          " AND NOT EXISTS (SELECT 1 FROM checkpoints c WHERE c.seq ="
                          " jobs.seq AND c.saved_ms >= jobs.started_ms)");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, max);
  sqlite3_bind_int64(st, 2, srv_now_ms());
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) return -1;
  int n = sqlite3_changes(s->w->db);
  if (n) fprintf(stderr, "store: %d poison job(s) failed (max-attempts %ld)\n", n, max);
  *(long *)arg = n;
  return 0;
}

long srv_store_fail_poison(srv_store *s, long max_attempts) {
  long a = max_attempts;
  return write_sync(s, op_fail_poison, &a) == 0 ? a : -1;
}

int srv_store_recover(srv_store *s, int64_t **seqs, size_t *n) {
  recover_arg a = {0};
  if (write_sync(s, op_recover, &a) != 0) {
    free(a.seqs);
    return -1;
  }
  *seqs = a.seqs;
  *n = a.n;
  return 0;
}

/* ---- reads ---------------------------------------------------------------------- */

#define STATUS_COLS                                                              \
  "j.id, j.engine, j.label, j.state, j.progress, j.created_ms, j.started_ms,"    \
  " j.finished_ms, j.attempts, j.message, j.seq"


static void add_time_ms(cJSON *o, const char *key, int64_t ms) {
  if (ms < 0) {
    cJSON_AddNullToObject(o, key);
    return;
  }
  char t[40];
  srv_rfc3339(ms, t, sizeof t);
  cJSON_AddStringToObject(o, key, t);
}

cJSON *srv_status_info(const char *id, const char *engine, const char *label,
                       const char *state, double progress, int64_t created_ms,
                       int64_t started_ms, int64_t finished_ms, int attempts,
                       const char *message) {
  cJSON *o = cJSON_CreateObject();
  if (!o) return NULL;
  cJSON_AddStringToObject(o, "jobID", id);
  cJSON_AddStringToObject(o, "id", id);
  cJSON_AddStringToObject(o, "status", state);
  cJSON_AddStringToObject(o, "engine", engine);
  if (label)
    cJSON_AddStringToObject(o, "label", label);
  else
    cJSON_AddNullToObject(o, "label");
  cJSON_AddNumberToObject(o, "progress", round(progress * 10) / 10);
  add_time_ms(o, "created", created_ms);
  add_time_ms(o, "started", started_ms);
  add_time_ms(o, "finished", finished_ms);
  cJSON_AddNumberToObject(o, "attempts", attempts);
  if (message)
    cJSON_AddStringToObject(o, "message", message);
  else
    cJSON_AddNullToObject(o, "message");
  cJSON *links = cJSON_AddArrayToObject(o, "links");
  char href[96];
  const char *rels[] = {"self", "results"};
  for (int i = 0; i < 2; i++) {
    cJSON *l = cJSON_CreateObject();
    snprintf(href, sizeof href, i ? "/jobs/%s/results" : "/jobs/%s", id);
    cJSON_AddStringToObject(l, "rel", rels[i]);
    cJSON_AddStringToObject(l, "href", href);
    cJSON_AddStringToObject(l, "type", "application/json");
    cJSON_AddItemToArray(links, l);
  }
  return o;
}

static int64_t col_ms(sqlite3_stmt *st, int col) {
  return sqlite3_column_type(st, col) == SQLITE_NULL ? -1 : sqlite3_column_int64(st, col);
}

static cJSON *status_from_row(sqlite3_stmt *st) {
  return srv_status_info(
      (const char *)sqlite3_column_text(st, 0), (const char *)sqlite3_column_text(st, 1),
      (const char *)sqlite3_column_text(st, 2), (const char *)sqlite3_column_text(st, 3),
      sqlite3_column_double(st, 4), col_ms(st, 5), col_ms(st, 6), col_ms(st, 7),
      sqlite3_column_int(st, 8), (const char *)sqlite3_column_text(st, 9));
}

/* ---- parent/child columns of a status (studies) ---- */
#define FAMILY_COLS                                                              \
  "(SELECT p.id FROM jobs p WHERE p.seq = j.parent), j.child_index, j.kind"

/* Adds parent, child_index and kind from FAMILY_COLS at column `col`, and a
 * "children" link for a study (a job with a kind). */
static void add_family(cJSON *o, sqlite3_stmt *st, int col) {
  if (!o) return;
  if (sqlite3_column_type(st, col) == SQLITE_NULL) {
    cJSON_AddNullToObject(o, "parent");
  } else {
    cJSON_AddStringToObject(o, "parent", (const char *)sqlite3_column_text(st, col));
    cJSON_AddNumberToObject(o, "child_index", sqlite3_column_int(st, col + 1));
  }
  if (sqlite3_column_type(st, col + 2) != SQLITE_NULL) {
    cJSON_AddStringToObject(o, "kind", (const char *)sqlite3_column_text(st, col + 2));
    cJSON *links = cJSON_GetObjectItemCaseSensitive(o, "links");
    const cJSON *id = cJSON_GetObjectItemCaseSensitive(o, "id");
    cJSON *l = cJSON_CreateObject();
    if (l && cJSON_IsString(id)) {
      char href[96];
      snprintf(href, sizeof href, "/jobs?parent=%s", id->valuestring);
      cJSON_AddStringToObject(l, "rel", "children");
      cJSON_AddStringToObject(l, "href", href);
      cJSON_AddStringToObject(l, "type", "application/json");
      cJSON_AddItemToArray(links, l);
    } else {
      cJSON_Delete(l);
    }
  }
}

cJSON *srv_store_status(srv_store *s, const char *id, int64_t *seq,
                        char state[16]) {
  conn *c = reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st =
      prep(c, "SELECT " STATUS_COLS ", " FAMILY_COLS " FROM jobs j WHERE j.id = ?1");
  if (!st) return NULL;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
  cJSON *o = NULL;
  if (sqlite3_step(st) == SQLITE_ROW) {
    o = status_from_row(st);
    add_family(o, st, 11);
    if (seq) *seq = sqlite3_column_int64(st, 10);
    if (state) snprintf(state, 16, "%s", (const char *)sqlite3_column_text(st, 3));
  }
  sqlite3_reset(st);
  return o;
}

bool srv_store_checkpoint_since_start(srv_store *s, int64_t seq) {
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT 1 FROM checkpoints c JOIN jobs j ON j.seq = c.seq"
                             " WHERE c.seq = ?1 AND c.saved_ms >= j.started_ms");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool yes = sqlite3_step(st) == SQLITE_ROW;
  sqlite3_reset(st);
  return yes;
}

int srv_store_attempts(srv_store *s, int64_t seq) {
  conn *c = reader(s);
  if (!c) return -1;
  sqlite3_stmt *st = prep(c, "SELECT attempts FROM jobs WHERE seq = ?1");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, seq);
  int n = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
  sqlite3_reset(st);
  return n;
}

char *srv_store_scene(srv_store *s, int64_t seq) {
  conn *c = reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = prep(c, "SELECT scene FROM jobs WHERE seq = ?1");
  if (!st) return NULL;
  sqlite3_bind_int64(st, 1, seq);
  char *out = NULL;
  if (sqlite3_step(st) == SQLITE_ROW) {
    const char *t = (const char *)sqlite3_column_text(st, 0);
    out = t ? strdup(t) : NULL;
  }
  sqlite3_reset(st);
  return out;
}

cJSON *srv_store_result(srv_store *s, int64_t seq, cJSON **series) {
  conn *c = reader(s);
  if (!c) return NULL;
  /* Both reads in one read transaction so a concurrent dismiss cannot split them. */
  sqlite3_stmt *b = prep(c, "BEGIN");
  if (!b || sqlite3_step(b) != SQLITE_DONE) return NULL;
  sqlite3_reset(b);
  cJSON *doc = NULL;
  sqlite3_stmt *st = prep(c, "SELECT doc FROM results WHERE seq = ?1");
  if (st) {
    sqlite3_bind_int64(st, 1, seq);
    if (sqlite3_step(st) == SQLITE_ROW)
      doc = cJSON_Parse((const char *)sqlite3_column_text(st, 0));
    sqlite3_reset(st);
  }
  if (doc && series) {
    *series = cJSON_CreateObject();
    st = prep(c, "SELECT name, data FROM series WHERE seq = ?1 ORDER BY pos");
    if (st) {
      sqlite3_bind_int64(st, 1, seq);
      while (sqlite3_step(st) == SQLITE_ROW) {
        cJSON *one = cJSON_Parse((const char *)sqlite3_column_text(st, 1));
        if (one)
          cJSON_AddItemToObject(*series, (const char *)sqlite3_column_text(st, 0), one);
      }
      sqlite3_reset(st);
    }
  }
  sqlite3_stmt *e = prep(c, "COMMIT");
  if (e) {
    sqlite3_step(e);
    sqlite3_reset(e);
  }
  return doc;
}

cJSON *srv_store_series(srv_store *s, int64_t seq, const char *name) {
  conn *c = reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = prep(c, "SELECT data FROM series WHERE seq = ?1 AND name = ?2");
  if (!st) return NULL;
  sqlite3_bind_int64(st, 1, seq);
  sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
  cJSON *o = NULL;
  if (sqlite3_step(st) == SQLITE_ROW)
    o = cJSON_Parse((const char *)sqlite3_column_text(st, 0));
  sqlite3_reset(st);
  return o;
}

bool srv_store_artifact(srv_store *s, int64_t seq, const char *name,
                        unsigned char **data, size_t *size, char type[48]) {
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT type, data FROM artifacts WHERE seq = ?1 AND name = ?2");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
  bool ok = false;
  if (sqlite3_step(st) == SQLITE_ROW) {
    snprintf(type, 48, "%s", (const char *)sqlite3_column_text(st, 0));
    const void *b = sqlite3_column_blob(st, 1);
    size_t n = (size_t)sqlite3_column_bytes(st, 1);
    *data = malloc(n ? n : 1);
    if (*data) {
      if (n) memcpy(*data, b, n);
      *size = n;
      ok = true;
    }
  }
  sqlite3_reset(st);
  return ok;
}

int srv_store_count_states(srv_store *s, long counts[5]) {
  static const char *const names[5] = {"accepted", "running", "successful", "failed",
                                       "dismissed"};
  memset(counts, 0, 5 * sizeof counts[0]);
  conn *c = reader(s);
  if (!c) return -1;
  sqlite3_stmt *st = prep(c, "SELECT state, count(*) FROM jobs GROUP BY state");
  if (!st) return -1;
  while (sqlite3_step(st) == SQLITE_ROW) {
    const char *n = (const char *)sqlite3_column_text(st, 0);
    for (int i = 0; i < 5; i++)
      if (n && strcmp(n, names[i]) == 0) counts[i] = sqlite3_column_int64(st, 1);
  }
  sqlite3_reset(st);
  return 0;
}

bool srv_store_metric_name_ok(const char *name) {
  if (!name || !*name || strlen(name) > 60) return false;
  for (const char *p = name; *p; p++)
    if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') ||
          (*p >= '0' && *p <= '9') || *p == '_'))
      return false;
  return true;
}

/* Metrics with a generated, indexed column in `results`. */
static const char *const indexed_metrics[] = {"efficiency",      "rate_per_rev",
                                              "core_fraction",   "interface_final",
                                              "axial_diffusivity", "lacey", NULL};

/* Writes the SQL expression of a metric into out: the generated column when
 * there is one (so the index is used), else json_extract on the summary. The
 * name is checked by srv_store_metric_name_ok, so it is safe in a path. */
static void metric_expr(const char *name, char *out, size_t cap) {
  for (int i = 0; indexed_metrics[i]; i++)
    if (strcmp(name, indexed_metrics[i]) == 0) {
      snprintf(out, cap, "r.%s", name);
      return;
    }
  snprintf(out, cap, "json_extract(r.summary, '$.%s')", name);
}

/* Regular-polygon names live in shape_name, container shapes in shape. */
static bool shape_is_name(const char *v) {
  static const char *const names[] = {"triangle", "square",  "pentagon",   "hexagon",
                                      "heptagon", "octagon", "nonagon",    "decagon",
                                      "hendecagon", "dodecagon", NULL};
  for (int i = 0; names[i]; i++)
    if (strcmp(v, names[i]) == 0) return true;
  return false;
}

cJSON *srv_store_list(srv_store *s, const srv_list_query *q, bool *more,
                      bool *last_null, double *last_val, int64_t *last_seq) {
  conn *c = reader(s);
  if (!c) return NULL;
  srv_buf sql = {0};
  char key[160];
  const char *tie = "j.seq";
  bool by_seq = strcmp(q->sort, "created") == 0;
  if (by_seq) {
    snprintf(key, sizeof key, "j.seq");
  } else if (strcmp(q->sort, "fill") == 0) {
    snprintf(key, sizeof key, "j.fill_level");
  } else {
    metric_expr(q->sort, key, sizeof key);
    tie = "r.seq"; /* so that results_<metric> (metric, seq) serves the ORDER BY */
  }
  /* Sorting by a metric (or fill) lists the jobs that have one: an inner
   * join with the key NOT NULL, which lets SQLite walk the index in order. */
  srv_buf_printf(&sql, "SELECT " STATUS_COLS ", r.summary, %s, " FAMILY_COLS " FROM jobs j"
                       " %s JOIN results r ON r.seq = j.seq WHERE %s IS NOT NULL",
                 key, by_seq || strcmp(q->sort, "fill") == 0 ? "LEFT" : "", key);
  /* Parameters are numbered by position; we bind in the same order below.
   * When the sort key has its own index, a unary '+' keeps SQLite from
   * choosing a filter's index instead: walking the sort index in order and
   * stopping at LIMIT beats sorting every row that passes the filter. */
  const char *ix = by_seq ? "" : "+";
  if (q->n_states) {
    srv_buf_printf(&sql, " AND %sj.state IN (", ix);
    for (int i = 0; i < q->n_states; i++) srv_buf_printf(&sql, "%s?", i ? "," : "");
    srv_buf_printf(&sql, ")");
  }
  if (q->engine) srv_buf_printf(&sql, " AND %sj.engine = ?", ix);
  if (q->shape)
    srv_buf_printf(&sql, " AND %sj.%s = ?", ix, shape_is_name(q->shape) ? "shape_name" : "shape");
  if (q->label) srv_buf_printf(&sql, " AND %sj.label = ?", ix);
  if (q->has_parent) srv_buf_printf(&sql, " AND %sj.parent = ?", ix);
  if (q->top_level) srv_buf_printf(&sql, " AND %sj.parent IS NULL", ix);
  if (q->kind) srv_buf_printf(&sql, " AND %sj.kind = ?", ix);
  if (q->has_fill_min) srv_buf_printf(&sql, " AND %sj.fill_level >= ?", ix);
  if (q->has_fill_max) srv_buf_printf(&sql, " AND %sj.fill_level <= ?", ix);
  if (q->has_after) srv_buf_printf(&sql, " AND %sj.created_ms > ?", ix);
  if (q->has_before) srv_buf_printf(&sql, " AND %sj.created_ms < ?", ix);
  for (int i = 0; i < q->n_metrics; i++) {
    char e[160];
    metric_expr(q->metrics[i].name, e, sizeof e);
    if (q->metrics[i].has_min) srv_buf_printf(&sql, " AND %s >= ?", e);
    if (q->metrics[i].has_max) srv_buf_printf(&sql, " AND %s <= ?", e);
  }
  /* Keyset: rows strictly after the cursor in (key, seq) order. */
  const char *cmp = q->desc ? "<" : ">";
  if (q->has_cursor) {
    if (by_seq)
      srv_buf_printf(&sql, " AND j.seq %s ?", cmp);
    else
      srv_buf_printf(&sql, " AND (%s %s ? OR (%s = ? AND %s %s ?))", key, cmp, key, tie, cmp);
  }
  const char *dir = q->desc ? "DESC" : "ASC";
  if (by_seq)
    srv_buf_printf(&sql, " ORDER BY j.seq %s", dir);
  else
    srv_buf_printf(&sql, " ORDER BY %s %s, %s %s", key, dir, tie, dir);
  srv_buf_printf(&sql, " LIMIT ?");
  if (sql.failed) {
    srv_buf_free(&sql);
    return NULL;
  }
  sqlite3_stmt *st = prep(c, sql.p);
  srv_buf_free(&sql);
  if (!st) return NULL;
  int k = 1;
  for (int i = 0; i < q->n_states; i++) sqlite3_bind_text(st, k++, q->states[i], -1, SQLITE_STATIC);
  if (q->engine) sqlite3_bind_text(st, k++, q->engine, -1, SQLITE_STATIC);
  if (q->shape) sqlite3_bind_text(st, k++, q->shape, -1, SQLITE_STATIC);
  if (q->label) sqlite3_bind_text(st, k++, q->label, -1, SQLITE_STATIC);
  if (q->has_parent) sqlite3_bind_int64(st, k++, q->parent_seq);
  if (q->kind) sqlite3_bind_text(st, k++, q->kind, -1, SQLITE_STATIC);
  if (q->has_fill_min) sqlite3_bind_double(st, k++, q->fill_min);
  if (q->has_fill_max) sqlite3_bind_double(st, k++, q->fill_max);
  if (q->has_after) sqlite3_bind_int64(st, k++, q->after);
  if (q->has_before) sqlite3_bind_int64(st, k++, q->before);
  for (int i = 0; i < q->n_metrics; i++) {
    if (q->metrics[i].has_min) sqlite3_bind_double(st, k++, q->metrics[i].min);
    if (q->metrics[i].has_max) sqlite3_bind_double(st, k++, q->metrics[i].max);
  }
  if (q->has_cursor) {
    if (by_seq) {
      sqlite3_bind_int64(st, k++, q->cur_seq);
    } else {
      sqlite3_bind_double(st, k++, q->cur_val);
      sqlite3_bind_double(st, k++, q->cur_val);
      sqlite3_bind_int64(st, k++, q->cur_seq);
    }
  }
  sqlite3_bind_int64(st, k++, q->limit + 1);
  cJSON *arr = cJSON_CreateArray();
  long n = 0;
  *more = false;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    if (n == q->limit) {
      *more = true;
      break;
    }
    cJSON *o = status_from_row(st);
    if (!o) continue;
    if (sqlite3_column_type(st, 11) != SQLITE_NULL) {
      cJSON *sum = cJSON_Parse((const char *)sqlite3_column_text(st, 11));
      if (sum) cJSON_AddItemToObject(o, "summary", sum);
    }
    add_family(o, st, 13);
    cJSON_AddItemToArray(arr, o);
    *last_seq = sqlite3_column_int64(st, 10);
    *last_null = sqlite3_column_type(st, 12) == SQLITE_NULL;
    *last_val = *last_null ? 0 : sqlite3_column_double(st, 12);
    n++;
  }
  if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
    fprintf(stderr, "store: list failed: %s\n", sqlite3_errmsg(c->db));
    cJSON_Delete(arr);
    arr = NULL;
  }
  sqlite3_reset(st);
  return arr;
}

bool srv_store_idem_lookup(srv_store *s, const char *key, char id[32],
                           int64_t *seq, char hash[40]) {
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT id, seq, body_hash FROM jobs WHERE idem_key = ?1");
  if (!st) return false;
  sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
  bool found = false;
  if (sqlite3_step(st) == SQLITE_ROW) {
    found = true;
    snprintf(id, 32, "%s", (const char *)sqlite3_column_text(st, 0));
    *seq = sqlite3_column_int64(st, 1);
    const char *h = (const char *)sqlite3_column_text(st, 2);
    snprintf(hash, 40, "%s", h ? h : "");
  }
  sqlite3_reset(st);
  return found;
}

bool srv_store_metric_known(srv_store *s, const char *name) {
  if (!srv_store_metric_name_ok(name)) return false;
  for (int i = 0; indexed_metrics[i]; i++)
    if (strcmp(name, indexed_metrics[i]) == 0) return true;
  /* Any other name must occur in some stored summary: a typo is refused
   * instead of silently matching nothing. */
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT 1 FROM results WHERE json_type(summary, ?1) IN"
                             " ('integer', 'real') LIMIT 1");
  if (!st) return false;
  char path[80];
  snprintf(path, sizeof path, "$.%s", name);
  sqlite3_bind_text(st, 1, path, -1, SQLITE_TRANSIENT);
  bool found = sqlite3_step(st) == SQLITE_ROW;
  sqlite3_reset(st);
  return found;
}

/* ---- checkpoints ------------------------------------------------------------- */

typedef struct {
  int64_t seq;
  void *data;
  size_t len;
} ckpt_arg;

static int op_ckpt_put(srv_store *s, void *arg) {
  ckpt_arg *a = arg;
  /* Only for a job still running: a late checkpoint must not outlive it. */
  sqlite3_stmt *st = prep(s->w, "INSERT OR REPLACE INTO checkpoints (seq, saved_ms, data)"
                                " SELECT ?1, ?2, ?3 WHERE EXISTS (SELECT 1 FROM jobs"
                                " WHERE seq = ?1 AND state = 'running')");
  int rc = -1;
  if (st) {
    sqlite3_bind_int64(st, 1, a->seq);
    sqlite3_bind_int64(st, 2, srv_now_ms());
    sqlite3_bind_blob64(st, 3, a->data, a->len, SQLITE_STATIC);
    rc = sqlite3_step(st) == SQLITE_DONE ? 0 : -1;
    sqlite3_reset(st);
  }
  free(a->data);
  a->data = NULL;
  return rc;
}

void srv_store_checkpoint_put(srv_store *s, int64_t seq, const void *data, size_t len) {
  ckpt_arg *a = calloc(1, sizeof *a);
  void *copy = malloc(len ? len : 1);
  if (!a || !copy) {
    free(a);
    free(copy);
    return;
  }
  memcpy(copy, data, len);
  *a = (ckpt_arg){seq, copy, len};
  write_async(s, op_ckpt_put, a);
}

static int op_ckpt_drop(srv_store *s, void *arg) {
  ckpt_arg *a = arg;
  sqlite3_stmt *st = prep(s->w, "DELETE FROM checkpoints WHERE seq = ?1");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  int rc = sqlite3_step(st) == SQLITE_DONE ? 0 : -1;
  sqlite3_reset(st);
  return rc;
}

void srv_store_checkpoint_drop(srv_store *s, int64_t seq) {
  ckpt_arg *a = calloc(1, sizeof *a);
  if (!a) return;
  a->seq = seq;
  write_async(s, op_ckpt_drop, a);
}

void *srv_store_checkpoint_get(srv_store *s, int64_t seq, size_t *len) {
  *len = 0;
  conn *c = reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = prep(c, "SELECT data FROM checkpoints WHERE seq = ?1");
  if (!st) return NULL;
  sqlite3_bind_int64(st, 1, seq);
  void *out = NULL;
  if (sqlite3_step(st) == SQLITE_ROW) {
    size_t n = (size_t)sqlite3_column_bytes(st, 0);
    out = malloc(n ? n : 1);
    if (out) {
      memcpy(out, sqlite3_column_blob(st, 0), n);
      *len = n;
    }
  }
  sqlite3_reset(st);
  return out;
}

/* ---- backup ------------------------------------------------------------------ */

int srv_store_backup(const char *db_path, const char *out_path, char *err, size_t errlen) {
  sqlite3 *src = NULL, *dst = NULL;
  sqlite3_backup *b = NULL;
  int result = -1;
  char tmp[1100];
  snprintf(tmp, sizeof tmp, "%s.part", out_path);
  unlink(tmp);
  if (access(db_path, R_OK) != 0) {
    snprintf(err, errlen, "%s: %s", db_path, strerror(errno));
    return -1;
  }
  if (sqlite3_open_v2(db_path, &src, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK) {
    snprintf(err, errlen, "cannot open %s: %s", db_path, sqlite3_errmsg(src));
    goto out;
  }
  sqlite3_busy_timeout(src, 10000);
  if (sqlite3_open_v2(tmp, &dst, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL) !=
      SQLITE_OK) {
    snprintf(err, errlen, "cannot create %s: %s", tmp, sqlite3_errmsg(dst));
    goto out;
  }
  b = sqlite3_backup_init(dst, "main", src, "main");
  if (!b) {
    snprintf(err, errlen, "backup: %s", sqlite3_errmsg(dst));
    goto out;
  }
  /* All pages in one step: one read transaction on the source, so the copy
   * is one consistent snapshot however busy the daemon's writer is (WAL lets
   * it keep committing meanwhile). */
  int rc;
  for (int tries = 0; (rc = sqlite3_backup_step(b, -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED;
       tries++) {
    if (tries > 200) break;
    usleep(50000);
  }
  sqlite3_backup_finish(b);
  b = NULL;
  if (rc != SQLITE_DONE) {
    snprintf(err, errlen, "backup failed: %s", sqlite3_errstr(rc));
    goto out;
  }
  /* A self-contained file (no -wal beside it), checked before it is named. */
  char *msg = NULL;
  if (sqlite3_exec(dst, "PRAGMA journal_mode = DELETE", NULL, NULL, &msg) != SQLITE_OK) {
    snprintf(err, errlen, "backup: %s", msg ? msg : "journal mode");
    sqlite3_free(msg);
    goto out;
  }
  sqlite3_stmt *st = NULL;
  bool ok = sqlite3_prepare_v2(dst, "PRAGMA integrity_check(1)", -1, &st, NULL) == SQLITE_OK &&
            sqlite3_step(st) == SQLITE_ROW &&
            strcmp((const char *)sqlite3_column_text(st, 0), "ok") == 0;
  sqlite3_finalize(st);
  if (!ok) {
    snprintf(err, errlen, "the copy fails integrity_check (is %s corrupt?)", db_path);
    goto out;
  }
  if (sqlite3_close(dst) != SQLITE_OK) {
    snprintf(err, errlen, "cannot close %s", tmp);
    dst = NULL;
    goto out;
  }
  dst = NULL;
  if (rename(tmp, out_path) != 0) {
    snprintf(err, errlen, "cannot rename %s to %s: %s", tmp, out_path, strerror(errno));
    goto out;
  }
  result = 0;
out:
  if (b) sqlite3_backup_finish(b);
  sqlite3_close(dst);
  sqlite3_close(src);
  if (result != 0) unlink(tmp);
  return result;
}

/* ---- parent/child jobs (studies and sweeps; see server/children.c) ---------- */

typedef struct {
  int64_t parent;
  srv_child_row *rows;
  size_t n;
} children_arg;

static int op_insert_children(srv_store *s, void *arg) {
  children_arg *a = arg;
  for (size_t i = 0; i < a->n; i++) {
    srv_child_row *r = &a->rows[i];
    sqlite3_stmt *st =
        prep(s->w, "SELECT seq, id, state FROM jobs WHERE parent = ?1 AND child_index = ?2");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->parent);
    sqlite3_bind_int(st, 2, r->index);
    if (sqlite3_step(st) == SQLITE_ROW) {
      r->seq = sqlite3_column_int64(st, 0);
      snprintf(r->id, sizeof r->id, "%s", (const char *)sqlite3_column_text(st, 1));
      snprintf(r->state, sizeof r->state, "%s", (const char *)sqlite3_column_text(st, 2));
      r->created = false;
      sqlite3_reset(st);
      continue;
    }
    sqlite3_reset(st);
    insert_arg ia = {.job = &r->job, .rc = SRV_INS_ERROR};
    if (op_insert(s, &ia) != 0 || ia.rc != SRV_INS_CREATED) return -1;
    st = prep(s->w, "UPDATE jobs SET parent = ?1, child_index = ?2 WHERE seq = ?3");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->parent);
    sqlite3_bind_int(st, 2, r->index);
    sqlite3_bind_int64(st, 3, ia.seq);
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return -1;
    r->seq = ia.seq;
    snprintf(r->id, sizeof r->id, "%s", ia.id);
    snprintf(r->state, sizeof r->state, "accepted");
    r->created = true;
  }
  return 0;
}

int srv_store_insert_children(srv_store *s, int64_t parent, srv_child_row *rows,
                              size_t n) {
  children_arg a = {.parent = parent, .rows = rows, .n = n};
  return write_sync(s, op_insert_children, &a) == 0 ? 0 : -1;
}

bool srv_store_parent_of(srv_store *s, int64_t seq, int64_t *parent, int *index) {
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT parent, child_index FROM jobs WHERE seq = ?1");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool found = false;
  if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL) {
    *parent = sqlite3_column_int64(st, 0);
    *index = sqlite3_column_int(st, 1);
    found = true;
  }
  sqlite3_reset(st);
  return found;
}

bool srv_store_state(srv_store *s, int64_t seq, char state[16], char **message) {
  conn *c = reader(s);
  if (!c) return false;
  sqlite3_stmt *st = prep(c, "SELECT state, message FROM jobs WHERE seq = ?1");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool found = false;
  if (message) *message = NULL;
  if (sqlite3_step(st) == SQLITE_ROW) {
    snprintf(state, 16, "%s", (const char *)sqlite3_column_text(st, 0));
    const char *m = (const char *)sqlite3_column_text(st, 1);
    if (message && m) *message = strdup(m);
    found = true;
  }
  sqlite3_reset(st);
  return found;
}

typedef struct {
  int64_t parent;
  bool all;
  int64_t *seqs;
  size_t n, cap;
  long count;
} dismiss_children_arg;

static int op_dismiss_children(srv_store *s, void *arg) {
  dismiss_children_arg *a = arg;
  sqlite3_stmt *st = prep(s->w, "SELECT seq, state FROM jobs WHERE parent = ?1 AND"
                                " state <> 'dismissed' ORDER BY seq");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->parent);
  while (sqlite3_step(st) == SQLITE_ROW) {
    const char *state = (const char *)sqlite3_column_text(st, 1);
    bool live = strcmp(state, "accepted") == 0 || strcmp(state, "running") == 0;
    if (!live && !a->all) continue;
    if (a->n == a->cap) {
      size_t cap = a->cap ? 2 * a->cap : 64;
      int64_t *p = realloc(a->seqs, cap * sizeof *p);
      if (!p) {
        sqlite3_reset(st);
        return -1;
      }
      a->seqs = p;
      a->cap = cap;
    }
    /* the sign marks a finished child: dismissed, but not in the queue */
    a->seqs[a->n++] = live ? sqlite3_column_int64(st, 0) : -sqlite3_column_int64(st, 0);
  }
  sqlite3_reset(st);
  static const char *const sql[] = {
      "UPDATE jobs SET state = 'dismissed', finished_ms = coalesce(finished_ms, ?2)"
      " WHERE seq = ?1",
      "DELETE FROM results WHERE seq = ?1",
      "DELETE FROM series WHERE seq = ?1",
      "DELETE FROM artifacts WHERE seq = ?1",
  };
  for (size_t i = 0; i < a->n; i++)
    for (size_t k = 0; k < sizeof sql / sizeof sql[0]; k++) {
      st = prep(s->w, sql[k]);
      if (!st) return -1;
      sqlite3_bind_int64(st, 1, a->seqs[i] > 0 ? a->seqs[i] : -a->seqs[i]);
      sqlite3_bind_int64(st, 2, srv_now_ms());
      int rc = sqlite3_step(st);
      sqlite3_reset(st);
      if (rc != SQLITE_DONE) return -1;
    }
  a->count = (long)a->n;
  return 0;
}

long srv_store_dismiss_children(srv_store *s, int64_t parent, bool all,
                                int64_t **seqs, size_t *n) {
  dismiss_children_arg a = {.parent = parent, .all = all};
  *seqs = NULL;
  *n = 0;
  if (write_sync(s, op_dismiss_children, &a) != 0) {
    free(a.seqs);
    return -1;
  }
  /* Only the live ones go back to the caller (for the queue). */
  size_t k = 0;
  for (size_t i = 0; i < a.n; i++)
    if (a.seqs[i] > 0) a.seqs[k++] = a.seqs[i];
  *seqs = a.seqs;
  *n = k;
  return a.count;
}

/* ---- hooks for the extension modules (store_ext.h) --------------------------- */

int srv_store_ext_write(srv_store *s, srv_store_write_fn fn, void *arg) {
  return write_sync(s, fn, arg);
}

sqlite3_stmt *srv_store_ext_wstmt(srv_store *s, const char *sql) { return prep(s->w, sql); }

int srv_store_ext_changes(srv_store *s) { return sqlite3_changes(s->w->db); }

sqlite3_stmt *srv_store_ext_rstmt(srv_store *s, const char *sql) {
  conn *c = reader(s);
  return c ? prep(c, sql) : NULL;
}

int srv_store_ext_finish(srv_store *s, int64_t seq, const srv_job_output *out) {
  seq_arg a = {.seq = seq, .out = out};
  return op_finish(s, &a);
}
