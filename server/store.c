/* SQLite store: opening (lock, start-up check, WAL, migrations), closing,
 * storage faults and the online backup. The other layers are in
 * store_*.c (see store_impl.h): connections, the writer, writes, reads and
 * the list query.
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
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "store_impl.h"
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

void store_fault_write(const char *fmt, ...) {
  char why[256];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(why, sizeof why, fmt, ap);
  va_end(ap);
  fault_set(&fault_write, "%s", why);
}

void store_fault_write_clear(void) { atomic_store(&fault_write, false); }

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
    if (store_exec(db, "BEGIN IMMEDIATE") != SQLITE_OK) goto fail;
    char setv[64];
    snprintf(setv, sizeof setv, "PRAGMA user_version = %d", n);
    if (store_exec(db, f->text) != SQLITE_OK || store_exec(db, setv) != SQLITE_OK) {
      store_exec(db, "ROLLBACK");
      snprintf(err, errlen, "migration %s failed", f->path);
      return -1;
    }
    if (store_exec(db, "COMMIT") != SQLITE_OK) goto fail;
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
  store_fault_write_clear();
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
    store_conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  sqlite3 *db = s->w->db;
  sqlite3_busy_timeout(db, 5000);
  if (quick_check(db, path, err, errlen) != 0) {
    store_conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  if (store_exec(db, "PRAGMA journal_mode = WAL") != SQLITE_OK ||
      store_exec(db, sync_full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL") !=
          SQLITE_OK ||
      store_exec(db, "PRAGMA foreign_keys = ON") != SQLITE_OK) {
    snprintf(err, errlen, "cannot configure %s: %s", path, sqlite3_errmsg(db));
    store_conn_close(s->w);
    close(s->lock_fd);
    free(s);
    return NULL;
  }
  if (migrate(db, err, errlen) != 0) {
    store_conn_close(s->w);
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
  pthread_key_create(&s->reader_key, store_reader_free);
  store_ckpt_start(s, sync_full);
  if (pthread_create(&s->writer, NULL, store_writer_main, s) != 0) {
    snprintf(err, errlen, "cannot start the writer thread");
    store_ckpt_stop(s);
    store_conn_close(s->w);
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
  store_ckpt_stop(s);
  conn *r = pthread_getspecific(s->reader_key);
  if (r) {
    pthread_setspecific(s->reader_key, NULL);
    store_conn_close(r);
  }
  /* Readers of threads still alive are closed by their thread's exit; the key
   * stays allocated because those destructors still refer to it. */
  store_exec(s->w->db, "PRAGMA wal_checkpoint(TRUNCATE)");
  store_conn_close(s->w);
  close(s->lock_fd);
  pthread_mutex_destroy(&s->mu);
  pthread_cond_destroy(&s->work_cv);
  pthread_cond_destroy(&s->done_cv);
  free(s);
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

