/* Integration-test harness (see harness.h): process control of the real
 * daemon, libcurl requests, cJSON helpers. The daemon is started with
 * PR_SET_PDEATHSIG so a test killed by ctest's timeout never leaves it behind. */
#include "../check.h"
#include "harness.h"

#include <ctype.h>
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

int th_failures = 0;
int th_checks = 0;
static pthread_mutex_t check_lock = PTHREAD_MUTEX_INITIALIZER;
static double t_start = -1;

double th_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

void th_sleep_ms(int ms) {
  struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

static double elapsed(void) {
  if (t_start < 0) t_start = th_now();
  return th_now() - t_start;
}

/* Checks print through tests/check.h (one format for the whole suite); the
 * lock makes them safe from the tests' client threads. */
int th_check(int cond, const char *file, int line, const char *fmt, ...) {
  pthread_mutex_lock(&check_lock);
  va_list ap;
  va_start(ap, fmt);
  check_vat(cond, 0, file, line, fmt, ap);
  va_end(ap);
  th_failures = check_failures;
  th_checks = check_count;
  pthread_mutex_unlock(&check_lock);
  return cond;
}

void th_note(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  fprintf(stdout, "[%7.2fs] ", elapsed());
  vfprintf(stdout, fmt, ap);
  fputc('\n', stdout);
  fflush(stdout);
  va_end(ap);
}

int th_finish(const char *name) {
  int passed = th_checks - th_failures;
  printf("%s: %d passed, %d failed\n", name, passed, th_failures);
  fflush(stdout);
  return (th_failures == 0 && th_checks > 0) ? 0 : 1;
}

/* ---- daemon ------------------------------------------------------------- */

static pthread_once_t curl_once = PTHREAD_ONCE_INIT;
static void curl_init_once(void) { curl_global_init(CURL_GLOBAL_DEFAULT); }

int th_daemon_init(th_daemon *d, const char *bin) {
  memset(d, 0, sizeof *d);
  pthread_once(&curl_once, curl_init_once);
  elapsed();
  /* A dead pipe must not kill the test (curl handles EPIPE itself). */
  signal(SIGPIPE, SIG_IGN);
  /* Absolute: the daemon runs with its temp dir as cwd. */
  char *abs = realpath(bin, NULL);
  snprintf(d->bin, sizeof d->bin, "%s", abs ? abs : bin);
  free(abs);
  const char *tmp = getenv("TMPDIR");
  snprintf(d->dir, sizeof d->dir, "%s/tumbler-it-XXXXXX", tmp && *tmp ? tmp : "/tmp");
  if (!mkdtemp(d->dir)) {
    perror("mkdtemp");
    return -1;
  }
  snprintf(d->db, sizeof d->db, "%s/tumbler.db", d->dir);
  return 0;
}

void th_daemon_arg(th_daemon *d, const char *arg) {
  if (d->nargs < (int)(sizeof d->args / sizeof d->args[0]) - 1)
    d->args[d->nargs++] = arg;
}

static char *slurp(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  size_t cap = 4096, n = 0;
  char *buf = malloc(cap);
  size_t k;
  while (buf && (k = fread(buf + n, 1, cap - n - 1, f)) > 0) {
    n += k;
    if (cap - n < 2) {
      char *nb = realloc(buf, cap * 2);
      if (!nb) {
        free(buf);
        buf = NULL;
        break;
      }
      buf = nb;
      cap *= 2;
    }
  }
  fclose(f);
  if (buf) buf[n] = 0;
  if (len) *len = n;
  return buf;
}

void th_daemon_dump_log(const th_daemon *d) {
  size_t n = 0;
  char *text = slurp(d->log, &n);
  if (!text) return;
  const char *from = n > 3000 ? text + n - 3000 : text;
  printf("---- daemon stderr (%s, last %zu bytes) ----\n%s\n---- end ----\n",
         d->log, strlen(from), from);
  free(text);
}

int th_daemon_start(th_daemon *d) {
  char out[320];
  d->runs++;
  snprintf(out, sizeof out, "%s/stdout.%d.log", d->dir, d->runs);
  snprintf(d->log, sizeof d->log, "%s/stderr.%d.log", d->dir, d->runs);
  const char *argv[64];
  int n = 0;
  argv[n++] = d->bin;
  argv[n++] = "serve";
  argv[n++] = "--listen";
  argv[n++] = "127.0.0.1:0";
  argv[n++] = "--db";
  argv[n++] = d->db;
  for (int i = 0; i < d->nargs; i++) argv[n++] = d->args[i];
  argv[n] = NULL;

  pid_t parent = getpid();
  pid_t pid = fork();
  if (pid < 0) {
    perror("fork");
    return -1;
  }
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    int fo = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    int fe = open(d->log, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    int fi = open("/dev/null", O_RDONLY);
    if (fo < 0 || fe < 0 || fi < 0 || chdir(d->dir) != 0) _exit(127);
    dup2(fi, 0);
    dup2(fo, 1);
    dup2(fe, 2);
    signal(SIGPIPE, SIG_DFL);
    execv(d->bin, (char *const *)argv);
    _exit(127);
  }
  d->pid = pid;
  d->port = 0;
  double t0 = th_now();
  while (th_now() - t0 < 20.0) {
    char *text = slurp(out, NULL);
    const char *p = text ? strstr(text, "listening on http://127.0.0.1:") : NULL;
    if (p && strchr(p, '\n')) {
      d->port = atoi(p + strlen("listening on http://127.0.0.1:"));
      /* Exactly one line on stdout: anything before it breaks scripts. */
      TH_CHECK(p == text, "daemon stdout has text before the listening line: %.80s", text);
    }
    free(text);
    if (d->port > 0) break;
    int st;
    if (waitpid(pid, &st, WNOHANG) == pid) {
      d->pid = 0;
      printf("daemon exited before listening (status %d, run %d)\n",
             WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), d->runs);
      th_daemon_dump_log(d);
      return -1;
    }
    th_sleep_ms(20);
  }
  if (d->port <= 0) {
    printf("daemon did not print 'listening on http://127.0.0.1:PORT' within 20 s\n");
    th_daemon_dump_log(d);
    th_daemon_signal(d, SIGKILL, 5);
    return -1;
  }
  snprintf(d->base, sizeof d->base, "http://127.0.0.1:%d", d->port);
  th_note("daemon run %d: pid %d on %s (%s)", d->runs, (int)d->pid, d->base, d->dir);
  return 0;
}

