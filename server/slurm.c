/* The Slurm executor (slurm.h). Layout of the shared directory, the same
 * path on the daemon's machine and on the nodes:
 *   tumbler-job.sh          the batch script (rewritten at every start)
 *   jobs/ID/scene.json      the stored scene; the node writes beside it:
 *          slurm-id         "JOBID RESTARTS" at the start of each attempt
 *          progress         fraction done (tumbler run --progress)
 *          checkpoint       resumed by a requeued attempt (--checkpoint)
 *          result.json      the result document, renamed into place at the end
 *          artifacts/       the artifacts (PNG snapshots), the same
 *          stderr           tumbler run's stderr (a problem document on failure)
 *          exit             the exit status, written last
 *   batch/TAG.list          the job ids of one sbatch, task i on line i + 1
 *   logs/TAG_N.out          the batch script's own output
 * A submission: intent rows (store) -> sbatch --parsable -> record the id
 * (store). A daemon that died between the first and the last finds the job
 * by its --job-name (TAG) in squeue, or by its slurm-id file, before it
 * submits again. The tracking thread polls squeue; a job that ended is
 * imported from its files in one transaction (the same srv_result_rows as a
 * local worker, so the stored rows are the same bytes). */
#include "slurm.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "children.h"
#include "jobs.h"
#include "metrics.h"
#include "pipeline.h"
#include "sse.h"
#include "store_slurm.h"
#include "tumbler/study.h"

extern char **environ;

#define MAX_ARGS 64
#define CMD_TIMEOUT_S 60.0

typedef struct {
  srv_executor base;
  srv_slurm_config cfg;
  char shared[1024], script[1100], tumbler[1024];
  char *extra[MAX_ARGS]; /* sbatch_args split */
  int n_extra;
  char *extra_buf;
  struct srv_jobs *jobs;
  pthread_t thread;
  bool started;
  pthread_mutex_t mu;
  pthread_cond_t cv;
  bool stopping, wake;
  /* Facts for /health and /metrics (under mu). */
  long by_state[6]; /* pending, running, completing, requeued, other, intended */
  char last_error[256];
  double last_poll; /* monotonic */
  char inflight[64]; /* tag of the sbatch the dispatcher is making, "" if none */
  unsigned long sbatch_calls, sbatch_jobs, sbatch_failures, imports, failures, cancels,
      reattached, found_after_crash, requeues;
  double lag_sum, lag_max, lag_last;
  unsigned long lag_count;
} slurm_x;

/* ---- running the Slurm commands ------------------------------------------------ */

/* Runs argv (looked up in PATH) with stdout into out and stderr into err
 * (each NUL-terminated, truncated to its cap). Returns the exit status, 128 +
 * signal, or -1 when it could not run (err says why). */
static int run_cmd(char *const argv[], char *out, size_t outcap, char *err, size_t errcap) {
  int po[2], pe[2];
  out[0] = err[0] = 0;
  if (pipe2(po, O_CLOEXEC) != 0) {
    snprintf(err, errcap, "pipe: %s", strerror(errno));
    return -1;
  }
  if (pipe2(pe, O_CLOEXEC) != 0) {
    close(po[0]);
    close(po[1]);
    snprintf(err, errcap, "pipe: %s", strerror(errno));
    return -1;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, po[1], 1);
  posix_spawn_file_actions_adddup2(&fa, pe[1], 2);
  posix_spawnattr_t at;
  posix_spawnattr_init(&at);
  /* The daemon blocks SIGTERM/SIGINT in every thread: the child must not. */
  sigset_t none, def;
  sigemptyset(&none);
  sigemptyset(&def);
  sigaddset(&def, SIGPIPE);
  sigaddset(&def, SIGTERM);
  sigaddset(&def, SIGINT);
  posix_spawnattr_setsigmask(&at, &none);
  posix_spawnattr_setsigdefault(&at, &def);
  posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  pid_t pid;
  int rc = posix_spawnp(&pid, argv[0], &fa, &at, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&at);
  close(po[1]);
  close(pe[1]);
  if (rc != 0) {
    close(po[0]);
    close(pe[0]);
    snprintf(err, errcap, "cannot run %s: %s", argv[0], strerror(rc));
    return -1;
  }
  size_t no = 0, ne = 0;
  struct pollfd fds[2] = {{.fd = po[0], .events = POLLIN}, {.fd = pe[0], .events = POLLIN}};
  double t_end = srv_mono() + CMD_TIMEOUT_S;
  int open_fds = 2;
  while (open_fds > 0) {
    int left = (int)((t_end - srv_mono()) * 1000);
    if (left <= 0) {
      kill(pid, SIGKILL);
      break;
    }
    if (poll(fds, 2, left) < 0 && errno != EINTR) break;
    for (int i = 0; i < 2; i++) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char chunk[4096];
      ssize_t k = read(fds[i].fd, chunk, sizeof chunk);
      if (k <= 0) {
        close(fds[i].fd);
        fds[i].fd = -1;
        open_fds--;
        continue;
      }
      char *dst = i == 0 ? out : err;
      size_t *len = i == 0 ? &no : &ne;
      size_t cap = i == 0 ? outcap : errcap;
      size_t take = (size_t)k < cap - 1 - *len ? (size_t)k : cap - 1 - *len;
      memcpy(dst + *len, chunk, take);
      *len += take;
      dst[*len] = 0;
    }
  }
  for (int i = 0; i < 2; i++)
    if (fds[i].fd >= 0) close(fds[i].fd);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  /* One line of stderr is enough for a message. */
  for (size_t i = ne; i > 0 && (err[i - 1] == '\n' || err[i - 1] == ' '); i--) err[i - 1] = 0;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

/* ---- files ------------------------------------------------------------------------ */

static int mkdir_p(const char *path) {
  char tmp[1200];
  snprintf(tmp, sizeof tmp, "%s", path);
  for (char *p = tmp + 1; *p; p++) {
    if (*p != '/') continue;
    *p = 0;
    if (mkdir(tmp, 0755) != 0 && errno != EEXIST) return -1;
    *p = '/';
  }
  return mkdir(tmp, 0755) != 0 && errno != EEXIST ? -1 : 0;
}

