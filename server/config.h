/* Configuration of `tumbler serve`: one declarative table of options (name,
 * type, default, bounds, help) read from an optional key=value file and then
 * from the command line, which wins. */
#ifndef SRV_CONFIG_H
#define SRV_CONFIG_H

#include <stddef.h>

#define SRV_MAX_CORS 16

typedef struct {
  char listen[256];       /* ADDR:PORT; port 0 picks a free one */
  char db[1024];          /* SQLite file */
  long workers;           /* simulation threads (jobs at once) */
  long threads_per_job;   /* OpenMP threads per job */
  long worker_nice;       /* nice value of worker threads (HTTP stays at 0) */
  char worker_sched[8];    /* worker threads' policy: batch | idle | other */
  long http_threads;      /* libmicrohttpd pool size */
  long max_queue;         /* accepted jobs before 503 */
  long max_body;          /* bytes of a request body before 413 */
  char token_file[1024];  /* bearer tokens, one per line; "" = no auth */
  double grace;           /* SIGTERM drain, seconds */
  char cors[SRV_MAX_CORS][256]; /* allowed origins ("*" = any) */
  int n_cors;
  double max_elements, max_steps, max_bytes, max_seconds; /* per-job cost */
  char synchronous[16];   /* SQLite synchronous: normal | full */
  double conn_timeout;    /* idle connection timeout, seconds */
  double request_timeout; /* whole request (head + body) deadline, s; 0 = none */
  long max_attempts;      /* starts of a job before it is failed as poison */
  char isolation[8];      /* process (a worker process per job) | thread */
  double checkpoint_interval; /* seconds between checkpoints of a job; 0 = off */
  double integrity_timeout; /* bound on the start-up quick_check, s; 0 = skip */
  char executor[8];       /* local | slurm (executor.h) */
  char slurm_partition[128], slurm_account[128];
  char slurm_sbatch_args[1024];
  char slurm_shared_dir[1024]; /* "" = the db's directory + /slurm */
  char slurm_tumbler[1024];    /* "" = this binary */
  double slurm_poll_interval, slurm_time_factor;
  long slurm_pack;             /* sweep points / study children per array task */
  char config[1024];      /* the file read, if any */
} srv_config;

/* Fills cfg with defaults, then the --config file, then argv (argv[0] is the
 * first option, not the program). Returns 0, or -1 with a message in err;
 * returns 1 when --help was printed. */
int srv_config_load(srv_config *cfg, int argc, char **argv, char *err,
                    size_t errlen);
/* Prints the option table (names, defaults, bounds) to stdout. */
void srv_config_usage(void);

#endif