int th_daemon_signal(th_daemon *d, int sig, double timeout_s) {
  if (d->pid <= 0) return -1;
  kill(d->pid, sig);
  double t0 = th_now();
  for (;;) {
    int st;
    pid_t w = waitpid(d->pid, &st, WNOHANG);
    if (w == d->pid) {
      d->pid = 0;
      return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    if (th_now() - t0 > timeout_s) {
      kill(d->pid, SIGKILL);
      waitpid(d->pid, &st, 0);
      d->pid = 0;
      return -1;
    }
    th_sleep_ms(10);
  }
}

int th_daemon_stop(th_daemon *d) { return th_daemon_signal(d, SIGTERM, 15.0); }

static int rm_entry(const char *path, const struct stat *sb, int flag,
                    struct FTW *ftw) {
  (void)sb;
  (void)flag;
  (void)ftw;
  return remove(path);
}

void th_daemon_cleanup(th_daemon *d) {
  if (d->pid > 0) th_daemon_signal(d, SIGKILL, 5);
  /* Keep the directory (logs, db) when something failed, for diagnosis. */
  if (th_failures == 0 && d->dir[0])
    nftw(d->dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
  else if (d->dir[0])
    printf("kept %s for diagnosis\n", d->dir);
}

/* ---- HTTP --------------------------------------------------------------- */

typedef struct {
  char *buf;
  size_t len, cap;
} growbuf;

static int gb_add(growbuf *g, const char *p, size_t n) {
  /* Hard cap: a test never needs more than 64 MiB of response. */
  if (g->len + n + 1 > (size_t)64 << 20) return -1;
  if (g->len + n + 1 > g->cap) {
    size_t c = g->cap ? g->cap : 1024;
    while (c < g->len + n + 1) c *= 2;
    char *nb = realloc(g->buf, c);
    if (!nb) return -1;
    g->buf = nb;
    g->cap = c;
  }
  memcpy(g->buf + g->len, p, n);
  g->len += n;
  g->buf[g->len] = 0;
  return 0;
}

static size_t on_body(char *p, size_t sz, size_t n, void *u) {
  return gb_add(u, p, sz * n) == 0 ? sz * n : 0;
}

static size_t on_header(char *p, size_t sz, size_t n, void *u) {
  growbuf *g = u;
  /* A new status line starts the final response's headers over (100-continue,
   * redirects). */
  if (sz * n >= 5 && strncmp(p, "HTTP/", 5) == 0) g->len = 0;
  return gb_add(g, p, sz * n) == 0 ? sz * n : 0;
}

long th_request(const th_daemon *d, const char *method, const char *path,
                const char *body, size_t body_len, const char *content_type,
                const char *const *hdrs, th_resp *r) {
  memset(r, 0, sizeof *r);
  growbuf b = {0}, h = {0};
  gb_add(&b, "", 0);
  gb_add(&h, "", 0);
  CURL *c = curl_easy_init();
  if (!c) {
    snprintf(r->error, sizeof r->error, "curl_easy_init failed");
    r->body = b.buf;
    r->headers = h.buf;
    return 0;
  }
  char url[2048];
  snprintf(url, sizeof url, "%s%s", d->base, path);
  struct curl_slist *list = NULL;
  int has_auth = 0, has_ct = 0;
  for (const char *const *p = hdrs; p && *p; p++) {
    list = curl_slist_append(list, *p);
    if (strncasecmp(*p, "Authorization:", 14) == 0) has_auth = 1;
    if (strncasecmp(*p, "Content-Type:", 13) == 0) has_ct = 1;
  }
  if (d->token[0] && !has_auth) {
    char a[200];
    snprintf(a, sizeof a, "Authorization: Bearer %s", d->token);
    list = curl_slist_append(list, a);
  }
  if (body && !has_ct) {
    char ct[200];
    snprintf(ct, sizeof ct, "Content-Type: %s", content_type ? content_type : "application/json");
    list = curl_slist_append(list, ct);
  }
  /* No 100-continue round trip: tests measure the daemon, not curl's wait. */
  list = curl_slist_append(list, "Expect:");
  curl_easy_setopt(c, CURLOPT_URL, url);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(c, CURLOPT_TIMEOUT, 30L);
  curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT, 5L);
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, list);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, &b);
  curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(c, CURLOPT_HEADERDATA, &h);
  if (strcmp(method, "HEAD") == 0) {
    curl_easy_setopt(c, CURLOPT_NOBODY, 1L);
  } else if (strcmp(method, "GET") != 0) {
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
  }
  if (body) {
    curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)body_len);
    curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
    if (strcmp(method, "POST") != 0) curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
  }
  CURLcode rc = curl_easy_perform(c);
  if (rc == CURLE_OK) {
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &r->status);
  } else {
    /* A server may answer (413) and close before reading the whole body;
     * curl then reports a send error after having received the status. */
    long code = 0;
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &code);
    r->status = code;
    snprintf(r->error, sizeof r->error, "%s", curl_easy_strerror(rc));
  }
  curl_easy_getinfo(c, CURLINFO_TOTAL_TIME, &r->seconds);
  curl_slist_free_all(list);
  curl_easy_cleanup(c);
  r->body = b.buf;
  r->len = b.len;
  r->headers = h.buf;
  return r->status;
}

