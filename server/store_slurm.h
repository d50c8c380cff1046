/* The Slurm executor's rows (table slurm_jobs, migration 0005) and the job
 * state changes it makes, on the store's writer and readers (store_impl.h).
 * Every write below is one transaction (a savepoint of a group commit). */
#ifndef SRV_STORE_SLURM_H
#define SRV_STORE_SLURM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "store.h"

typedef struct {
  int64_t seq;
  char id[32];           /* the public job id */
  char tag[64];          /* sbatch --job-name */
  int array_index;       /* its array task, -1 for a single job */
  char slurm_id[48];     /* "" while only intended */
  char slurm_state[24];
  int restarts;
  char job_state[16];    /* jobs.state */
  double progress;       /* jobs.progress */
} srv_slurm_row;

/* Writes the intent rows of one sbatch (tag) for those of seqs that are
 * still accepted; ok[i] says which. seqs[i] runs in array task i / pack, or
 * as a single job (array_index NULL) when pack is 0. Returns how many, -1
 * on error. */
long srv_slurm_intend(srv_store *s, const int64_t *seqs, size_t n, const char *tag, int pack,
                      bool *ok);
/* The submission went through: slurm_id = job_id (array: "job_id_INDEX") for
 * every row of tag, in one transaction. 0 or -1. */
int srv_slurm_record(srv_store *s, const char *tag, const char *job_id, bool array);
/* sbatch refused: the rows of tag go, and their jobs fail with message
 * (NULL: the jobs stay accepted, for another try). */
int srv_slurm_unintend(srv_store *s, const char *tag, const char *message);
/* The rows not yet done, in seq order (malloc'd; *n). NULL with *n = 0 when
 * none or on error. */
srv_slurm_row *srv_slurm_active(srv_store *s, size_t *n);
/* The row of one job, false when it has none or it is done. */
bool srv_slurm_get(srv_store *s, int64_t seq, srv_slurm_row *r);

/* The public id of a job; false when unknown. */
bool srv_slurm_job_id(srv_store *s, int64_t seq, char id[32]);

/* What one poll saw of a job on the cluster. */
typedef struct {
  int64_t seq;
  const char *slurm_state, *reason;
  int restarts;
  /* The job's state from it: "running" (started; attempts = restarts + 1),
   * "accepted" (pending again after a requeue: message says why), or NULL
   * to leave it. */
  const char *job_state;
  const char *message; /* with accepted: why it waits again */
  double progress;     /* percent, NAN for none */
} srv_slurm_obs;
/* Applies a poll's observations in one transaction. 0 or -1. */
int srv_slurm_observe(srv_store *s, const srv_slurm_obs *obs, size_t n);
/* The job ended well on the cluster: result, series and artifacts in, the
 * job successful (from accepted or running) and the row done, in ONE
 * transaction. 0, 1 when the job is no longer accepted/running (dismissed),
 * -1 on error. */
int srv_slurm_import(srv_store *s, int64_t seq, const srv_job_output *out, int64_t ended_ms);
/* The job failed on the cluster: failed with message, row done. */
int srv_slurm_fail(srv_store *s, int64_t seq, const char *message, int64_t ended_ms);
/* The row is done without touching the job (dismissed). */
int srv_slurm_forget(srv_store *s, int64_t seq);

#endif
