/* GET /jobs in SQL: the filters, sort keys and keyset cursor of a
 * srv_list_query turned into one statement over jobs and results. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_impl.h"
#include "util.h"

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

bool srv_store_list(srv_store *s, const srv_list_query *q, srv_job_row **rows, size_t *n,
                    bool *more, bool *last_null, double *last_val, int64_t *last_seq) {
  *rows = NULL;
  *n = 0;
  *more = false;
  conn *c = store_reader(s);
  if (!c || q->limit < 1) return false;
  srv_buf sql = {.limit = 64 << 10}; /* ~200 bytes a filter, at most 16 metrics */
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
  srv_buf_printf(&sql, "SELECT " STORE_STATUS_COLS ", r.summary, %s, " STORE_FAMILY_COLS
                       " FROM jobs j"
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
    return false;
  }
  sqlite3_stmt *st = store_prep(c, sql.p);
  srv_buf_free(&sql);
  if (!st) return false;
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
  /* The page is bounded by the query's limit (GET /jobs caps it). */
  srv_job_row *out = calloc((size_t)q->limit, sizeof *out);
  if (!out) {
    sqlite3_reset(st);
    return false;
  }
  size_t k2 = 0;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    if (k2 == (size_t)q->limit) {
      *more = true;
      break;
    }
    srv_job_row *r = &out[k2++];
    store_job_row(st, 13, r);
    const char *sum = (const char *)sqlite3_column_text(st, 11);
    if (sum) r->summary = strdup(sum);
    *last_seq = sqlite3_column_int64(st, 10);
    *last_null = sqlite3_column_type(st, 12) == SQLITE_NULL;
    *last_val = *last_null ? 0 : sqlite3_column_double(st, 12);
  }
  bool failed = rc != SQLITE_ROW && rc != SQLITE_DONE;
  if (failed) fprintf(stderr, "store: list failed: %s\n", sqlite3_errmsg(c->db));
  sqlite3_reset(st);
  if (failed) {
    srv_job_rows_free(out, k2);
    return false;
  }
  *rows = out;
  *n = k2;
  return true;
}


bool srv_store_metric_known(srv_store *s, const char *name) {
  if (!srv_store_metric_name_ok(name)) return false;
  for (int i = 0; indexed_metrics[i]; i++)
    if (strcmp(name, indexed_metrics[i]) == 0) return true;
  /* Any other name must occur in some stored summary: a typo is refused
   * instead of silently matching nothing. */
  conn *c = store_reader(s);
  if (!c) return false;
  sqlite3_stmt *st = store_prep(c, "SELECT 1 FROM results WHERE json_type(summary, ?1) IN"
                             " ('integer', 'real') LIMIT 1");
  if (!st) return false;
  char path[80];
  snprintf(path, sizeof path, "$.%s", name);
  sqlite3_bind_text(st, 1, path, -1, SQLITE_TRANSIENT);
  bool found = sqlite3_step(st) == SQLITE_ROW;
  sqlite3_reset(st);
  return found;
}

