-- The current pealab database schema, in one piece (PRAGMA user_version = 12).
-- Databases are built and upgraded only by db/migrations/NNNN_*.sql, applied in order at start;
-- this file is the readable sum of them, and tests/db/migrations_test.cpp proves the two agree.

CREATE TABLE suites (
  id         INTEGER PRIMARY KEY AUTOINCREMENT,
  kind       TEXT NOT NULL,                   -- 'paper'
  gains      TEXT NOT NULL,                   -- 'paper' | 'tuned' | 'both'
  created_at TEXT NOT NULL,
  jobs       TEXT NOT NULL,                   -- JSON array: one descriptor per run, in suite order
  result     TEXT                             -- JSON {rows, claims} once evaluated (a cache)
);

-- A base experiment swept over axes (or Monte-Carlo samples of it); its runs are its points.
CREATE TABLE studies (
  id          INTEGER PRIMARY KEY AUTOINCREMENT,
  name        TEXT    NOT NULL,
  kind        TEXT    NOT NULL CHECK (kind IN ('grid', 'monte_carlo', 'grid_monte_carlo')),
  spec        TEXT    NOT NULL,               -- the study spec JSON as given (axes in the order written)
  digest      TEXT    NOT NULL,               -- FNV-1a 64 of the spec (shards carry it)
  points      INTEGER NOT NULL,
  status      TEXT    NOT NULL CHECK (status IN ('running', 'completed', 'completed_with_failures', 'stopped',
                                                 'failed', 'interrupted')),
  source      TEXT    NOT NULL DEFAULT 'server',  -- 'server' | 'merge' (imported shard results)
  created_at  TEXT    NOT NULL,
  finished_at TEXT,
  error       TEXT,                           -- the first reasons of failed points, or why the study failed
  results_digest TEXT                         -- merged: SHA-256 over the result files' digests, in shard order
);
-- A spec's shard results are merged once (older merges, without a results_digest, are not held to it).
CREATE UNIQUE INDEX studies_merged_once ON studies (digest) WHERE source = 'merge' AND results_digest IS NOT NULL;

CREATE TABLE runs (
  id          INTEGER PRIMARY KEY AUTOINCREMENT,
  name        TEXT    NOT NULL,
  scenario    TEXT    NOT NULL DEFAULT '',
  status      TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'completed', 'diverged',
                                                 'stopped', 'failed', 'interrupted', 'faulted')),
  pace        TEXT    NOT NULL CHECK (pace IN ('fast', 'realtime')),
  controller  TEXT    NOT NULL,
  backend     TEXT    NOT NULL,
  config      TEXT    NOT NULL,               -- canonical experiment JSON, every default spelled out
  dt          REAL    NOT NULL,               -- s
  total_steps INTEGER NOT NULL,
  steps_done  INTEGER NOT NULL DEFAULT 0,
  created_at  TEXT    NOT NULL,               -- ISO 8601 UTC
  started_at  TEXT,
  finished_at TEXT,
  metrics     TEXT,                           -- JSON, NULL until the run ends
  e_rl        REAL,                           -- copies of metrics, for sorting
  e_rms       REAL,
  e_max       REAL,
  error       TEXT,                           -- divergence / failure / interruption reason
  version     TEXT    NOT NULL,               -- pealab version that ran it
  suite_id    INTEGER REFERENCES suites (id) ON DELETE SET NULL,
  finals      TEXT,                           -- JSON {"name": number} computed at the end, or NULL
  events_dropped INTEGER NOT NULL DEFAULT 0,  -- events not stored (beyond the per-run cap)
  stage       TEXT,                           -- the admin-configured stage a hardware run drove, or NULL
  timing      TEXT,                           -- JSON real-time figures of a stage run (see web/docs/reference/api.md), or NULL
  plugin_file   TEXT,                         -- controller plugin (.so) the run used, NULL when built in
  plugin_sha256 TEXT,                         -- hex SHA-256 of that file
  study_id    INTEGER REFERENCES studies (id) ON DELETE SET NULL,
  study_index INTEGER,                        -- the point's index in its study
  study_point TEXT,                           -- JSON {PATH: VALUE} of the point
  preset      TEXT,                           -- the gain preset the params came from (controller.preset), or NULL
  tune_job    INTEGER REFERENCES tune_jobs (id) ON DELETE SET NULL,  -- the tuning job that wrote that preset
  note        TEXT    NOT NULL DEFAULT ''     -- the user's note (PATCH /api/runs/{id})
);
CREATE INDEX runs_by_created ON runs (created_at);
CREATE INDEX runs_by_status ON runs (status);
CREATE INDEX runs_by_suite ON runs (suite_id);
CREATE INDEX runs_by_study ON runs (study_id, study_index);

