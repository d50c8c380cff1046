/* Handlers of /jobs and its sub-resources: submit (validate, commit, queue),
 * list (filters, sort, keyset cursor), status, dismiss, results, series
 * (JSON or CSV) and artifacts. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "children.h"
#include "pipeline.h"
#include "problem.h"
#include "study_jobs.h"
#include "routes.h"
#include "sse.h"
#include "tumbler/json.h"
#include "tumbler/study.h"
#include "util.h"

/* A job that cannot be found in a corrupt database may be lost data, not a
 * wrong id: say so with a 500 instead of a 404. */
static bool storage_corrupt(srv_store *st, srv_resp *rs) {
  char why[256];
  if (!srv_store_corrupt(st)) return false;
  srv_resp_problem(rs, 500, "storage-corrupt", "Storage corrupt", "%s",
                   srv_store_fault(st, why, sizeof why) ? why : "database corrupt");
  return true;
}

static void not_found_job(srv_req *rq, srv_resp *rs) {
  if (storage_corrupt(rq->app->store, rs)) return;
  srv_resp_problem(rs, 404, "not-found", "Unknown job", "there is no job '%s'", rq->seg[1]);
}

static void status_response(srv_req *rq, srv_resp *rs, int status, const char *id) {
  cJSON *info = srv_store_status(rq->app->store, id, NULL, NULL);
  if (!info) {
    srv_resp_problem(rs, 500, "storage", "Storage error", "the job could not be read back");
    return;
  }
  srv_resp_json(rs, status, info);
}

static bool json_content_type(const char *ct) {
  if (!ct) return false;
  while (*ct == ' ') ct++;
  size_t n = strcspn(ct, "; ");
  return (n == 16 && strncasecmp(ct, "application/json", 16) == 0) ||
         (n > 5 && strncasecmp(ct + n - 5, "+json", 5) == 0 &&
          strncasecmp(ct, "application/", 12) == 0);
}

/* A POST between its validation and its answer. The scene stays parsed
 * because nj's strings point into it; the body stays with the connection. */
typedef struct {
  srv_app *app;
  cJSON *scene;
  srv_new_job nj;
  char *resolved; /* a study body rewritten with its jobs' data (study_jobs.h) */
  char key[256], hash[33];
  srv_defer *d;
  srv_ins_rc rc; /* set by post_committed */
  char id[32];
  int64_t seq, created;
} post_state;

static void post_free(void *p) {
  post_state *ps = p;
  if (!ps) return;
  cJSON_Delete(ps->scene);
  free(ps->resolved);
  free(ps);
}

/* Writer thread, right after the commit: queue the job at once (also if the
 * client has gone meanwhile), then wake the connection. */
static void post_committed(void *user, srv_ins_rc rc, const char *id, int64_t seq,
                           int64_t created_ms) {
  post_state *ps = user;
  ps->rc = rc;
  snprintf(ps->id, sizeof ps->id, "%s", rc == SRV_INS_ERROR ? "" : id);
  ps->seq = seq;
  ps->created = created_ms;
  if (rc == SRV_INS_CREATED)
    srv_jobs_enqueue(ps->app->jobs, seq, true);
  else
    srv_jobs_release(ps->app->jobs);
  srv_defer_resume(ps->d);
}

