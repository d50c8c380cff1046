/* GET /jobs: the query parameters (one declarative table), the keyset
 * cursor and the page with its next link. The rows come from the store
 * (store_list.c); their representation from status.h. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "problem.h"
#include "routes.h"
#include "util.h"

typedef struct {
  srv_store *store;
  srv_list_query q;
  const char *cursor;
  char bad[64];
  char why[256];
} list_parse;

static const char *const job_states[] = {"accepted", "running", "successful", "failed",
                                         "dismissed", NULL};

static bool fail_param(list_parse *lp, const char *key, const char *fmt, const char *val) {
  snprintf(lp->bad, sizeof lp->bad, "%.60s", key);
  snprintf(lp->why, sizeof lp->why, fmt, val);
  return false;
}

static bool parse_states(list_parse *lp, const char *key, const char *val) {
  const char *p = val;
  while (*p) {
    size_t n = strcspn(p, ",");
    int hit = -1;
    for (int i = 0; job_states[i]; i++)
      if (strlen(job_states[i]) == n && strncmp(job_states[i], p, n) == 0) hit = i;
    if (hit < 0)
      return fail_param(lp, key,
                        "'%s' is not a state; use accepted, running, successful, failed or "
                        "dismissed (comma-separated)",
                        val);
    bool dup = false;
    for (int i = 0; i < lp->q.n_states; i++) dup |= lp->q.states[i] == job_states[hit];
    if (!dup) lp->q.states[lp->q.n_states++] = job_states[hit];
    p += n;
    if (*p == ',') p++;
  }
  if (!lp->q.n_states) return fail_param(lp, key, "an empty state list%s", "");
  return true;
}

static srv_metric_filter *metric_slot(list_parse *lp, const char *name, size_t n) {
  for (int i = 0; i < lp->q.n_metrics; i++)
    if (strlen(lp->q.metrics[i].name) == n && strncmp(lp->q.metrics[i].name, name, n) == 0)
      return &lp->q.metrics[i];
  if (lp->q.n_metrics == SRV_LIST_MAX_METRICS || n >= sizeof lp->q.metrics[0].name) return NULL;
  srv_metric_filter *m = &lp->q.metrics[lp->q.n_metrics++];
  memset(m, 0, sizeof *m);
  memcpy(m->name, name, n);
  m->name[n] = 0;
  return m;
}

/* The parameters of GET /jobs, declared once: how each is parsed and where it
 * goes in the query. Names match exactly, except "<metric>_min/_max": any
 * other NAME_min or NAME_max names a summary metric. The refusal of an
 * unknown parameter lists the names in this order. */
typedef enum {
  LP_STATES, /* comma-separated job states */
  LP_TEXT,   /* a non-empty string */
  LP_ANY,    /* any string, empty too */
  LP_PARENT, /* a job id, or "none" for the top level */
  LP_NUMBER, /* a finite number */
  LP_TIME,   /* an RFC 3339 date-time, kept as Unix ms */
  LP_LIMIT,  /* an integer in [lo, hi] */
  LP_SORT,   /* created, fill or a summary metric, '-' for descending */
  LP_CURSOR, /* the opaque keyset of a next link */
  LP_METRIC  /* NAME_min / NAME_max of a summary metric */
} lp_kind;

typedef struct {
  const char *name;
  lp_kind kind;
  size_t val; /* offset of the value in srv_list_query */
  size_t has; /* offset of its has_* flag (LP_NUMBER, LP_TIME) */
  bool alias; /* left out of the list of names */
  long lo, hi;
} lp_def;

#define Q(f) offsetof(srv_list_query, f)
static const lp_def list_params[] = {
    {"state", LP_STATES, 0, 0, false, 0, 0},
    {"status", LP_STATES, 0, 0, true, 0, 0},
    {"engine", LP_TEXT, Q(engine), 0, false, 0, 0},
    {"shape", LP_TEXT, Q(shape), 0, false, 0, 0},
    {"label", LP_ANY, Q(label), 0, false, 0, 0},
    {"parent", LP_PARENT, 0, 0, false, 0, 0},
    {"kind", LP_TEXT, Q(kind), 0, false, 0, 0},
    {"fill_min", LP_NUMBER, Q(fill_min), Q(has_fill_min), false, 0, 0},
    {"fill_max", LP_NUMBER, Q(fill_max), Q(has_fill_max), false, 0, 0},
    {"created_after", LP_TIME, Q(after), Q(has_after), false, 0, 0},
    {"created_before", LP_TIME, Q(before), Q(has_before), false, 0, 0},
    {"<metric>_min", LP_METRIC, 0, 0, false, 0, 0},
    {"<metric>_max", LP_METRIC, 0, 0, false, 0, 0},
    {"sort", LP_SORT, 0, 0, false, 0, 0},
    {"limit", LP_LIMIT, Q(limit), 0, false, 1, 1000},
    {"cursor", LP_CURSOR, 0, 0, false, 0, 0},
};
#undef Q
#define N_LIST_PARAMS (sizeof list_params / sizeof list_params[0])

