/* The route table and the service-level resources: /, /engines, /health,
 * /metrics. */
#include "routes.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "metrics.h"
#include "problem.h"
#include "routes_ui.h"
#include "sse.h"
#include "util.h"

const srv_route srv_routes[] = {
    {"GET", "/", srv_route_root},
    {"GET", "/engines", srv_route_engines},
    {"GET", "/engines/{}", srv_route_engine},
    {"GET", "/jobs", srv_route_jobs_list},
    {"POST", "/jobs", srv_route_jobs_post},
    {"GET", "/jobs/{}", srv_route_job_get},
    {"DELETE", "/jobs/{}", srv_route_job_delete},
    {"GET", "/jobs/{}/results", srv_route_job_results},
    {"GET", "/jobs/{}/series/{}", srv_route_job_series},
    {"GET", "/jobs/{}/artifacts/{}", srv_route_job_artifact},
    {"GET", "/jobs/{}/events", srv_route_job_events},
    {"GET", "/jobs/{}/plots/{}", srv_route_job_plot},
    {"GET", "/schema/{}", srv_route_schema},
    {"GET", "/schema/engines/{}", srv_route_schema},
    {"GET", "/examples", srv_route_examples},
    {"GET", "/examples/{}", srv_route_example},
    {"GET", "/ui", srv_route_ui},
    {"GET", "/ui/{}", srv_route_ui},
    {"GET", "/ui/jobs/{}", srv_route_ui},
    {"GET", "/app.js", srv_route_asset},
    {"GET", "/client.js", srv_route_asset},
    {"GET", "/style.css", srv_route_asset},
    {"GET", "/health", srv_route_health},
    {"GET", "/metrics", srv_route_metrics},
    {NULL, NULL, NULL},
};

static void add_link(cJSON *arr, const char *rel, const char *href, const char *type,
                     const char *title) {
  cJSON *l = cJSON_CreateObject();
  cJSON_AddStringToObject(l, "rel", rel);
  cJSON_AddStringToObject(l, "href", href);
  cJSON_AddStringToObject(l, "type", type);
  if (title) cJSON_AddStringToObject(l, "title", title);
  cJSON_AddItemToArray(arr, l);
}

void srv_route_root(srv_req *rq, srv_resp *rs) {
  if (srv_ui_wants_html(rq)) { /* a browser: the page (routes_ui.c) */
    srv_route_ui(rq, rs);
    return;
  }
  srv_resp_header(rs, "Vary", "Accept, Origin");
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "title", "Tumbler");
  cJSON_AddStringToObject(o, "description",
                          "Simulations of granular mixing in slowly rotated containers");
  cJSON_AddStringToObject(o, "version", tm_version());
  cJSON *links = cJSON_AddArrayToObject(o, "links");
  add_link(links, "self", "/", "application/json", "this document");
  add_link(links, "engines", "/engines", "application/json", "engines and what they accept");
  add_link(links, "jobs", "/jobs", "application/json", "submit (POST) and list jobs");
  add_link(links, "health", "/health", "application/json", "liveness and queue");
  add_link(links, "metrics", "/metrics", "text/plain", "Prometheus metrics");
  add_link(links, "app", "/", "text/html", "the web page (ask for text/html)");
  add_link(links, "client", "/client.js", "text/javascript", "ES module client of this API");
  srv_resp_json(rs, 200, o);
}

static cJSON *engine_entry(const tm_engine_ops *e) {
  cJSON *o = cJSON_CreateObject();
  char href[128];
  snprintf(href, sizeof href, "/engines/%s", e->name);
  cJSON_AddStringToObject(o, "name", e->name);
  cJSON_AddStringToObject(o, "title", e->title ? e->title : e->name);
  cJSON_AddStringToObject(o, "href", href);
  return o;
}

void srv_route_engines(srv_req *rq, srv_resp *rs) {
  (void)rq;
  cJSON *o = cJSON_CreateObject();
  cJSON *arr = cJSON_AddArrayToObject(o, "engines");
  for (const tm_engine_ops *const *e = tm_engines(); *e; e++)
    cJSON_AddItemToArray(arr, engine_entry(*e));
  srv_resp_json(rs, 200, o);
}