/* HTTP thread, after the resume: the answer. */
static void post_finish(srv_req *rq, srv_resp *rs, void *p) {
  post_state *ps = p;
  char loc[64];
  switch (ps->rc) {
  case SRV_INS_CREATED: {
    /* The status of a new job is known without reading it back: accepted at
     * commit (a worker may have started it since; GET says so). */
    cJSON *info = srv_status_info(ps->id, ps->nj.engine, ps->nj.label, "accepted", 0,
                                  ps->created, -1, -1, 0, NULL);
    /* the family fields GET gives: a POSTed job is no child; a study or
     * sweep has its kind and a link to its children */
    if (info) {
      cJSON_AddNullToObject(info, "parent");
      if (ps->nj.kind) {
        cJSON_AddStringToObject(info, "kind", ps->nj.kind);
        cJSON *links = cJSON_GetObjectItemCaseSensitive(info, "links");
        cJSON *l = cJSON_IsArray(links) ? cJSON_CreateObject() : NULL;
        char href[96];
        snprintf(href, sizeof href, "/jobs?parent=%s", ps->id);
        if (l) {
          cJSON_AddStringToObject(l, "rel", "children");
          cJSON_AddStringToObject(l, "href", href);
          cJSON_AddStringToObject(l, "type", "application/json");
          cJSON_AddItemToArray(links, l);
        }
      }
    }
    snprintf(loc, sizeof loc, "/jobs/%s", ps->id);
    srv_resp_header(rs, "Location", loc);
    srv_resp_json(rs, 201, info);
    return;
  }
  case SRV_INS_EXISTING:
    snprintf(loc, sizeof loc, "/jobs/%s", ps->id);
    srv_resp_header(rs, "Location", loc);
    status_response(rq, rs, 200, ps->id);
    return;
  case SRV_INS_CONFLICT:
    srv_resp_problem(rs, 422, "idempotency-key-reused", "Idempotency-Key reused",
                     "the Idempotency-Key was used with a different body (job %s)", ps->id);
    return;
  case SRV_INS_ERROR:
    break;
  }
  if (storage_corrupt(rq->app->store, rs)) return;
  srv_resp_problem(rs, 503, "storage", "Storage unavailable",
                   "the job could not be committed; retry later");
  srv_resp_header(rs, "Retry-After", "1");
}

