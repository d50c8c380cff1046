/* libmicrohttpd glue and the dispatcher (see http.h). Every request walks the
 * same steps: collect the body under max-body, split the path, answer CORS
 * preflights, check the bearer token, find the route (404 / 405 + Allow),
 * run the handler, add CORS headers, count the status, queue the response. */
#include "http.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "metrics.h"
#include "problem.h"
#include "routes.h"
#include "routes_ui.h"
#include "sse.h"
#include "util.h"

struct srv_defer {
  struct MHD_Connection *conn;
  srv_req rq; /* as the handler saw it (its pointers live in req_ctx / MHD) */
  srv_resp rs;
  srv_defer_finish finish;
  void (*free_state)(void *);
  void *state;
};

typedef struct {
  srv_buf body;
  bool too_big;
  const char *bad_framing; /* why the message framing is refused (400) */
  bool responded;
  srv_defer *defer; /* set while a deferred answer is pending */
  char path[2048];
} req_ctx;

/* The whole-request deadline (slow loris). libmicrohttpd's timeout counts
 * idle time only, so a client sending a byte a second holds a connection for
 * ever. Every connection is listed here from accept; a request must be in
 * (head and body) within --request-timeout seconds of the end of the previous
 * one (or of the accept). A reaper thread shuts down the socket of a late
 * one; libmicrohttpd then closes it as it would a dropped client. */
typedef struct conn_slot {
  int fd;
  double since;         /* start of the current request's clock */
  bool waiting;         /* head or body still arriving */
  struct conn_slot *prev, *next;
} conn_slot;

static struct {
  pthread_mutex_t mu;
  pthread_cond_t cv;
  conn_slot *head;
  pthread_t reaper;
  bool started, stop;
  double limit;
  atomic_long dropped;
} slow = {.mu = PTHREAD_MUTEX_INITIALIZER, .cv = PTHREAD_COND_INITIALIZER};

static void on_connection(void *cls, struct MHD_Connection *c, void **socket_context,
                          enum MHD_ConnectionNotificationCode code) {
  (void)cls;
  if (code == MHD_CONNECTION_NOTIFY_STARTED) {
    conn_slot *e = calloc(1, sizeof *e);
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    if (!e || !ci) {
      free(e);
      *socket_context = NULL;
      return;
    }
    e->fd = ci->connect_fd;
    e->since = srv_mono();
    e->waiting = true;
    pthread_mutex_lock(&slow.mu);
    e->next = slow.head;
    if (slow.head) slow.head->prev = e;
    slow.head = e;
    pthread_mutex_unlock(&slow.mu);
    *socket_context = e;
  } else if (code == MHD_CONNECTION_NOTIFY_CLOSED) {
    conn_slot *e = *socket_context;
    if (!e) return;
    pthread_mutex_lock(&slow.mu);
    if (e->prev) e->prev->next = e->next; else slow.head = e->next;
    if (e->next) e->next->prev = e->prev;
    pthread_mutex_unlock(&slow.mu);
    free(e);
    *socket_context = NULL;
  }
}

/* Marks the connection's request as complete (waiting = false: the handler
 * runs, the response goes out under the idle timeout) or restarts its clock
 * for the next request on a kept-alive connection. */
static void conn_mark(struct MHD_Connection *c, bool waiting) {
  const union MHD_ConnectionInfo *ci =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
  conn_slot *e = ci ? ci->socket_context : NULL;
  if (!e) return;
  pthread_mutex_lock(&slow.mu);
  e->waiting = waiting;
  e->since = srv_mono();
  pthread_mutex_unlock(&slow.mu);
}

