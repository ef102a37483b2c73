-- 0002: suites (the paper suite queued as stored runs) and the runs that belong to one.
CREATE TABLE suites (
  id         INTEGER PRIMARY KEY AUTOINCREMENT,
  kind       TEXT NOT NULL,                   -- 'paper'
  gains      TEXT NOT NULL,                   -- 'paper' | 'tuned' | 'both'
  created_at TEXT NOT NULL,
  jobs       TEXT NOT NULL,                   -- JSON array: one descriptor per run, in suite order
  result     TEXT                             -- JSON {rows, claims} once evaluated (a cache)
);
ALTER TABLE runs ADD COLUMN suite_id INTEGER REFERENCES suites (id) ON DELETE SET NULL;
CREATE INDEX runs_by_suite ON runs (suite_id);
