/* The SQLite store of the daemon: one file in WAL mode, migrations from
 * schema/db/ (embedded) applied at open by PRAGMA user_version. Writes go
 * through ONE writer thread that groups whatever is queued into one
 * transaction (group commit: many POSTs share one commit, each in its own
 * savepoint so one failure does not undo the others); callers block until
 * their write is committed, except srv_store_insert_async, which calls back
 * after the commit (POST /jobs uses it so that no HTTP thread waits). Reads use a read-only connection per calling
 * thread with prepared statements cached on it. All functions are
 * thread-safe. */
#ifndef SRV_STORE_H
#define SRV_STORE_H

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "tumbler/engine.h"

typedef struct srv_store srv_store;

/* Opens (creating the file and its directory) and migrates. sync_full selects
 * synchronous=FULL (durable across power loss) instead of NORMAL (durable
 * across a process crash only); see store.c. NULL with a message in err on
 * failure. */
srv_store *srv_store_open(const char *path, bool sync_full, char *err,
                          size_t errlen);
/* Bound, in seconds, of the PRAGMA quick_check that srv_store_open runs
 * before anything else (a corrupt file is refused); 0 skips it. Default 10.
 * Call before srv_store_open. */
void srv_store_set_check_seconds(double seconds);
/* NULL when storage is healthy; else a one-line reason (in buf): the
 * database is corrupt (sticky: SQLITE_CORRUPT seen anywhere) or the last
 * group commit failed (disk full, I/O error; cleared by the next commit). */
const char *srv_store_fault(srv_store *s, char *buf, size_t cap);
/* True once SQLite reported corruption of the database. */
bool srv_store_corrupt(srv_store *s);
/* Copies the live database into out_path with SQLite's online backup API
 * (a consistent snapshot, while other connections keep writing). 0, or -1
 * with a message in err. */
int srv_store_backup(const char *db_path, const char *out_path, char *err, size_t errlen);

/* Stops the writer (after committing what is queued) and closes. NULL ok. */
void srv_store_close(srv_store *s);

/* ---- writes (each blocks until committed unless said otherwise) ---------- */

typedef struct {
  const char *scene; /* scene text as submitted */
  size_t scene_len;
  const char *engine, *label, *shape, *shape_name; /* NULL allowed but engine */
  double fill_level;    /* NAN when the scene gives only mass_fraction */
  const char *idem_key; /* NULL: no Idempotency-Key */
  const char *body_hash;
  const char *kind; /* study kind of a parent ("sweep", "optimum"), NULL otherwise */
} srv_new_job;

typedef enum {
  SRV_INS_CREATED,  /* a new job; id and seq set */
  SRV_INS_EXISTING, /* same Idempotency-Key and body: id/seq of that job */
  SRV_INS_CONFLICT, /* same key, different body */
  SRV_INS_ERROR
} srv_ins_rc;
srv_ins_rc srv_store_insert(srv_store *s, const srv_new_job *job,
                            char id[32], int64_t *seq, int64_t *created_ms);

/* The same as srv_store_insert without blocking: cb(user, ...) is called
 * once, on the writer thread, after the group commit that holds the insert
 * (or its failure: SRV_INS_ERROR). *job and its strings must stay valid until
 * then. cb must be quick and must not call back into the store's writes.
 * Returns false (cb never called) when the store is stopping or out of
 * memory. */
typedef void (*srv_insert_cb)(void *user, srv_ins_rc rc, const char *id, int64_t seq,
                              int64_t created_ms);
bool srv_store_insert_async(srv_store *s, const srv_new_job *job, srv_insert_cb cb,
                            void *user);

/* accepted -> running (attempts + 1). False if the job is no longer accepted. */
bool srv_store_start(srv_store *s, int64_t seq);
/* Records progress (0..100) of a running job; asynchronous, may coalesce. */
void srv_store_progress(srv_store *s, int64_t seq, double percent);

typedef struct {
  const char *name;
  char *data; /* JSON text of the series object */
} srv_series_row;

typedef struct {
  const char *summary; /* JSON text of doc.summary ("{}" if none) */
  const char *doc;     /* JSON text of the result document without series */
  double fill_level;   /* from the result (NAN if absent) */
  const srv_series_row *series;
  size_t n_series;
  const tm_artifact *artifacts;
  size_t n_artifacts;
} srv_job_output;

/* running -> successful with result, series and artifacts in ONE transaction.
 * False if the job is no longer running (dismissed meanwhile) or on error. */
bool srv_store_finish(srv_store *s, int64_t seq, const srv_job_output *out);
/* running -> failed with a message. */
bool srv_store_fail(srv_store *s, int64_t seq, const char *message);
/* running -> accepted (a drain that ran out of grace). */
bool srv_store_requeue(srv_store *s, int64_t seq);
/* Any state -> dismissed; deletes results, series and artifacts. Returns 1
 * and the previous state, 0 if there is no such job, -1 on error. */
int srv_store_dismiss(srv_store *s, const char *id, int64_t *seq,
                      char prev_state[16]);
/* Poison jobs, before srv_store_recover: a job still `running` after
 * max_attempts starts died with its process each time; it is failed with
 * that reason instead of being run again, unless its last attempt saved a
 * checkpoint (it was making progress). Returns how many, or -1. */
long srv_store_fail_poison(srv_store *s, long max_attempts);
/* Crash recovery: running -> accepted, then the accepted jobs in submission
 * order (malloc'd array, caller frees). Returns 0 or -1. */
int srv_store_recover(srv_store *s, int64_t **seqs, size_t *n);

/* ---- reads ---------------------------------------------------------------- */

/* One job as stored: the jobs table, its parent named by id. The strings
 * are the row's own; free with srv_job_row_free. (The status-info JSON with
 * its links is built from it in routes: status.h.) */
