/* SQL of the Slurm executor (see store_slurm.h), run through the store's
 * writer (each write a savepoint of a group commit) and per-thread readers
 * (store_impl.h). */
#include "store_slurm.h"

#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_impl.h"
#include "util.h"

/* A cached statement on the calling thread's read-only connection. */
static sqlite3_stmt *reader_stmt(srv_store *s, const char *sql) {
  conn *c = store_reader(s);
  return c ? store_prep(c, sql) : NULL;
}

static int step_done(sqlite3_stmt *st) {
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  return rc == SQLITE_DONE ? 0 : -1;
}

static void bind_text(sqlite3_stmt *st, int i, const char *v) {
  if (v)
    sqlite3_bind_text(st, i, v, -1, SQLITE_TRANSIENT);
  else
    sqlite3_bind_null(st, i);
}

static void col_copy(sqlite3_stmt *st, int col, char *out, size_t cap) {
  const unsigned char *t = sqlite3_column_text(st, col);
  snprintf(out, cap, "%s", t ? (const char *)t : "");
}

/* ---- intent and record ----------------------------------------------------- */

typedef struct {
  const int64_t *seqs;
  size_t n;
  const char *tag;
  int pack;
  bool *ok;
  long count;
} intend_arg;

static int op_intend(srv_store *s, void *p) {
  intend_arg *a = p;
  int64_t now = srv_now_ms();
  for (size_t i = 0; i < a->n; i++) {
    a->ok[i] = false;
    sqlite3_stmt *st = store_prep(
        s->w, "INSERT OR REPLACE INTO slurm_jobs (seq, tag, array_index, intent_ms)"
           " SELECT seq, ?2, ?3, ?4 FROM jobs WHERE seq = ?1 AND state = 'accepted'");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, a->seqs[i]);
    sqlite3_bind_text(st, 2, a->tag, -1, SQLITE_STATIC);
    if (a->pack > 0)
      sqlite3_bind_int64(st, 3, (sqlite3_int64)(i / (size_t)a->pack));
    else
      sqlite3_bind_null(st, 3);
    sqlite3_bind_int64(st, 4, now);
    if (step_done(st) != 0) return -1;
    if (sqlite3_changes(s->w->db)) {
      a->ok[i] = true;
      a->count++;
    }
  }
  return 0;
}

long srv_slurm_intend(srv_store *s, const int64_t *seqs, size_t n, const char *tag, int pack,
                      bool *ok) {
  intend_arg a = {.seqs = seqs, .n = n, .tag = tag, .pack = pack, .ok = ok};
  return store_write_sync(s, op_intend, &a) == 0 ? a.count : -1;
}

typedef struct {
  const char *tag, *job_id, *message;
  bool array;
} record_arg;

static int op_record(srv_store *s, void *p) {
  record_arg *a = p;
  sqlite3_stmt *st = store_prep(
      s->w, "UPDATE slurm_jobs SET slurm_id = CASE WHEN array_index IS NULL THEN ?2"
         " ELSE ?2 || '_' || array_index END, submitted_ms = ?3, slurm_state = 'PENDING'"
         " WHERE tag = ?1 AND done = 0");
  if (!st) return -1;
  sqlite3_bind_text(st, 1, a->tag, -1, SQLITE_STATIC);
  sqlite3_bind_text(st, 2, a->job_id, -1, SQLITE_STATIC);
  sqlite3_bind_int64(st, 3, srv_now_ms());
  return step_done(st);
}

int srv_slurm_record(srv_store *s, const char *tag, const char *job_id, bool array) {
  record_arg a = {.tag = tag, .job_id = job_id, .array = array};
  return store_write_sync(s, op_record, &a);
}

static int op_unintend(srv_store *s, void *p) {
  record_arg *a = p;
  if (a->message) {
    sqlite3_stmt *st = store_prep(
        s->w, "UPDATE jobs SET state = 'failed', finished_ms = ?2, message = ?3 WHERE seq IN"
           " (SELECT seq FROM slurm_jobs WHERE tag = ?1 AND done = 0)"
           " AND state IN ('accepted', 'running')");
    if (!st) return -1;
    sqlite3_bind_text(st, 1, a->tag, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, srv_now_ms());
    sqlite3_bind_text(st, 3, a->message, -1, SQLITE_STATIC);
    if (step_done(st) != 0) return -1;
  }
  sqlite3_stmt *st = store_prep(s->w, "DELETE FROM slurm_jobs WHERE tag = ?1 AND done = 0");
  if (!st) return -1;
  sqlite3_bind_text(st, 1, a->tag, -1, SQLITE_STATIC);
  return step_done(st);
}

