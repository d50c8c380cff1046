/* Status info (status.h): the representation of a job row, with links. */
#include "status.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "util.h"

static void add_time_ms(cJSON *o, const char *key, int64_t ms) {
  if (ms < 0) {
    cJSON_AddNullToObject(o, key);
    return;
  }
  char t[40];
  srv_rfc3339(ms, t, sizeof t);
  cJSON_AddStringToObject(o, key, t);
}

static void add_link(cJSON *links, const char *rel, const char *fmt, const char *id) {
  cJSON *l = links ? cJSON_CreateObject() : NULL;
  if (!l) return;
  char href[96];
  snprintf(href, sizeof href, fmt, id);
  cJSON_AddStringToObject(l, "rel", rel);
  cJSON_AddStringToObject(l, "href", href);
  cJSON_AddStringToObject(l, "type", "application/json");
  cJSON_AddItemToArray(links, l);
}

cJSON *srv_status_info(const char *id, const char *engine, const char *label,
                       const char *state, double progress, int64_t created_ms,
                       int64_t started_ms, int64_t finished_ms, int attempts,
                       const char *message) {
  cJSON *o = cJSON_CreateObject();
  if (!o) return NULL;
  cJSON_AddStringToObject(o, "jobID", id);
  cJSON_AddStringToObject(o, "id", id);
  cJSON_AddStringToObject(o, "status", state);
  cJSON_AddStringToObject(o, "engine", engine);
  if (label)
    cJSON_AddStringToObject(o, "label", label);
  else
    cJSON_AddNullToObject(o, "label");
  cJSON_AddNumberToObject(o, "progress", round(progress * 10) / 10);
  add_time_ms(o, "created", created_ms);
  add_time_ms(o, "started", started_ms);
  add_time_ms(o, "finished", finished_ms);
  cJSON_AddNumberToObject(o, "attempts", attempts);
  if (message)
    cJSON_AddStringToObject(o, "message", message);
  else
    cJSON_AddNullToObject(o, "message");
  cJSON *links = cJSON_AddArrayToObject(o, "links");
  add_link(links, "self", "/jobs/%s", id);
  add_link(links, "results", "/jobs/%s/results", id);
  return o;
}

cJSON *srv_status_json(const srv_job_row *r, bool with_summary) {
  cJSON *o = srv_status_info(r->id, r->engine, r->label, r->state, r->progress, r->created_ms,
                             r->started_ms, r->finished_ms, r->attempts, r->message);
  if (!o) return NULL;
  if (with_summary && r->summary) {
    cJSON *sum = cJSON_Parse(r->summary);
    if (sum) cJSON_AddItemToObject(o, "summary", sum);
  }
  if (r->has_parent) {
    cJSON_AddStringToObject(o, "parent", r->parent);
    cJSON_AddNumberToObject(o, "child_index", r->child_index);
  } else {
    cJSON_AddNullToObject(o, "parent");
  }
  if (r->kind[0]) {
    cJSON_AddStringToObject(o, "kind", r->kind);
    add_link(cJSON_GetObjectItemCaseSensitive(o, "links"), "children", "/jobs?parent=%s", r->id);
  }
  return o;
}

cJSON *srv_job_status(srv_store *s, const char *id, int64_t *seq, char state[16]) {
  srv_job_row r;
  if (!srv_store_job(s, id, &r)) return NULL;
  cJSON *o = srv_status_json(&r, false);
  if (o && seq) *seq = r.seq;
  if (o && state) snprintf(state, 16, "%s", r.state);
  srv_job_row_free(&r);
  return o;
}
