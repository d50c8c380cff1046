/* The HTTP layer on libmicrohttpd: a thread pool of HTTP threads, request
 * bodies collected under a hard cap (413), one dispatcher that applies the
 * generic rules once (CORS, bearer auth, route lookup, 404/405 with Allow,
 * request counting) before calling a route handler, and helpers that build
 * JSON, problem+json and plain responses. */
#ifndef SRV_HTTP_H
#define SRV_HTTP_H

#include <cjson/cJSON.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>

#include "config.h"
#include "jobs.h"
#include "status.h"
#include "store.h"
#include "tumbler/engine.h"

typedef struct {
  const srv_config *cfg;
  srv_store *store;
  srv_jobs *jobs;
  tm_limits limits;
  char **tokens; /* bearer tokens; NULL/0 = authentication off */
  int *token_scopes; /* SRV_SCOPE_* per token (NULL: all are SRV_SCOPE_ALL) */
  size_t n_tokens;
  atomic_bool draining; /* SIGTERM received: POST /jobs answers 503 */
} srv_app;

/* Token scopes (token file: "TOKEN [read|submit|all]"), ordered by power:
 * read = GET/HEAD, submit = read + POST, all = every method. */
enum { SRV_SCOPE_READ = 0, SRV_SCOPE_SUBMIT = 1, SRV_SCOPE_ALL = 2 };
const char *srv_scope_name(int scope);

#define SRV_MAX_SEGS 8
#define SRV_MAX_HDRS 8

typedef struct {
  srv_app *app;
  void *conn; /* struct MHD_Connection */
  const char *method; /* "GET", ...; HEAD is dispatched as GET */
  const char *path;
  const char *seg[SRV_MAX_SEGS]; /* path segments, "jobs", "ID", ... */
  int nseg;
  const char *body;
  size_t body_len;
  void *priv; /* http.c's per-request state */
} srv_req;

typedef struct {
  int status;
  char *body; /* malloc'd */
  size_t len;
  const char *ctype;
  char hname[SRV_MAX_HDRS][32];
  char hval[SRV_MAX_HDRS][512];
  int nhdr;
  void *raw; /* a prepared struct MHD_Response * (event streams, sse.c); sent
              * instead of body, with ctype and the headers above */
} srv_resp;

/* Request header / query parameter (case-insensitive name), NULL if absent. */
const char *srv_req_header(const srv_req *rq, const char *name);
const char *srv_req_query(const srv_req *rq, const char *name);
/* Calls fn for every query parameter; stops and returns false when fn does. */
bool srv_req_each_query(const srv_req *rq,
                        bool (*fn)(void *user, const char *key, const char *val),
                        void *user);

/* Responses. Each replaces the body; json and problem take ownership of doc. */
void srv_resp_json(srv_resp *rs, int status, cJSON *doc);
void srv_resp_problem_doc(srv_resp *rs, cJSON *problem);
void srv_resp_problem(srv_resp *rs, int status, const char *slug, const char *title,
                      const char *fmt, ...) __attribute__((format(printf, 5, 6)));
void srv_resp_bytes(srv_resp *rs, int status, const char *ctype, char *body,
                    size_t len);
void srv_resp_header(srv_resp *rs, const char *name, const char *value);

/* Deferred answers. A handler that must wait for something slow that is not
 * CPU work (POST /jobs waits for the group commit) calls srv_req_defer
 * instead of answering: the connection is suspended and the HTTP thread goes
 * on serving other connections. Later any thread calls srv_defer_resume(d)
 * exactly once; then finish(rq, rs, state) runs on an HTTP thread and builds
 * the answer in rs (which keeps the headers set before the defer). free_state
 * (may be NULL) frees state afterwards — also when the client went away and
 * finish never ran. Call srv_req_defer at most once, from the handler. */
typedef struct srv_defer srv_defer;
typedef void (*srv_defer_finish)(srv_req *rq, srv_resp *rs, void *state);
srv_defer *srv_req_defer(srv_req *rq, srv_resp *rs, srv_defer_finish finish,
                         void (*free_state)(void *state), void *state);
void srv_defer_resume(srv_defer *d);

/* Binds and listens on an ADDR:PORT spec (port 0 picks one): returns the
 * socket and the bound port, or -1 with a message in err. Done before the
 * store is opened, so that a daemon that cannot listen changes nothing. */
int srv_http_listen(const char *spec, int *port, char *err, size_t errlen);
/* Serves the listening socket fd (taken over, closed on failure) with a pool
 * of cfg->http_threads. Returns the daemon (struct MHD_Daemon *) or NULL with
 * a message in err. */
void *srv_http_start(srv_app *app, int fd, char *err, size_t errlen);
void srv_http_stop(void *daemon);
/* Connections dropped so far for missing the --request-timeout deadline. */
long srv_http_slow_dropped(void);

#endif