int srv_slurm_unintend(srv_store *s, const char *tag, const char *message) {
  record_arg a = {.tag = tag, .message = message};
  return store_write_sync(s, op_unintend, &a);
}

/* ---- reads ------------------------------------------------------------------- */

#define ROW_COLS                                                                       \
  "s.seq, j.id, s.tag, coalesce(s.array_index, -1), s.slurm_id, s.slurm_state, s.restarts," \
  " j.state, j.progress"

static void row_read(sqlite3_stmt *st, srv_slurm_row *r) {
  r->seq = sqlite3_column_int64(st, 0);
  col_copy(st, 1, r->id, sizeof r->id);
  col_copy(st, 2, r->tag, sizeof r->tag);
  r->array_index = sqlite3_column_int(st, 3);
  col_copy(st, 4, r->slurm_id, sizeof r->slurm_id);
  col_copy(st, 5, r->slurm_state, sizeof r->slurm_state);
  r->restarts = sqlite3_column_int(st, 6);
  col_copy(st, 7, r->job_state, sizeof r->job_state);
  r->progress = sqlite3_column_double(st, 8);
}

srv_slurm_row *srv_slurm_active(srv_store *s, size_t *n) {
  *n = 0;
  sqlite3_stmt *st = reader_stmt(
      s, "SELECT " ROW_COLS " FROM slurm_jobs s JOIN jobs j ON j.seq = s.seq"
         " WHERE s.done = 0 ORDER BY s.seq");
  if (!st) return NULL;
  srv_slurm_row *rows = NULL;
  size_t cap = 0;
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (*n == cap) {
      cap = cap ? cap * 2 : 64;
      srv_slurm_row *p = realloc(rows, cap * sizeof *p);
      if (!p) break;
      rows = p;
    }
    row_read(st, &rows[(*n)++]);
  }
  sqlite3_reset(st);
  return rows;
}

bool srv_slurm_get(srv_store *s, int64_t seq, srv_slurm_row *r) {
  sqlite3_stmt *st = reader_stmt(
      s, "SELECT " ROW_COLS " FROM slurm_jobs s JOIN jobs j ON j.seq = s.seq"
         " WHERE s.seq = ?1 AND s.done = 0");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool found = sqlite3_step(st) == SQLITE_ROW;
  if (found) row_read(st, r);
  sqlite3_reset(st);
  return found;
}

/* ---- what the cluster says ------------------------------------------------------ */

typedef struct {
  const srv_slurm_obs *obs;
  size_t n;
} observe_arg;

static int op_observe(srv_store *s, void *p) {
  observe_arg *a = p;
  int64_t now = srv_now_ms();
  for (size_t i = 0; i < a->n; i++) {
    const srv_slurm_obs *o = &a->obs[i];
    sqlite3_stmt *st = store_prep(
        s->w, "UPDATE slurm_jobs SET slurm_state = ?2, reason = ?3, restarts = ?4"
           " WHERE seq = ?1 AND done = 0");
    if (!st) return -1;
    sqlite3_bind_int64(st, 1, o->seq);
    bind_text(st, 2, o->slurm_state);
    bind_text(st, 3, o->reason);
    sqlite3_bind_int(st, 4, o->restarts);
    if (step_done(st) != 0) return -1;
    if (o->job_state && strcmp(o->job_state, "running") == 0) {
      /* Started (again): attempts counts Slurm's starts of it. */
      st = store_prep(
          s->w, "UPDATE jobs SET state = 'running', started_ms = ?2, progress = 0,"
             " attempts = ?3, message = NULL WHERE seq = ?1 AND state = 'accepted'");
      if (!st) return -1;
      sqlite3_bind_int64(st, 1, o->seq);
      sqlite3_bind_int64(st, 2, now);
      sqlite3_bind_int(st, 3, o->restarts + 1);
      if (step_done(st) != 0) return -1;
    } else if (o->job_state && strcmp(o->job_state, "accepted") == 0) {
      st = store_prep(
          s->w, "UPDATE jobs SET state = 'accepted', progress = 0, message = ?2"
             " WHERE seq = ?1 AND state = 'running'");
      if (!st) return -1;
      sqlite3_bind_int64(st, 1, o->seq);
      bind_text(st, 2, o->message);
      if (step_done(st) != 0) return -1;
    }
    if (!isnan(o->progress)) {
      st = store_prep(
          s->w, "UPDATE jobs SET progress = ?2 WHERE seq = ?1 AND state = 'running'");
      if (!st) return -1;
      sqlite3_bind_int64(st, 1, o->seq);
      sqlite3_bind_double(st, 2, o->progress);
      if (step_done(st) != 0) return -1;
    }
  }
  return 0;
}