void srv_route_engine(srv_req *rq, srv_resp *rs) {
  const tm_engine_ops *e = tm_engine_find(rq->seg[1]);
  if (!e) {
    srv_resp_problem(rs, 404, "not-found", "Unknown engine", "there is no engine '%s'; see /engines",
                     rq->seg[1]);
    return;
  }
  cJSON *o = engine_entry(e);
  /* The engine's own description (schema, outputs, containers, defaults,
   * limits) follows name/title/href at the top level. */
  cJSON *d = e->describe ? e->describe() : NULL;
  while (d && d->child) {
    cJSON *item = cJSON_DetachItemViaPointer(d, d->child);
    if (cJSON_GetObjectItemCaseSensitive(o, item->string))
      cJSON_Delete(item);
    else
      cJSON_AddItemToObject(o, item->string, item);
  }
  cJSON_Delete(d);
  srv_resp_json(rs, 200, o);
}

void srv_route_health(srv_req *rq, srv_resp *rs) {
  srv_app *app = rq->app;
  char why[256];
  const char *fault = srv_store_fault(app->store, why, sizeof why);
  /* Storage faults make the daemon unhealthy (503, a problem document with
   * the usual fields besides) so that a balancer or a probe sees them: a
   * corrupt file (sticky) or failing writes (disk full; clears with the next
   * commit that succeeds). */
  cJSON *o = fault ? srv_problem_new(503, "storage-unhealthy", "Storage failing", why)
                   : cJSON_CreateObject();
  if (!fault) cJSON_AddStringToObject(o, "status", atomic_load(&app->draining) ? "draining" : "ok");
  cJSON_AddStringToObject(o, "storage", fault ? why : "ok");
  cJSON_AddNumberToObject(o, "slow_requests_dropped", (double)srv_http_slow_dropped());
  cJSON_AddNumberToObject(o, "queue_depth", srv_jobs_queue_depth(app->jobs));
  cJSON_AddNumberToObject(o, "busy_workers", srv_jobs_busy(app->jobs));
  cJSON_AddNumberToObject(o, "workers", srv_jobs_workers(app->jobs));
  srv_executor *x = srv_jobs_executor(app->jobs);
  cJSON_AddStringToObject(o, "executor", x ? x->ops->name : "local");
  if (x) x->ops->health(x, o);
  if (fault)
    srv_resp_problem_doc(rs, o);
  else
    srv_resp_json(rs, 200, o);
}

void srv_route_metrics(srv_req *rq, srv_resp *rs) {
  srv_app *app = rq->app;
  srv_buf b = {.limit = 1 << 20};
  static const char *const states[5] = {"accepted", "running", "successful", "failed",
                                        "dismissed"};
  long counts[5];
  srv_store_count_states(app->store, counts);
  srv_buf_printf(&b, "# HELP tumbler_jobs Jobs in the store, by state.\n"
                     "# TYPE tumbler_jobs gauge\n");
  for (int i = 0; i < 5; i++)
    srv_buf_printf(&b, "tumbler_jobs{state=\"%s\"} %ld\n", states[i], counts[i]);
  srv_buf_printf(&b, "# HELP tumbler_queue_depth Jobs waiting for a worker.\n"
                     "# TYPE tumbler_queue_depth gauge\ntumbler_queue_depth %d\n",
                 srv_jobs_queue_depth(app->jobs));
  srv_buf_printf(&b, "# HELP tumbler_busy_workers Workers running a job.\n"
                     "# TYPE tumbler_busy_workers gauge\ntumbler_busy_workers %d\n",
                 srv_jobs_busy(app->jobs));
  srv_buf_printf(&b, "# HELP tumbler_event_watchers Open /jobs/{id}/events streams.\n"
                     "# TYPE tumbler_event_watchers gauge\ntumbler_event_watchers %d\n",
                 srv_sse_watchers());
  srv_executor *x = srv_jobs_executor(app->jobs);
  srv_buf_printf(&b, "# HELP tumbler_executor Where jobs run (the label).\n"
                     "# TYPE tumbler_executor gauge\ntumbler_executor{executor=\"%s\"} 1\n",
                 x ? x->ops->name : "local");
  if (x) x->ops->metrics(x, &b);
  srv_metrics_render(&b);
  if (b.failed || !b.p) {
    srv_buf_free(&b);
    srv_resp_problem(rs, 500, "internal", "Internal error", "metrics too large");
    return;
  }
  srv_resp_bytes(rs, 200, "text/plain; version=0.0.4; charset=utf-8", b.p, b.len);
}
