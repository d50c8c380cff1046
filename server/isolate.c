/* Worker process per job (see isolate.h). The pipe carries frames: a tag
 * byte, a 64-bit length, the payload. P = progress (a double), E = an error
 * item (pointer NUL detail NUL), D = the result document (JSON text),
 * C = a checkpoint (tm_checkpoint_pack bytes, handed to opts->checkpoint),
 * A = an artifact (name NUL type NUL bytes), S = the final status (int32,
 * always last). A child that ends without an S frame died. */
#include "isolate.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "pipeline.h"
#include "util.h"

#define MAX_FRAME ((uint64_t)1 << 31) /* 2 GiB: far above any real result */

/* ---- child ------------------------------------------------------------------ */

static int out_fd = -1;

static bool write_all(const void *p, size_t n) {
  const char *c = p;
  while (n) {
    ssize_t w = write(out_fd, c, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    c += w;
    n -= (size_t)w;
  }
  return true;
}

static bool frame(char tag, const void *a, size_t na, const void *b, size_t nb,
                  const void *c, size_t nc) {
  uint64_t len = na + nb + nc;
  return write_all(&tag, 1) && write_all(&len, sizeof len) && (!na || write_all(a, na)) &&
         (!nb || write_all(b, nb)) && (!nc || write_all(c, nc));
}

static void child_progress(void *user, double f) {
  (void)user;
  frame('P', &f, sizeof f, NULL, 0, NULL, 0);
}

static void child_checkpoint(void *user, const void *data, size_t len) {
  (void)user;
  frame('C', data, len, NULL, 0, NULL, 0);
}

static _Noreturn void child_main(const cJSON *scene, const tm_run_opts *parent_opts) {
  tm_run_opts opts = *parent_opts;
  opts.cancelled = NULL; /* the parent kills the child instead */
  opts.progress = child_progress;
  opts.checkpoint = parent_opts->checkpoint ? child_checkpoint : NULL;
  opts.resumed_steps = NULL;
  opts.user = NULL;
  tm_result res;
  tm_errors errs = {0};
  int32_t st = tm_result_init(&res);
  if (st == TM_OK) st = srv_scene_run(scene, &opts, &res, &errs);
  for (size_t i = 0; i < errs.count; i++)
    frame('E', errs.items[i].pointer, strlen(errs.items[i].pointer) + 1, errs.items[i].detail,
          strlen(errs.items[i].detail) + 1, NULL, 0);
  char *doc = res.doc ? cJSON_PrintUnformatted(res.doc) : NULL;
  if (doc) frame('D', doc, strlen(doc), NULL, 0, NULL, 0);
  for (size_t i = 0; i < res.n_artifacts; i++) {
    const tm_artifact *a = &res.artifacts[i];
    frame('A', a->name, strlen(a->name) + 1, a->type, strlen(a->type) + 1, a->data, a->size);
  }
  if (st == TM_OK && !doc) st = TM_ENOMEM;
  bool ok = frame('S', &st, sizeof st, NULL, 0, NULL, 0);
  _exit(ok ? 0 : 3);
}

/* ---- parent ----------------------------------------------------------------- */

typedef struct {
  char *p;
  size_t len, cap, pos;
} inbuf;

static bool in_add(inbuf *b, const char *d, size_t n) {
  if (b->len + n > b->cap) {
    size_t c = b->cap ? b->cap : 65536;
    while (c < b->len + n) c *= 2;
    if (c > MAX_FRAME + 64) return false;
    char *np = realloc(b->p, c);
    if (!np) return false;
    b->p = np;
    b->cap = c;
  }
  memcpy(b->p + b->len, d, n);
  b->len += n;
  return true;
}

/* Consumes every complete frame; returns 1 after S, 0 for more, -1 on a bad
 * frame. */
static int in_frames(inbuf *b, const tm_run_opts *opts, tm_result *res, tm_errors *errs,
                     int32_t *status) {
  for (;;) {
    if (b->len - b->pos < 9) break;
    char tag = b->p[b->pos];
    uint64_t n;
    memcpy(&n, b->p + b->pos + 1, sizeof n);
    if (n > MAX_FRAME) return -1;
    if (b->len - b->pos - 9 < n) break;
    const char *d = b->p + b->pos + 9;
    b->pos += 9 + n;
    switch (tag) {
    case 'P': {
      double f;
      if (n != sizeof f) return -1;
      memcpy(&f, d, sizeof f);
      if (opts && opts->progress) opts->progress(opts->user, f);
      break;
    }
    case 'E': {
      const char *ptr = d, *z = memchr(d, 0, n);
      if (!z || !memchr(z + 1, 0, n - (size_t)(z + 1 - d))) return -1;
      tm_errors_add(errs, ptr, "%s", z + 1);
      break;
    }
    case 'D': {
      cJSON *doc = cJSON_ParseWithLength(d, n);
      if (!doc) return -1;
      cJSON_Delete(res->doc);
      res->doc = doc;
      break;
    }
    case 'A': {
      const char *z1 = memchr(d, 0, n);
      const char *z2 = z1 ? memchr(z1 + 1, 0, n - (size_t)(z1 + 1 - d)) : NULL;
      if (!z2) return -1;
      size_t sz = n - (size_t)(z2 + 1 - d);
      unsigned char *data = malloc(sz ? sz : 1);
      if (!data) return -1;
      memcpy(data, z2 + 1, sz);
      if (tm_result_add_artifact(res, d, z1 + 1, data, sz) != TM_OK) return -1;
      break;
    }
    case 'C':
      if (opts && opts->checkpoint) opts->checkpoint(opts->user, d, n);
      break;
    case 'S':
      if (n != sizeof *status) return -1;
      memcpy(status, d, sizeof *status);
      return 1;
    default:
      return -1;
    }
  }
  /* Keep the buffer small: drop what was consumed. */
  if (b->pos > (1u << 20) || b->pos == b->len) {
    memmove(b->p, b->p + b->pos, b->len - b->pos);
    b->len -= b->pos;
    b->pos = 0;
  }
  return 0;
}

tm_status srv_isolated_run(const cJSON *scene, const tm_run_opts *opts, tm_result *res,
                           tm_errors *errs, int *died) {
  *died = 0;
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) {
    tm_errors_add(errs, "", "cannot create the worker pipe: %s", strerror(errno));
    return TM_EINTERNAL;
  }
  pid_t parent = getpid();
  pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    tm_errors_add(errs, "", "cannot fork the worker process: %s", strerror(errno));
    return TM_EINTERNAL;
  }
  if (pid == 0) {
    /* Dies with the daemon (also kill -9), and holds none of its sockets
     * or files: only the pipe, as descriptor 3. */
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(4);
    prctl(PR_SET_NAME, "tm-job");
    sigset_t none;
    sigemptyset(&none);
    pthread_sigmask(SIG_SETMASK, &none, NULL);
    signal(SIGPIPE, SIG_DFL);
    if (dup2(fds[1], 3) < 0) _exit(5);
    close_range(4, ~0U, 0);
    int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0) {
      dup2(devnull, 0);
      dup2(devnull, 1);
      if (devnull > 3) close(devnull);
    }
    out_fd = 3;
    child_main(scene, opts);
  }
  close(fds[1]);
  inbuf b = {0};
  int32_t status = TM_EINTERNAL;
  int got = 0;
  bool cancelled = false, bad = false;
  char chunk[65536];
  for (;;) {
    if (opts && opts->cancelled && opts->cancelled(opts->user)) {
      kill(pid, SIGKILL);
      cancelled = true;
      break;
    }
    struct pollfd p = {fds[0], POLLIN, 0};
    int pr = poll(&p, 1, 100);
    if (pr < 0 && errno != EINTR) break;
    if (pr <= 0) continue;
    ssize_t r = read(fds[0], chunk, sizeof chunk);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break; /* EOF: the child is gone */
    if (!in_add(&b, chunk, (size_t)r)) {
      bad = true;
      kill(pid, SIGKILL);
      break;
    }
    got = in_frames(&b, opts, res, errs, &status);
    if (got != 0) break;
  }
  close(fds[0]);
  free(b.p);
  int ws = 0;
  while (waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  if (cancelled) return TM_ECANCELED;
  if (got == 1) return (tm_status)status;
  if (WIFSIGNALED(ws))
    *died = WTERMSIG(ws);
  else
    *died = 128 + (WIFEXITED(ws) ? WEXITSTATUS(ws) : 0);
  tm_errors_clear(errs);
  if (bad || got < 0)
    tm_errors_add(errs, "", "the worker process sent a malformed or oversized answer");
  else if (WIFSIGNALED(ws))
    tm_errors_add(errs, "", "the worker process running the job died of signal %d (%s)",
                  WTERMSIG(ws), strsignal(WTERMSIG(ws)));
  else
    tm_errors_add(errs, "", "the worker process ended (status %d) without a result",
                  WIFEXITED(ws) ? WEXITSTATUS(ws) : -1);
  return TM_EINTERNAL;
}
