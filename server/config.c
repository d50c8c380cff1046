/* The option table of `tumbler serve` (Redis-style: typed entries with bounds
 * and defaults in one place). The same names serve as long flags
 * (--max-queue 10, --max-queue=10) and as config-file keys (max-queue = 10 or
 * max_queue = 10). */
#include "config.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tumbler/engine.h"
#include "util.h"

typedef enum { OPT_STR, OPT_LONG, OPT_DOUBLE, OPT_LIST } opt_type;

typedef struct {
  const char *name;
  opt_type type;
  size_t offset;
  size_t size;     /* bytes for strings */
  double lo, hi;   /* bounds for numbers */
  const char *help;
} opt_def;

#define F(field) offsetof(srv_config, field), sizeof(((srv_config *)0)->field)
static const opt_def options[] = {
    {"listen", OPT_STR, F(listen), 0, 0, "ADDR:PORT to listen on (port 0 = pick one)"},
    {"db", OPT_STR, F(db), 0, 0, "SQLite database file"},
    {"workers", OPT_LONG, F(workers), 1, 256, "simulation worker threads"},
    {"threads-per-job", OPT_LONG, F(threads_per_job), 1, 256, "OpenMP threads per job"},
    {"worker-nice", OPT_LONG, F(worker_nice), 0, 19, "nice of worker threads, so HTTP wins the CPU"},
    {"worker-sched", OPT_STR, F(worker_sched), 0, 0,
     "worker scheduling policy: batch, idle or other (Linux)"},
    {"http-threads", OPT_LONG, F(http_threads), 1, 64, "HTTP thread pool size"},
    {"max-queue", OPT_LONG, F(max_queue), 1, 10000000, "accepted jobs before 503"},
    {"max-body", OPT_LONG, F(max_body), 64, 1 << 30, "largest request body, bytes"},
    {"token-file", OPT_STR, F(token_file), 0, 0, "bearer tokens, one per line"},
    {"grace", OPT_DOUBLE, F(grace), 0, 86400, "SIGTERM drain grace, seconds"},
    {"cors-origin", OPT_LIST, F(cors), 0, 0, "allowed CORS origin (repeatable, * = any)"},
    {"max-elements", OPT_DOUBLE, F(max_elements), 0, 1e15, "per-job cells/particles (0 = none)"},
    {"max-steps", OPT_DOUBLE, F(max_steps), 0, 1e18, "per-job steps (0 = none)"},
    {"max-bytes", OPT_DOUBLE, F(max_bytes), 0, 1e15, "per-job memory, bytes (0 = none)"},
    {"max-seconds", OPT_DOUBLE, F(max_seconds), 0, 1e9, "per-job estimated seconds (0 = none)"},
    {"synchronous", OPT_STR, F(synchronous), 0, 0,
     "SQLite synchronous: full (fsync per group commit) or normal"},
    {"connection-timeout", OPT_DOUBLE, F(conn_timeout), 1, 3600, "idle connection timeout, s"},
    {"request-timeout", OPT_DOUBLE, F(request_timeout), 0, 3600,
     "deadline for a whole request (head and body), s (0 = none)"},
    {"max-attempts", OPT_LONG, F(max_attempts), 1, 1000,
     "starts of a job (crashes included) before it is failed"},
    {"isolation", OPT_STR, F(isolation), 0, 0,
     "process (each job in a worker process of its own) or thread"},
    {"checkpoint-interval", OPT_DOUBLE, F(checkpoint_interval), 0, 86400,
     "seconds between checkpoints of a running job, resumed after a restart (0 = off)"},
    {"integrity-timeout", OPT_DOUBLE, F(integrity_timeout), 0, 86400,
     "time bound of the start-up quick_check, s (0 = skip it)"},
    {"executor", OPT_STR, F(executor), 0, 0,
     "where jobs run: local (the worker threads) or slurm (sbatch on a cluster)"},
    {"slurm-partition", OPT_STR, F(slurm_partition), 0, 0, "sbatch --partition (slurm executor)"},
    {"slurm-account", OPT_STR, F(slurm_account), 0, 0, "sbatch --account (slurm executor)"},
    {"slurm-sbatch-args", OPT_STR, F(slurm_sbatch_args), 0, 0,
     "extra sbatch arguments, split at blanks (--qos=high --constraint=avx2)"},
    {"slurm-shared-dir", OPT_STR, F(slurm_shared_dir), 0, 0,
     "directory the daemon and the nodes share, same path on both (default: DB dir/slurm)"},
    {"slurm-tumbler", OPT_STR, F(slurm_tumbler), 0, 0,
     "path of tumbler on the nodes (default: this binary's path)"},
    {"slurm-poll-interval", OPT_DOUBLE, F(slurm_poll_interval), 0.05, 3600,
     "seconds between squeue polls"},
    {"slurm-time-factor", OPT_DOUBLE, F(slurm_time_factor), 0.1, 1000,
     "sbatch --time = the engine's estimate x this, + 1 minute"},
    {"slurm-pack", OPT_LONG, F(slurm_pack), 1, 1000,
     "sweep points / study children run one after the other by one array task"},
    {"config", OPT_STR, F(config), 0, 0, "key = value file with these names"},
};
#undef F
#define N_OPTIONS (sizeof options / sizeof options[0])