void srv_route_jobs_post(srv_req *rq, srv_resp *rs) {
  srv_app *app = rq->app;
  if (atomic_load(&app->draining)) {
    srv_resp_problem(rs, 503, "shutting-down", "Shutting down",
                     "the server is draining and accepts no new jobs; retry later");
    srv_resp_header(rs, "Retry-After", "30");
    return;
  }
  const char *ct = srv_req_header(rq, "Content-Type");
  if (!json_content_type(ct)) {
    srv_resp_problem(rs, 415, "unsupported-media-type", "Unsupported media type",
                     "POST /jobs takes Content-Type: application/json (got %s)",
                     ct ? ct : "none");
    srv_resp_header(rs, "Accept-Post", "application/json");
    return;
  }
  cJSON *problem = NULL;
  char *resolved = NULL; /* a study naming stored jobs gets their data */
  if (srv_study_resolve(app->store, rq->body, rq->body_len, &resolved, &problem) != 0) {
    srv_resp_problem_doc(rs, problem);
    return;
  }
  const char *text = resolved ? resolved : rq->body;
  size_t text_len = resolved ? strlen(resolved) : rq->body_len;
  cJSON *scene = srv_scene_load(text, text_len, &app->limits, NULL, &problem);
  if (!scene) {
    free(resolved);
    srv_resp_problem_doc(rs, problem);
    return;
  }
  char hash[33];
  srv_hash128(rq->body, rq->body_len, hash);
  const char *key = srv_req_header(rq, "Idempotency-Key");
  char id[32], loc[64];
  int64_t seq = 0;
  if (key && (!*key || strlen(key) > 255)) {
    cJSON_Delete(scene);
    free(resolved);
    srv_resp_problem(rs, 400, "bad-idempotency-key", "Bad Idempotency-Key",
                     "Idempotency-Key must be 1 to 255 characters");
    return;
  }
  char old_hash[40];
  /* A replay is answered even when the queue is full. */
  if (key && srv_store_idem_lookup(app->store, key, id, &seq, old_hash)) {
    cJSON_Delete(scene);
    free(resolved);
    if (strcmp(old_hash, hash) != 0) {
      srv_resp_problem(rs, 422, "idempotency-key-reused", "Idempotency-Key reused",
                       "the Idempotency-Key was used with a different body (job %s)", id);
      return;
    }
    snprintf(loc, sizeof loc, "/jobs/%s", id);
    srv_resp_header(rs, "Location", loc);
    status_response(rq, rs, 200, id);
    return;
  }
  if (!srv_jobs_reserve(app->jobs)) {
    cJSON_Delete(scene);
    free(resolved);
    srv_resp_problem(rs, 503, "queue-full", "Queue full",
                     "%d jobs are waiting (max-queue = %ld); retry later",
                     srv_jobs_queue_depth(app->jobs), app->cfg->max_queue);
    srv_resp_header(rs, "Retry-After", "5");
    return;
  }
  /* A study's facts are those of the scene its runs derive from. */
  const cJSON *base = tm_study_scene(scene);
  const cJSON *en = tm_json_at(base, "/engine");
  const cJSON *label = tm_json_at(scene, "/label");
  if (!label) label = tm_json_at(base, "/label");
  const cJSON *fill = tm_json_at(base, "/fill/level");
  srv_new_job nj = {.scene = text,
                    .scene_len = text_len,
                    .engine = en->valuestring,
                    .label = cJSON_IsString(label) ? label->valuestring : NULL,
                    .fill_level = cJSON_IsNumber(fill) ? fill->valuedouble : NAN,
                    .idem_key = key,
                    .body_hash = hash,
                    .kind = tm_study_kind(scene)};
  srv_scene_shape(base, &nj.shape, &nj.shape_name);
  /* The commit is waited for without holding this HTTP thread: the insert
   * joins the writer's next group commit and the connection is suspended
   * until that commit is on disk (post_committed, writer thread), then
   * answered (post_finish, HTTP thread). */
  post_state *ps = calloc(1, sizeof *ps);
  if (!ps) {
    cJSON_Delete(scene);
    free(resolved);
    srv_jobs_release(app->jobs);
    srv_resp_problem(rs, 500, "internal", "Internal error", "out of memory");
    return;
  }
  ps->app = app;
  ps->scene = scene;
  ps->resolved = resolved;
  ps->nj = nj;
  if (key) snprintf(ps->key, sizeof ps->key, "%s", key);
  ps->nj.idem_key = key ? ps->key : NULL;
  memcpy(ps->hash, hash, sizeof hash);
  ps->nj.body_hash = ps->hash;
  ps->d = srv_req_defer(rq, rs, post_finish, post_free, ps);
  if (!ps->d) {
    post_free(ps);
    srv_jobs_release(app->jobs);
    srv_resp_problem(rs, 500, "internal", "Internal error", "out of memory");
    return;
  }
  if (!srv_store_insert_async(app->store, &ps->nj, post_committed, ps)) {
    ps->rc = SRV_INS_ERROR;
    srv_jobs_release(app->jobs);
    srv_defer_resume(ps->d);
  }
}

void srv_route_job_get(srv_req *rq, srv_resp *rs) {
  cJSON *info = srv_store_status(rq->app->store, rq->seg[1], NULL, NULL);
  if (!info) {
    not_found_job(rq, rs);
    return;
  }
  srv_resp_json(rs, 200, info);
}