long th_get(const th_daemon *d, const char *path, th_resp *r) {
  return th_request(d, "GET", path, NULL, 0, NULL, NULL, r);
}

long th_post_json(const th_daemon *d, const char *path, const char *json,
                  th_resp *r) {
  return th_request(d, "POST", path, json, strlen(json), NULL, NULL, r);
}

long th_delete(const th_daemon *d, const char *path, th_resp *r) {
  return th_request(d, "DELETE", path, NULL, 0, NULL, NULL, r);
}

double th_post_parallel(const th_daemon *d, const char *path, int n,
                        const char *const *bodies, const char *extra_hdr,
                        th_resp *out) {
  CURLM *m = curl_multi_init();
  CURL **h = calloc((size_t)n, sizeof *h);
  growbuf *b = calloc((size_t)n, sizeof *b), *hd = calloc((size_t)n, sizeof *hd);
  struct curl_slist *list = NULL;
  char url[2048], auth[200];
  double t0 = th_now();
  if (!m || !h || !b || !hd) goto done;
  snprintf(url, sizeof url, "%s%s", d->base, path);
  list = curl_slist_append(list, "Content-Type: application/json");
  list = curl_slist_append(list, "Expect:");
  if (extra_hdr) list = curl_slist_append(list, extra_hdr);
  if (d->token[0]) {
    snprintf(auth, sizeof auth, "Authorization: Bearer %s", d->token);
    list = curl_slist_append(list, auth);
  }
  curl_multi_setopt(m, CURLMOPT_MAX_TOTAL_CONNECTIONS, (long)n);
  for (int i = 0; i < n; i++) {
    memset(&out[i], 0, sizeof out[i]);
    gb_add(&b[i], "", 0);
    gb_add(&hd[i], "", 0);
    h[i] = curl_easy_init();
    curl_easy_setopt(h[i], CURLOPT_URL, url);
    curl_easy_setopt(h[i], CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h[i], CURLOPT_TIMEOUT, 60L);
    curl_easy_setopt(h[i], CURLOPT_HTTPHEADER, list);
    curl_easy_setopt(h[i], CURLOPT_POSTFIELDS, bodies[i]);
    curl_easy_setopt(h[i], CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(h[i], CURLOPT_WRITEDATA, &b[i]);
    curl_easy_setopt(h[i], CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(h[i], CURLOPT_HEADERDATA, &hd[i]);
    /* One fresh connection per request, so all n are in flight together. */
    curl_easy_setopt(h[i], CURLOPT_FRESH_CONNECT, 1L);
    curl_easy_setopt(h[i], CURLOPT_PRIVATE, (void *)(intptr_t)i);
    curl_multi_add_handle(m, h[i]);
  }
  int running = 1;
  while (running) {
    if (curl_multi_perform(m, &running) != CURLM_OK) break;
    if (running) curl_multi_poll(m, NULL, 0, 100, NULL);
    CURLMsg *msg;
    int left;
    while ((msg = curl_multi_info_read(m, &left))) {
      if (msg->msg != CURLMSG_DONE) continue;
      void *pv = NULL;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_PRIVATE, &pv);
      int i = (int)(intptr_t)pv;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_RESPONSE_CODE, &out[i].status);
      curl_easy_getinfo(msg->easy_handle, CURLINFO_TOTAL_TIME, &out[i].seconds);
      if (msg->data.result != CURLE_OK)
        snprintf(out[i].error, sizeof out[i].error, "%s", curl_easy_strerror(msg->data.result));
    }
  }
done:
  for (int i = 0; h && b && hd && i < n; i++) {
    if (h[i]) {
      curl_multi_remove_handle(m, h[i]);
      curl_easy_cleanup(h[i]);
    }
    out[i].body = b[i].buf;
    out[i].len = b[i].len;
    out[i].headers = hd[i].buf;
  }
  curl_slist_free_all(list);
  if (m) curl_multi_cleanup(m);
  free(h);
  free(b);
  free(hd);
  return th_now() - t0;
}

