/* The store's reads, on the calling thread's read-only connection. They
 * return rows and stored documents; representations are the routes'. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_impl.h"

/* ---- job rows ----------------------------------------------------------------- */

static void copy_col(char *out, size_t cap, sqlite3_stmt *st, int col) {
  const char *t = (const char *)sqlite3_column_text(st, col);
  snprintf(out, cap, "%s", t ? t : "");
}

static char *dup_col(sqlite3_stmt *st, int col) {
  const char *t = (const char *)sqlite3_column_text(st, col);
  return t ? strdup(t) : NULL;
}

int64_t store_col_ms(sqlite3_stmt *st, int col) {
  return sqlite3_column_type(st, col) == SQLITE_NULL ? -1 : sqlite3_column_int64(st, col);
}

void store_job_row(sqlite3_stmt *st, int family, srv_job_row *r) {
  memset(r, 0, sizeof *r);
  copy_col(r->id, sizeof r->id, st, 0);
  copy_col(r->engine, sizeof r->engine, st, 1);
  r->label = dup_col(st, 2);
  copy_col(r->state, sizeof r->state, st, 3);
  r->progress = sqlite3_column_double(st, 4);
  r->created_ms = store_col_ms(st, 5);
  r->started_ms = store_col_ms(st, 6);
  r->finished_ms = store_col_ms(st, 7);
  r->attempts = sqlite3_column_int(st, 8);
  r->message = dup_col(st, 9);
  r->seq = sqlite3_column_int64(st, 10);
  if (sqlite3_column_type(st, family) != SQLITE_NULL) {
    r->has_parent = true;
    copy_col(r->parent, sizeof r->parent, st, family);
    r->child_index = sqlite3_column_int(st, family + 1);
  }
  copy_col(r->kind, sizeof r->kind, st, family + 2);
}

void srv_job_row_free(srv_job_row *r) {
  if (!r) return;
  free(r->label);
  free(r->message);
  free(r->summary);
  r->label = r->message = r->summary = NULL;
}

void srv_job_rows_free(srv_job_row *rows, size_t n) {
  for (size_t i = 0; i < n; i++) srv_job_row_free(&rows[i]);
  free(rows);
}

bool srv_store_job(srv_store *s, const char *id, srv_job_row *row) {
  memset(row, 0, sizeof *row);
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(
      c, "SELECT " STORE_STATUS_COLS ", " STORE_FAMILY_COLS " FROM jobs j WHERE j.id = ?1");
  if (!st) return false;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
  bool found = sqlite3_step(st) == SQLITE_ROW;
  if (found) store_job_row(st, 11, row);
  sqlite3_reset(st);
  return found;
}

/* ---- other reads ------------------------------------------------------------- */

bool srv_store_checkpoint_since_start(srv_store *s, int64_t seq) {
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT 1 FROM checkpoints c JOIN jobs j ON j.seq = c.seq"
                             " WHERE c.seq = ?1 AND c.saved_ms >= j.started_ms");
  if (!st) return false;
  sqlite3_bind_int64(st, 1, seq);
  bool yes = sqlite3_step(st) == SQLITE_ROW;
  sqlite3_reset(st);
  return yes;
}

int srv_store_attempts(srv_store *s, int64_t seq) {
  conn *c = store_reader(s);
  if (!c) return -1;
  sqlite3_stmt *st = store_prep(c, "SELECT attempts FROM jobs WHERE seq = ?1");
  if (!st) return -1;
  sqlite3_bind_int64(st, 1, seq);
  int n = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
  sqlite3_reset(st);
  return n;
}

char *srv_store_scene(srv_store *s, int64_t seq) {
  conn *c = store_reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = store_prep(c, "SELECT scene FROM jobs WHERE seq = ?1");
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
  conn *c = store_reader(s);
  if (!c) return NULL;
  /* Both reads in one read transaction so a concurrent dismiss cannot split them. */
  sqlite3_stmt *b = store_prep(c, "BEGIN");
  if (!b || sqlite3_step(b) != SQLITE_DONE) return NULL;
  sqlite3_reset(b);
  cJSON *doc = NULL;
  sqlite3_stmt *st = store_prep(c, "SELECT doc FROM results WHERE seq = ?1");
  if (st) {
    sqlite3_bind_int64(st, 1, seq);
    if (sqlite3_step(st) == SQLITE_ROW)
      doc = cJSON_Parse((const char *)sqlite3_column_text(st, 0));
    sqlite3_reset(st);
  }
  if (doc && series) {
    *series = cJSON_CreateObject();
    st = store_prep(c, "SELECT name, data FROM series WHERE seq = ?1 ORDER BY pos");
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
  sqlite3_stmt *e = store_prep(c, "COMMIT");
  if (e) {
    sqlite3_step(e);
    sqlite3_reset(e);
  }
  return doc;
}

cJSON *srv_store_series(srv_store *s, int64_t seq, const char *name) {
  conn *c = store_reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = store_prep(c, "SELECT data FROM series WHERE seq = ?1 AND name = ?2");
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
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT type, data FROM artifacts WHERE seq = ?1 AND name = ?2");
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
  conn *c = store_reader(s);
  if (!c) return -1;
  sqlite3_stmt *st = store_prep(c, "SELECT state, count(*) FROM jobs GROUP BY state");
  if (!st) return -1;
  while (sqlite3_step(st) == SQLITE_ROW) {
    const char *n = (const char *)sqlite3_column_text(st, 0);
    for (int i = 0; i < 5; i++)
      if (n && strcmp(n, names[i]) == 0) counts[i] = sqlite3_column_int64(st, 1);
  }
  sqlite3_reset(st);
  return 0;
}


bool srv_store_idem_lookup(srv_store *s, const char *key, char id[32],
                           int64_t *seq, char hash[40]) {
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT id, seq, body_hash FROM jobs WHERE idem_key = ?1");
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


void *srv_store_checkpoint_get(srv_store *s, int64_t seq, size_t *len) {
  *len = 0;
  conn *c = store_reader(s);
  if (!c) return NULL;
  sqlite3_stmt *st = store_prep(c, "SELECT data FROM checkpoints WHERE seq = ?1");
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


bool srv_store_parent_of(srv_store *s, int64_t seq, int64_t *parent, int *index) {
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT parent, child_index FROM jobs WHERE seq = ?1");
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
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT state, message FROM jobs WHERE seq = ?1");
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