static bool unknown_param(list_parse *lp, const char *key) {
  char names[224];
  size_t k = 0;
  for (size_t i = 0; i < N_LIST_PARAMS; i++)
    if (!list_params[i].alias && k < sizeof names)
      k += (size_t)snprintf(names + k, sizeof names - k, "%s%s", k ? ", " : "",
                            list_params[i].name);
  snprintf(lp->bad, sizeof lp->bad, "%.60s", key);
  snprintf(lp->why, sizeof lp->why, "unknown query parameter; use %s", names);
  return false;
}

/* NAME_min / NAME_max: a range on a summary metric some stored job has. */
static bool metric_param(list_parse *lp, const char *key, const char *val) {
  size_t kl = strlen(key);
  if (kl <= 4 || (strcmp(key + kl - 4, "_min") != 0 && strcmp(key + kl - 4, "_max") != 0))
    return unknown_param(lp, key);
  char name[64];
  if (kl - 4 >= sizeof name) return fail_param(lp, key, "unknown query parameter%s", "");
  memcpy(name, key, kl - 4);
  name[kl - 4] = 0;
  if (!srv_store_metric_known(lp->store, name))
    return fail_param(lp, key, "'%s' is not a summary metric of any stored job", name);
  double d;
  if (!srv_parse_double(val, &d)) return fail_param(lp, key, "'%s' is not a number", val);
  srv_metric_filter *m = metric_slot(lp, name, kl - 4);
  if (!m) return fail_param(lp, key, "too many metric filters%s", "");
  if (key[kl - 2] == 'i') {
    m->has_min = true;
    m->min = d;
  } else {
    m->has_max = true;
    m->max = d;
  }
  return true;
}

static bool sort_param(list_parse *lp, const char *key, const char *val) {
  srv_list_query *q = &lp->q;
  const char *name = val[0] == '-' ? val + 1 : val;
  if (strlen(name) >= sizeof q->sort ||
      (strcmp(name, "created") != 0 && strcmp(name, "fill") != 0 &&
       !srv_store_metric_known(lp->store, name)))
    return fail_param(lp, key,
                      "'%s' is not a sort key; use created, fill or a summary metric "
                      "(efficiency, rate_per_rev, ...), with '-' for descending",
                      val);
  q->desc = val[0] == '-';
  memcpy(q->sort, name, strlen(name) + 1);
  return true;
}

static bool list_param(void *user, const char *key, const char *val) {
  list_parse *lp = user;
  const lp_def *d = NULL;
  for (size_t i = 0; i < N_LIST_PARAMS && !d; i++)
    if (list_params[i].kind != LP_METRIC && strcmp(list_params[i].name, key) == 0)
      d = &list_params[i];
  if (!d) return metric_param(lp, key, val);
  char *q = (char *)&lp->q;
  switch (d->kind) {
  case LP_STATES: return parse_states(lp, key, val);
  case LP_TEXT:
    if (!*val) return fail_param(lp, key, "must not be empty%s", "");
    /* fall through */
  case LP_ANY: *(const char **)(q + d->val) = val; return true;
  case LP_PARENT: {
    /* parent=ID: the children of a study; parent=none: jobs that are no
     * study's child. */
    if (strcmp(val, "none") == 0) return (lp->q.top_level = true, true);
    srv_job_row r;
    bool found = srv_store_job(lp->store, val, &r);
    lp->q.parent_seq = r.seq;
    srv_job_row_free(&r);
    if (!found) return fail_param(lp, key, "there is no job '%s' (or use parent=none)", val);
    lp->q.has_parent = true;
    return true;
  }
  case LP_NUMBER: {
    double v;
    if (!srv_parse_double(val, &v)) return fail_param(lp, key, "'%s' is not a number", val);
    *(double *)(q + d->val) = v;
    *(bool *)(q + d->has) = true;
    return true;
  }
  case LP_TIME: {
    int64_t ms;
    if (!srv_parse_rfc3339(val, &ms))
      return fail_param(lp, key, "'%s' is not an RFC 3339 date-time (2026-01-31T12:00:00Z)", val);
    *(int64_t *)(q + d->val) = ms;
    *(bool *)(q + d->has) = true;
    return true;
  }
  case LP_LIMIT: {
    long v;
    if (!srv_parse_long(val, &v) || v < d->lo || v > d->hi) {
      char fmt[80];
      snprintf(fmt, sizeof fmt, "'%%s' is not an integer in %ld..%ld", d->lo, d->hi);
      return fail_param(lp, key, fmt, val);
    }
    *(long *)(q + d->val) = v;
    return true;
  }
  case LP_SORT: return sort_param(lp, key, val);
  case LP_CURSOR: return (lp->cursor = val, true);
  case LP_METRIC: break;
  }
  return unknown_param(lp, key);
}