/* Writes a whole file through a rename, so a reader never sees half of it. */
static int write_file(const char *path, const char *data, size_t len, mode_t mode) {
  char tmp[1200];
  snprintf(tmp, sizeof tmp, "%s.part", path);
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) return -1;
  size_t off = 0;
  while (off < len) {
    ssize_t k = write(fd, data + off, len - off);
    if (k <= 0) {
      close(fd);
      return -1;
    }
    off += (size_t)k;
  }
  if (close(fd) != 0) return -1;
  return rename(tmp, path);
}

/* Reads a whole file (malloc'd, NUL-terminated), NULL when absent. */
static char *read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *p = srv_read_stream(f, (size_t)1 << 31, len);
  fclose(f);
  return p;
}

static void job_path(const slurm_x *x, const char *id, const char *name, char *out, size_t cap) {
  snprintf(out, cap, "%s/jobs/%s%s%s", x->shared, id, name ? "/" : "", name ? name : "");
}

/* The exit status the node wrote (and when, in Unix ms), or -1 if none. */
static int exit_status(const slurm_x *x, const char *id, int64_t *when_ms) {
  char p[1200];
  job_path(x, id, "exit", p, sizeof p);
  char *t = read_file(p, NULL);
  if (!t) return -1;
  int rc = atoi(t);
  free(t);
  struct stat sb;
  *when_ms = stat(p, &sb) == 0
                 ? (int64_t)sb.st_mtim.tv_sec * 1000 + sb.st_mtim.tv_nsec / 1000000
                 : srv_now_ms();
  return rc;
}

static void rm_rf(const char *path) {
  char *argv[] = {"rm", "-rf", (char *)path, NULL};
  char out[64], err[256];
  run_cmd(argv, out, sizeof out, err, sizeof err);
}

/* The batch script: arguments LIST INDEX-BASE SHARED TUMBLER THREADS CKPT_S.
 * Written by the daemon so that nodes need nothing but `tumbler`. */
static const char script_text[] =
    "#!/bin/bash\n"
    "# Written by tumbler serve (server/slurm.c): runs the jobs of one array\n"
    "# task (PACK lines of the batch list; one for a single job) with\n"
    "# `tumbler run`, the same pipeline as the daemon's own workers.\n"
    "list=$1 shared=$2 tumbler=$3 threads=$4 ckpt=$5 pack=${6:-1}\n"
    "export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-$threads}\n"
    "run_one() {\n"
    "  rm -f exit\n"
    "  echo \"${SLURM_JOB_ID:-0} ${SLURM_RESTART_COUNT:-0}\" > slurm-id\n"
    "  local ck=()\n"
    "  [ \"$ckpt\" != 0 ] && ck=(--checkpoint checkpoint --checkpoint-every \"$ckpt\")\n"
    "  rm -rf artifacts.part\n"
    "  \"$tumbler\" run --threads \"$threads\" \"${ck[@]}\" --progress progress \\\n"
    "    --artifacts artifacts.part scene.json > result.part 2> stderr\n"
    "  local rc=$?\n"
    "  if [ $rc -eq 0 ]; then\n"
    "    rm -rf artifacts && mv artifacts.part artifacts && mv result.part result.json || rc=4\n"
    "  fi\n"
    "  echo $rc > exit.part && mv exit.part exit\n"
    "  return $rc\n"
    "}\n"
    "first=$(( ${SLURM_ARRAY_TASK_ID:-0} * pack + 1 ))\n"
    "status=0\n"
    "for i in $(seq \"$first\" $(( first + pack - 1 ))); do\n"
    "  id=$(sed -n \"${i}p\" \"$list\")\n"
    "  [ -n \"$id\" ] || break\n"
    "  # Gone: imported after an earlier attempt of this task. Exit 0: done\n"
    "  # by it, not imported yet. Either way not again.\n"
    "  [ -d \"$shared/jobs/$id\" ] || continue\n"
    "  [ \"$(cat \"$shared/jobs/$id/exit\" 2>/dev/null)\" = 0 ] && continue\n"
    "  (cd \"$shared/jobs/$id\" && run_one) || status=$?\n"
    "done\n"
    "exit $status\n";

/* ---- Slurm states -------------------------------------------------------------------- */

typedef struct {
  char id[48], state[24], reason[128], name[96];
  int restarts;
} sq_entry;

static bool state_is(const char *s, const char *const *list) {
  for (; *list; list++)
    if (strcmp(s, *list) == 0) return true;
  return false;
}

static const char *const st_pending[] = {"PENDING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED",
                                         "RESV_DEL_HOLD", NULL};
static const char *const st_running[] = {"RUNNING", "CONFIGURING", "COMPLETING", "SUSPENDED",
                                         "STOPPED", "SIGNALING", "STAGE_OUT", "RESIZING",
                                         NULL};

/* squeue of this user's jobs whose name starts with "tumbler-": every array
 * task on a line of its own, jobs that ended while Slurm still keeps them
 * (MinJobAge) included. NULL on a failure (err set). */