static void *reaper_main(void *arg) {
  (void)arg;
  pthread_setname_np(pthread_self(), "tm-reaper");
  pthread_mutex_lock(&slow.mu);
  while (!slow.stop) {
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_nsec += 200 * 1000000L;
    if (until.tv_nsec >= 1000000000L) {
      until.tv_sec++;
      until.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&slow.cv, &slow.mu, &until);
    double now = srv_mono();
    for (conn_slot *e = slow.head; e; e = e->next)
      if (e->waiting && now - e->since > slow.limit && e->fd >= 0) {
        /* The descriptor stays open (libmicrohttpd owns it); reads and
         * writes on it now fail, and the connection is closed. */
        shutdown(e->fd, SHUT_RDWR);
        e->waiting = false;
        atomic_fetch_add(&slow.dropped, 1);
      }
  }
  pthread_mutex_unlock(&slow.mu);
  return NULL;
}

long srv_http_slow_dropped(void) { return atomic_load(&slow.dropped); }

/* Connections suspended and not yet resumed: srv_http_stop waits for them,
 * because libmicrohttpd must not be stopped with suspended connections. */
static atomic_int n_suspended;

srv_defer *srv_req_defer(srv_req *rq, srv_resp *rs, srv_defer_finish finish,
                         void (*free_state)(void *state), void *state) {
  req_ctx *ctx = rq->priv;
  srv_defer *d = calloc(1, sizeof *d);
  if (!d) return NULL;
  d->conn = rq->conn;
  d->rq = *rq;
  d->rs = *rs; /* headers (CORS) so far; the body is set by finish */
  d->rs.body = NULL;
  d->finish = finish;
  d->free_state = free_state;
  d->state = state;
  ctx->defer = d;
  atomic_fetch_add(&n_suspended, 1);
  /* Before the handler hands d to another thread, so that a resume can never
   * come before the suspend. The suspension takes effect when the access
   * handler returns. */
  MHD_suspend_connection(d->conn);
  return d;
}

void srv_defer_resume(srv_defer *d) {
  struct MHD_Connection *c = d->conn;
  /* d belongs to the HTTP thread from here on: touch only c. */
  MHD_resume_connection(c);
  atomic_fetch_sub(&n_suspended, 1);
}

static void defer_free(srv_defer *d) {
  if (!d) return;
  if (d->free_state) d->free_state(d->state);
  free(d->rs.body);
  free(d);
}

const char *srv_req_header(const srv_req *rq, const char *name) {
  return MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, name);
}

const char *srv_req_query(const srv_req *rq, const char *name) {
  return MHD_lookup_connection_value(rq->conn, MHD_GET_ARGUMENT_KIND, name);
}

typedef struct {
  bool (*fn)(void *, const char *, const char *);
  void *user;
  bool ok;
} each_ctx;

static enum MHD_Result each_cb(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *value) {
  (void)kind;
  each_ctx *e = cls;
  if (!e->fn(e->user, key, value ? value : "")) {
    e->ok = false;
    return MHD_NO;
  }
  return MHD_YES;
}

bool srv_req_each_query(const srv_req *rq,
                        bool (*fn)(void *user, const char *key, const char *val),
                        void *user) {
  each_ctx e = {fn, user, true};
  MHD_get_connection_values(rq->conn, MHD_GET_ARGUMENT_KIND, each_cb, &e);
  return e.ok;
}

void srv_resp_bytes(srv_resp *rs, int status, const char *ctype, char *body,
                    size_t len) {
  free(rs->body);
  rs->status = status;
  rs->ctype = ctype;
  rs->body = body;
  rs->len = body ? len : 0;
}

void srv_resp_json(srv_resp *rs, int status, cJSON *doc) {
  char *txt = doc ? cJSON_PrintUnformatted(doc) : NULL;
  cJSON_Delete(doc);
  if (!txt) {
    srv_resp_bytes(rs, 500, "application/problem+json",
                   strdup("{\"type\":\"" SRV_PROBLEM_BASE "internal\",\"title\":\"Internal "
                          "error\",\"status\":500,\"detail\":\"out of memory\"}"),
                   0);
    rs->len = rs->body ? strlen(rs->body) : 0;
    return;
  }
  srv_resp_bytes(rs, status, "application/json", txt, strlen(txt));
}

