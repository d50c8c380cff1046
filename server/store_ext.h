/* For the store's extension modules (store_slurm.c): their own SQL on the
 * store's connections, without a second writer. A write function runs on the
 * writer thread inside the next group transaction, in a savepoint of its own
 * (a non-zero return rolls back that savepoint only), like the store's own
 * writes; statements are prepared once and cached per connection. */
#ifndef SRV_STORE_EXT_H
#define SRV_STORE_EXT_H

#include <sqlite3.h>

#include "store.h"

typedef int (*srv_store_write_fn)(srv_store *s, void *arg);
/* Runs fn(s, arg) in the next group commit and waits for the commit; returns
 * fn's rc, or -1 if the commit failed. */
int srv_store_ext_write(srv_store *s, srv_store_write_fn fn, void *arg);
/* Inside a write function only: a cached statement on the writer's
 * connection (reset, bindings cleared), NULL on a prepare error. */
sqlite3_stmt *srv_store_ext_wstmt(srv_store *s, const char *sql);
/* Rows changed by the writer's last statement (inside a write function). */
int srv_store_ext_changes(srv_store *s);
/* A cached statement on the calling thread's read-only connection. */
sqlite3_stmt *srv_store_ext_rstmt(srv_store *s, const char *sql);
/* Inside a write function only: running -> successful with its rows, as
 * srv_store_finish does, in the caller's transaction. 0 done, 1 the job was
 * not running, -1 error. */
int srv_store_ext_finish(srv_store *s, int64_t seq, const srv_job_output *out);

#endif