void th_resp_free(th_resp *r) {
  free(r->body);
  free(r->headers);
  r->body = r->headers = NULL;
}

int th_header(const th_resp *r, const char *name, char *out, size_t cap) {
  size_t nl = strlen(name);
  const char *p = r->headers;
  while (p && *p) {
    const char *eol = strchr(p, '\n');
    size_t ll = eol ? (size_t)(eol - p) : strlen(p);
    if (ll > nl && strncasecmp(p, name, nl) == 0 && p[nl] == ':') {
      const char *v = p + nl + 1;
      const char *e = p + ll;
      while (v < e && (*v == ' ' || *v == '\t')) v++;
      while (e > v && (e[-1] == '\r' || e[-1] == ' ')) e--;
      if (out && cap) {
        size_t k = (size_t)(e - v) < cap - 1 ? (size_t)(e - v) : cap - 1;
        memcpy(out, v, k);
        out[k] = 0;
      }
      return 1;
    }
    p = eol ? eol + 1 : NULL;
  }
  if (out && cap) out[0] = 0;
  return 0;
}

cJSON *th_json(const th_resp *r) {
  if (!r->body || !r->len) return NULL;
  return cJSON_ParseWithLength(r->body, r->len);
}

const char *th_str(const cJSON *o, const char *key) {
  const cJSON *v = o ? cJSON_GetObjectItemCaseSensitive(o, key) : NULL;
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

double th_num(const cJSON *o, const char *key, double dflt) {
  const cJSON *v = o ? cJSON_GetObjectItemCaseSensitive(o, key) : NULL;
  return cJSON_IsNumber(v) ? v->valuedouble : dflt;
}

cJSON *th_check_problem(const th_resp *r, long want, long want2,
                        const char *what) {
  int ok_status = r->status == want || (want2 && r->status == want2);
  if (want2)
    TH_CHECK(ok_status, "%s: status %ld, want %ld or %ld; body: %.300s", what,
             r->status, want, want2, r->body ? r->body : "");
  else
    TH_CHECK(ok_status, "%s: status %ld, want %ld; body: %.300s", what,
             r->status, want, r->body ? r->body : "");
  char ct[128];
  th_header(r, "Content-Type", ct, sizeof ct);
  TH_CHECK(strncasecmp(ct, "application/problem+json", 24) == 0,
           "%s: Content-Type '%s', want application/problem+json", what, ct);
  cJSON *p = th_json(r);
  if (!TH_CHECK(cJSON_IsObject(p), "%s: body is not a JSON object: %.200s", what,
                r->body ? r->body : ""))
    return p;
  TH_CHECK(th_str(p, "type") != NULL, "%s: problem has no string 'type'", what);
  TH_CHECK(th_str(p, "title") != NULL, "%s: problem has no string 'title'", what);
  TH_CHECK(th_str(p, "detail") != NULL, "%s: problem has no string 'detail'", what);
  TH_CHECK((long)th_num(p, "status", -1) == r->status,
           "%s: problem 'status' %g differs from HTTP status %ld", what,
           th_num(p, "status", -1), r->status);
  return p;
}

/* ---- jobs --------------------------------------------------------------- */

long th_submit(const th_daemon *d, const char *scene, char *id, size_t cap) {
  th_resp r;
  long st = th_post_json(d, "/jobs", scene, &r);
  if (id && cap) id[0] = 0;
  if (st == 201) {
    cJSON *j = th_json(&r);
    const char *s = th_str(j, "jobID");
    if (!s) s = th_str(j, "id");
    if (s && id) snprintf(id, cap, "%s", s);
    cJSON_Delete(j);
  } else if (st != 503 && st != 429) {
    th_note("POST /jobs -> %ld: %.300s", st, r.body ? r.body : r.error);
  }
  th_resp_free(&r);
  return st;
}

cJSON *th_job(const th_daemon *d, const char *id) {
  char path[256];
  th_resp r;
  snprintf(path, sizeof path, "/jobs/%s", id);
  cJSON *j = NULL;
  if (th_get(d, path, &r) == 200) j = th_json(&r);
  th_resp_free(&r);
  return j;
}

static int in_list(const char *s, const char *list) {
  size_t n = strlen(s);
  const char *p = list;
  while (p && *p) {
    const char *c = strchr(p, ',');
    size_t k = c ? (size_t)(c - p) : strlen(p);
    if (k == n && strncmp(p, s, n) == 0) return 1;
    p = c ? c + 1 : NULL;
  }
  return 0;
}

double th_wait_idle(const th_daemon *d, double timeout_s) {
  double t0 = th_now(), busy = -1;
  for (;;) {
    th_resp r;
    th_get(d, "/health", &r);
    cJSON *h = th_json(&r);
    busy = th_num(h, "busy_workers", -1);
    cJSON_Delete(h);
    th_resp_free(&r);
    if (busy == 0 || th_now() - t0 >= timeout_s) return busy;
    th_sleep_ms(20);
  }
}

cJSON *th_wait_job(const th_daemon *d, const char *id, const char *states,
                   double timeout_s) {
  double t0 = th_now();
  cJSON *j = NULL;
  for (;;) {
    cJSON_Delete(j);
    j = th_job(d, id);
    const char *s = th_str(j, "status");
    if (s && in_list(s, states)) return j;
    if (th_now() - t0 > timeout_s) return j;
    th_sleep_ms(50);
  }
}

int th_is_rfc3339(const char *s) {
  if (!s) return 0;
  /* YYYY-MM-DDTHH:MM:SS */
  const char *pat = "dddd-dd-ddTdd:dd:dd";
  for (int i = 0; pat[i]; i++) {
    if (pat[i] == 'd' ? !isdigit((unsigned char)s[i]) : (toupper((unsigned char)s[i]) != pat[i]))
      return 0;
  }
  const char *p = s + 19;
  if (*p == '.') {
    p++;
    if (!isdigit((unsigned char)*p)) return 0;
    while (isdigit((unsigned char)*p)) p++;
  }
  if ((*p == 'Z' || *p == 'z') && p[1] == 0) return 1;
  if ((*p == '+' || *p == '-') && isdigit((unsigned char)p[1]) && isdigit((unsigned char)p[2]) &&
      p[3] == ':' && isdigit((unsigned char)p[4]) && isdigit((unsigned char)p[5]) && p[6] == 0)
    return 1;
  return 0;
}

static int str_or_null(const cJSON *o, const char *k) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
  return cJSON_IsString(v) || cJSON_IsNull(v);
}

