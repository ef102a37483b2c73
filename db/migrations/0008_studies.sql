-- 0008: studies (a base experiment swept over axes, or Monte-Carlo samples of it) and the runs
-- that are its points. A study's runs keep metrics only, apart from the few with traces.
CREATE TABLE studies (
  id          INTEGER PRIMARY KEY AUTOINCREMENT,
  name        TEXT    NOT NULL,
  kind        TEXT    NOT NULL CHECK (kind IN ('grid', 'monte_carlo', 'grid_monte_carlo')),
  spec        TEXT    NOT NULL,               -- the study spec JSON as given
  digest      TEXT    NOT NULL,               -- FNV-1a 64 of the spec (shards carry it)
  points      INTEGER NOT NULL,
  status      TEXT    NOT NULL CHECK (status IN ('running', 'completed', 'stopped', 'failed', 'interrupted')),
  source      TEXT    NOT NULL DEFAULT 'server',  -- 'server' | 'merge' (imported shard results)
  created_at  TEXT    NOT NULL,
  finished_at TEXT
);
ALTER TABLE runs ADD COLUMN study_id INTEGER REFERENCES studies (id) ON DELETE SET NULL;
ALTER TABLE runs ADD COLUMN study_index INTEGER;  -- the point's index in the study
ALTER TABLE runs ADD COLUMN study_point TEXT;     -- JSON {PATH: VALUE} of the point
CREATE INDEX runs_by_study ON runs (study_id, study_index);
