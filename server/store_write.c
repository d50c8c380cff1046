/* The store's writes: each an op run on the writer thread inside a group
 * transaction (store_writer.c), and its caller-side wrapper. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_impl.h"
#include "util.h"

/* ---- write operations (run on the writer thread) -------------------------- */

void store_bind_text(sqlite3_stmt *st, int i, const char *v) {
  if (v)
    sqlite3_bind_text(st, i, v, -1, SQLITE_TRANSIENT);
  else
    sqlite3_bind_null(st, i);
}

void store_bind_real(sqlite3_stmt *st, int i, double v) {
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
    st = store_prep(s->w, "SELECT id, seq, body_hash FROM jobs WHERE idem_key = ?1");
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
  st = store_prep(s->w,
            "INSERT INTO jobs (id, scene, engine, label, shape, shape_name, fill_level,"
            " state, created_ms, idem_key, body_hash, kind)"
            " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, 'accepted', ?8, ?9, ?10, ?11)");
  if (!st) return -1;
  sqlite3_bind_text(st, 1, idtxt, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, j->scene, (int)j->scene_len, SQLITE_STATIC);
  sqlite3_bind_text(st, 3, j->engine, -1, SQLITE_STATIC);
  store_bind_text(st, 4, j->label);
  store_bind_text(st, 5, j->shape);
  store_bind_text(st, 6, j->shape_name);
  store_bind_real(st, 7, j->fill_level);
  sqlite3_bind_int64(st, 8, now);
  store_bind_text(st, 9, j->idem_key);
  store_bind_text(st, 10, j->idem_key ? j->body_hash : NULL);
  store_bind_text(st, 11, j->kind);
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
  if (store_write_sync(s, op_insert, &a) != 0) return SRV_INS_ERROR;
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
  if (ok) store_enqueue(s, op);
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
  sqlite3_stmt *st = store_prep(s->w, sql);
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_int64(st, 2, srv_now_ms());
  if (a->text)
    sqlite3_bind_text(st, 3, a->text, -1, SQLITE_STATIC);
  else
    store_bind_real(st, 3, a->value);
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
  return store_write_sync(s, op_start, &a) == 0 && a.changed;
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
  store_write_async(s, op_progress, a);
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
  sqlite3_stmt *st = store_prep(s->w, "INSERT OR REPLACE INTO results (seq, summary, doc) VALUES (?1, ?2, ?3)");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_text(st, 2, o->summary, -1, SQLITE_STATIC);
  sqlite3_bind_text(st, 3, o->doc, -1, SQLITE_STATIC);
  rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) return -1;
  for (size_t i = 0; i < o->n_series; i++) {
    st = store_prep(s->w, "INSERT OR REPLACE INTO series (seq, pos, name, data) VALUES (?1, ?2, ?3, ?4)");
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
    st = store_prep(s->w, "INSERT OR REPLACE INTO artifacts (seq, name, type, data) VALUES (?1, ?2, ?3, ?4)");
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

int store_op_finish(srv_store *s, int64_t seq, const srv_job_output *out) {
  seq_arg a = {.seq = seq, .out = out};
  return op_finish(s, &a);
}

bool srv_store_finish(srv_store *s, int64_t seq, const srv_job_output *out) {
  seq_arg a = {.seq = seq, .out = out};
  return store_write_sync(s, op_finish, &a) == 0;
}

static int op_fail(srv_store *s, void *a) {
  return update_one(s,
                    "UPDATE jobs SET state = 'failed', finished_ms = ?2, message = ?3"
                    " WHERE seq = ?1 AND state = 'running'",
                    a);
}

bool srv_store_fail(srv_store *s, int64_t seq, const char *message) {
  seq_arg a = {.seq = seq, .text = message ? message : "failed"};
  return store_write_sync(s, op_fail, &a) == 0;
}

static int op_requeue(srv_store *s, void *a) {
  return update_one(s,
                    "UPDATE jobs SET state = 'accepted', progress = 0, started_ms = NULL"
                    " WHERE seq = ?1 AND state = 'running'",
                    a);
}

bool srv_store_requeue(srv_store *s, int64_t seq) {
  seq_arg a = {.seq = seq, .value = NAN};
  return store_write_sync(s, op_requeue, &a) == 0;
}

/* Marks job seq dismissed and deletes its result rows. 0 or -1. */
static int dismiss_seq(srv_store *s, int64_t seq) {
  static const char *const sql[] = {
      "UPDATE jobs SET state = 'dismissed', finished_ms = coalesce(finished_ms, ?2)"
      " WHERE seq = ?1",
      "DELETE FROM results WHERE seq = ?1",
      "DELETE FROM series WHERE seq = ?1",
      "DELETE FROM artifacts WHERE seq = ?1",
  };
  for (size_t i = 0; i < sizeof sql / sizeof sql[0]; i++) {
    sqlite3_stmt *st = store_prep(s->w, sql[i]);
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, seq);
    sqlite3_bind_int64(st, 2, srv_now_ms());
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return -1;
  }
  return 0;
}

typedef struct {
  const char *id;
  int64_t seq;
  char prev[16];
  int found;
} dismiss_arg;

