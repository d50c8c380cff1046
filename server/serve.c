/* `tumbler serve`: configuration, store (with crash recovery), worker pool,
 * HTTP, then wait for SIGTERM/SIGINT and drain: new jobs get 503, running
 * jobs get --grace seconds, what is left goes back to accepted, exit 0.
 * Signals are blocked in every thread and taken by sigwait in this one, so
 * no handler runs inside SQLite or an engine. */
#include <ctype.h>
#include <gsl/gsl_errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include "cli.h"
#include "config.h"
#include "http.h"
#include "jobs.h"
#include "slurm.h"
#include "store.h"

typedef struct {
  sigset_t sigs;
  srv_jobs *jobs;
  atomic_bool done; /* the drain ended; the signal that wakes us is our own */
} hurry_arg;

/* During a drain, a second SIGTERM/SIGINT ends the grace at once. */
static void *second_signal(void *p) {
  hurry_arg *h = p;
  int sig = 0;
  if (sigwait(&h->sigs, &sig) == 0 && !atomic_load(&h->done)) {
    fprintf(stderr, "tumbler serve: second signal: re-queueing the running jobs now\n");
    srv_jobs_hurry(h->jobs);
  }
  return NULL;
}

static int load_tokens(const char *path, srv_app *app) {
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "tumbler serve: cannot open --token-file %s\n", path);
    return -1;
  }
  char line[1024];
  size_t cap = 0;
  while (fgets(line, sizeof line, f)) {
    char *s = line;
    while (isspace((unsigned char)*s)) s++;
    size_t n = strlen(s);
    while (n && isspace((unsigned char)s[n - 1])) s[--n] = 0;
    if (!n || *s == '#') continue;
    /* "TOKEN" or "TOKEN SCOPE" (read, submit, all; default all). */
    int scope = SRV_SCOPE_ALL;
    char *sp = s + strcspn(s, " \t");
    if (*sp) {
      *sp++ = 0;
      while (isspace((unsigned char)*sp)) sp++;
      if (strcmp(sp, "read") == 0)
        scope = SRV_SCOPE_READ;
      else if (strcmp(sp, "submit") == 0)
        scope = SRV_SCOPE_SUBMIT;
      else if (strcmp(sp, "all") != 0) {
        fprintf(stderr, "tumbler serve: --token-file %s: unknown scope '%s' (read, submit, all)\n",
                path, sp);
        fclose(f);
        return -1;
      }
    }
    if (app->n_tokens == cap) {
      cap = cap ? cap * 2 : 8;
      char **t = realloc(app->tokens, cap * sizeof *t);
      if (t) app->tokens = t;
      int *sc = t ? realloc(app->token_scopes, cap * sizeof *sc) : NULL;
      if (sc) app->token_scopes = sc;
      if (!t || !sc) break;
    }
    app->token_scopes[app->n_tokens] = scope;
    app->tokens[app->n_tokens++] = strdup(s);
  }
  fclose(f);
  if (!app->n_tokens) {
    fprintf(stderr, "tumbler serve: --token-file %s holds no token\n", path);
    return -1;
  }
  return 0;
}

static void host_of(const char *listen, char *out, size_t cap) {
  const char *colon = strrchr(listen, ':');
  size_t n = colon ? (size_t)(colon - listen) : strlen(listen);
  if (n >= cap) n = cap - 1;
  memcpy(out, listen, n);
  out[n] = 0;
}