/* Replaces *text (cJSON-allocated) by its sanitized copy if it is not UTF-8. */
static void utf8_fix(char **text) {
  size_t n = *text ? strlen(*text) : 0;
  if (!*text || srv_utf8_invalid_at(*text, n) == n) return;
  size_t cap = 3 * n + 5;
  char *clean = cJSON_malloc(cap);
  if (!clean) return;
  srv_utf8_sanitize(*text, clean, cap);
  cJSON_free(*text);
  *text = clean;
}

/* Problem documents echo what the client sent (parameter names, values):
 * every string and key of one is made valid UTF-8 before it is sent. */
static void utf8_fix_tree(cJSON *node) {
  for (cJSON *c = node; c; c = c->next) {
    if (c->string && !(c->type & cJSON_StringIsConst)) utf8_fix(&c->string);
    if (cJSON_IsString(c) && !(c->type & cJSON_IsReference)) utf8_fix(&c->valuestring);
    if (c->child) utf8_fix_tree(c->child);
  }
}

void srv_resp_problem_doc(srv_resp *rs, cJSON *problem) {
  if (problem) utf8_fix_tree(problem->child);
  const cJSON *s = cJSON_GetObjectItemCaseSensitive(problem, "status");
  int status = cJSON_IsNumber(s) ? (int)s->valuedouble : 500;
  srv_resp_json(rs, status, problem);
  if (rs->status == status) rs->ctype = "application/problem+json";
}