static sq_entry *squeue_all(size_t *n, char *err, size_t errcap) {
  char *argv[] = {"squeue", "-h", "--me", "-r", "-t", "all", "-O",
                  "JobArrayID:|,State:|,RestartCnt:|,Name:|,Reason:|", NULL};
  size_t cap = (size_t)8 << 20;
  char *out = malloc(cap);
  if (!out) return NULL;
  int rc = run_cmd(argv, out, cap, err, errcap);
  *n = 0;
  if (rc != 0) {
    if (!err[0]) snprintf(err, errcap, "squeue exited %d", rc);
    free(out);
    return NULL;
  }
  size_t lines = 1;
  for (char *c = out; *c; c++) lines += *c == '\n';
  sq_entry *e = calloc(lines, sizeof *e);
  if (!e) {
    free(out);
    return NULL;
  }
  char *save = NULL;
  for (char *line = strtok_r(out, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
    char *f[5] = {0};
    char *p = line;
    for (int k = 0; k < 5 && p; k++) {
      f[k] = p;
      p = strchr(p, '|');
      if (p) *p++ = 0;
    }
    if (!f[4] || strncmp(f[3], "tumbler-", 8) != 0) continue;
    sq_entry *q = &e[(*n)++];
    snprintf(q->id, sizeof q->id, "%s", f[0]);
    snprintf(q->state, sizeof q->state, "%s", f[1]);
    q->restarts = atoi(f[2]);
    snprintf(q->name, sizeof q->name, "%s", f[3]);
    snprintf(q->reason, sizeof q->reason, "%s", f[4]);
    /* State names may carry a suffix ("CANCELLED by 0"). */
    char *sp = strchr(q->state, ' ');
    if (sp) *sp = 0;
  }
  free(out);
  return e;
}

static int cmp_entry(const void *a, const void *b) {
  return strcmp(((const sq_entry *)a)->id, ((const sq_entry *)b)->id);
}

static const sq_entry *find_entry(const sq_entry *e, size_t n, const char *id) {
  sq_entry key;
  snprintf(key.id, sizeof key.id, "%s", id);
  return bsearch(&key, e, n, sizeof *e, cmp_entry);
}

/* True when Slurm no longer knows the job (it ended and aged out). */
static bool slurm_forgot(const char *slurm_id) {
  char *argv[] = {"scontrol", "-o", "show", "job", (char *)slurm_id, NULL};
  char out[4096], err[512];
  int rc = run_cmd(argv, out, sizeof out, err, sizeof err);
  return rc != 0 && strstr(err, "Invalid job id") != NULL;
}

/* ---- ending a job -------------------------------------------------------------------- */

static void note_lag(slurm_x *x, int64_t ended_ms) {
  double lag = ended_ms > 0 ? (double)(srv_now_ms() - ended_ms) / 1000.0 : NAN;
  pthread_mutex_lock(&x->mu);
  x->imports++;
  if (isfinite(lag) && lag >= 0) {
    x->lag_sum += lag;
    x->lag_count++;
    x->lag_last = lag;
    if (lag > x->lag_max) x->lag_max = lag;
  }
  pthread_mutex_unlock(&x->mu);
}

static void ended(slurm_x *x, int64_t seq, const char *state) {
  srv_sse_status(seq, state, strcmp(state, "successful") == 0 ? 100 : NAN);
  srv_children_job_ended(srv_jobs_children(x->jobs), seq);
}

static void fail_job(slurm_x *x, const srv_slurm_row *r, const char *msg, int64_t ended_ms) {
  fprintf(stderr, "slurm: job %s (Slurm %s) failed: %s\n", r->id, r->slurm_id, msg);
  int rc = srv_slurm_fail(x->cfg.store, r->seq, msg, ended_ms);
  pthread_mutex_lock(&x->mu);
  x->failures++;
  pthread_mutex_unlock(&x->mu);
  if (rc == 0) ended(x, r->seq, "failed");
}

/* The detail of the problem document tumbler run left in stderr, if any. */
static void stderr_detail(const slurm_x *x, const char *id, char *out, size_t cap) {
  char p[1200];
  job_path(x, id, "stderr", p, sizeof p);
  out[0] = 0;
  char *t = read_file(p, NULL);
  if (!t) return;
  char *brace = strstr(t, "\n{");
  char *start = t[0] == '{' ? t : brace ? brace + 1 : NULL;
  cJSON *doc = start ? cJSON_Parse(start) : NULL;
  const cJSON *d = cJSON_GetObjectItemCaseSensitive(doc, "detail");
  if (cJSON_IsString(d)) {
    snprintf(out, cap, "%s", d->valuestring);
  } else {
    /* The last line, whatever it is. */
    size_t n = strlen(t);
    while (n && (t[n - 1] == '\n' || t[n - 1] == ' ')) t[--n] = 0;
    char *nl = strrchr(t, '\n');
    snprintf(out, cap, "%s", nl ? nl + 1 : t);
  }
  cJSON_Delete(doc);
  free(t);
}

/* Reads the result files of a job that exited 0 and imports them. */
static void import_job(slurm_x *x, const srv_slurm_row *r, int64_t ended_ms) {
  char p[1200], why[1800] = "";
  job_path(x, r->id, "result.json", p, sizeof p);
  size_t len = 0;
  char *text = read_file(p, &len);
  tm_result res = {0};
  cJSON *doc = text ? cJSON_ParseWithLength(text, len) : NULL;
  free(text);
  if (!doc) {
    snprintf(why, sizeof why, "Slurm job %s exited 0 but left no readable %s", r->slurm_id, p);
    fail_job(x, r, why, ended_ms);
    return;
  }
  /* `tumbler run` publishes the document for no job: undo exactly that, so
   * the rows are those a local worker stores. */
  cJSON_DeleteItemFromObjectCaseSensitive(doc, "job");
  res.doc = doc;
  const cJSON *a;
  cJSON_ArrayForEach(a, cJSON_GetObjectItemCaseSensitive(doc, "artifacts")) {
    const cJSON *name = cJSON_GetObjectItemCaseSensitive(a, "name");
    const cJSON *type = cJSON_GetObjectItemCaseSensitive(a, "type");
    if (!cJSON_IsString(name) || !cJSON_IsString(type) || strchr(name->valuestring, '/'))
      continue;
    char ap[1400];
    snprintf(ap, sizeof ap, "%s/jobs/%s/artifacts/%s", x->shared, r->id, name->valuestring);
    size_t sz = 0;
    char *data = read_file(ap, &sz);
    if (!data) {
      snprintf(why, sizeof why, "Slurm job %s: artifact %s missing in %s", r->slurm_id,
               name->valuestring, ap);
      break;
    }
    if (tm_result_add_artifact(&res, name->valuestring, type->valuestring,
                               (unsigned char *)data, sz) != TM_OK) {
      snprintf(why, sizeof why, "out of memory while importing the artifacts");
      break;
    }
  }
  if (why[0]) {
    tm_result_free(&res);
    fail_job(x, r, why, ended_ms);
    return;
  }
  srv_result_rows rr;
  if (!srv_result_rows_make(&rr, &res, true)) {
    srv_result_rows_free(&rr);
    tm_result_free(&res);
    fail_job(x, r, "out of memory while importing the result", ended_ms);
    return;
  }
  int rc = srv_slurm_import(x->cfg.store, r->seq, &rr.out, ended_ms);
  srv_result_rows_free(&rr);
  tm_result_free(&res);
  if (rc < 0) return; /* the store refused (disk full): the next poll tries again */
  note_lag(x, ended_ms);
  if (rc == 0) {
    ended(x, r->seq, "successful");
    job_path(x, r->id, NULL, p, sizeof p);
    rm_rf(p); /* the shared directory holds only what is in flight */
  }
}

/* A job Slurm ended otherwise than COMPLETED, or that it forgot. */
static void job_over(slurm_x *x, const srv_slurm_row *r, const sq_entry *q) {
  int64_t when = 0;
  int rc = exit_status(x, r->id, &when);
  if (rc == 0 && (!q || strcmp(q->state, "COMPLETED") == 0 || strcmp(q->state, "COMPLETING") == 0)) {
    import_job(x, r, when);
    return;
  }
  char detail[600] = "", msg[1400];
  if (rc > 0) stderr_detail(x, r->id, detail, sizeof detail);
  if (q)
    snprintf(msg, sizeof msg, "Slurm job %s ended %s (reason %s)", r->slurm_id, q->state,
             q->reason);
  else
    snprintf(msg, sizeof msg, "Slurm job %s is gone from the cluster%s", r->slurm_id,
             rc < 0 ? " without an exit status (lost with its node or the controller)" : "");
  if (rc >= 0) {
    size_t l = strlen(msg);
    snprintf(msg + l, sizeof msg - l, ", tumbler run exited %d%s%s", rc, detail[0] ? ": " : "",
             detail);
  }
  fail_job(x, r, msg, rc >= 0 ? when : srv_now_ms());
}

/* ---- the tracking round ------------------------------------------------------------- */

static void scancel_ids(char **ids, size_t n) {
  for (size_t i = 0; i < n;) {
    char *argv[MAX_ARGS + 2] = {"scancel"};
    int k = 1;
    while (i < n && k < MAX_ARGS) argv[k++] = ids[i++];
    argv[k] = NULL;
    char out[256], err[512];
    if (run_cmd(argv, out, sizeof out, err, sizeof err) != 0)
      fprintf(stderr, "slurm: scancel: %s\n", err);
  }
}

static double progress_of(const slurm_x *x, const char *id) {
  char p[1200];
  job_path(x, id, "progress", p, sizeof p);
  char *t = read_file(p, NULL);
  if (!t) return NAN;
  double f = strtod(t, NULL);
  free(t);
  if (!isfinite(f)) return NAN;
  return 100.0 * (f < 0 ? 0 : f > 1 ? 1 : f);
}

/* True when another job that is still wanted runs in r's Slurm task. */
static bool task_shared(const srv_slurm_row *rows, size_t n, const srv_slurm_row *r) {
  if (r->array_index < 0) return false;
  for (size_t i = 0; i < n; i++)
    if (&rows[i] != r && strcmp(rows[i].slurm_id, r->slurm_id) == 0 &&
        (strcmp(rows[i].job_state, "accepted") == 0 || strcmp(rows[i].job_state, "running") == 0))
      return true;
  return false;
}

static void poll_round(slurm_x *x) {
  size_t n = 0, nq = 0;
  srv_slurm_row *rows = srv_slurm_active(x->cfg.store, &n);
  long by[6] = {0};
  char err[512] = "";
  sq_entry *q = NULL;
  bool any_submitted = false;
  for (size_t i = 0; i < n; i++) any_submitted |= rows[i].slurm_id[0] != 0;
  if (any_submitted) {
    q = squeue_all(&nq, err, sizeof err);
    if (q) qsort(q, nq, sizeof *q, cmp_entry);
  }
  srv_slurm_obs *obs = calloc(n ? n : 1, sizeof *obs);
  char **cancel = calloc(n ? n : 1, sizeof *cancel);
  size_t n_obs = 0, n_cancel = 0;
  for (size_t i = 0; obs && cancel && i < n; i++) {
    srv_slurm_row *r = &rows[i];
    if (!r->slurm_id[0]) {
      /* sbatch in flight, or a crash before its record: the dispatcher
       * decides when the job comes back from the queue. A job that ended
       * meanwhile (dismissed) has nothing left to decide. */
      pthread_mutex_lock(&x->mu);
      bool inflight = strcmp(x->inflight, r->tag) == 0;
      pthread_mutex_unlock(&x->mu);
      if (!inflight && strcmp(r->job_state, "accepted") != 0 &&
          strcmp(r->job_state, "running") != 0)
        srv_slurm_forget(x->cfg.store, r->seq);
      else
        by[5]++;
      continue;
    }
    const sq_entry *e = q ? find_entry(q, nq, r->slurm_id) : NULL;
    if (strcmp(r->job_state, "dismissed") == 0 || strcmp(r->job_state, "successful") == 0 ||
        strcmp(r->job_state, "failed") == 0) {
      /* Dismissed over HTTP (or ended elsewhere): stop it on the cluster,
       * unless its array task also runs other jobs still wanted (pack). */
      if ((!e || state_is(e->state, st_pending) || state_is(e->state, st_running)) &&
          !task_shared(rows, n, r))
        cancel[n_cancel++] = r->slurm_id;
      srv_slurm_forget(x->cfg.store, r->seq);
      if (strcmp(r->job_state, "dismissed") == 0) {
        char p[1200];
        job_path(x, r->id, NULL, p, sizeof p);
        rm_rf(p);
      }
      continue;
    }
    if (!q) continue; /* squeue failed: nothing is known this round */
    if (!e) {
      /* Not in squeue: ended and aged out, or lost. Ask once more. */
      int64_t when;
      if (exit_status(x, r->id, &when) >= 0 || slurm_forgot(r->slurm_id)) job_over(x, r, NULL);
      continue;
    }
    bool pending = state_is(e->state, st_pending);
    bool running = state_is(e->state, st_running);
    if (pending)
      by[strcmp(e->state, "PENDING") == 0 && e->restarts == 0 ? 0 : 3]++;
    else if (running)
      by[strcmp(e->state, "COMPLETING") == 0 ? 2 : 1]++;
    else
      by[4]++;
    if (!pending && !running) {
      job_over(x, r, e);
      continue;
    }
    srv_slurm_obs *o = &obs[n_obs];
    *o = (srv_slurm_obs){.seq = r->seq, .slurm_state = e->state, .reason = e->reason,
                         .restarts = e->restarts, .progress = NAN};
    bool changed = strcmp(e->state, r->slurm_state) != 0 || e->restarts != r->restarts;
    if (running && strcmp(r->job_state, "accepted") == 0) {
      o->job_state = "running";
      changed = true;
    } else if (pending && strcmp(r->job_state, "running") == 0) {
      /* Requeued by Slurm (node failure, preemption, scontrol requeue). */
      o->job_state = "accepted";
      o->message = "requeued by Slurm";
      changed = true;
      pthread_mutex_lock(&x->mu);
      x->requeues++;
      pthread_mutex_unlock(&x->mu);
      fprintf(stderr, "slurm: job %s (Slurm %s) requeued (%s, restarts %d)\n", r->id,
              r->slurm_id, e->reason, e->restarts);
    }
    int64_t when = 0;
    int rc_file = running ? exit_status(x, r->id, &when) : -1;
    if (rc_file >= 0) {
      /* Its run is over (a packed task goes on with the next line, or
       * Slurm has yet to see the script end): no need to wait. */
      if (rc_file == 0) {
        import_job(x, r, when);
      } else {
        char detail[600], msg[900];
        stderr_detail(x, r->id, detail, sizeof detail);
        snprintf(msg, sizeof msg, "Slurm job %s: tumbler run exited %d%s%s", r->slurm_id,
                 rc_file, detail[0] ? ": " : "", detail);
        fail_job(x, r, msg, when);
      }
      continue;
    }
    if (running && strcmp(e->state, "RUNNING") == 0) {
      o->progress = progress_of(x, r->id);
      /* Half a percent is the resolution worth a write. */
      if (!isnan(o->progress) && (fabs(o->progress - r->progress) >= 0.5 || o->job_state))
        changed = true;
      else if (!o->job_state)
        o->progress = NAN;
    }
    if (changed) n_obs++;
  }
  if (n_obs && srv_slurm_observe(x->cfg.store, obs, n_obs) == 0) {
    for (size_t i = 0; i < n_obs; i++) {
      if (obs[i].job_state) srv_sse_status(obs[i].seq, obs[i].job_state, 0);
      if (!isnan(obs[i].progress)) srv_sse_progress(obs[i].seq, obs[i].progress);
    }
  }
  if (n_cancel) {
    scancel_ids(cancel, n_cancel);
    pthread_mutex_lock(&x->mu);
    x->cancels += n_cancel;
    pthread_mutex_unlock(&x->mu);
  }
  pthread_mutex_lock(&x->mu);
  memcpy(x->by_state, by, sizeof by);
  x->last_poll = srv_mono();
  if (any_submitted) snprintf(x->last_error, sizeof x->last_error, "%s", q ? "" : err);
  pthread_mutex_unlock(&x->mu);
  free(obs);
  free(cancel);
  free(q);
  free(rows);
}

static void *track_main(void *arg) {
  slurm_x *x = arg;
  pthread_setname_np(pthread_self(), "tm-slurm");
  pthread_mutex_lock(&x->mu);
  while (!x->stopping) {
    pthread_mutex_unlock(&x->mu);
    poll_round(x);
    pthread_mutex_lock(&x->mu);
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    double s = (double)until.tv_sec + 1e-9 * (double)until.tv_nsec + x->cfg.poll_interval;
    until.tv_sec = (time_t)s;
    until.tv_nsec = (long)((s - (double)until.tv_sec) * 1e9);
    while (!x->stopping && !x->wake)
      if (pthread_cond_timedwait(&x->cv, &x->mu, &until) != 0) break;
    x->wake = false;
  }
  pthread_mutex_unlock(&x->mu);
  return NULL;
}

/* ---- submission ----------------------------------------------------------------------- */

/* Looks a tag up on the cluster: the Slurm job id of its sbatch ("123", the
 * array's id for an array), "" when Slurm has no job of that name. -1 when
 * squeue failed. */
static int find_tag(const char *tag, char *job_id, size_t cap) {
  char name[128];
  snprintf(name, sizeof name, "--name=%s", tag);
  char *argv[] = {"squeue", "-h", "--me", "-t", "all", name, "-O", "ArrayJobID:|", NULL};
  char out[4096], err[512];
  job_id[0] = 0;
  if (run_cmd(argv, out, sizeof out, err, sizeof err) != 0) return -1;
  size_t k = strcspn(out, "|\n");
  if (k >= cap) k = cap - 1;
  memcpy(job_id, out, k);
  job_id[k] = 0;
  return 0;
}

/* A job left with only an intent (a daemon that died during sbatch, or an
 * sbatch whose answer was lost): 1 if it was submitted after all (the id is
 * then recorded), 0 if the cluster has no such job, -1 when that cannot be
 * told now (squeue failing): submitting again could make it twice. */
static int resolve_intent(slurm_x *x, const srv_slurm_row *r) {
  char job_id[64];
  if (find_tag(r->tag, job_id, sizeof job_id) != 0) return -1;
  if (!job_id[0]) {
    /* Ended and aged out of Slurm's memory? Its attempt left slurm-id. */
    char p[1200];
    job_path(x, r->id, "slurm-id", p, sizeof p);
    char *t = read_file(p, NULL);
    if (t && r->array_index < 0) snprintf(job_id, sizeof job_id, "%lld", atoll(t));
    free(t);
    /* (An array task's file names its own id, not the array's: such a job
     * is submitted again, which only repeats finished work.) */
  }
  if (!job_id[0] || strcmp(job_id, "0") == 0) return 0;
  if (srv_slurm_record(x->cfg.store, r->tag, job_id, r->array_index >= 0) != 0) return -1;
  pthread_mutex_lock(&x->mu);
  x->found_after_crash++;
  pthread_mutex_unlock(&x->mu);
  fprintf(stderr, "slurm: job %s was submitted before the restart as Slurm job %s\n", r->id,
          job_id);
  return 1;
}

/* Starts a job on the daemon itself: a study (its children come back
 * through the queue) or a scene that fails its check. True when taken. */
static bool take_locally(slurm_x *x, int64_t seq, tm_estimate *est) {
  char *text = srv_store_scene(x->cfg.store, seq);
  if (!text) return false;
  cJSON *problem = NULL;
  cJSON *scene = srv_scene_load(text, strlen(text), &x->cfg.limits, est, &problem);
  free(text);
  if (!scene) {
    const cJSON *d = cJSON_GetObjectItemCaseSensitive(problem, "detail");
    if (srv_store_start(x->cfg.store, seq)) {
      srv_store_fail(x->cfg.store, seq, cJSON_IsString(d) ? d->valuestring : "invalid scene");
      ended(x, seq, "failed");
    }
    cJSON_Delete(problem);
    return true;
  }
  bool study = tm_study_present(scene);
  if (study && srv_store_start(x->cfg.store, seq)) {
    srv_sse_status(seq, "running", 0);
    srv_children_start(srv_jobs_children(x->jobs), seq, scene);
  }
  cJSON_Delete(scene);
  return study;
}

/* --time in minutes and --mem in MiB from the estimate. */
static void limits_of(const slurm_x *x, const tm_estimate *est, long *minutes, long *mib) {
  double sec = isfinite(est->seconds) && est->seconds > 0 ? est->seconds : 60;
  double threads = x->cfg.threads_per_job > 0 ? x->cfg.threads_per_job : 1;
  (void)threads; /* the estimate is for one core: more threads only go faster */
  double m = ceil(sec * x->cfg.time_factor / 60.0) + 1;
  *minutes = m > 525600 ? 525600 : (long)m;
  double bytes = isfinite(est->bytes) && est->bytes > 0 ? est->bytes : 0;
  /* The process itself (binary, OpenMP, cJSON copies of the series) on top. */
  double mb = ceil(bytes * 1.5 / 1048576.0) + 128;
  *mib = mb > 1e8 ? 100000000L : (long)mb;
}

static void slurm_submit(srv_executor *base, const int64_t *seqs, size_t n) {
  slurm_x *x = (slurm_x *)base;
  int64_t *todo = calloc(n, sizeof *todo);
  int64_t *defer = calloc(n, sizeof *defer); /* back to the queue after a pause */
  size_t n_defer = 0;
  char (*ids)[32] = calloc(n, sizeof *ids);
  bool *ok = calloc(n, sizeof *ok);
  if (!todo || !ids || !ok || !defer) goto out;
  size_t m = 0;
  tm_estimate worst = {0};
  for (size_t i = 0; i < n; i++) {
    srv_slurm_row r;
    if (srv_slurm_get(x->cfg.store, seqs[i], &r)) {
      if (r.slurm_id[0]) {
        /* On the cluster already (queued again by the restart): tracked. */
        pthread_mutex_lock(&x->mu);
        x->reattached++;
        pthread_mutex_unlock(&x->mu);
        continue;
      }
      int found = resolve_intent(x, &r);
      if (found == 1) continue;
      if (found < 0) {
        defer[n_defer++] = seqs[i];
        continue;
      }
    }
    tm_estimate est = {0};
    if (take_locally(x, seqs[i], &est)) continue;
    if (!srv_slurm_job_id(x->cfg.store, seqs[i], ids[m])) continue;
    char d[1200], p[1300];
    job_path(x, ids[m], NULL, d, sizeof d);
    char *scene = srv_store_scene(x->cfg.store, seqs[i]);
    snprintf(p, sizeof p, "%s/scene.json", d);
    if (!scene || mkdir_p(d) != 0 || write_file(p, scene, strlen(scene), 0644) != 0) {
      fprintf(stderr, "slurm: cannot write %s: %s\n", p, strerror(errno));
      free(scene);
      if (srv_store_start(x->cfg.store, seqs[i])) {
        srv_store_fail(x->cfg.store, seqs[i], "cannot write the scene into the shared directory");
        ended(x, seqs[i], "failed");
      }
      continue;
    }
    free(scene);
    if (est.seconds > worst.seconds) worst.seconds = est.seconds;
    if (est.bytes > worst.bytes) worst.bytes = est.bytes;
    todo[m++] = seqs[i];
  }
  if (!m) goto out;
  bool array = m > 1;
  char tag[64];
  snprintf(tag, sizeof tag, "tumbler-%s-%llx", ids[0], (unsigned long long)srv_now_ms());
  /* The list of the batch, one job id a line: task i runs line i + 1. */
  srv_buf list = {.limit = (size_t)1 << 26};
  for (size_t i = 0; i < m; i++) srv_buf_printf(&list, "%s\n", ids[i]);
  char listp[1200];
  snprintf(listp, sizeof listp, "%s/batch/%s.list", x->shared, tag);
  if (list.failed || write_file(listp, list.p, list.len, 0644) != 0) {
    srv_buf_free(&list);
    fprintf(stderr, "slurm: cannot write %s\n", listp);
    goto out; /* the jobs stay accepted in the store: the next start retries */
  }
  srv_buf_free(&list);
  /* An array task runs `pack` consecutive lines of the list. */
  int pack = array ? x->cfg.pack : 0;
  size_t tasks = array ? (m + (size_t)pack - 1) / (size_t)pack : 1;
  pthread_mutex_lock(&x->mu);
  snprintf(x->inflight, sizeof x->inflight, "%s", tag);
  pthread_mutex_unlock(&x->mu);
  long intended = srv_slurm_intend(x->cfg.store, todo, m, tag, pack, ok);
  if (intended <= 0) goto out; /* dismissed meanwhile, or the store refused */

  long minutes, mib;
  /* A task runs up to `pack` jobs one after the other. */
  if (pack > 1) worst.seconds *= (double)((size_t)pack < m ? (size_t)pack : m);
  limits_of(x, &worst, &minutes, &mib);
  char a_name[128], a_out[1300], a_time[32], a_mem[32], a_cpus[32], a_part[300], a_acct[300],
      a_array[48], a_threads[16], a_ckpt[32], a_pack[16];
  snprintf(a_name, sizeof a_name, "--job-name=%s", tag);
  snprintf(a_out, sizeof a_out, "--output=%s/logs/%s_%s.out", x->shared, tag, array ? "%a" : "0");
  snprintf(a_time, sizeof a_time, "--time=%ld", minutes);
  snprintf(a_mem, sizeof a_mem, "--mem=%ldM", mib);
  snprintf(a_cpus, sizeof a_cpus, "--cpus-per-task=%d", x->cfg.threads_per_job);
  snprintf(a_array, sizeof a_array, "--array=0-%zu", tasks - 1);
  snprintf(a_pack, sizeof a_pack, "%d", pack > 0 ? pack : 1);
  snprintf(a_threads, sizeof a_threads, "%d", x->cfg.threads_per_job);
  snprintf(a_ckpt, sizeof a_ckpt, "%g", x->cfg.checkpoint_interval);
  char *argv[MAX_ARGS * 2] = {"sbatch", "--parsable", a_name, "--comment=tumbler",
                              a_out, "--open-mode=append", a_time, a_mem, a_cpus,
                              "--requeue"};
  int k = 10;
  if (x->cfg.partition && x->cfg.partition[0]) {
    snprintf(a_part, sizeof a_part, "--partition=%s", x->cfg.partition);
    argv[k++] = a_part;
  }
  if (x->cfg.account && x->cfg.account[0]) {
    snprintf(a_acct, sizeof a_acct, "--account=%s", x->cfg.account);
    argv[k++] = a_acct;
  }
  if (array) argv[k++] = a_array;
  for (int i = 0; i < x->n_extra; i++) argv[k++] = x->extra[i];
  argv[k++] = x->script;
  argv[k++] = listp;
  argv[k++] = x->shared;
  argv[k++] = x->tumbler;
  argv[k++] = a_threads;
  argv[k++] = a_ckpt;
  argv[k++] = a_pack;
  argv[k] = NULL;
  char out[4096], err[2048];
  int rc = -1;
  for (int attempt = 0; attempt < 3; attempt++) {
    rc = run_cmd(argv, out, sizeof out, err, sizeof err);
    pthread_mutex_lock(&x->mu);
    x->sbatch_calls++;
    if (rc != 0) x->sbatch_failures++;
    pthread_mutex_unlock(&x->mu);
    /* Retry what looks transient (the controller busy or restarting). */
    if (rc == 0 || !(strstr(err, "contact") || strstr(err, "timed out") || strstr(err, "Socket")))
      break;
    sleep(1 + attempt);
  }
  long id = rc == 0 ? atol(out) : 0;
  if (id <= 0 && rc != 0 && (strstr(err, "contact") || strstr(err, "timed out") ||
                             strstr(err, "Socket"))) {
    /* The controller is away. The intent rows stay: the job may have been
     * taken before the answer was lost, which the next try asks squeue. */
    fprintf(stderr, "slurm: sbatch failed (%s); the jobs stay accepted and are tried again\n",
            err);
    for (size_t i = 0; i < m; i++)
      if (ok[i]) defer[n_defer++] = todo[i];
    goto out;
  }
  if (id <= 0) {
    char msg[2300];
    snprintf(msg, sizeof msg, "sbatch refused the job: %s", err[0] ? err : "no job id");
    fprintf(stderr, "slurm: %s\n", msg);
    srv_slurm_unintend(x->cfg.store, tag, msg);
    for (size_t i = 0; i < m; i++)
      if (ok[i]) ended(x, todo[i], "failed");
    goto out;
  }
  char job_id[32];
  snprintf(job_id, sizeof job_id, "%ld", id);
  /* Fault injection (tests/slurm): die as a crash would, after sbatch and
   * before the record, to prove that the next start finds the job. */
  const char *die = getenv("TUMBLER_TEST_SLURM_DIE_AFTER_SBATCH");
  if (die && strcmp(die, "1") == 0) {
    fprintf(stderr, "slurm: TUMBLER_TEST_SLURM_DIE_AFTER_SBATCH: dying after Slurm job %s\n",
            job_id);
    _exit(137);
  }
  if (srv_slurm_record(x->cfg.store, tag, job_id, array) != 0)
    fprintf(stderr, "slurm: Slurm job %s submitted but not recorded; the next start finds it"
            " by its name %s\n", job_id, tag);
  pthread_mutex_lock(&x->mu);
  x->sbatch_jobs += (unsigned long)intended;
  pthread_mutex_unlock(&x->mu);
out:
  pthread_mutex_lock(&x->mu);
  x->inflight[0] = 0;
  pthread_mutex_unlock(&x->mu);
  if (n_defer) {
    sleep(5); /* the dispatcher waits with them: the cluster is away anyway */
    for (size_t i = 0; i < n_defer; i++) srv_jobs_enqueue(x->jobs, defer[i], false);
  }
  free(defer);
  free(todo);
  free(ids);
  free(ok);
}

/* ---- the rest of the interface ---------------------------------------------------------- */

static void wake_tracker(slurm_x *x) {
  pthread_mutex_lock(&x->mu);
  x->wake = true;
  pthread_cond_signal(&x->cv);
  pthread_mutex_unlock(&x->mu);
}

static void slurm_cancel(srv_executor *base, int64_t seq) {
  (void)seq; /* the tracker scancels every row whose job is dismissed */
  wake_tracker((slurm_x *)base);
}

static void slurm_poll(srv_executor *base) { poll_round((slurm_x *)base); }

static int slurm_start(srv_executor *base, struct srv_jobs *jobs) {
  slurm_x *x = (slurm_x *)base;
  x->jobs = jobs;
  if (pthread_create(&x->thread, NULL, track_main, x) != 0) return -1;
  x->started = true;
  return 0;
}

static const char *const state_names[6] = {"pending", "running", "completing", "requeued",
                                           "other", "submitting"};

static void slurm_health(srv_executor *base, cJSON *o) {
  slurm_x *x = (slurm_x *)base;
  cJSON *s = cJSON_AddObjectToObject(o, "slurm");
  if (!s) return;
  pthread_mutex_lock(&x->mu);
  cJSON_AddStringToObject(s, "partition", x->cfg.partition ? x->cfg.partition : "");
  cJSON_AddStringToObject(s, "shared_dir", x->shared);
  cJSON *j = cJSON_AddObjectToObject(s, "jobs");
  for (int i = 0; j && i < 6; i++) cJSON_AddNumberToObject(j, state_names[i], (double)x->by_state[i]);
  cJSON_AddNumberToObject(s, "sbatch_calls", (double)x->sbatch_calls);
  cJSON_AddNumberToObject(s, "submitted", (double)x->sbatch_jobs);
  cJSON_AddNumberToObject(s, "imported", (double)x->imports);
  cJSON_AddNumberToObject(s, "failed", (double)x->failures);
  cJSON_AddNumberToObject(s, "requeues_seen", (double)x->requeues);
  cJSON_AddNumberToObject(s, "reattached", (double)x->reattached);
  cJSON_AddNumberToObject(s, "found_after_restart", (double)x->found_after_crash);
  cJSON_AddNumberToObject(s, "import_lag_last_s", x->lag_count ? x->lag_last : 0);
  cJSON_AddNumberToObject(s, "import_lag_mean_s", x->lag_count ? x->lag_sum / (double)x->lag_count : 0);
  cJSON_AddNumberToObject(s, "import_lag_max_s", x->lag_max);
  cJSON_AddNumberToObject(s, "last_poll_age_s", x->last_poll > 0 ? srv_mono() - x->last_poll : -1);
  cJSON_AddStringToObject(s, "controller", x->last_error[0] ? x->last_error : "ok");
  pthread_mutex_unlock(&x->mu);
}

static void slurm_metrics(srv_executor *base, srv_buf *b) {
  slurm_x *x = (slurm_x *)base;
  pthread_mutex_lock(&x->mu);
  srv_buf_printf(b, "# HELP tumbler_slurm_jobs Jobs on the Slurm cluster, by Slurm state.\n"
                    "# TYPE tumbler_slurm_jobs gauge\n");
  for (int i = 0; i < 6; i++)
    srv_buf_printf(b, "tumbler_slurm_jobs{state=\"%s\"} %ld\n", state_names[i], x->by_state[i]);
  srv_buf_printf(b, "# HELP tumbler_slurm_sbatch_total sbatch invocations.\n"
                    "# TYPE tumbler_slurm_sbatch_total counter\ntumbler_slurm_sbatch_total %lu\n",
                 x->sbatch_calls);
  srv_buf_printf(b, "# HELP tumbler_slurm_submitted_total Jobs submitted (array tasks count one each).\n"
                    "# TYPE tumbler_slurm_submitted_total counter\n"
                    "tumbler_slurm_submitted_total %lu\n", x->sbatch_jobs);
  srv_buf_printf(b, "# HELP tumbler_slurm_imported_total Results imported from the cluster.\n"
                    "# TYPE tumbler_slurm_imported_total counter\n"
                    "tumbler_slurm_imported_total %lu\n", x->imports);
  srv_buf_printf(b, "# HELP tumbler_slurm_failed_total Jobs that failed on the cluster.\n"
                    "# TYPE tumbler_slurm_failed_total counter\n"
                    "tumbler_slurm_failed_total %lu\n", x->failures);
  srv_buf_printf(b, "# HELP tumbler_slurm_requeues_total Slurm requeues seen.\n"
                    "# TYPE tumbler_slurm_requeues_total counter\n"
                    "tumbler_slurm_requeues_total %lu\n", x->requeues);
  srv_buf_printf(b, "# HELP tumbler_slurm_import_lag_seconds From the node's exit status to the"
                    " result in the store.\n# TYPE tumbler_slurm_import_lag_seconds summary\n"
                    "tumbler_slurm_import_lag_seconds_sum %.6f\n"
                    "tumbler_slurm_import_lag_seconds_count %lu\n"
                    "# HELP tumbler_slurm_import_lag_max_seconds Largest import lag.\n"
                    "# TYPE tumbler_slurm_import_lag_max_seconds gauge\n"
                    "tumbler_slurm_import_lag_max_seconds %.6f\n",
                 x->lag_sum, x->lag_count, x->lag_max);
  srv_buf_printf(b, "# HELP tumbler_slurm_up 1 when the last squeue worked.\n"
                    "# TYPE tumbler_slurm_up gauge\ntumbler_slurm_up %d\n",
                 x->last_error[0] ? 0 : 1);
  pthread_mutex_unlock(&x->mu);
}

static void slurm_stop(srv_executor *base) {
  slurm_x *x = (slurm_x *)base;
  pthread_mutex_lock(&x->mu);
  x->stopping = true;
  pthread_cond_signal(&x->cv);
  pthread_mutex_unlock(&x->mu);
  if (x->started) pthread_join(x->thread, NULL);
  x->started = false;
}

static void slurm_destroy(srv_executor *base) {
  slurm_x *x = (slurm_x *)base;
  if (!x) return;
  slurm_stop(base);
  pthread_mutex_destroy(&x->mu);
  pthread_cond_destroy(&x->cv);
  free(x->extra_buf);
  free(x);
}

static const srv_executor_ops slurm_ops = {
    .name = "slurm",
    .start = slurm_start,
    .submit = slurm_submit,
    .cancel = slurm_cancel,
    .poll = slurm_poll,
    .health = slurm_health,
    .metrics = slurm_metrics,
    .stop = slurm_stop,
    .destroy = slurm_destroy,
};

srv_executor *srv_slurm_create(const srv_slurm_config *cfg, char *err, size_t errlen) {
  if (!cfg->shared_dir || cfg->shared_dir[0] != '/') {
    snprintf(err, errlen, "slurm-shared-dir must be an absolute path (the same on the nodes)");
    return NULL;
  }
  slurm_x *x = calloc(1, sizeof *x);
  if (!x) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  x->base.ops = &slurm_ops;
  x->cfg = *cfg;
  if (x->cfg.poll_interval <= 0) x->cfg.poll_interval = 1;
  if (x->cfg.time_factor <= 0) x->cfg.time_factor = 3;
  if (x->cfg.threads_per_job < 1) x->cfg.threads_per_job = 1;
  if (x->cfg.pack < 1) x->cfg.pack = 1;
  snprintf(x->shared, sizeof x->shared, "%s", cfg->shared_dir);
  snprintf(x->tumbler, sizeof x->tumbler, "%s", cfg->tumbler);
  snprintf(x->script, sizeof x->script, "%s/tumbler-job.sh", x->shared);
  pthread_mutex_init(&x->mu, NULL);
  pthread_cond_init(&x->cv, NULL);
  x->extra_buf = strdup(cfg->sbatch_args ? cfg->sbatch_args : "");
  char *save = NULL;
  for (char *t = x->extra_buf ? strtok_r(x->extra_buf, " \t", &save) : NULL;
       t && x->n_extra < MAX_ARGS - 16; t = strtok_r(NULL, " \t", &save))
    x->extra[x->n_extra++] = t;
  char p[1200];
  const char *subs[] = {"jobs", "batch", "logs"};
  for (int i = 0; i < 3; i++) {
    snprintf(p, sizeof p, "%s/%s", x->shared, subs[i]);
    if (mkdir_p(p) != 0) {
      snprintf(err, errlen, "cannot create %s: %s", p, strerror(errno));
      slurm_destroy(&x->base);
      return NULL;
    }
  }
  if (write_file(x->script, script_text, sizeof script_text - 1, 0755) != 0) {
    snprintf(err, errlen, "cannot write %s: %s", x->script, strerror(errno));
    slurm_destroy(&x->base);
    return NULL;
  }
  return &x->base;
}
