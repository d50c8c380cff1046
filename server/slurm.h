/* The Slurm executor (executor.h): each job becomes an `sbatch` of
 * `tumbler run` on the cluster, a batch of a study's children one job
 * array; a thread polls squeue, maps Slurm's states onto the job's, and
 * imports the result files from the shared directory into the store in one
 * transaction when a job ends. Submissions are recorded before and after
 * sbatch (store_slurm.h), so a restarted daemon re-attaches to its jobs on
 * the cluster and never submits one twice. */
#ifndef SRV_SLURM_H
#define SRV_SLURM_H

#include "executor.h"
#include "store.h"
#include "tumbler/engine.h"

typedef struct {
  srv_store *store;
  const char *partition, *account; /* "" = the cluster's default */
  const char *sbatch_args;         /* extra sbatch arguments, split at blanks */
  const char *shared_dir;          /* absolute; the same path on the nodes */
  const char *tumbler;             /* path of `tumbler` on the nodes */
  double poll_interval;            /* seconds between squeue polls */
  double time_factor;              /* --time = estimate.seconds * this (+1 min) */
  int threads_per_job;             /* --cpus-per-task and `run --threads` */
  double checkpoint_interval;      /* `run --checkpoint-every`; 0 = none */
  int pack;                        /* jobs of a batch run by one array task */
  tm_limits limits;
} srv_slurm_config;

/* NULL (with a message in err) when the shared directory cannot be made. */
srv_executor *srv_slurm_create(const srv_slurm_config *cfg, char *err, size_t errlen);

#endif