static void cursor_encode(const srv_list_query *q, bool is_null, double v, int64_t seq,
                          char *out, size_t cap) {
  char txt[160];
  snprintf(txt, sizeof txt, "%s%s|%c|%.17g|%lld", q->desc ? "-" : "", q->sort,
           is_null ? 'n' : 'v', is_null ? 0.0 : v, (long long)seq);
  size_t k = 0;
  for (const char *p = txt; *p && k + 2 < cap; p++)
    k += (size_t)snprintf(out + k, cap - k, "%02x", (unsigned char)*p);
  out[k] = 0;
}

static bool cursor_decode(list_parse *lp) {
  char txt[160];
  size_t n = strlen(lp->cursor);
  if (n % 2 || n / 2 >= sizeof txt) return false;
  for (size_t i = 0; i < n / 2; i++) {
    unsigned v;
    if (sscanf(lp->cursor + 2 * i, "%2x", &v) != 1) return false;
    txt[i] = (char)v;
  }
  txt[n / 2] = 0;
  char sort[80], flag;
  double v;
  long long seq;
  if (sscanf(txt, "%79[^|]|%c|%lf|%lld", sort, &flag, &v, &seq) != 4) return false;
  char want[80];
  snprintf(want, sizeof want, "%s%s", lp->q.desc ? "-" : "", lp->q.sort);
  if (strcmp(sort, want) != 0 || flag != 'v') return false;
  lp->q.has_cursor = true;
  lp->q.cur_null = flag == 'n';
  lp->q.cur_val = v;
  lp->q.cur_seq = seq;
  return true;
}

typedef struct {
  srv_buf *b;
  int n;
} next_ctx;

static bool copy_param(void *user, const char *key, const char *val) {
  next_ctx *nc = user;
  if (strcmp(key, "cursor") == 0) return true;
  srv_buf_add(nc->b, nc->n++ ? "&" : "?", 1);
  srv_buf_urlenc(nc->b, key);
  srv_buf_add(nc->b, "=", 1);
  srv_buf_urlenc(nc->b, val);
  return true;
}

void srv_route_jobs_list(srv_req *rq, srv_resp *rs) {
  list_parse lp;
  memset(&lp, 0, sizeof lp);
  lp.store = rq->app->store;
  lp.q.limit = 50;
  snprintf(lp.q.sort, sizeof lp.q.sort, "created");
  lp.q.desc = true;
  if (!srv_req_each_query(rq, list_param, &lp)) {
    cJSON *p = srv_problem_new(400, "bad-parameter", "Invalid query parameter", NULL);
    char detail[400];
    snprintf(detail, sizeof detail, "%s: %s", lp.bad, lp.why);
    cJSON_ReplaceItemInObjectCaseSensitive(p, "detail", cJSON_CreateString(detail));
    cJSON_AddStringToObject(p, "parameter", lp.bad);
    srv_resp_problem_doc(rs, p);
    return;
  }
  if (lp.cursor && !cursor_decode(&lp)) {
    cJSON *p = srv_problem_new(400, "bad-parameter", "Invalid query parameter",
                               "cursor: not a cursor of this listing (use the next link as given)");
    cJSON_AddStringToObject(p, "parameter", "cursor");
    srv_resp_problem_doc(rs, p);
    return;
  }
  bool more = false, last_null = false;
  double last_val = 0;
  int64_t last_seq = 0;
  srv_job_row *rows = NULL;
  size_t count = 0;
  if (!srv_store_list(rq->app->store, &lp.q, &rows, &count, &more, &last_null, &last_val,
                      &last_seq)) {
    srv_resp_problem(rs, 500, "storage", "Storage error", "the listing failed");
    return;
  }
  cJSON *o = cJSON_CreateObject();
  cJSON *jobs = cJSON_AddArrayToObject(o, "jobs");
  for (size_t i = 0; i < count; i++) cJSON_AddItemToArray(jobs, srv_status_json(&rows[i], true));
  srv_job_rows_free(rows, count);
  if (more) {
    srv_buf b = {.limit = 256 << 10}; /* the request line is shorter still */
    next_ctx nc = {&b, 0};
    srv_buf_printf(&b, "/jobs");
    srv_req_each_query(rq, copy_param, &nc);
    char cur[400];
    cursor_encode(&lp.q, last_null, last_val, last_seq, cur, sizeof cur);
    srv_buf_printf(&b, "%scursor=%s", nc.n ? "&" : "?", cur);
    cJSON_AddStringToObject(o, "next", b.p ? b.p : "");
    srv_buf_free(&b);
  } else {
    cJSON_AddNullToObject(o, "next");
  }
  cJSON_AddNumberToObject(o, "count", (double)count);
  srv_resp_json(rs, 200, o);
}