/* The Slurm executor from the configuration (serve --executor slurm). */
static srv_executor *make_slurm(const srv_config *cfg, srv_store *store, const tm_limits *limits) {
  char shared[1100], self[1024], err[1400];
  if (cfg->slurm_shared_dir[0]) {
    snprintf(shared, sizeof shared, "%s", cfg->slurm_shared_dir);
  } else {
    /* Beside the database: right on one machine, and a hint for a cluster. */
    char db[1024], *real;
    snprintf(db, sizeof db, "%s", cfg->db);
    char *slash = strrchr(db, '/');
    if (slash) *slash = 0;
    real = realpath(slash ? db : ".", NULL);
    snprintf(shared, sizeof shared, "%s/slurm", real ? real : ".");
    free(real);
  }
  ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  self[n > 0 ? n : 0] = 0;
  srv_slurm_config sc = {.store = store,
                         .partition = cfg->slurm_partition,
                         .account = cfg->slurm_account,
                         .sbatch_args = cfg->slurm_sbatch_args,
                         .shared_dir = shared,
                         .tumbler = cfg->slurm_tumbler[0] ? cfg->slurm_tumbler : self,
                         .poll_interval = cfg->slurm_poll_interval,
                         .time_factor = cfg->slurm_time_factor,
                         .threads_per_job = (int)cfg->threads_per_job,
                         .checkpoint_interval = cfg->checkpoint_interval,
                         .pack = (int)cfg->slurm_pack,
                         .limits = *limits};
  srv_executor *x = srv_slurm_create(&sc, err, sizeof err);
  if (!x) fprintf(stderr, "tumbler serve: --executor slurm: %s\n", err);
  else
    fprintf(stderr, "tumbler serve: executor slurm: shared dir %s, nodes run %s%s%s\n", shared,
            sc.tumbler, cfg->slurm_partition[0] ? ", partition " : "", cfg->slurm_partition);
  return x;
}

static int is_loopback(const char *host) {
  return strncmp(host, "127.", 4) == 0 || strcmp(host, "[::1]") == 0 ||
         strcmp(host, "localhost") == 0;
}