void srv_route_job_delete(srv_req *rq, srv_resp *rs) {
  int64_t seq = 0;
  char prev[16];
  /* A study's children: the unfinished ones are always dismissed with it;
   * ?children=dismiss dismisses the finished ones too (default: keep). */
  const char *ch = srv_req_query(rq, "children");
  if (ch && strcmp(ch, "keep") != 0 && strcmp(ch, "dismiss") != 0) {
    srv_resp_problem(rs, 400, "bad-parameter", "Invalid query parameter",
                     "children: expected keep (the default) or dismiss");
    return;
  }
  int rc = srv_store_dismiss(rq->app->store, rq->seg[1], &seq, prev);
  if (rc == 0) {
    not_found_job(rq, rs);
    return;
  }
  if (rc < 0) {
    srv_resp_problem(rs, 503, "storage", "Storage unavailable", "the job could not be dismissed");
    return;
  }
  if (strcmp(prev, "accepted") == 0 || strcmp(prev, "running") == 0)
    srv_jobs_cancel(rq->app->jobs, seq);
  cJSON *info = srv_store_status(rq->app->store, rq->seg[1], NULL, NULL);
  /* A study or sweep (it has a kind): its children go with it. */
  if (info && cJSON_GetObjectItemCaseSensitive(info, "kind") &&
      srv_children_dismiss(srv_jobs_children(rq->app->jobs), seq,
                           ch && strcmp(ch, "dismiss") == 0) < 0) {
    cJSON_Delete(info);
    srv_resp_problem(rs, 503, "storage", "Storage unavailable",
                     "the job's children could not be dismissed");
    return;
  }
  srv_sse_status(seq, "dismissed", NAN);
  if (!info) {
    srv_resp_problem(rs, 500, "storage", "Storage error", "the job could not be read back");
    return;
  }
  srv_resp_json(rs, 200, info);
}

/* Finds a job that has results; otherwise answers 404 or 409 and returns 0. */
static int64_t finished_job(srv_req *rq, srv_resp *rs) {
  int64_t seq = 0;
  char state[16];
  cJSON *info = srv_store_status(rq->app->store, rq->seg[1], &seq, state);
  if (!info) {
    not_found_job(rq, rs);
    return 0;
  }
  if (strcmp(state, "successful") == 0) {
    cJSON_Delete(info);
    return seq;
  }
  const cJSON *msg = cJSON_GetObjectItemCaseSensitive(info, "message");
  if (strcmp(state, "dismissed") == 0)
    srv_resp_problem(rs, 404, "no-results", "No results",
                     "job %s was dismissed; it has no results", rq->seg[1]);
  else if (strcmp(state, "failed") == 0)
    srv_resp_problem(rs, 409, "job-failed", "Job failed", "job %s failed: %s", rq->seg[1],
                     cJSON_IsString(msg) ? msg->valuestring : "no reason recorded");
  else
    srv_resp_problem(rs, 409, "not-finished", "Results not ready",
                     "job %s is %s; results exist once it is successful", rq->seg[1], state);
  cJSON_Delete(info);
  return 0;
}

void srv_route_job_results(srv_req *rq, srv_resp *rs) {
  int64_t seq = finished_job(rq, rs);
  if (!seq) return;
  cJSON *series = NULL;
  cJSON *doc = srv_store_result(rq->app->store, seq, &series);
  if (!doc) {
    if (storage_corrupt(rq->app->store, rs)) return;
    /* Dismissed between the two reads. */
    srv_resp_problem(rs, 404, "no-results", "No results", "job %s has no results", rq->seg[1]);
    return;
  }
  srv_result_publish(doc, rq->seg[1], series);
  srv_resp_json(rs, 200, doc);
}

static bool wants_csv(const srv_req *rq, bool *bad) {
  const char *f = srv_req_query(rq, "format");
  *bad = false;
  if (f) {
    if (strcmp(f, "csv") == 0) return true;
    if (strcmp(f, "json") == 0) return false;
    *bad = true;
    return false;
  }
  const char *acc = srv_req_header(rq, "Accept");
  return acc && strstr(acc, "text/csv") && !strstr(acc, "application/json");
}

/* A CSV field (RFC 4180): quoted, with quotes doubled, when it holds a comma,
 * a quote or a line break. */
static void csv_field(srv_buf *b, const char *v) {
  if (!strpbrk(v, ",\"\r\n")) {
    srv_buf_printf(b, "%s", v);
    return;
  }
  srv_buf_printf(b, "\"");
  for (const char *c = v; *c; c++) srv_buf_printf(b, *c == '"' ? "\"\"" : "%c", *c);
  srv_buf_printf(b, "\"");
}