static int op_dismiss(srv_store *s, void *arg) {
  dismiss_arg *a = arg;
  sqlite3_stmt *st = store_prep(s->w, "SELECT seq, state FROM jobs WHERE id = ?1");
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
  return dismiss_seq(s, a->seq);
}

int srv_store_dismiss(srv_store *s, const char *id, int64_t *seq,
                      char prev_state[16]) {
  dismiss_arg a = {.id = id};
  if (store_write_sync(s, op_dismiss, &a) != 0) return -1;
  if (!a.found) return 0;
  *seq = a.seq;
  snprintf(prev_state, 16, "%s", a.prev);
  return 1;
}

/* A list of job seqs grows up to STORE_MAX_SEQS: the most jobs a queue may
 * hold (max-queue's bound), beyond which the operation fails. */
#define STORE_MAX_SEQS ((size_t)10000000)

static bool seqs_push(int64_t **seqs, size_t *n, size_t *cap, int64_t v) {
  if (*n == *cap) {
    size_t c = *cap ? 2 * *cap : 64;
    if (c > STORE_MAX_SEQS) c = STORE_MAX_SEQS;
    if (*n >= c) {
      fprintf(stderr, "store: more than %zu jobs in one list\n", STORE_MAX_SEQS);
      return false;
    }
    int64_t *p = realloc(*seqs, c * sizeof *p);
    if (!p) return false;
    *seqs = p;
    *cap = c;
  }
  (*seqs)[(*n)++] = v;
  return true;
}

typedef struct {
  int64_t *seqs;
  size_t n, cap;
} recover_arg;

static int op_recover(srv_store *s, void *arg) {
  recover_arg *a = arg;
  if (store_exec(s->w->db, "UPDATE jobs SET state = 'accepted', progress = 0, started_ms = NULL"
                     " WHERE state = 'running'") != SQLITE_OK)
    return -1;
  int n = sqlite3_changes(s->w->db);
  if (n) fprintf(stderr, "store: %d job(s) left running by a previous process re-queued\n", n);
  sqlite3_stmt *st = store_prep(s->w, "SELECT seq FROM jobs WHERE state = 'accepted' ORDER BY seq");
  if (!st) return -1;
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (!seqs_push(&a->seqs, &a->n, &a->cap, sqlite3_column_int64(st, 0))) {
      sqlite3_reset(st);
      return -1;
    }
  }
  sqlite3_reset(st);
  return 0;
}

static int op_fail_poison(srv_store *s, void *arg) {
  long max = *(long *)arg;
  sqlite3_stmt *st = store_prep(s->w,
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
  return store_write_sync(s, op_fail_poison, &a) == 0 ? a : -1;
}

int srv_store_recover(srv_store *s, int64_t **seqs, size_t *n) {
  recover_arg a = {0};
  if (store_write_sync(s, op_recover, &a) != 0) {
    free(a.seqs);
    return -1;
  }
  *seqs = a.seqs;
  *n = a.n;
  return 0;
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
  sqlite3_stmt *st = store_prep(s->w, "INSERT OR REPLACE INTO checkpoints (seq, saved_ms, data)"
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
  store_write_async(s, op_ckpt_put, a);
}

static int op_ckpt_drop(srv_store *s, void *arg) {
  ckpt_arg *a = arg;
  sqlite3_stmt *st = store_prep(s->w, "DELETE FROM checkpoints WHERE seq = ?1");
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
  store_write_async(s, op_ckpt_drop, a);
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
        store_prep(s->w, "SELECT seq, id, state FROM jobs WHERE parent = ?1 AND child_index = ?2");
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
    st = store_prep(s->w, "UPDATE jobs SET parent = ?1, child_index = ?2 WHERE seq = ?3");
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
  return store_write_sync(s, op_insert_children, &a) == 0 ? 0 : -1;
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
  sqlite3_stmt *st = store_prep(s->w, "SELECT seq, state FROM jobs WHERE parent = ?1 AND"
                                " state <> 'dismissed' ORDER BY seq");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->parent);
  while (sqlite3_step(st) == SQLITE_ROW) {
    const char *state = (const char *)sqlite3_column_text(st, 1);
    bool live = strcmp(state, "accepted") == 0 || strcmp(state, "running") == 0;
    if (!live && !a->all) continue;
    /* the sign marks a finished child: dismissed, but not in the queue */
    int64_t seq = sqlite3_column_int64(st, 0);
    if (!seqs_push(&a->seqs, &a->n, &a->cap, live ? seq : -seq)) {
      sqlite3_reset(st);
      return -1;
    }
  }
  sqlite3_reset(st);
  for (size_t i = 0; i < a->n; i++)
    if (dismiss_seq(s, a->seqs[i] > 0 ? a->seqs[i] : -a->seqs[i]) != 0) return -1;
  a->count = (long)a->n;
  return 0;
}

long srv_store_dismiss_children(srv_store *s, int64_t parent, bool all,
                                int64_t **seqs, size_t *n) {
  dismiss_children_arg a = {.parent = parent, .all = all};
  *seqs = NULL;
  *n = 0;
  if (store_write_sync(s, op_dismiss_children, &a) != 0) {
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