static int time_or_null(const cJSON *o, const char *k) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
  return cJSON_IsNull(v) || (cJSON_IsString(v) && th_is_rfc3339(v->valuestring));
}

void th_check_status_info(const cJSON *info, const char *what) {
  if (!TH_CHECK(cJSON_IsObject(info), "%s: status info is not an object", what)) return;
  const char *jid = th_str(info, "jobID"), *id = th_str(info, "id");
  TH_CHECK(jid && *jid, "%s: no string jobID", what);
  TH_CHECK(id && jid && strcmp(id, jid) == 0, "%s: id '%s' != jobID '%s'", what,
           id ? id : "(none)", jid ? jid : "(none)");
  const char *st = th_str(info, "status");
  TH_CHECK(st && in_list(st, "accepted,running,successful,failed,dismissed"),
           "%s: status '%s' is not one of the five states", what, st ? st : "(none)");
  TH_CHECK(th_str(info, "engine") != NULL, "%s: no string 'engine'", what);
  TH_CHECK(str_or_null(info, "label"), "%s: 'label' is neither string nor null", what);
  double pr = th_num(info, "progress", -1);
  TH_CHECK(pr >= 0 && pr <= 100, "%s: progress %g not in 0..100", what, pr);
  TH_CHECK(th_is_rfc3339(th_str(info, "created")), "%s: created '%s' is not RFC 3339",
           what, th_str(info, "created") ? th_str(info, "created") : "(none)");
  TH_CHECK(time_or_null(info, "started"), "%s: started is neither RFC 3339 nor null", what);
  TH_CHECK(time_or_null(info, "finished"), "%s: finished is neither RFC 3339 nor null", what);
  TH_CHECK(th_num(info, "attempts", -1) >= 0, "%s: no numeric 'attempts'", what);
  TH_CHECK(str_or_null(info, "message"), "%s: 'message' is neither string nor null", what);
  const cJSON *links = cJSON_GetObjectItemCaseSensitive(info, "links");
  TH_CHECK(cJSON_IsArray(links) || cJSON_IsObject(links), "%s: no 'links'", what);
  if (st && strcmp(st, "successful") == 0) {
    TH_CHECK(pr == 100, "%s: successful job with progress %g", what, pr);
    TH_CHECK(th_is_rfc3339(th_str(info, "started")) && th_is_rfc3339(th_str(info, "finished")),
             "%s: successful job without started/finished times", what);
  }
  if (st && strcmp(st, "accepted") == 0)
    TH_CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(info, "finished")),
             "%s: accepted job has a finished time", what);
}