void srv_resp_problem(srv_resp *rs, int status, const char *slug, const char *title,
                      const char *fmt, ...) {
  char detail[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(detail, sizeof detail, fmt, ap);
  va_end(ap);
  /* Details echo paths and parameters: keep the document valid UTF-8. */
  char clean[1024];
  srv_utf8_sanitize(detail, clean, sizeof clean);
  srv_resp_problem_doc(rs, srv_problem_new(status, slug, title, clean));
}

void srv_resp_header(srv_resp *rs, const char *name, const char *value) {
  for (int i = 0; i < rs->nhdr; i++)
    if (strcasecmp(rs->hname[i], name) == 0) {
      snprintf(rs->hval[i], sizeof rs->hval[i], "%s", value);
      return;
    }
  if (rs->nhdr == SRV_MAX_HDRS) return;
  snprintf(rs->hname[rs->nhdr], sizeof rs->hname[0], "%s", name);
  snprintf(rs->hval[rs->nhdr], sizeof rs->hval[0], "%s", value);
  rs->nhdr++;
}

/* ---- dispatch --------------------------------------------------------------- */

static int split_path(char *path, const char **seg) {
  int n = 0;
  char *p = path;
  while (*p == '/') p++;
  while (*p) {
    if (n == SRV_MAX_SEGS) return -1;
    seg[n++] = p;
    char *slash = strchr(p, '/');
    if (!slash) break;
    *slash = 0;
    p = slash + 1;
    /* "/jobs/" is "/jobs"; an empty inner segment is not a route. */
    if (*p == '/') return -1;
  }
  return n;
}

static bool pattern_match(const char *pat, const char *const *seg, int nseg) {
  int i = 0;
  const char *p = pat;
  while (*p == '/') p++;
  while (*p) {
    const char *end = strchr(p, '/');
    size_t len = end ? (size_t)(end - p) : strlen(p);
    if (i >= nseg) return false;
    if (!(len == 2 && p[0] == '{' && p[1] == '}') &&
        (strlen(seg[i]) != len || strncmp(seg[i], p, len) != 0))
      return false;
    i++;
    p += len;
    while (*p == '/') p++;
  }
  return i == nseg;
}

/* Methods allowed on the path ("GET, HEAD, OPTIONS"); returns the count. */
static int allowed_methods(const char *const *seg, int nseg, char *out, size_t cap) {
  int n = 0;
  size_t k = 0;
  out[0] = 0;
  for (const srv_route *r = srv_routes; r->method; r++) {
    if (!pattern_match(r->pattern, seg, nseg)) continue;
    k += (size_t)snprintf(out + k, cap - k, "%s%s", n ? ", " : "", r->method);
    if (strcmp(r->method, "GET") == 0)
      k += (size_t)snprintf(out + k, cap - k, ", HEAD");
    n++;
  }
  if (n) snprintf(out + k, cap - k, ", OPTIONS");
  return n;
}

static const char *cors_allow(const srv_app *app, const char *origin) {
  if (!origin) return NULL;
  for (int i = 0; i < app->cfg->n_cors; i++) {
    if (strcmp(app->cfg->cors[i], "*") == 0) return "*";
    if (strcasecmp(app->cfg->cors[i], origin) == 0) return origin;
  }
  return NULL;
}

/* The scope of the presented token (SRV_SCOPE_*), or -1 when it is missing
 * or unknown; SRV_SCOPE_ALL when authentication is off. */
static int token_scope(const srv_app *app, const char *auth) {
  if (app->n_tokens == 0) return SRV_SCOPE_ALL;
  if (!auth || strncasecmp(auth, "Bearer ", 7) != 0) return -1;
  const char *tok = auth + 7;
  while (*tok == ' ') tok++;
  size_t len = strlen(tok);
  while (len && isspace((unsigned char)tok[len - 1])) len--;
  /* Compare against every token, without stopping at a match, so the time
   * says nothing about which token (or how much of one) matched. */
  int scope = -1;
  for (size_t i = 0; i < app->n_tokens; i++) {
    bool eq = srv_ct_equal(tok, len, app->tokens[i], strlen(app->tokens[i]));
    int sc = app->token_scopes ? app->token_scopes[i] : SRV_SCOPE_ALL;
    scope = eq && sc > scope ? sc : scope;
  }
  return len > 0 ? scope : -1;
}

/* What a scope may do: read = GET/HEAD, submit = read + POST, all = any. */
static bool scope_allows(int scope, const char *method) {
  if (scope >= SRV_SCOPE_ALL) return true;
  if (strcmp(method, "GET") == 0) return scope >= SRV_SCOPE_READ;
  if (strcmp(method, "POST") == 0) return scope >= SRV_SCOPE_SUBMIT;
  return false;
}

const char *srv_scope_name(int scope) {
  return scope == SRV_SCOPE_READ ? "read" : scope == SRV_SCOPE_SUBMIT ? "submit" : "all";
}

static void dispatch(srv_req *rq, srv_resp *rs, req_ctx *ctx, bool too_big) {
  srv_app *app = rq->app;
  char allow[160];
  int nseg = split_path(ctx->path, rq->seg);
  rq->nseg = nseg < 0 ? 0 : nseg;
  const char *origin = srv_req_header(rq, "Origin");
  const char *cors = cors_allow(app, origin);
  if (cors) {
    srv_resp_header(rs, "Access-Control-Allow-Origin", cors);
    srv_resp_header(rs, "Access-Control-Expose-Headers",
                    "Location, Retry-After, WWW-Authenticate, Content-Length");
  }
  if (app->cfg->n_cors) srv_resp_header(rs, "Vary", "Origin");

  /* Before anything else: a proxy in front may have framed it otherwise. */
  if (ctx->bad_framing) {
    srv_resp_problem(rs, 400, "bad-request", "Bad request", "%s", ctx->bad_framing);
    srv_resp_header(rs, "Connection", "close");
    return;
  }
  int n_allowed = nseg < 0 ? 0 : allowed_methods(rq->seg, nseg, allow, sizeof allow);
  if (strcmp(rq->method, "OPTIONS") == 0) {
    /* Preflights carry no credentials, so they are answered before auth. */
    if (!n_allowed) {
      srv_resp_problem(rs, 404, "not-found", "Not found", "no resource at %s", rq->path);
      return;
    }
    srv_resp_bytes(rs, 204, NULL, NULL, 0);
    srv_resp_header(rs, "Allow", allow);
    if (cors) {
      srv_resp_header(rs, "Access-Control-Allow-Methods", allow);
      srv_resp_header(rs, "Access-Control-Allow-Headers",
                      "Authorization, Content-Type, Accept, Idempotency-Key");
      srv_resp_header(rs, "Access-Control-Max-Age", "600");
    }
    return;
  }
  bool is_health = nseg == 1 && strcmp(rq->seg[0], "health") == 0 &&
                   strcmp(rq->method, "GET") == 0;
  /* The page and its scripts hold no data: a browser must load them before
   * it can ask for the token (routes_ui.c). */
  int scope = is_health || srv_ui_public(rq)
                  ? SRV_SCOPE_ALL
                  : token_scope(app, srv_req_header(rq, "Authorization"));
  if (scope < 0) {
    srv_resp_problem(rs, 401, "unauthorized", "Unauthorized",
                     "this server requires 'Authorization: Bearer <token>'");
    srv_resp_header(rs, "WWW-Authenticate", "Bearer realm=\"tumbler\"");
    return;
  }
  if (n_allowed && !scope_allows(scope, rq->method)) {
    srv_resp_problem(rs, 403, "forbidden", "Forbidden",
                     "this token has scope '%s', which does not allow %s", srv_scope_name(scope),
                     rq->method);
    srv_resp_header(rs, "WWW-Authenticate",
                    "Bearer realm=\"tumbler\", error=\"insufficient_scope\"");
    return;
  }
  if (!n_allowed) {
    srv_resp_problem(rs, 404, "not-found", "Not found", "no resource at %s", rq->path);
    return;
  }
  const srv_route *hit = NULL;
  for (const srv_route *r = srv_routes; r->method; r++)
    if (strcmp(r->method, rq->method) == 0 && pattern_match(r->pattern, rq->seg, nseg)) {
      hit = r;
      break;
    }
  if (!hit) {
    srv_resp_problem(rs, 405, "method-not-allowed", "Method not allowed",
                     "%s is not allowed on %s; allowed: %s", rq->method, rq->path, allow);
    srv_resp_header(rs, "Allow", allow);
    return;
  }
  if (too_big) {
    srv_resp_problem(rs, 413, "body-too-large", "Request body too large",
                     "the body exceeds max-body = %ld bytes", app->cfg->max_body);
    return;
  }
  hit->handler(rq, rs);
}

static enum MHD_Result send_resp(struct MHD_Connection *c, srv_resp *rs) {
  struct MHD_Response *r;
  if (rs->raw)
    r = rs->raw;
  else if (rs->body)
    r = MHD_create_response_from_buffer(rs->len, rs->body, MHD_RESPMEM_MUST_FREE);
  else
    r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  if (!r) {
    free(rs->body);
    rs->body = NULL;
    return MHD_NO;
  }
  if (rs->raw) free(rs->body);
  rs->body = NULL;
  rs->raw = NULL;
  if (rs->ctype) MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, rs->ctype);
  for (int i = 0; i < rs->nhdr; i++) MHD_add_response_header(r, rs->hname[i], rs->hval[i]);
  srv_metrics_request(rs->status);
  enum MHD_Result ret = MHD_queue_response(c, (unsigned)rs->status, r);
  MHD_destroy_response(r);
  return ret;
}

