/* The page and its assets (see routes_ui.h). Assets are the files of
 * server/web/ embedded at build time (tm_web_files); nothing is read from
 * disk or fetched at run time. */
#include "routes_ui.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "tumbler/embedded.h"

extern const tm_embedded_file tm_web_files[];
extern const tm_embedded_file tm_example_files[];
extern const tm_embedded_file tm_schema_files[]; /* engine/schema.c reads it too */

static const tm_embedded_file *web_file(const char *name) {
  for (const tm_embedded_file *f = tm_web_files; f->path; f++)
    if (strcmp(f->path, name) == 0) return f;
  return NULL;
}

static const char *type_of(const char *name) {
  const char *dot = strrchr(name, '.');
  if (!dot) return "application/octet-stream";
  if (strcmp(dot, ".html") == 0) return "text/html; charset=utf-8";
  if (strcmp(dot, ".js") == 0) return "text/javascript; charset=utf-8";
  if (strcmp(dot, ".css") == 0) return "text/css; charset=utf-8";
  if (strcmp(dot, ".svg") == 0) return "image/svg+xml";
  if (strcmp(dot, ".json") == 0) return "application/json";
  return "application/octet-stream";
}

bool srv_ui_wants_html(const srv_req *rq) {
  const char *acc = srv_req_header(rq, "Accept");
  if (!acc || !strstr(acc, "text/html")) return false;
  /* "application/json, text/html;q=0.1" still wants JSON first. */
  const char *j = strstr(acc, "application/json");
  return !j || strstr(acc, "text/html") < j;
}

bool srv_ui_public(const srv_req *rq) {
  if (strcmp(rq->method, "GET") != 0) return false;
  if (rq->nseg == 0) return srv_ui_wants_html(rq);
  if (strcmp(rq->seg[0], "ui") == 0) return true;
  return rq->nseg == 1 && strcmp(rq->seg[0], "index.html") != 0 && web_file(rq->seg[0]);
}

static void send_file(srv_resp *rs, const tm_embedded_file *f) {
  size_t n = strlen(f->text);
  char *copy = malloc(n ? n : 1);
  if (!copy) {
    srv_resp_problem(rs, 503, "internal", "Out of memory", "the asset could not be sent");
    return;
  }
  memcpy(copy, f->text, n);
  srv_resp_bytes(rs, 200, type_of(f->path), copy, n);
  /* Assets change with the binary; revalidating is cheap on loopback. */
  srv_resp_header(rs, "Cache-Control", "no-cache");
  srv_resp_header(rs, "X-Content-Type-Options", "nosniff");
}

void srv_route_ui(srv_req *rq, srv_resp *rs) {
  (void)rq;
  const tm_embedded_file *f = web_file("index.html");
  if (!f) {
    srv_resp_problem(rs, 404, "not-found", "Not found", "this build has no web page");
    return;
  }
  send_file(rs, f);
  srv_resp_header(rs, "Vary", "Accept, Origin");
  /* Everything from this origin; inline styles only for the drawn SVG. No
   * frame-ancestors limit: embedding one job's view is a feature. */
  srv_resp_header(rs, "Content-Security-Policy",
                  "default-src 'self'; style-src 'self' 'unsafe-inline'; "
                  "img-src 'self' data: blob:; connect-src *");
}

void srv_route_asset(srv_req *rq, srv_resp *rs) {
  const tm_embedded_file *f = web_file(rq->seg[0]);
  if (!f || strcmp(rq->seg[0], "index.html") == 0) {
    srv_resp_problem(rs, 404, "not-found", "Not found", "no resource at %s", rq->path);
    return;
  }
  send_file(rs, f);
}

/* GET /schema/{file} and /schema/engines/{file}: the embedded JSON Schemas
 * the daemon validates with, so a client (the page's form) reads the same. */
void srv_route_schema(srv_req *rq, srv_resp *rs) {
  char path[160];
  if (rq->nseg == 3)
    snprintf(path, sizeof path, "%s/%s", rq->seg[1], rq->seg[2]);
  else
    snprintf(path, sizeof path, "%s", rq->seg[1]);
  for (const tm_embedded_file *f = tm_schema_files; f->path; f++)
    if (strcmp(f->path, path) == 0) {
      send_file(rs, f);
      rs->ctype = "application/schema+json";
      return;
    }
  srv_resp_problem(rs, 404, "not-found", "Unknown schema", "there is no schema '%s'", path);
}

/* GET /examples: the ready-to-submit scenes of schema/examples (name,
 * engine, label, href); GET /examples/{name}: one scene. */
void srv_route_examples(srv_req *rq, srv_resp *rs) {
  (void)rq;
  cJSON *o = cJSON_CreateObject();
  cJSON *arr = cJSON_AddArrayToObject(o, "examples");
  for (const tm_embedded_file *f = tm_example_files; f->path; f++) {
    cJSON *scene = cJSON_Parse(f->text);
    cJSON *e = cJSON_CreateObject();
    char name[128], href[160];
    snprintf(name, sizeof name, "%.*s", (int)(strlen(f->path) > 5 ? strlen(f->path) - 5 : 0), f->path);
    snprintf(href, sizeof href, "/examples/%s", name);
    cJSON_AddStringToObject(e, "name", name);
    const cJSON *en = cJSON_GetObjectItemCaseSensitive(scene, "engine");
    const cJSON *lb = cJSON_GetObjectItemCaseSensitive(scene, "label");
    cJSON_AddStringToObject(e, "engine", cJSON_IsString(en) ? en->valuestring : "");
    cJSON_AddStringToObject(e, "label", cJSON_IsString(lb) ? lb->valuestring : name);
    cJSON_AddStringToObject(e, "href", href);
    cJSON_AddItemToArray(arr, e);
    cJSON_Delete(scene);
  }
  srv_resp_json(rs, 200, o);
}

void srv_route_example(srv_req *rq, srv_resp *rs) {
  char path[160];
  snprintf(path, sizeof path, "%s.json", rq->seg[1]);
  for (const tm_embedded_file *f = tm_example_files; f->path; f++)
    if (strcmp(f->path, path) == 0) {
      send_file(rs, f);
      rs->ctype = "application/json";
      return;
    }
  srv_resp_problem(rs, 404, "not-found", "Unknown example",
                   "there is no example '%s'; see /examples", rq->seg[1]);
}