/* Shortest of %.15g / %.17g that reads back as the same double (as cJSON). */
static void fmt_num(double v, char out[32]) {
  snprintf(out, 32, "%.15g", v);
  if (strtod(out, NULL) != v) snprintf(out, 32, "%.17g", v);
}

void srv_route_job_series(srv_req *rq, srv_resp *rs) {
  bool bad;
  bool csv = wants_csv(rq, &bad);
  if (bad) {
    srv_resp_problem(rs, 400, "bad-parameter", "Invalid query parameter",
                     "format: expected csv or json");
    return;
  }
  int64_t seq = finished_job(rq, rs);
  if (!seq) return;
  cJSON *s = srv_store_series(rq->app->store, seq, rq->seg[3]);
  if (!s) {
    if (storage_corrupt(rq->app->store, rs)) return;
    srv_resp_problem(rs, 404, "not-found", "Unknown series",
                     "job %s has no series '%s'; see its results", rq->seg[1], rq->seg[3]);
    return;
  }
  cJSON *pts = cJSON_GetObjectItemCaseSensitive(s, "points");
  if (csv) {
    srv_buf b = {0};
    /* header: the x label and the series name (e.g. revolutions,interface) */
    cJSON *xl = cJSON_GetObjectItemCaseSensitive(s, "x");
    csv_field(&b, cJSON_IsString(xl) && xl->valuestring[0] ? xl->valuestring : "x");
    srv_buf_printf(&b, ",");
    csv_field(&b, rq->seg[3]);
    srv_buf_printf(&b, "\n");
    cJSON *p;
    cJSON_ArrayForEach(p, pts) {
      cJSON *x = cJSON_GetArrayItem(p, 0), *y = cJSON_GetArrayItem(p, 1);
      char xs[32], ys[32];
      fmt_num(cJSON_IsNumber(x) ? x->valuedouble : NAN, xs);
      fmt_num(cJSON_IsNumber(y) ? y->valuedouble : NAN, ys);
      srv_buf_printf(&b, "%s,%s\n", xs, ys);
    }
    cJSON_Delete(s);
    if (b.failed || !b.p) {
      srv_buf_free(&b);
      srv_resp_problem(rs, 500, "internal", "Internal error", "out of memory");
      return;
    }
    srv_resp_bytes(rs, 200, "text/csv; charset=utf-8", b.p, b.len);
    return;
  }
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "name", rq->seg[3]);
  const char *keys[] = {"x", "y"};
  for (int i = 0; i < 2; i++) {
    cJSON *v = cJSON_DetachItemFromObjectCaseSensitive(s, keys[i]);
    cJSON_AddItemToObject(o, keys[i], v ? v : cJSON_CreateNull());
  }
  cJSON *p = cJSON_DetachItemFromObjectCaseSensitive(s, "points");
  cJSON_AddItemToObject(o, "points", p ? p : cJSON_CreateArray());
  /* Anything else the engine put in the series (units, notes) follows. */
  cJSON *rest = s->child;
  while (rest) {
    cJSON *next = rest->next;
    cJSON_AddItemToObject(o, rest->string, cJSON_DetachItemViaPointer(s, rest));
    rest = next;
  }
  cJSON_Delete(s);
  srv_resp_json(rs, 200, o);
}

void srv_route_job_artifact(srv_req *rq, srv_resp *rs) {
  int64_t seq = finished_job(rq, rs);
  if (!seq) return;
  unsigned char *data = NULL;
  size_t n = 0;
  char type[48];
  if (!srv_store_artifact(rq->app->store, seq, rq->seg[3], &data, &n, type)) {
    srv_resp_problem(rs, 404, "not-found", "Unknown artifact", "job %s has no artifact '%s'",
                     rq->seg[1], rq->seg[3]);
    return;
  }
  /* The type string lives in the response's lifetime via a header copy. */
  srv_resp_bytes(rs, 200, NULL, (char *)data, n);
  srv_resp_header(rs, "Content-Type", type);
}

/* ---- GET /jobs ---------------------------------------------------------------- */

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

