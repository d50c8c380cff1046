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
  const char *def; /* default, as it would be given (NULL: none, or set in defaults()) */
  const char *const *choices; /* NULL-terminated: the only values a string may take */
} opt_def;

static const char *const sched_choices[] = {"batch", "idle", "other", NULL};
static const char *const sync_choices[] = {"normal", "full", NULL};
static const char *const isolation_choices[] = {"process", "thread", NULL};
static const char *const executor_choices[] = {"local", "slurm", NULL};

#define F(field) offsetof(srv_config, field), sizeof(((srv_config *)0)->field)
static const opt_def options[] = {
    {"listen", OPT_STR, F(listen), 0, 0, "ADDR:PORT to listen on (port 0 = pick one)",
     .def = "127.0.0.1:8080"},
    {"db", OPT_STR, F(db), 0, 0, "SQLite database file", .def = "./var/tumbler.db"},
    {"workers", OPT_LONG, F(workers), 1, 256, "simulation worker threads",
     .def = NULL /* half the cores: defaults() */},
    {"threads-per-job", OPT_LONG, F(threads_per_job), 1, 256, "OpenMP threads per job",
     .def = "1"},
    {"worker-nice", OPT_LONG, F(worker_nice), 0, 19,
     "nice of worker threads, so HTTP wins the CPU", .def = "10"},
    {"worker-sched", OPT_STR, F(worker_sched), 0, 0,
     "worker scheduling policy: batch, idle or other (Linux)", .def = "batch",
     .choices = sched_choices},
    {"http-threads", OPT_LONG, F(http_threads), 1, 64, "HTTP thread pool size", .def = "4"},
    {"max-queue", OPT_LONG, F(max_queue), 1, 10000000, "accepted jobs before 503",
     .def = "1000"},
    {"max-body", OPT_LONG, F(max_body), 64, 1 << 30, "largest request body, bytes",
     .def = "1048576"},
    {"token-file", OPT_STR, F(token_file), 0, 0, "bearer tokens, one per line", .def = NULL},
    {"grace", OPT_DOUBLE, F(grace), 0, 86400, "SIGTERM drain grace, seconds", .def = "30"},
    {"cors-origin", OPT_LIST, F(cors), 0, 0, "allowed CORS origin (repeatable, * = any)",
     .def = NULL},
    /* the per-job limits default to tm_limits_default(): defaults() */
    {"max-elements", OPT_DOUBLE, F(max_elements), 0, 1e15, "per-job cells/particles (0 = none)",
     .def = NULL},
    {"max-steps", OPT_DOUBLE, F(max_steps), 0, 1e18, "per-job steps (0 = none)", .def = NULL},
    {"max-bytes", OPT_DOUBLE, F(max_bytes), 0, 1e15, "per-job memory, bytes (0 = none)",
     .def = NULL},
    {"max-seconds", OPT_DOUBLE, F(max_seconds), 0, 1e9, "per-job estimated seconds (0 = none)",
     .def = NULL},
    {"synchronous", OPT_STR, F(synchronous), 0, 0,
     "SQLite synchronous: full (fsync per group commit) or normal", .def = "full",
     .choices = sync_choices},
    {"connection-timeout", OPT_DOUBLE, F(conn_timeout), 1, 3600, "idle connection timeout, s",
     .def = "30"},
    {"request-timeout", OPT_DOUBLE, F(request_timeout), 0, 3600,
     "deadline for a whole request (head and body), s (0 = none)", .def = "60"},
    {"max-attempts", OPT_LONG, F(max_attempts), 1, 1000,
     "starts of a job (crashes included) before it is failed", .def = "3"},
    {"isolation", OPT_STR, F(isolation), 0, 0,
     "process (each job in a worker process of its own) or thread", .def = "process",
     .choices = isolation_choices},
    {"checkpoint-interval", OPT_DOUBLE, F(checkpoint_interval), 0, 86400,
     "seconds between checkpoints of a running job, resumed after a restart (0 = off)",
     .def = "60"},
    {"integrity-timeout", OPT_DOUBLE, F(integrity_timeout), 0, 86400,
     "time bound of the start-up quick_check, s (0 = skip it)", .def = "10"},
    {"executor", OPT_STR, F(executor), 0, 0,
     "where jobs run: local (the worker threads) or slurm (sbatch on a cluster)",
     .def = "local", .choices = executor_choices},
    {"slurm-partition", OPT_STR, F(slurm_partition), 0, 0, "sbatch --partition (slurm executor)",
     .def = NULL},
    {"slurm-account", OPT_STR, F(slurm_account), 0, 0, "sbatch --account (slurm executor)",
     .def = NULL},
    {"slurm-sbatch-args", OPT_STR, F(slurm_sbatch_args), 0, 0,
     "extra sbatch arguments, split at blanks (--qos=high --constraint=avx2)", .def = NULL},
    {"slurm-shared-dir", OPT_STR, F(slurm_shared_dir), 0, 0,
     "directory the daemon and the nodes share, same path on both (none: DB dir/slurm)",
     .def = NULL},
    {"slurm-tumbler", OPT_STR, F(slurm_tumbler), 0, 0,
     "path of tumbler on the nodes (none: this binary's path)", .def = NULL},
    {"slurm-poll-interval", OPT_DOUBLE, F(slurm_poll_interval), 0.05, 3600,
     "seconds between squeue polls (one squeue for all jobs)", .def = "5"},
    {"slurm-time-factor", OPT_DOUBLE, F(slurm_time_factor), 0.1, 1000,
     "sbatch --time = the engine's estimate x this, + 1 minute", .def = "3"},
    {"slurm-pack", OPT_LONG, F(slurm_pack), 1, 1000,
     "sweep points / study children run one after the other by one array task", .def = "1"},
    {"config", OPT_STR, F(config), 0, 0, "key = value file with these names", .def = NULL},
};
#undef F
#define N_OPTIONS (sizeof options / sizeof options[0])

