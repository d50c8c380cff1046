-- 0003: the last checkpoint of a running job (issue 11). A restarted job
-- resumes from it instead of from zero; the row goes when the job ends.
CREATE TABLE checkpoints (
  seq      INTEGER PRIMARY KEY REFERENCES jobs (seq) ON DELETE CASCADE,
  saved_ms INTEGER NOT NULL,
  data     BLOB NOT NULL                 -- tm_checkpoint_pack bytes
);