/* ---- scenes ------------------------------------------------------------- */

static _Thread_local char scene_buf[2048];

static const char *scene(const char *label, int seed, int cells, double revs,
                         const char *outputs) {
  snprintf(scene_buf, sizeof scene_buf,
           "{\"engine\":\"geometric\",\"label\":\"%s\","
           "\"container\":{\"shape\":\"circle\",\"radius\":0.1},"
           "\"fill\":{\"level\":0.3},"
           "\"material\":{\"dynamic_angle\":60,\"static_angle\":52},"
           "\"rotation\":{\"direction\":\"cw\",\"revolutions\":%g},"
           "\"resolution\":{\"cells\":%d},"
           "\"initial\":{\"layout\":\"side_by_side\"},"
           "\"outputs\":%s,"
           "\"seed\":%d}",
           label, revs, cells, outputs, seed);
  return scene_buf;
}

const char *th_scene_small(const char *label, int seed) {
  return scene(label, seed, 64, 5, "[\"interface\",\"efficiency\",\"snapshots\"]");
}

const char *th_scene_long(const char *label, int seed) {
  const char *e = getenv("TUMBLER_TEST_LONG_REVS");
  double revs = e && *e ? atof(e) : 4000;
  const char *c = getenv("TUMBLER_TEST_LONG_CELLS");
  int cells = c && *c ? atoi(c) : 256;
  /* Only the efficiency output: the per-avalanche interface series of
   * thousands of revolutions would make a results document of ~70 MB. */
  return scene(label, seed, cells, revs, "[\"efficiency\"]");
}