int srv_serve_main(int argc, char **argv) {
  static srv_config cfg;
  char err[1200];
  int rc = srv_config_load(&cfg, argc, argv, err, sizeof err);
  if (rc == 1) return 0;
  if (rc != 0) {
    fprintf(stderr, "tumbler serve: %s\n", err);
    return 2;
  }
  gsl_set_error_handler_off();
  signal(SIGPIPE, SIG_IGN);
  /* Every connection is a descriptor; take what the hard limit allows. */
  struct rlimit rl;
  if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < rl.rlim_max) {
    rl.rlim_cur = rl.rlim_max;
    setrlimit(RLIMIT_NOFILE, &rl);
  }

  srv_app app = {.cfg = &cfg};
  atomic_init(&app.draining, false);
  app.limits = (tm_limits){.max_elements = cfg.max_elements,
                           .max_steps = cfg.max_steps,
                           .max_bytes = cfg.max_bytes,
                           .max_seconds = cfg.max_seconds};
  if (cfg.token_file[0] && load_tokens(cfg.token_file, &app) != 0) return 2;
  char host[256];
  host_of(cfg.listen, host, sizeof host);
  if (!is_loopback(host) && !app.n_tokens)
    fprintf(stderr, "tumbler serve: WARNING: listening on %s without --token-file\n", host);

  /* Block before any thread starts so that every thread inherits the mask. */
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, NULL);

  int status = 1;
  void *http = NULL;
  srv_jobs *jobs = NULL;
  srv_store *store = NULL;
  srv_executor *executor = NULL;
  int64_t *seqs = NULL;
  size_t n_seqs = 0;
  /* Listen before opening the store: a second daemon whose port is taken
   * must not run crash recovery on the jobs the first one is running (the
   * store's lock on the file covers a second daemon on another port). */
  int port = 0;
  int listen_fd = srv_http_listen(cfg.listen, &port, err, sizeof err);
  if (listen_fd < 0) {
    fprintf(stderr, "tumbler serve: %s\n", err);
    goto out;
  }
  srv_store_set_check_seconds(cfg.integrity_timeout);
  store = srv_store_open(cfg.db, strcmp(cfg.synchronous, "full") == 0, err,
                                    sizeof err);
  if (!store) {
    fprintf(stderr, "tumbler serve: %s\n", err);
    goto out;
  }
  app.store = store;
  bool slurm = strcmp(cfg.executor, "slurm") == 0;
  /* On Slurm, attempts are the cluster's starts (requeues), not crashes of
   * this process: no poison rule; the jobs there are re-attached. */
  if ((!slurm && srv_store_fail_poison(store, cfg.max_attempts) < 0) ||
      srv_store_recover(store, &seqs, &n_seqs) != 0) {
    fprintf(stderr, "tumbler serve: crash recovery failed\n");
    goto out;
  }
  srv_jobs_config jc = {.store = store,
                        .workers = (int)cfg.workers,
                        .threads_per_job = (int)cfg.threads_per_job,
                        .nice = (int)cfg.worker_nice,
                        .sched = cfg.worker_sched,
                        .max_queue = cfg.max_queue,
                        .isolate = strcmp(cfg.isolation, "process") == 0,
                        .max_attempts = cfg.max_attempts,
                        .checkpoint_interval = cfg.checkpoint_interval,
                        .limits = app.limits};
  if (slurm && !(executor = jc.executor = make_slurm(&cfg, store, &app.limits))) goto out;
  jobs = srv_jobs_create(&jc);
  if (!jobs) {
    fprintf(stderr, "tumbler serve: cannot start the workers\n");
    goto out;
  }
  app.jobs = jobs;
  for (size_t i = 0; i < n_seqs; i++) srv_jobs_enqueue(jobs, seqs[i], false);
  if (n_seqs) fprintf(stderr, "tumbler serve: %zu accepted job(s) queued from the store\n", n_seqs);

  http = srv_http_start(&app, listen_fd, err, sizeof err);
  listen_fd = -1; /* taken over */
  if (!http) {
    fprintf(stderr, "tumbler serve: %s\n", err);
    srv_jobs_drain(jobs, 0);
    goto out;
  }
  printf("listening on http://%s:%d\n", host, port);
  fflush(stdout);
  if (slurm)
    fprintf(stderr, "tumbler serve: db %s, jobs to Slurm x %ld thread(s), max-queue %ld%s\n",
            cfg.db, cfg.threads_per_job, cfg.max_queue, app.n_tokens ? ", bearer auth on" : "");
  else
    fprintf(stderr, "tumbler serve: db %s, %ld worker(s) x %ld thread(s), max-queue %ld%s\n",
            cfg.db, cfg.workers, cfg.threads_per_job, cfg.max_queue,
            app.n_tokens ? ", bearer auth on" : "");

  int sig = 0;
  sigwait(&sigs, &sig);
  fprintf(stderr, "tumbler serve: %s: draining (grace %g s)\n",
          sig == SIGINT ? "SIGINT" : "SIGTERM", cfg.grace);
  atomic_store(&app.draining, true);
  hurry_arg ha = {.sigs = sigs, .jobs = jobs};
  atomic_init(&ha.done, false);
  pthread_t hurry;
  bool hurry_started = pthread_create(&hurry, NULL, second_signal, &ha) == 0;
  srv_jobs_drain(jobs, cfg.grace);
  if (hurry_started) {
    /* Wake the waiter if no second signal came. */
    atomic_store(&ha.done, true);
    pthread_kill(hurry, SIGTERM);
    pthread_join(hurry, NULL);
  }
  srv_http_stop(http);
  http = NULL;
  status = 0;
  fprintf(stderr, "tumbler serve: stopped\n");
out:
  srv_http_stop(http);
  srv_jobs_destroy(jobs);
  if (executor) executor->ops->destroy(executor);
  srv_store_close(store);
  if (listen_fd >= 0) close(listen_fd);
  free(seqs);
  for (size_t i = 0; i < app.n_tokens; i++) free(app.tokens[i]);
  free(app.tokens);
  free(app.token_scopes);
  return status;
}
