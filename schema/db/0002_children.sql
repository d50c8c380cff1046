-- 0002: parent/child jobs (studies and sweeps). A child is an ordinary job
-- with `parent` set to its study's seq and `child_index` its position in the
-- study (0, 1, ...: the study asks for children in a fixed order, so after a
-- restart the same index means the same scene). `kind` names the study kind
-- of a parent ('sweep', 'optimum', ...), NULL for a single run.
ALTER TABLE jobs ADD COLUMN parent INTEGER REFERENCES jobs (seq);
ALTER TABLE jobs ADD COLUMN child_index INTEGER;
ALTER TABLE jobs ADD COLUMN kind TEXT;
CREATE UNIQUE INDEX jobs_parent ON jobs (parent, child_index) WHERE parent IS NOT NULL;
CREATE INDEX jobs_parent_seq ON jobs (parent, seq);
CREATE INDEX jobs_kind ON jobs (kind, seq);