static void defaults(srv_config *c) {
  memset(c, 0, sizeof *c);
  snprintf(c->listen, sizeof c->listen, "127.0.0.1:8080");
  snprintf(c->db, sizeof c->db, "./var/tumbler.db");
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  c->workers = n / 2 > 1 ? n / 2 : 1;
  c->threads_per_job = 1;
  c->worker_nice = 10;
  snprintf(c->worker_sched, sizeof c->worker_sched, "batch");
  c->http_threads = 4;
  c->max_queue = 1000;
  c->max_body = 1 << 20;
  c->grace = 30;
  tm_limits l = tm_limits_default();
  c->max_elements = l.max_elements;
  c->max_steps = l.max_steps;
  c->max_bytes = l.max_bytes;
  c->max_seconds = l.max_seconds;
  /* FULL: a 201 means the job is on disk (fsync'ed), also across a power
   * loss; the group commit makes it cheap enough (store.c). */
  snprintf(c->synchronous, sizeof c->synchronous, "full");
  c->conn_timeout = 30;
  c->request_timeout = 60;
  c->max_attempts = 3;
  c->integrity_timeout = 10;
  snprintf(c->isolation, sizeof c->isolation, "process");
  c->checkpoint_interval = 60;
  snprintf(c->executor, sizeof c->executor, "local");
  c->slurm_poll_interval = 1;
  c->slurm_time_factor = 3;
  c->slurm_pack = 1;
}

static const opt_def *find(const char *name, size_t len) {
  char norm[64];
  if (len >= sizeof norm) return NULL;
  for (size_t i = 0; i < len; i++) norm[i] = name[i] == '_' ? '-' : name[i];
  norm[len] = 0;
  for (size_t i = 0; i < N_OPTIONS; i++)
    if (strcmp(options[i].name, norm) == 0) return &options[i];
  return NULL;
}

static int set(srv_config *c, const opt_def *o, const char *val, char *err,
               size_t errlen) {
  char *base = (char *)c + o->offset;
  switch (o->type) {
  case OPT_STR:
    if (strlen(val) >= o->size) {
      snprintf(err, errlen, "--%s: value too long", o->name);
      return -1;
    }
    snprintf(base, o->size, "%s", val);
    return 0;
  case OPT_LIST:
    if (c->n_cors >= SRV_MAX_CORS || strlen(val) >= sizeof c->cors[0]) {
      snprintf(err, errlen, "--%s: too many or too long", o->name);
      return -1;
    }
    snprintf(c->cors[c->n_cors++], sizeof c->cors[0], "%s", val);
    return 0;
  case OPT_LONG: {
    long v;
    if (!srv_parse_long(val, &v) || v < o->lo || v > o->hi) {
      snprintf(err, errlen, "--%s: expected an integer in [%.0f, %.0f], got '%s'",
               o->name, o->lo, o->hi, val);
      return -1;
    }
    *(long *)base = v;
    return 0;
  }
  case OPT_DOUBLE: {
    double v;
    if (!srv_parse_double(val, &v) || v < o->lo || v > o->hi) {
      snprintf(err, errlen, "--%s: expected a number in [%g, %g], got '%s'",
               o->name, o->lo, o->hi, val);
      return -1;
    }
    *(double *)base = v;
    return 0;
  }
  }
  return -1;
}

static char *trim(char *s) {
  while (isspace((unsigned char)*s)) s++;
  size_t n = strlen(s);
  while (n && isspace((unsigned char)s[n - 1])) s[--n] = 0;
  return s;
}

