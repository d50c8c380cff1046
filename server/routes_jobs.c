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
  cJSON *info = srv_job_status(rq->app->store, id, NULL, NULL);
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

/* The checks of a POST, in order, filling ps (scene, facts, key, hash) and
 * reserving a queue slot. False when rs holds the answer already: a refusal,
 * or the status of the job an Idempotency-Key replay names. */
static bool post_check(srv_req *rq, srv_resp *rs, post_state *ps) {
  srv_app *app = rq->app;
  if (atomic_load(&app->draining)) {
    srv_resp_problem(rs, 503, "shutting-down", "Shutting down",
                     "the server is draining and accepts no new jobs; retry later");
    srv_resp_header(rs, "Retry-After", "30");
    return false;
  }
  const char *ct = srv_req_header(rq, "Content-Type");
  if (!json_content_type(ct)) {
    srv_resp_problem(rs, 415, "unsupported-media-type", "Unsupported media type",
                     "POST /jobs takes Content-Type: application/json (got %s)",
                     ct ? ct : "none");
    srv_resp_header(rs, "Accept-Post", "application/json");
    return false;
  }
  cJSON *problem = NULL;
  /* a study naming stored jobs gets their data */
  if (srv_study_resolve(app->store, rq->body, rq->body_len, &ps->resolved, &problem) != 0) {
    srv_resp_problem_doc(rs, problem);
    return false;
  }
  const char *text = ps->resolved ? ps->resolved : rq->body;
  size_t text_len = ps->resolved ? strlen(ps->resolved) : rq->body_len;
  ps->scene = srv_scene_load(text, text_len, &app->limits, NULL, &problem);
  if (!ps->scene) {
    srv_resp_problem_doc(rs, problem);
    return false;
  }
  srv_hash128(rq->body, rq->body_len, ps->hash);
  const char *key = srv_req_header(rq, "Idempotency-Key");
  if (key && (!*key || strlen(key) >= sizeof ps->key)) {
    srv_resp_problem(rs, 400, "bad-idempotency-key", "Bad Idempotency-Key",
                     "Idempotency-Key must be 1 to 255 characters");
    return false;
  }
  char id[32], old_hash[40];
  int64_t seq = 0;
  /* A replay is answered even when the queue is full. */
  if (key && srv_store_idem_lookup(app->store, key, id, &seq, old_hash)) {
    if (strcmp(old_hash, ps->hash) != 0) {
      srv_resp_problem(rs, 422, "idempotency-key-reused", "Idempotency-Key reused",
                       "the Idempotency-Key was used with a different body (job %s)", id);
      return false;
    }
    char loc[64];
    snprintf(loc, sizeof loc, "/jobs/%s", id);
    srv_resp_header(rs, "Location", loc);
    status_response(rq, rs, 200, id);
    return false;
  }
  if (!srv_jobs_reserve(app->jobs)) {
    srv_resp_problem(rs, 503, "queue-full", "Queue full",
                     "%d jobs are waiting (max-queue = %ld); retry later",
                     srv_jobs_queue_depth(app->jobs), app->cfg->max_queue);
    srv_resp_header(rs, "Retry-After", "5");
    return false;
  }
  /* A study's facts are those of the scene its runs derive from. */
  const cJSON *base = tm_study_scene(ps->scene);
  const cJSON *label = tm_json_at(ps->scene, "/label");
  if (!label) label = tm_json_at(base, "/label");
  const cJSON *fill = tm_json_at(base, "/fill/level");
  if (key) snprintf(ps->key, sizeof ps->key, "%s", key);
  ps->nj = (srv_new_job){.scene = text,
                         .scene_len = text_len,
                         .engine = tm_json_at(base, "/engine")->valuestring,
                         .label = cJSON_IsString(label) ? label->valuestring : NULL,
                         .fill_level = cJSON_IsNumber(fill) ? fill->valuedouble : NAN,
                         .idem_key = key ? ps->key : NULL,
                         .body_hash = ps->hash,
                         .kind = tm_study_kind(ps->scene)};
  srv_scene_shape(base, &ps->nj.shape, &ps->nj.shape_name);
  return true;
}

/* The commit is waited for without holding this HTTP thread: the insert
 * joins the writer's next group commit and the connection is suspended
 * until that commit is on disk (post_committed, writer thread), then
 * answered (post_finish, HTTP thread). ps is the deferral's from here. */
static void post_commit(srv_req *rq, srv_resp *rs, post_state *ps) {
  ps->app = rq->app;
  ps->d = srv_req_defer(rq, rs, post_finish, post_free, ps);
  if (!ps->d) {
    post_free(ps);
    srv_jobs_release(rq->app->jobs);
    srv_resp_problem(rs, 500, "internal", "Internal error", "out of memory");
  } else if (!srv_store_insert_async(rq->app->store, &ps->nj, post_committed, ps)) {
    ps->rc = SRV_INS_ERROR;
    srv_jobs_release(rq->app->jobs);
    srv_defer_resume(ps->d);
  }
}

void srv_route_jobs_post(srv_req *rq, srv_resp *rs) {
  post_state *ps = calloc(1, sizeof *ps);
  if (!ps)
    srv_resp_problem(rs, 500, "internal", "Internal error", "out of memory");
  else if (!post_check(rq, rs, ps))
    post_free(ps);
  else
    post_commit(rq, rs, ps);
}

void srv_route_job_get(srv_req *rq, srv_resp *rs) {
  cJSON *info = srv_job_status(rq->app->store, rq->seg[1], NULL, NULL);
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
  cJSON *info = srv_job_status(rq->app->store, rq->seg[1], NULL, NULL);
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
  cJSON *info = srv_job_status(rq->app->store, rq->seg[1], &seq, state);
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
    srv_buf b = {.limit = SRV_BUF_MAX};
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