-- One row per recorded channel. encoding 'zstd-poly-shuffle-64k': blocks of 64 Ki samples,
-- each compressed on its own, with XXH64 checksums (db/trace_codec.hpp); 'f64le' (older rows):
-- raw little-endian IEEE-754 float64.
CREATE TABLE traces (
  id       INTEGER PRIMARY KEY,
  run_id   INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  idx      INTEGER NOT NULL,                  -- channel order (t first)
  channel  TEXT    NOT NULL,
  dt       REAL    NOT NULL,
  samples  INTEGER NOT NULL,
  encoding TEXT    NOT NULL DEFAULT 'f64le',
  data     BLOB    NOT NULL,
  checksum INTEGER,                           -- XXH64 of the blob's block table; NULL for 'f64le'
  UNIQUE (run_id, idx),
  UNIQUE (run_id, channel)
);

-- Live parameter changes, stop requests, warnings and status changes, in order.
CREATE TABLE events (
  id         INTEGER PRIMARY KEY,
  run_id     INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  t          REAL,                            -- run time (s) when it took effect; NULL outside the loop
  kind       TEXT    NOT NULL CHECK (kind IN ('param', 'stop', 'warning', 'status', 'estop')),
  payload    TEXT    NOT NULL,                -- JSON object
  created_at TEXT    NOT NULL
);
CREATE INDEX events_by_run ON events (run_id, id);

-- A run's tags, a set (PATCH /api/runs/{id}); GET /api/runs?tag= filters by them.
CREATE TABLE run_tags (
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  tag    TEXT    NOT NULL,                    -- 1-64 characters, no comma or control character
  PRIMARY KEY (run_id, tag)
);
CREATE INDEX run_tags_by_tag ON run_tags (tag, run_id);

-- Named controller presets saved by users (gain sets), offered in the form and as
-- controller.preset in an experiment.
CREATE TABLE presets (
  name       TEXT PRIMARY KEY,                -- unique, 1-80 characters
  controller TEXT NOT NULL,                   -- controller type the params belong to
  params     TEXT NOT NULL,                   -- JSON object {"name": value}, validated at the edge
  created_at TEXT NOT NULL,
  tune_job   INTEGER REFERENCES tune_jobs (id) ON DELETE SET NULL  -- the tuning job that wrote it, or NULL
);

-- Tuning jobs (POST /api/tune): `pealab tune`'s search run by the server, its progress and
-- convergence history, and the gain preset (presets.name) its result was saved as.
CREATE TABLE tune_jobs (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  controller   TEXT    NOT NULL,                -- controller type (one with a tuning space)
  budget       INTEGER NOT NULL,                -- candidate evaluations asked for
  seed         INTEGER NOT NULL,
  scenarios    TEXT    NOT NULL,                -- JSON array of paper scenario ids
  stage        TEXT    NOT NULL,                -- stage variant id (experiment/stage_variants)
  preset       TEXT    NOT NULL,                -- name of the gain preset the result is saved as
  status       TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'completed', 'cancelled', 'failed', 'interrupted')),
  evaluations  INTEGER NOT NULL DEFAULT 0,      -- candidates costed so far
  best_cost    REAL,                            -- best objective so far
  paper_cost   REAL,                            -- objective of the Table 1 point
  params       TEXT,                            -- JSON {"name": value} of the best candidate
  history      TEXT    NOT NULL DEFAULT '[]',   -- JSON: best objective after each evaluation
  preset_saved INTEGER NOT NULL DEFAULT 0,      -- 1 once the preset row holds the result
  error        TEXT,
  created_at   TEXT    NOT NULL,
  started_at   TEXT,
  finished_at  TEXT,
  options      TEXT    NOT NULL DEFAULT '{}',   -- JSON {"max_ms_db", "objective": {"step_emax_weight"}, "fixed"}
  margins      TEXT                             -- JSON margins of the result, measured by the loop probe
);

-- The latched emergency stop of real stages: one row per latched stage, deleted when
-- POST /api/estop/reset releases it (so the latch survives a restart).
CREATE TABLE stage_estops (
  stage      TEXT PRIMARY KEY,                -- the stages file's name of the stage
  latched_at TEXT NOT NULL,                   -- ISO 8601 UTC
  reason     TEXT NOT NULL,                   -- e.g. 'emergency stop'
  source     TEXT NOT NULL                    -- who latched it, e.g. 'POST /api/estop'
);