static int load_file(srv_config *c, const char *path, char *err, size_t errlen) {
  FILE *f = fopen(path, "r");
  if (!f) {
    snprintf(err, errlen, "--config %s: cannot open", path);
    return -1;
  }
  char line[2048];
  int lineno = 0, rc = 0;
  while (rc == 0 && fgets(line, sizeof line, f)) {
    lineno++;
    char *s = trim(line);
    if (!*s || *s == '#' || *s == ';') continue;
    char *eq = strchr(s, '=');
    if (!eq) {
      snprintf(err, errlen, "%s:%d: expected key = value", path, lineno);
      rc = -1;
      break;
    }
    *eq = 0;
    char *key = trim(s), *val = trim(eq + 1);
    size_t vl = strlen(val);
    if (vl >= 2 && val[0] == '"' && val[vl - 1] == '"') {
      val[vl - 1] = 0;
      val++;
    }
    const opt_def *o = find(key, strlen(key));
    if (!o || strcmp(o->name, "config") == 0) {
      snprintf(err, errlen, "%s:%d: unknown key '%s'", path, lineno, key);
      rc = -1;
      break;
    }
    char sub[1024];
    rc = set(c, o, val, sub, sizeof sub);
    if (rc) snprintf(err, errlen, "%s:%d: %s", path, lineno, sub);
  }
  fclose(f);
  return rc;
}

void srv_config_usage(void) {
  printf("usage: tumbler serve [options]\n");
  srv_config d;
  defaults(&d);
  for (size_t i = 0; i < N_OPTIONS; i++) {
    const opt_def *o = &options[i];
    const char *base = (const char *)&d + o->offset;
    char def[300];
    switch (o->type) {
    case OPT_STR: snprintf(def, sizeof def, "%s", base); break;
    case OPT_LIST: snprintf(def, sizeof def, "none"); break;
    case OPT_LONG: snprintf(def, sizeof def, "%ld", *(const long *)base); break;
    case OPT_DOUBLE: snprintf(def, sizeof def, "%g", *(const double *)base); break;
    }
    printf("  --%-20s %s (default: %s)\n", o->name, o->help, *def ? def : "none");
  }
}

int srv_config_load(srv_config *c, int argc, char **argv, char *err,
                    size_t errlen) {
  defaults(c);
  /* The file first, so that flags override it whatever their order. */
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    if (strncmp(a, "--config=", 9) == 0) {
      if (load_file(c, a + 9, err, errlen)) return -1;
      snprintf(c->config, sizeof c->config, "%s", a + 9);
    } else if (strcmp(a, "--config") == 0 && i + 1 < argc) {
      if (load_file(c, argv[i + 1], err, errlen)) return -1;
      snprintf(c->config, sizeof c->config, "%s", argv[i + 1]);
    }
  }
  int n_cors_file = c->n_cors;
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      srv_config_usage();
      return 1;
    }
    if (strncmp(a, "--", 2) != 0) {
      snprintf(err, errlen, "unexpected argument '%s'", a);
      return -1;
    }
    const char *name = a + 2, *eq = strchr(name, '=');
    const opt_def *o = find(name, eq ? (size_t)(eq - name) : strlen(name));
    if (!o) {
      snprintf(err, errlen, "unknown option '%s' (see --help)", a);
      return -1;
    }
    const char *val = eq ? eq + 1 : NULL;
    if (!val) {
      if (i + 1 >= argc) {
        snprintf(err, errlen, "--%s needs a value", o->name);
        return -1;
      }
      val = argv[++i];
    }
    if (strcmp(o->name, "config") == 0) continue;
    /* Origins on the command line replace those of the file. */
    if (o->type == OPT_LIST && n_cors_file > 0) {
      c->n_cors = 0;
      n_cors_file = 0;
    }
    if (set(c, o, val, err, errlen)) return -1;
  }
  if (strcmp(c->worker_sched, "batch") != 0 && strcmp(c->worker_sched, "idle") != 0 &&
      strcmp(c->worker_sched, "other") != 0) {
    snprintf(err, errlen, "--worker-sched: expected batch, idle or other");
    return -1;
  }
  if (strcmp(c->isolation, "process") != 0 && strcmp(c->isolation, "thread") != 0) {
    snprintf(err, errlen, "--isolation: expected process or thread");
    return -1;
  }
  if (strcmp(c->executor, "local") != 0 && strcmp(c->executor, "slurm") != 0) {
    snprintf(err, errlen, "--executor: expected local or slurm");
    return -1;
  }
  if (strcmp(c->synchronous, "normal") != 0 && strcmp(c->synchronous, "full") != 0) {
    snprintf(err, errlen, "--synchronous: expected normal or full");
    return -1;
  }
  return 0;
}
