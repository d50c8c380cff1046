/* Any bytes as an HTTP request: the daemon's whole request handling (method,
 * path, headers, query, body framing, the dispatcher, every route, the
 * store) runs in this process, started once with a temporary database, and
 * each input is written to it over one loopback connection. The contract:
 * the daemon never crashes, hangs or trips a sanitizer; every answer is
 * HTTP/1.x with a status from 100 to 599; every body that says it is JSON is
 * valid UTF-8 that parses. Jobs that are accepted run on one worker thread
 * under tight cost limits, so that the fuzzer explores requests, not runs. */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "config.h"
#include "http.h"
#include "jobs.h"
#include "store.h"
#include "util.h"

static srv_config cfg;
static srv_app app;
static int port;

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  signal(SIGPIPE, SIG_IGN);
  char dir[] = "/tmp/tumbler-fuzz-http-XXXXXX", db[128], err[1200];
  if (!mkdtemp(dir)) abort();
  snprintf(db, sizeof db, "%s/fuzz.db", dir);
  char *args[] = {"--db", db, "--synchronous", "normal", "--isolation", "thread",
                  "--workers", "1", "--max-queue", "50", "--max-body", "65536",
                  "--request-timeout", "0.3", "--connection-timeout", "1",
                  "--checkpoint-interval", "0"};
  if (srv_config_load(&cfg, (int)(sizeof args / sizeof args[0]), args, err, sizeof err) != 0)
    abort();
  app.cfg = &cfg;
  app.limits = (tm_limits){.max_elements = 20000, .max_steps = 1e5, .max_bytes = 64e6,
                           .max_seconds = 0.2};
  int fd = srv_http_listen("127.0.0.1:0", &port, err, sizeof err);
  app.store = fd >= 0 ? srv_store_open(db, false, err, sizeof err) : NULL;
  srv_jobs_config jc = {.store = app.store, .workers = 1, .threads_per_job = 1,
                        .max_queue = cfg.max_queue, .limits = app.limits,
                        .max_attempts = 3};
  app.jobs = app.store ? srv_jobs_create(&jc) : NULL;
  if (!app.jobs || !srv_http_start(&app, fd, err, sizeof err)) {
    fprintf(stderr, "fuzz_http: cannot start: %s\n", err);
    abort();
  }
  return 0;
}

/* The response's status and, for a JSON body, its validity. */
static void check_response(const char *r, size_t n) {
  if (n == 0) return; /* the daemon may close an unparseable request silently */
  if (n < 12 || strncmp(r, "HTTP/1.", 7) != 0) abort();
  int status = atoi(r + 9);
  if (status < 100 || status > 599) abort();
  const char *end = memmem(r, n, "\r\n\r\n", 4);
  if (!end) return; /* cut off: our read limit */
  const char *ct = memmem(r, (size_t)(end - r), "application/", 12);
  bool json = ct && (strncmp(ct, "application/json", 16) == 0 ||
                     strncmp(ct, "application/problem+json", 24) == 0);
  const char *body = end + 4;
  size_t blen = n - (size_t)(body - r);
  /* Only this response's body: more responses may follow (pipelining). */
  const char *cl = memmem(r, (size_t)(end - r), "\r\nContent-Length: ", 18);
  if (!cl) return;
  size_t want = (size_t)strtoul(cl + 18, NULL, 10);
  if (want < blen) blen = want;
  if (want > blen) return; /* cut off: our read limit */
  if (json && blen > 0 && !memmem(r, (size_t)(end - r), "chunked", 7)) {
    if (srv_utf8_invalid_at(body, blen) != blen) abort();
    cJSON *j = cJSON_ParseWithLength(body, blen);
    if (!j) abort();
    cJSON_Delete(j);
  }
}

/* True once buf holds one whole response (head, and a body of its
 * Content-Length; a head without one has no body here but for chunked). */
static bool first_complete(const char *buf, size_t n) {
  const char *end = memmem(buf, n, "\r\n\r\n", 4);
  if (!end) return false;
  size_t head = (size_t)(end + 4 - buf);
  const char *cl = memmem(buf, head, "\r\nContent-Length: ", 18);
  if (cl) return n >= head + (size_t)strtoul(cl + 18, NULL, 10);
  return !memmem(buf, head, "chunked", 7);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0) abort();
  size_t sent = 0;
  while (sent < size) {
    ssize_t w = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (w <= 0) break;
    sent += (size_t)w;
  }
  shutdown(fd, SHUT_WR);
  static char buf[1 << 20];
  size_t got = 0;
  /* One answer (or a close) within the request deadline plus slack; a
   * daemon that neither answers nor closes is a hang. */
  for (;;) {
    struct pollfd p = {fd, POLLIN, 0};
    int pr = poll(&p, 1, 5000);
    if (pr == 0) abort();
    if (pr < 0 && errno == EINTR) continue;
    ssize_t r = recv(fd, buf + got, sizeof buf - 1 - got, 0);
    if (r <= 0 || got + (size_t)r >= sizeof buf - 1) break;
    got += (size_t)r;
    if (first_complete(buf, got)) break; /* no need to wait for the close */
  }
  close(fd);
  static long inputs, answered;
  inputs++;
  answered += got > 0;
  if (getenv("FUZZ_REPORT") && (inputs & (inputs - 1)) == 0)
    fprintf(stderr, "fuzz_http: %ld inputs, %ld answered\n", inputs, answered);
  /* A HEAD answer has a length but no body: the bytes after it are not its. */
  if (size < 4 || memcmp(data, "HEAD", 4) != 0) check_response(buf, got);
  return 0;
}