typedef struct {
  int64_t seq;
  char id[32], engine[32], state[16];
  char *label, *message; /* NULL for none */
  double progress;       /* percent, 0..100 */
  int64_t created_ms, started_ms, finished_ms; /* Unix ms, -1 for none */
  int attempts;
  bool has_parent; /* a study's child: parent (its id) and child_index */
  char parent[32];
  int child_index;
  char kind[32]; /* study kind of a parent, "" otherwise */
  char *summary; /* list rows of finished jobs: JSON text of doc.summary */
} srv_job_row;
void srv_job_row_free(srv_job_row *r);
/* Frees rows[0..n) and the array. */
void srv_job_rows_free(srv_job_row *rows, size_t n);
/* The row of job `id`; false (row zeroed) if unknown or on a read error. */
bool srv_store_job(srv_store *s, const char *id, srv_job_row *row);
/* Checkpoints of running jobs (table checkpoints, 0003): put replaces the
 * job's last one (asynchronous; the bytes are copied; ignored once the job
 * is no longer running), get returns it (malloc'd, *len) or NULL, drop
 * deletes it (asynchronous). */
void srv_store_checkpoint_put(srv_store *s, int64_t seq, const void *data, size_t len);
void *srv_store_checkpoint_get(srv_store *s, int64_t seq, size_t *len);
void srv_store_checkpoint_drop(srv_store *s, int64_t seq);
/* True if the job saved a checkpoint since it was last started (it made
 * progress: a long job, not a poison one). */
bool srv_store_checkpoint_since_start(srv_store *s, int64_t seq);
/* How many times the job was started, or -1. */
int srv_store_attempts(srv_store *s, int64_t seq);
/* Scene text of a job (malloc'd) or NULL. */
char *srv_store_scene(srv_store *s, int64_t seq);
/* The stored result document (without series; parsed) and the series object
 * {name: {...}} in their original order; NULL if none. */
cJSON *srv_store_result(srv_store *s, int64_t seq, cJSON **series);
/* One series as parsed JSON, NULL if absent. */
cJSON *srv_store_series(srv_store *s, int64_t seq, const char *name);
/* One artifact: malloc'd bytes and its type. False if absent. */
bool srv_store_artifact(srv_store *s, int64_t seq, const char *name,
                        unsigned char **data, size_t *size, char type[48]);
/* Number of jobs per state, in the order accepted, running, successful,
 * failed, dismissed. */
int srv_store_count_states(srv_store *s, long counts[5]);

#define SRV_LIST_MAX_METRICS 16
typedef struct {
  char name[64];
  bool has_min, has_max;
  double min, max;
} srv_metric_filter;

typedef struct {
  const char *states[5];
  int n_states;
  const char *engine, *shape, *label;
  bool has_fill_min, has_fill_max;
  double fill_min, fill_max;
  bool has_after, has_before;
  int64_t after, before;
  srv_metric_filter metrics[SRV_LIST_MAX_METRICS];
  int n_metrics;
  bool has_parent, top_level; /* children of parent_seq / jobs without a parent */
  int64_t parent_seq;
  const char *kind; /* study kind of a parent */
  char sort[64]; /* "created", "fill" or a summary metric */
  bool desc;
  long limit;
  bool has_cursor, cur_null; /* keyset position (value, seq); cur_null unused */
  double cur_val;
  int64_t cur_seq;
} srv_list_query;

/* One page of at most q->limit rows (*rows malloc'd, with summary set for
 * finished jobs; free with srv_job_rows_free). Sorting by fill or a metric
 * lists only the jobs that have a value for it. *more says whether another
 * page follows; last_* give the keyset of the last row. False on error. */
bool srv_store_list(srv_store *s, const srv_list_query *q, srv_job_row **rows, size_t *n,
                    bool *more, bool *last_null, double *last_val, int64_t *last_seq);
/* True if `name` can be a summary metric (letters, digits, '_'). */
bool srv_store_metric_name_ok(const char *name);
/* True if `name` is an indexed metric or a number in some stored summary. */
bool srv_store_metric_known(srv_store *s, const char *name);



/* ---- parent/child jobs (studies, sweeps; server/children.c) --------------- */

/* One child to insert: its index in the parent's study and its facts. */
typedef struct {
  int index;
  srv_new_job job; /* scene and facts; idem_key/body_hash/kind unused */
  /* out: */
  int64_t seq;
  char id[32];
  char state[16]; /* "accepted" when created, else the existing child's state */
  bool created;
} srv_child_row;

/* Inserts the children of `parent` in one transaction; a child whose
 * (parent, index) already exists (a replay after a restart) is not inserted
 * again but reported with its seq and state. Returns 0 or -1. */
int srv_store_insert_children(srv_store *s, int64_t parent, srv_child_row *rows,
                              size_t n);
/* The parent seq and child index of a job; false if it has no parent. */
bool srv_store_parent_of(srv_store *s, int64_t seq, int64_t *parent, int *index);
/* State and message (malloc'd or NULL) of a job; false if unknown. */
bool srv_store_state(srv_store *s, int64_t seq, char state[16], char **message);
/* Dismisses the children of a parent: the unfinished ones (accepted,
 * running), or every one when `all`; their results go as with
 * srv_store_dismiss. *seqs (malloc'd) gets those that were accepted or
 * running, for the queue to cancel. Returns the count dismissed or -1. */
long srv_store_dismiss_children(srv_store *s, int64_t parent, bool all,
                                int64_t **seqs, size_t *n);

/* Looks up an Idempotency-Key: true (with the job id, seq and the body
 * fingerprint stored with it) if some job was submitted with it. */
bool srv_store_idem_lookup(srv_store *s, const char *key, char id[32],
                           int64_t *seq, char hash[40]);
#endif