int th_write_file(const th_daemon *d, const char *name, const char *text,
                  char *out, size_t cap) {
  snprintf(out, cap, "%s/%s", d->dir, name);
  FILE *f = fopen(out, "wb");
  if (!f) return -1;
  size_t n = strlen(text);
  int ok = fwrite(text, 1, n, f) == n;
  return (fclose(f) == 0 && ok) ? 0 : -1;
}

/* ---- raw sockets, the CLI, UTF-8 ------------------------------------------- */

int th_raw(const th_daemon *d, const char *req, size_t len, size_t chunk, int gap_ms,
           double timeout_s, char *out, size_t cap, double *closed_after) {
  int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)d->port)};
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
    if (fd >= 0) close(fd);
    return -2;
  }
  double t0 = th_now();
  if (closed_after) *closed_after = -1;
  size_t sent = 0, got = 0;
  char buf[65536];
  int peer_closed = 0;
  if (chunk == 0) chunk = len;
  while (sent < len && th_now() - t0 < timeout_s) {
    size_t k = len - sent < chunk ? len - sent : chunk;
    ssize_t w = send(fd, req + sent, k, MSG_NOSIGNAL);
    if (w <= 0) {
      peer_closed = 1;
      break;
    }
    sent += (size_t)w;
    if (sent < len && gap_ms > 0) {
      /* Between pieces, notice whether the peer has hung up on us. */
      struct pollfd p = {fd, POLLIN, 0};
      if (poll(&p, 1, gap_ms) > 0) {
        ssize_t r = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
        if (r == 0 || (r < 0 && errno != EAGAIN)) {
          peer_closed = 1;
          break;
        }
        if (r > 0 && out && got + (size_t)r < cap) {
          memcpy(out + got, buf, (size_t)r);
          got += (size_t)r;
        }
      }
    }
  }
  while (!peer_closed && th_now() - t0 < timeout_s) {
    struct pollfd p = {fd, POLLIN, 0};
    int ms = (int)((timeout_s - (th_now() - t0)) * 1000);
    if (poll(&p, 1, ms > 0 ? ms : 1) <= 0) continue;
    ssize_t r = recv(fd, buf, sizeof buf, 0);
    if (r <= 0) {
      peer_closed = 1;
      break;
    }
    if (out && got + (size_t)r < cap) {
      memcpy(out + got, buf, (size_t)r);
      got += (size_t)r;
    }
  }
  if (closed_after && peer_closed) *closed_after = th_now() - t0;
  close(fd);
  if (out && cap) out[got < cap ? got : cap - 1] = 0;
  if (!peer_closed) return -1;
  if (out && got > 12 && strncmp(out, "HTTP/1.", 7) == 0) return atoi(out + 9);
  return 0;
}

