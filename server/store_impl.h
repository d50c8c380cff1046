/* Inside the store (server/store_*.c only; the rest of the server uses
 * store.h). The store is split along its layers:
 *   store.c         open/close, migrations, the start-up check, faults, backup
 *   store_stmt.c    connections and their prepared-statement caches
 *   store_writer.c  the writer thread (group commit) and the checkpointer
 *   store_write.c   the write operations (run on the writer thread)
 *   store_read.c    reads, returning rows (status JSON is built in routes)
 *   store_list.c    the GET /jobs query: filters, sort, keyset -> SQL
 * An extension module (store_slurm.c) uses the same calls for its own SQL. */
#ifndef SRV_STORE_IMPL_H
#define SRV_STORE_IMPL_H

#include <pthread.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>

#include "store.h"

/* ---- connections (store_stmt.c) ------------------------------------------ */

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

/* A cached statement on connection c (reset, bindings cleared), prepared
 * on first use; NULL (said on stderr) if SQL does not prepare. Callers
 * finish one statement before preparing the next on the same connection. */
sqlite3_stmt *store_prep(conn *c, const char *sql);
/* Finalizes the cached statements and closes; NULL ok. */
void store_conn_close(conn *c);
/* The calling thread's read-only connection (opened on first use), or NULL. */
conn *store_reader(srv_store *s);
/* Destructor of a thread's reader (pthread key). */
void store_reader_free(void *p);
/* sqlite3_exec, the error said on stderr. Returns the SQLite code. */
int store_exec(sqlite3 *db, const char *sql);
/* Runs a cached statement without results (BEGIN, SAVEPOINT, ...). */
bool store_step_once(conn *c, const char *sql);

/* ---- the writer (store_writer.c) ----------------------------------------- */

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

/* The writer thread's body (arg: the store). */
void *store_writer_main(void *arg);
/* Queues op; caller holds s->mu and has checked !s->stopping. */
void store_enqueue(srv_store *s, write_op *op);
/* Runs fn(s, arg) inside the next group transaction, in a savepoint of its
 * own; returns fn's rc, or -1 if the commit failed or the store stops. */
int store_write_sync(srv_store *s, write_fn fn, void *arg);
/* The same without waiting; the writer frees arg (malloc'd) afterwards. */
void store_write_async(srv_store *s, write_fn fn, void *arg);
/* The checkpointer thread: on failure SQLite's automatic checkpoint stays. */
void store_ckpt_start(srv_store *s, bool sync_full);
void store_ckpt_stop(srv_store *s);

/* ---- faults (store.c) ------------------------------------------------------ */

/* The last group commit failed (why) / succeeded: srv_store_fault reports it. */
void store_fault_write(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void store_fault_write_clear(void);

/* ---- shared by the write and read modules --------------------------------- */

void store_bind_text(sqlite3_stmt *st, int i, const char *v); /* NULL -> SQL NULL */
void store_bind_real(sqlite3_stmt *st, int i, double v);      /* non-finite -> NULL */
int64_t store_col_ms(sqlite3_stmt *st, int col);              /* NULL -> -1 */

/* The columns of a job row (alias j), and those of its family (parent id,
 * child_index, kind) that follow them at some column `family`. */
#define STORE_STATUS_COLS                                                        \
  "j.id, j.engine, j.label, j.state, j.progress, j.created_ms, j.started_ms,"    \
  " j.finished_ms, j.attempts, j.message, j.seq"
#define STORE_FAMILY_COLS                                                        \
  "(SELECT p.id FROM jobs p WHERE p.seq = j.parent), j.child_index, j.kind"
/* Fills *r from a row of STORE_STATUS_COLS then STORE_FAMILY_COLS at column
 * `family`; summary stays NULL. */
void store_job_row(sqlite3_stmt *st, int family, srv_job_row *r);
/* Writer thread only: running -> successful with the job's rows, as
 * srv_store_finish does, inside the caller's transaction. 0 done, 1 the job
 * was not running, -1 error. */
int store_op_finish(srv_store *s, int64_t seq, const srv_job_output *out);

#endif