typedef struct {
  int n_cl, n_te;
  bool cl_differ;
  const char *first_cl;
} framing;

static enum MHD_Result framing_cb(void *cls, enum MHD_ValueKind kind, const char *key,
                                  const char *value) {
  (void)kind;
  framing *f = cls;
  if (!key) return MHD_YES;
  if (strcasecmp(key, "Content-Length") == 0) {
    if (f->n_cl++ == 0)
      f->first_cl = value ? value : "";
    else if (strcmp(f->first_cl, value ? value : "") != 0)
      f->cl_differ = true;
  } else if (strcasecmp(key, "Transfer-Encoding") == 0) {
    f->n_te++;
  }
  return MHD_YES;
}

/* RFC 9112 section 6.3: Content-Length values that disagree, or one beside
 * Transfer-Encoding, frame the body ambiguously; a proxy in front of us may
 * have picked the other reading (request smuggling). NULL when fine. */
static const char *framing_problem(struct MHD_Connection *c) {
  framing f = {0};
  MHD_get_connection_values(c, MHD_HEADER_KIND, framing_cb, &f);
  if (f.cl_differ) return "conflicting Content-Length headers (RFC 9112 section 6.3)";
  if (f.n_cl && f.n_te)
    return "Content-Length together with Transfer-Encoding (RFC 9112 section 6.3)";
  if (f.first_cl && strspn(f.first_cl, "0123456789") != strlen(f.first_cl))
    return "Content-Length is not a decimal number";
  return NULL;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version,
                                  const char *upload, size_t *upload_size, void **con_cls) {
  (void)version;
  srv_app *app = cls;
  req_ctx *ctx = *con_cls;
  if (!ctx) {
    ctx = calloc(1, sizeof *ctx);
    if (!ctx) return MHD_NO;
    ctx->body.limit = (size_t)app->cfg->max_body;
    *con_cls = ctx;
    /* A declared oversize body is refused before it is read. */
    const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Length");
    long n;
    if (cl && srv_parse_long(cl, &n) && n > app->cfg->max_body) ctx->too_big = true;
    ctx->bad_framing = framing_problem(c);
    if (!ctx->too_big && !ctx->bad_framing) return MHD_YES;
  }
  if (ctx->responded) {
    *upload_size = 0;
    return MHD_YES;
  }
  if (ctx->defer) { /* called again after srv_defer_resume */
    srv_defer *d = ctx->defer;
    d->finish(&d->rq, &d->rs, d->state);
    ctx->responded = true;
    enum MHD_Result ret = send_resp(c, &d->rs);
    ctx->defer = NULL;
    defer_free(d);
    return ret;
  }
  if (*upload_size > 0 && !ctx->too_big) {
    if (!srv_buf_add(&ctx->body, upload, *upload_size)) ctx->too_big = true;
    *upload_size = 0;
    return MHD_YES;
  }
  if (*upload_size > 0) { /* discarding an oversize chunked body */
    *upload_size = 0;
    return MHD_YES;
  }
  snprintf(ctx->path, sizeof ctx->path, "%s", url);
  srv_req rq = {.app = app,
                .conn = c,
                .method = strcmp(method, "HEAD") == 0 ? "GET" : method,
                .path = url,
                .body = ctx->body.p ? ctx->body.p : "",
                .body_len = ctx->body.len,
                .priv = ctx};
  srv_resp rs = {.status = 500};
  conn_mark(c, false);
  dispatch(&rq, &rs, ctx, ctx->too_big);
  if (ctx->defer) { /* suspended: answered when resumed */
    free(rs.body);
    return MHD_YES;
  }
  ctx->responded = true;
  return send_resp(c, &rs);
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode toe) {
  (void)cls;
  (void)toe;
  conn_mark(c, true); /* the next request on this connection starts its clock */
  req_ctx *ctx = *con_cls;
  if (!ctx) return;
  defer_free(ctx->defer); /* the client left after the resume */
  srv_buf_free(&ctx->body);
  free(ctx);
  *con_cls = NULL;
}

