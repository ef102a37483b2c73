-- 0012: studies say how they ended. A study whose points did not all run ends
-- 'completed_with_failures' (some points failed, each stored as a `failed` run with its reason)
-- or 'failed' (none ran), with the first reasons in `error`. Merged shard results carry
-- `results_digest` (SHA-256 over the result files' content digests, in shard order), and a spec
-- is merged at most once: the partial unique index below (older merges, without a
-- results_digest, are left as they were). SQLite cannot change a CHECK constraint in place, so
-- `studies` is rebuilt as in 0005 (foreign keys are off while migrations run; runs.study_id
-- refers to the table by name and finds the new one).
CREATE TABLE new_studies (
  id             INTEGER PRIMARY KEY AUTOINCREMENT,
  name           TEXT    NOT NULL,
  kind           TEXT    NOT NULL CHECK (kind IN ('grid', 'monte_carlo', 'grid_monte_carlo')),
  spec           TEXT    NOT NULL,
  digest         TEXT    NOT NULL,
  points         INTEGER NOT NULL,
  status         TEXT    NOT NULL CHECK (status IN ('running', 'completed', 'completed_with_failures', 'stopped',
                                                    'failed', 'interrupted')),
  source         TEXT    NOT NULL DEFAULT 'server',
  created_at     TEXT    NOT NULL,
  finished_at    TEXT,
  error          TEXT,
  results_digest TEXT
);
INSERT INTO new_studies (id, name, kind, spec, digest, points, status, source, created_at, finished_at)
  SELECT id, name, kind, spec, digest, points, status, source, created_at, finished_at FROM studies;
DROP TABLE studies;
ALTER TABLE new_studies RENAME TO studies;
CREATE UNIQUE INDEX studies_merged_once ON studies (digest) WHERE source = 'merge' AND results_digest IS NOT NULL;