int srv_slurm_observe(srv_store *s, const srv_slurm_obs *obs, size_t n) {
  if (!n) return 0;
  observe_arg a = {.obs = obs, .n = n};
  return store_write_sync(s, op_observe, &a);
}

typedef struct {
  int64_t seq, ended_ms;
  const srv_job_output *out;
  const char *message;
  int changed;
} end_arg;

static int row_done(srv_store *s, int64_t seq, int64_t ended_ms) {
  sqlite3_stmt *st = store_prep(
      s->w, "UPDATE slurm_jobs SET done = 1, ended_ms = ?2, imported_ms = ?3 WHERE seq = ?1");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, seq);
  if (ended_ms > 0)
    sqlite3_bind_int64(st, 2, ended_ms);
  else
    sqlite3_bind_null(st, 2);
  sqlite3_bind_int64(st, 3, srv_now_ms());
  return step_done(st);
}

static int op_import(srv_store *s, void *p) {
  end_arg *a = p;
  /* A job that ran between two polls was never seen running. */
  sqlite3_stmt *st = store_prep(
      s->w, "UPDATE jobs SET state = 'running', started_ms = coalesce(started_ms, ?2),"
         " attempts = max(attempts, 1) WHERE seq = ?1 AND state = 'accepted'");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_int64(st, 2, srv_now_ms());
  if (step_done(st) != 0) return -1;
  int rc = store_op_finish(s, a->seq, a->out);
  if (rc < 0) return -1;
  a->changed = rc == 0;
  return row_done(s, a->seq, a->ended_ms);
}

int srv_slurm_import(srv_store *s, int64_t seq, const srv_job_output *out, int64_t ended_ms) {
  end_arg a = {.seq = seq, .out = out, .ended_ms = ended_ms};
  int rc = store_write_sync(s, op_import, &a);
  return rc != 0 ? -1 : a.changed ? 0 : 1;
}

static int op_fail(srv_store *s, void *p) {
  end_arg *a = p;
  sqlite3_stmt *st = store_prep(
      s->w, "UPDATE jobs SET state = 'failed', finished_ms = ?2, message = ?3,"
         " started_ms = coalesce(started_ms, ?2)"
         " WHERE seq = ?1 AND state IN ('accepted', 'running')");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, a->seq);
  sqlite3_bind_int64(st, 2, srv_now_ms());
  sqlite3_bind_text(st, 3, a->message, -1, SQLITE_STATIC);
  if (step_done(st) != 0) return -1;
  a->changed = sqlite3_changes(s->w->db);
  return row_done(s, a->seq, a->ended_ms);
}

int srv_slurm_fail(srv_store *s, int64_t seq, const char *message, int64_t ended_ms) {
  end_arg a = {.seq = seq, .message = message ? message : "failed on the cluster",
               .ended_ms = ended_ms};
  int rc = store_write_sync(s, op_fail, &a);
  return rc != 0 ? -1 : a.changed ? 0 : 1;
}

static int op_forget(srv_store *s, void *p) {
  end_arg *a = p;
  return row_done(s, a->seq, 0);
}

int srv_slurm_forget(srv_store *s, int64_t seq) {
  end_arg a = {.seq = seq};
  return store_write_sync(s, op_forget, &a);
}

bool srv_slurm_job_id(srv_store *s, int64_t seq, char id[32]) {
  sqlite3_stmt *st = reader_stmt(s, "SELECT id FROM jobs WHERE seq = ?1");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool found = sqlite3_step(st) == SQLITE_ROW;
  if (found) col_copy(st, 0, id, 32);
  sqlite3_reset(st);
  return found;
}
