/* The event hub behind GET /jobs/{id}/events (see sse.h). One mutex guards
 * the list of watchers and their buffers; a publish only appends bytes and
 * wakes suspended connections, so a worker never waits for a socket. An
 * idle stream's connection is suspended inside libmicrohttpd's content
 * reader (returning 0 there without suspending would spin) and resumed by
 * the next publish or heartbeat. */
#include "sse.h"

#include <math.h>
#include <microhttpd.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "util.h"

typedef struct watcher {
  struct watcher *prev, *next;
  int64_t seq;                 /* job watched */
  struct MHD_Connection *conn; /* its connection (valid until watcher_free) */
  char *buf;                   /* event text not yet sent: buf[off .. len) */
  size_t off, len, cap;
  unsigned long next_id;       /* id: of the next event */
  bool suspended;              /* the reader suspended the connection */
  bool ending;                 /* end the stream once buf is sent */
  bool broken;                 /* overflowed: end the stream with an error */
} watcher;

static struct {
  pthread_mutex_t mu;
  pthread_cond_t cv; /* watcher freed / heartbeat wake-up */
  watcher *head;
  int n;
  bool beat_started, stopping;
  double beat_s; /* heartbeat period */
  pthread_t beat;
} hub = {.mu = PTHREAD_MUTEX_INITIALIZER, .cv = PTHREAD_COND_INITIALIZER, .beat_s = 10};

/* hub.mu held. */
static void wake(watcher *w) {
  if (!w->suspended) return;
  w->suspended = false;
  MHD_resume_connection(w->conn);
}

/* Appends raw text; past SRV_SSE_BUFFER the watcher is dropped. hub.mu held. */
static void append(watcher *w, const char *s, size_t n) {
  if (w->ending || w->broken) return;
  if (w->off > 0 && w->off == w->len) w->off = w->len = 0;
  if (w->len - w->off + n > SRV_SSE_BUFFER) {
    w->broken = true;
    wake(w);
    return;
  }
  if (w->len + n > w->cap) {
    memmove(w->buf, w->buf + w->off, w->len - w->off);
    w->len -= w->off;
    w->off = 0;
    size_t cap = w->cap ? w->cap : 1024;
    while (cap < w->len + n) cap *= 2;
    if (cap > w->cap) {
      char *p = realloc(w->buf, cap);
      if (!p) {
        w->broken = true;
        wake(w);
        return;
      }
      w->buf = p;
      w->cap = cap;
    }
  }
  memcpy(w->buf + w->len, s, n);
  w->len += n;
  wake(w);
}

/* One event: "event: NAME\nid: N\ndata: JSON\n\n". hub.mu held. */
static void add_event(watcher *w, const char *name, const char *json) {
  char head[96];
  int h = snprintf(head, sizeof head, "event: %s\nid: %lu\ndata: ", name, w->next_id++);
  append(w, head, (size_t)h);
  append(w, json, strlen(json));
  append(w, "\n\n", 2);
}

static void publish(int64_t seq, const char *name, const char *json, bool terminal) {
  pthread_mutex_lock(&hub.mu);
  for (watcher *w = hub.head; w; w = w->next) {
    if (w->seq != seq) continue;
    add_event(w, name, json);
    if (terminal) {
      w->ending = true;
      wake(w);
    }
  }
  pthread_mutex_unlock(&hub.mu);
}

/* JSON numbers for events: finite or null. */
static void num(char *out, size_t cap, double v) {
  if (isfinite(v)) {
    snprintf(out, cap, "%.15g", v); /* shortest that reads back, as cJSON */
    if (strtod(out, NULL) != v) snprintf(out, cap, "%.17g", v);
  }
  else
    snprintf(out, cap, "null");
}

static bool terminal_state(const char *s) {
  return strcmp(s, "successful") == 0 || strcmp(s, "failed") == 0 ||
         strcmp(s, "dismissed") == 0;
}

void srv_sse_status(int64_t seq, const char *state, double progress) {
  char p[40], json[128];
  num(p, sizeof p, progress);
  snprintf(json, sizeof json, "{\"status\":\"%s\",\"progress\":%s}", state, p);
  publish(seq, "status", json, terminal_state(state));
}

void srv_sse_progress(int64_t seq, double percent) {
  char p[40], json[64];
  num(p, sizeof p, percent);
  snprintf(json, sizeof json, "{\"progress\":%s}", p);
  publish(seq, "progress", json, false);
}

void srv_sse_point(int64_t seq, const char *series, double x, double y) {
  char xs[40], ys[40], json[256];
  num(xs, sizeof xs, x);
  num(ys, sizeof ys, y);
  cJSON *name = cJSON_CreateString(series);
  char *q = name ? cJSON_PrintUnformatted(name) : NULL;
  cJSON_Delete(name);
  if (!q) return;
  snprintf(json, sizeof json, "{\"series\":%s,\"x\":%s,\"y\":%s}", q, xs, ys);
  free(q);
  publish(seq, "point", json, false);
}

int srv_sse_watchers(void) {
  pthread_mutex_lock(&hub.mu);
  int n = hub.n;
  pthread_mutex_unlock(&hub.mu);
  return n;
}

