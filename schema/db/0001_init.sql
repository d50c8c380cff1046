-- 0001: jobs, results, series, artifacts.
-- `seq` is the submission order: the queue order and the tie-breaker of every
-- keyset page. `id` is the opaque public id. Times are Unix milliseconds (UTC).
CREATE TABLE jobs (
  seq         INTEGER PRIMARY KEY,
  id          TEXT NOT NULL UNIQUE,
  scene       TEXT NOT NULL,             -- the submitted scene, as sent
  engine      TEXT NOT NULL,
  label       TEXT,
  shape       TEXT,                      -- container.shape
  shape_name  TEXT,                      -- triangle, square, ... for regular polygons
  fill_level  REAL,                      -- scene fill.level, else the result's
  state       TEXT NOT NULL DEFAULT 'accepted'
              CHECK (state IN ('accepted', 'running', 'successful', 'failed', 'dismissed')),
  progress    REAL NOT NULL DEFAULT 0,   -- 0..100
  attempts    INTEGER NOT NULL DEFAULT 0,-- runs started (a crash makes it grow)
  created_ms  INTEGER NOT NULL,
  started_ms  INTEGER,
  finished_ms INTEGER,
  message     TEXT,                      -- failure reason
  idem_key    TEXT UNIQUE,               -- Idempotency-Key header
  body_hash   TEXT                       -- fingerprint of the body sent with it
);
CREATE INDEX jobs_state   ON jobs (state, seq);
CREATE INDEX jobs_engine  ON jobs (engine, seq);
CREATE INDEX jobs_shape   ON jobs (shape, seq);
CREATE INDEX jobs_shape_n ON jobs (shape_name, seq);
CREATE INDEX jobs_fill    ON jobs (fill_level, seq);
CREATE INDEX jobs_created ON jobs (created_ms);
CREATE INDEX jobs_label   ON jobs (label, seq);

-- One row per successful job: its summary and the result document without
-- series (those live in `series`). The common metrics are STORED generated columns
-- with indexes so that filters and sorts on them are index lookups.
CREATE TABLE results (
  seq     INTEGER PRIMARY KEY REFERENCES jobs (seq) ON DELETE CASCADE,
  summary TEXT NOT NULL,
  doc     TEXT NOT NULL,
  efficiency        REAL GENERATED ALWAYS AS (json_extract(summary, '$.efficiency')) STORED,
  rate_per_rev      REAL GENERATED ALWAYS AS (json_extract(summary, '$.rate_per_rev')) STORED,
  core_fraction     REAL GENERATED ALWAYS AS (json_extract(summary, '$.core_fraction')) STORED,
  interface_final   REAL GENERATED ALWAYS AS (json_extract(summary, '$.interface_final')) STORED,
  axial_diffusivity REAL GENERATED ALWAYS AS (json_extract(summary, '$.axial_diffusivity')) STORED,
  lacey             REAL GENERATED ALWAYS AS (json_extract(summary, '$.lacey')) STORED
);
CREATE INDEX results_efficiency        ON results (efficiency, seq);
CREATE INDEX results_rate_per_rev      ON results (rate_per_rev, seq);
CREATE INDEX results_core_fraction     ON results (core_fraction, seq);
CREATE INDEX results_interface_final   ON results (interface_final, seq);
CREATE INDEX results_axial_diffusivity ON results (axial_diffusivity, seq);
CREATE INDEX results_lacey             ON results (lacey, seq);

CREATE TABLE series (
  seq  INTEGER NOT NULL REFERENCES jobs (seq) ON DELETE CASCADE,
  pos  INTEGER NOT NULL,                 -- order in the result document
  name TEXT NOT NULL,
  data TEXT NOT NULL,                    -- {"x": ..., "y": ..., "points": [[x, y], ...]}
  PRIMARY KEY (seq, name)
) WITHOUT ROWID;

CREATE TABLE artifacts (
  seq  INTEGER NOT NULL REFERENCES jobs (seq) ON DELETE CASCADE,
  name TEXT NOT NULL,
  type TEXT NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (seq, name)
);