static int set(srv_config *c, const opt_def *o, const char *val, char *err, size_t errlen);

/* The table's defaults, then those that depend on the machine or the
 * library. synchronous defaults to FULL: a 201 means the job is on disk
 * (fsync'ed), also across a power loss; the group commit makes it cheap
 * enough (store.c). */
static void defaults(srv_config *c) {
  memset(c, 0, sizeof *c);
  char err[160];
  for (size_t i = 0; i < N_OPTIONS; i++)
    if (options[i].def && set(c, &options[i], options[i].def, err, sizeof err) != 0)
      fprintf(stderr, "config: bad default: %s\n", err); /* a bug in the table */
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  c->workers = n / 2 > 1 ? n / 2 : 1;
  tm_limits l = tm_limits_default();
  c->max_elements = l.max_elements;
  c->max_steps = l.max_steps;
  c->max_bytes = l.max_bytes;
  c->max_seconds = l.max_seconds;
}

/* A string option outside its choices: "--NAME: expected A, B or C". */
static int check_choice(const opt_def *o, const char *v, char *err, size_t errlen) {
  int n = 0;
  for (; o->choices[n]; n++)
    if (strcmp(v, o->choices[n]) == 0) return 0;
  size_t k = (size_t)snprintf(err, errlen, "--%s: expected", o->name);
  for (int i = 0; i < n && k < errlen; i++)
    k += (size_t)snprintf(err + k, errlen - k, "%s%s", i == 0 ? " " : i == n - 1 ? " or " : ", ",
                          o->choices[i]);
  return -1;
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

static int set(srv_config *c, const opt_def *o, const char *val, char *err, size_t errlen) {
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
  /* Choices are checked once everything is read (a file's value may be
   * replaced by a flag). */
  for (size_t i = 0; i < N_OPTIONS; i++)
    if (options[i].choices &&
        check_choice(&options[i], (const char *)c + options[i].offset, err, errlen) != 0)
      return -1;
  return 0;
}