int srv_http_listen(const char *spec, int *port, char *err, size_t errlen) {
  char host[256], portstr[16];
  const char *colon = strrchr(spec, ':');
  if (!colon || colon == spec || !colon[1] || strlen(colon + 1) >= sizeof portstr) {
    snprintf(err, errlen, "--listen %s: expected ADDR:PORT", spec);
    return -1;
  }
  size_t hl = (size_t)(colon - spec);
  if (spec[0] == '[' && hl >= 2 && spec[hl - 1] == ']') {
    spec++;
    hl -= 2;
  }
  if (hl >= sizeof host) {
    snprintf(err, errlen, "--listen: address too long");
    return -1;
  }
  memcpy(host, spec, hl);
  host[hl] = 0;
  snprintf(portstr, sizeof portstr, "%s", colon + 1);
  /* getaddrinfo takes any decimal service and keeps its low 16 bits
   * (99999 listens on 34463): refuse what is not a port. */
  if (strspn(portstr, "0123456789") != strlen(portstr) || atol(portstr) > 65535) {
    snprintf(err, errlen, "--listen %s: the port must be a number from 0 to 65535", spec);
    return -1;
  }
  struct addrinfo hints = {.ai_family = AF_UNSPEC, .ai_socktype = SOCK_STREAM,
                           .ai_flags = AI_PASSIVE | AI_NUMERICSERV};
  struct addrinfo *ai = NULL;
  int g = getaddrinfo(host, portstr, &hints, &ai);
  if (g != 0) {
    snprintf(err, errlen, "--listen %s: %s", spec, gai_strerror(g));
    return -1;
  }
  int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
  int one = 1;
  if (fd >= 0) setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (fd < 0 || bind(fd, ai->ai_addr, ai->ai_addrlen) != 0 || listen(fd, 4096) != 0) {
    snprintf(err, errlen, "--listen %s: %s", spec, strerror(errno));
    if (fd >= 0) close(fd);
    freeaddrinfo(ai);
    return -1;
  }
  freeaddrinfo(ai);
  struct sockaddr_storage ss;
  socklen_t sl = sizeof ss;
  getsockname(fd, (struct sockaddr *)&ss, &sl);
  *port = ntohs(ss.ss_family == AF_INET6 ? ((struct sockaddr_in6 *)&ss)->sin6_port
                                         : ((struct sockaddr_in *)&ss)->sin_port);
  return fd;
}

