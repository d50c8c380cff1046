/* Scene -> result, the same for the CLI and the workers (see pipeline.h). */
#include "pipeline.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "problem.h"
#include "tumbler/json.h"
#include "util.h"

/* Appends a JSON pointer token (RFC 6901 escapes ~ and /). */
static void ptr_join(char *out, size_t cap, const char *base, const char *tok) {
  size_t o = (size_t)snprintf(out, cap, "%s/", base);
  for (const char *c = tok; *c && o + 3 < cap; c++) {
    if (*c == '~' || *c == '/') {
      out[o++] = '~';
      out[o++] = *c == '~' ? '0' : '1';
    } else {
      out[o++] = *c;
    }
  }
  if (o < cap) out[o] = 0;
}

/* Finds the first string (or key) holding invalid UTF-8; writes its JSON
 * pointer (keys sanitized) into out and returns true. */
static bool utf8_pointer(const cJSON *node, const char *at, char *out, size_t cap) {
  if (cJSON_IsString(node) && node->valuestring &&
      srv_utf8_invalid_at(node->valuestring, strlen(node->valuestring)) <
          strlen(node->valuestring)) {
    snprintf(out, cap, "%s", at[0] ? at : "/");
    return true;
  }
  int i = 0;
  for (const cJSON *c = node ? node->child : NULL; c; c = c->next, i++) {
    char tok[256], path[512];
    if (cJSON_IsObject(node) && c->string)
      srv_utf8_sanitize(c->string, tok, sizeof tok);
    else
      snprintf(tok, sizeof tok, "%d", i);
    ptr_join(path, sizeof path, at, tok);
    if (c->string && srv_utf8_invalid_at(c->string, strlen(c->string)) < strlen(c->string)) {
      snprintf(out, cap, "%s", path);
      return true;
    }
    if (utf8_pointer(c, path, out, cap)) return true;
  }
  return false;
}

cJSON *srv_scene_load(const char *text, size_t len, const tm_limits *limits,
                      tm_estimate *est, cJSON **problem) {
  *problem = NULL;
  size_t off = 0;
  size_t bad = srv_utf8_invalid_at(text, len);
  cJSON *scene = tm_scene_parse(text, len, &off);
  if (scene && bad < len) {
    /* cJSON copies the bytes as they are: refuse them here, or they would be
     * stored and break every JSON document that echoes them. */
    char ptr[512] = "";
    utf8_pointer(scene, "", ptr, sizeof ptr);
    char detail[700];
    snprintf(detail, sizeof detail, "invalid UTF-8 at byte offset %zu%s%s", bad,
             ptr[0] ? " in " : "", ptr);
    *problem = srv_problem_new(400, "invalid-utf8", "Invalid UTF-8", detail);
    if (*problem) {
      cJSON_AddNumberToObject(*problem, "offset", (double)bad);
      if (ptr[0]) cJSON_AddStringToObject(*problem, "pointer", ptr);
    }
    cJSON_Delete(scene);
    return NULL;
  }
  if (!scene) {
    char detail[200];
    if (off + 6 <= len && memcmp(text + off, "\\u0000", 6) == 0)
      snprintf(detail, sizeof detail,
               "the escape \\u0000 at byte offset %zu: text fields cannot contain NUL "
               "characters (and outside a string it is not JSON)", off);
    else
      snprintf(detail, sizeof detail, "the body is not valid JSON (error at byte offset %zu)",
               off);
    *problem = srv_problem_new(400, "malformed-json", "Malformed JSON", detail);
    if (*problem) cJSON_AddNumberToObject(*problem, "offset", (double)off);
    return NULL;
  }
  tm_errors errs = {0};
  tm_estimate e = {0};
  tm_status st = tm_scene_check(scene, limits, &e, &errs);
  if (st != TM_OK) {
    if (errs.count == 0) tm_errors_add(&errs, "", "%s", tm_status_message(st));
    *problem = srv_problem_from_check(st, &errs);
    tm_errors_free(&errs);
    cJSON_Delete(scene);
    return NULL;
  }
  tm_errors_free(&errs);
  if (est) *est = e;
  return scene;
}

tm_status srv_scene_run(const cJSON *scene, const tm_run_opts *opts,
                        tm_result *res, tm_errors *errs) {
  return tm_run(scene, opts, res, errs);
}