static bool list_param(void *user, const char *key, const char *val) {
  list_parse *lp = user;
  srv_list_query *q = &lp->q;
  double d;
  long l;
  if (strcmp(key, "state") == 0 || strcmp(key, "status") == 0) return parse_states(lp, key, val);
  if (strcmp(key, "engine") == 0) return *val ? (q->engine = val, true) : fail_param(lp, key, "must not be empty%s", "");
  if (strcmp(key, "shape") == 0) return *val ? (q->shape = val, true) : fail_param(lp, key, "must not be empty%s", "");
  if (strcmp(key, "label") == 0) return (q->label = val, true);
  if (strcmp(key, "kind") == 0)
    return *val ? (q->kind = val, true) : fail_param(lp, key, "must not be empty%s", "");
  if (strcmp(key, "parent") == 0) {
    /* parent=ID: the children of a study; parent=none: jobs that are no
     * study's child. */
    if (strcmp(val, "none") == 0) return (q->top_level = true, true);
    cJSON *info = srv_store_status(lp->store, val, &q->parent_seq, NULL);
    if (!info) return fail_param(lp, key, "there is no job '%s' (or use parent=none)", val);
    cJSON_Delete(info);
    q->has_parent = true;
    return true;
  }
  if (strcmp(key, "fill_min") == 0 || strcmp(key, "fill_max") == 0) {
    if (!srv_parse_double(val, &d)) return fail_param(lp, key, "'%s' is not a number", val);
    if (key[5] == 'm' && key[6] == 'i') {
      q->has_fill_min = true;
      q->fill_min = d;
    } else {
      q->has_fill_max = true;
      q->fill_max = d;
    }
    return true;
  }
  if (strcmp(key, "created_after") == 0 || strcmp(key, "created_before") == 0) {
    int64_t ms;
    if (!srv_parse_rfc3339(val, &ms))
      return fail_param(lp, key, "'%s' is not an RFC 3339 date-time (2026-01-31T12:00:00Z)", val);
    if (key[8] == 'a') {
      q->has_after = true;
      q->after = ms;
    } else {
      q->has_before = true;
      q->before = ms;
    }
    return true;
  }
  if (strcmp(key, "limit") == 0) {
    if (!srv_parse_long(val, &l) || l < 1 || l > 1000)
      return fail_param(lp, key, "'%s' is not an integer in 1..1000", val);
    q->limit = l;
    return true;
  }
  if (strcmp(key, "cursor") == 0) return (lp->cursor = val, true);
  if (strcmp(key, "sort") == 0) {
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
  size_t kl = strlen(key);
  if (kl > 4 && (strcmp(key + kl - 4, "_min") == 0 || strcmp(key + kl - 4, "_max") == 0)) {
    char name[64];
    if (kl - 4 >= sizeof name) return fail_param(lp, key, "unknown query parameter%s", "");
    memcpy(name, key, kl - 4);
    name[kl - 4] = 0;
    if (!srv_store_metric_known(lp->store, name))
      return fail_param(lp, key, "'%s' is not a summary metric of any stored job", name);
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
  return fail_param(lp, key,
                    "unknown query parameter; use state, engine, shape, label, parent, kind, "
                    "fill_min, "
                    "fill_max, created_after, created_before, <metric>_min, <metric>_max, "
                    "sort, limit, cursor%s",
                    "");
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
  cJSON *jobs = srv_store_list(rq->app->store, &lp.q, &more, &last_null, &last_val, &last_seq);
  if (!jobs) {
    srv_resp_problem(rs, 500, "storage", "Storage error", "the listing failed");
    return;
  }
  cJSON *o = cJSON_CreateObject();
  int count = cJSON_GetArraySize(jobs);
  cJSON_AddItemToObject(o, "jobs", jobs);
  if (more) {
    srv_buf b = {0};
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
  cJSON_AddNumberToObject(o, "count", count);
  srv_resp_json(rs, 200, o);
}