/* A comment line now and then: keeps the connection inside its idle
 * timeout and finds peers that went away (the write fails). */
static void *beat_main(void *arg) {
  (void)arg;
  pthread_setname_np(pthread_self(), "tm-sse-beat");
  pthread_mutex_lock(&hub.mu);
  while (!hub.stopping) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    double s = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec + hub.beat_s;
    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    pthread_cond_timedwait(&hub.cv, &hub.mu, &ts);
    if (hub.stopping) break;
    for (watcher *w = hub.head; w; w = w->next) append(w, ":\n\n", 3);
  }
  pthread_mutex_unlock(&hub.mu);
  return NULL;
}

static ssize_t reader(void *cls, uint64_t pos, char *out, size_t max) {
  (void)pos;
  watcher *w = cls;
  ssize_t ret;
  pthread_mutex_lock(&hub.mu);
  if (w->broken) {
    ret = MHD_CONTENT_READER_END_WITH_ERROR;
  } else if (w->len > w->off) {
    size_t n = w->len - w->off < max ? w->len - w->off : max;
    memcpy(out, w->buf + w->off, n);
    w->off += n;
    ret = (ssize_t)n;
  } else if (w->ending || hub.stopping) {
    ret = MHD_CONTENT_READER_END_OF_STREAM;
  } else {
    /* Nothing to send: park the connection until a publish wakes it. */
    w->suspended = true;
    MHD_suspend_connection(w->conn);
    ret = 0;
  }
  pthread_mutex_unlock(&hub.mu);
  return ret;
}

static void watcher_free(void *cls) {
  watcher *w = cls;
  pthread_mutex_lock(&hub.mu);
  if (w->prev)
    w->prev->next = w->next;
  else if (hub.head == w)
    hub.head = w->next;
  if (w->next) w->next->prev = w->prev;
  hub.n--;
  pthread_cond_broadcast(&hub.cv);
  pthread_mutex_unlock(&hub.mu);
  free(w->buf);
  free(w);
}

void srv_route_job_events(srv_req *rq, srv_resp *rs) {
  int64_t seq = 0;
  char state[16];
  cJSON *info = srv_job_status(rq->app->store, rq->seg[1], &seq, state);
  if (!info) {
    srv_resp_problem(rs, 404, "not-found", "Unknown job", "there is no job '%s'", rq->seg[1]);
    return;
  }
  cJSON_Delete(info);
  watcher *w = calloc(1, sizeof *w);
  if (!w) {
    srv_resp_problem(rs, 503, "internal", "Out of memory", "no room for another watcher");
    return;
  }
  w->seq = seq;
  w->conn = rq->conn;
  w->next_id = 1;
  /* Listen first, then read the status: an event published in between is
   * queued behind the status, so nothing that happens after it is missed. */
  pthread_mutex_lock(&hub.mu);
  if (hub.stopping) {
    pthread_mutex_unlock(&hub.mu);
    free(w);
    srv_resp_problem(rs, 503, "draining", "Shutting down", "the server is stopping");
    return;
  }
  w->next = hub.head;
  if (hub.head) hub.head->prev = w;
  hub.head = w;
  hub.n++;
  w->ending = true; /* hold publishes until the first event is in place */
  if (!hub.beat_started) {
    double t = rq->app->cfg->conn_timeout / 3;
    hub.beat_s = t < 10 ? (t > 0.2 ? t : 0.2) : 10;
    hub.beat_started = pthread_create(&hub.beat, NULL, beat_main, NULL) == 0;
  }
  pthread_mutex_unlock(&hub.mu);

  info = srv_job_status(rq->app->store, rq->seg[1], NULL, state);
  char *txt = info ? cJSON_PrintUnformatted(info) : NULL;
  cJSON_Delete(info);
  pthread_mutex_lock(&hub.mu);
  w->ending = false;
  append(w, "retry: 2000\n\n", 13);
  add_event(w, "status", txt ? txt : "{\"status\":\"dismissed\"}");
  if (!txt || terminal_state(state)) w->ending = true;
  pthread_mutex_unlock(&hub.mu);
  free(txt);

  struct MHD_Response *r =
      MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, reader, w, watcher_free);
  if (!r) {
    watcher_free(w);
    srv_resp_problem(rs, 503, "internal", "Out of memory", "no room for another watcher");
    return;
  }
  srv_resp_bytes(rs, 200, "text/event-stream; charset=utf-8", NULL, 0);
  rs->raw = r;
  srv_resp_header(rs, "Cache-Control", "no-cache");
  srv_resp_header(rs, "X-Accel-Buffering", "no");
}

void srv_sse_shutdown(void) {
  pthread_mutex_lock(&hub.mu);
  hub.stopping = true;
  for (watcher *w = hub.head; w; w = w->next) {
    w->ending = true;
    wake(w);
  }
  pthread_cond_broadcast(&hub.cv);
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  ts.tv_sec += 1;
  while (hub.n > 0)
    if (pthread_cond_timedwait(&hub.cv, &hub.mu, &ts) != 0) break;
  bool joined = hub.beat_started;
  hub.beat_started = false;
  pthread_mutex_unlock(&hub.mu);
  if (joined) pthread_join(hub.beat, NULL);
}