cJSON *srv_result_take_series(cJSON *doc) {
  cJSON *s = cJSON_DetachItemFromObjectCaseSensitive(doc, "series");
  return s ? s : cJSON_CreateObject();
}

void srv_result_publish(cJSON *doc, const char *job_id, cJSON *series) {
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "job");
  /* "job" first, as in DESIGN.md, so a reader sees it at once. */
  cJSON *job = job_id ? cJSON_CreateString(job_id) : cJSON_CreateNull();
  if (job) {
    cJSON *first = doc->child;
    if (first)
      cJSON_InsertItemInArray(doc, 0, job);
    else
      cJSON_AddItemToObject(doc, "job", job);
    if (job->string == NULL) job->string = strdup("job");
  }
  cJSON *arts = cJSON_GetObjectItemCaseSensitive(doc, "artifacts");
  cJSON *a;
  if (job_id) {
    cJSON_ArrayForEach(a, arts) {
      const cJSON *n = cJSON_GetObjectItemCaseSensitive(a, "name");
      if (!cJSON_IsString(n)) continue;
      char href[256];
      snprintf(href, sizeof href, "/jobs/%s/artifacts/%s", job_id, n->valuestring);
      cJSON_DeleteItemFromObjectCaseSensitive(a, "href");
      cJSON_AddStringToObject(a, "href", href);
    }
  }
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "series");
  if (series) cJSON_AddItemToObject(doc, "series", series);
}

char *srv_errors_text(tm_status st, const tm_errors *errs) {
  srv_buf b = {.limit = 4000};
  srv_buf_printf(&b, "%s", tm_status_message(st));
  for (size_t i = 0; errs && i < errs->count && !b.failed; i++)
    srv_buf_printf(&b, "%s%s%s%s", i ? "; " : ": ", errs->items[i].pointer,
                   errs->items[i].pointer[0] ? " " : "", errs->items[i].detail);
  if (!b.p) return strdup(tm_status_message(st));
  return b.p;
}

void srv_scene_shape(const cJSON *scene, const char **shape, const char **name) {
  static const char *const names[] = {NULL,       NULL,       NULL,      "triangle",
                                      "square",   "pentagon", "hexagon", "heptagon",
                                      "octagon",  "nonagon",  "decagon", "hendecagon",
                                      "dodecagon"};
  *shape = NULL;
  *name = NULL;
  const cJSON *s = tm_json_at(scene, "/container/shape");
  if (!cJSON_IsString(s)) return;
  *shape = s->valuestring;
  if (strcmp(s->valuestring, "regular_polygon") == 0) {
    const cJSON *n = tm_json_at(scene, "/container/sides");
    if (cJSON_IsNumber(n) && n->valuedouble >= 3 && n->valuedouble <= 12)
      *name = names[(int)n->valuedouble];
  }
}

bool srv_result_rows_make(srv_result_rows *r, tm_result *res, bool index_fill) {
  *r = (srv_result_rows){0};
  r->series = srv_result_take_series(res->doc);
  size_t n = (size_t)cJSON_GetArraySize(r->series), k = 0;
  r->rows = calloc(n ? n : 1, sizeof *r->rows);
  cJSON *one;
  cJSON_ArrayForEach(one, r->series) {
    if (!r->rows || k >= n) break;
    r->rows[k].name = one->string;
    r->rows[k].data = cJSON_PrintUnformatted(one);
    if (r->rows[k].data) k++;
  }
  const cJSON *sum = cJSON_GetObjectItemCaseSensitive(res->doc, "summary");
  r->summary = sum ? cJSON_PrintUnformatted(sum) : strdup("{}");
  r->doc = cJSON_PrintUnformatted(res->doc);
  const cJSON *fl = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(res->doc, "fill"), "level");
  r->out = (srv_job_output){.summary = r->summary,
                            .doc = r->doc,
                            .fill_level = index_fill && cJSON_IsNumber(fl) ? fl->valuedouble : NAN,
                            .series = r->rows,
                            .n_series = k,
                            .artifacts = res->artifacts,
                            .n_artifacts = res->n_artifacts};
  return r->rows && r->summary && r->doc;
}

void srv_result_rows_free(srv_result_rows *r) {
  for (size_t i = 0; r->rows && i < r->out.n_series; i++) free(r->rows[i].data);
  free(r->rows);
  free(r->summary);
  free(r->doc);
  cJSON_Delete(r->series);
  *r = (srv_result_rows){0};
}