int th_run_cli(const char *bin, const char *const *args, const char *stdin_path, char **out,
               char **err) {
  char tmpl_o[] = "/tmp/tumbler-cli-out-XXXXXX", tmpl_e[] = "/tmp/tumbler-cli-err-XXXXXX";
  int fo = mkstemp(tmpl_o), fe = mkstemp(tmpl_e);
  if (fo < 0 || fe < 0) return -1;
  const char *argv[64];
  int n = 0;
  argv[n++] = bin;
  for (const char *const *a = args; a && *a && n < 63; a++) argv[n++] = *a;
  argv[n] = NULL;
  pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    int fi = open(stdin_path ? stdin_path : "/dev/null", O_RDONLY);
    if (fi < 0) _exit(127);
    dup2(fi, 0);
    dup2(fo, 1);
    dup2(fe, 2);
    execv(bin, (char *const *)argv);
    _exit(127);
  }
  int st = 0, rc = -1;
  if (pid > 0 && waitpid(pid, &st, 0) == pid)
    rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  close(fo);
  close(fe);
  if (out) *out = slurp(tmpl_o, NULL);
  if (err) *err = slurp(tmpl_e, NULL);
  unlink(tmpl_o);
  unlink(tmpl_e);
  return rc;
}

int th_utf8_valid(const char *s, size_t n) {
  const unsigned char *p = (const unsigned char *)s;
  size_t i = 0;
  while (i < n) {
    unsigned c = p[i];
    size_t len;
    unsigned lo = 0x80, hi = 0xBF;
    if (c < 0x80) {
      i++;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      lo = c == 0xE0 ? 0xA0 : 0x80;
      hi = c == 0xED ? 0x9F : 0xBF;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      lo = c == 0xF0 ? 0x90 : 0x80;
      hi = c == 0xF4 ? 0x8F : 0xBF;
    } else {
      return 0;
    }
    if (n - i < len || p[i + 1] < lo || p[i + 1] > hi) return 0;
    for (size_t k = 2; k < len; k++)
      if (p[i + k] < 0x80 || p[i + k] > 0xBF) return 0;
    i += len;
  }
  return 1;
}
