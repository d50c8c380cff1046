-- 0005: jobs handed to a Slurm cluster (issue 15, server/slurm.c). A row is
-- written BEFORE sbatch runs (the intent: slurm_id NULL) and gets its Slurm
-- job id in the transaction that records the submission, so a daemon that
-- dies between the two finds the job on the cluster by its name (`tag`)
-- instead of submitting it again. `done` = 1 once the outcome is in `jobs`.
CREATE TABLE slurm_jobs (
  seq          INTEGER PRIMARY KEY REFERENCES jobs (seq) ON DELETE CASCADE,
  tag          TEXT NOT NULL,            -- sbatch --job-name (one per sbatch)
  array_index  INTEGER,                  -- task of a job array, NULL for a single job
  slurm_id     TEXT,                     -- "123" or "123_4"; NULL while only intended
  slurm_state  TEXT,                     -- last state squeue gave
  reason       TEXT,                     -- Slurm's last reason
  restarts     INTEGER NOT NULL DEFAULT 0, -- Slurm requeues seen
  intent_ms    INTEGER NOT NULL,
  submitted_ms INTEGER,
  ended_ms     INTEGER,                  -- when the node wrote the exit status
  imported_ms  INTEGER,
  done         INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX slurm_jobs_active ON slurm_jobs (done, seq);
CREATE INDEX slurm_jobs_tag ON slurm_jobs (tag);