void *srv_http_start(srv_app *app, int fd, char *err, size_t errlen) {
  unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_USE_ERROR_LOG |
                   MHD_ALLOW_SUSPEND_RESUME;
  struct MHD_Daemon *d = MHD_start_daemon(
      flags, 0, NULL, NULL, on_request, app, MHD_OPTION_LISTEN_SOCKET, fd,
      MHD_OPTION_THREAD_POOL_SIZE, (unsigned)app->cfg->http_threads,
      MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)app->cfg->conn_timeout,
      MHD_OPTION_CONNECTION_LIMIT, 4096u, MHD_OPTION_NOTIFY_COMPLETED, on_completed, NULL,
      MHD_OPTION_NOTIFY_CONNECTION, on_connection, NULL, MHD_OPTION_END);
  if (d && app->cfg->request_timeout > 0 && !slow.started) {
    slow.limit = app->cfg->request_timeout;
    slow.stop = false;
    slow.started = pthread_create(&slow.reaper, NULL, reaper_main, NULL) == 0;
  }
  if (!d) {
    snprintf(err, errlen, "libmicrohttpd failed to start on %s", app->cfg->listen);
    close(fd);
    return NULL;
  }
  return d;
}

void srv_http_stop(void *daemon) {
  if (!daemon) return;
  srv_sse_shutdown(); /* event streams are suspended connections too */
  /* Deferred POSTs are waiting for a commit the store's writer (still
   * running) will make within milliseconds; let them be answered. */
  for (int i = 0; i < 1000 && atomic_load(&n_suspended) > 0; i++) usleep(10000);
  if (slow.started) {
    pthread_mutex_lock(&slow.mu);
    slow.stop = true;
    pthread_cond_signal(&slow.cv);
    pthread_mutex_unlock(&slow.mu);
    pthread_join(slow.reaper, NULL);
    slow.started = false;
  }
  MHD_stop_daemon(daemon);
}
