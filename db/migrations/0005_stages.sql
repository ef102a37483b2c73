-- 0005: real stages. Runs get the status 'faulted' (a hardware fault, e-stop or link loss ended
-- the run), the name of the admin-configured `stage` they drove, and their real-time `timing`
-- figures; events get the kind 'estop'. SQLite cannot change a CHECK constraint in place, so
-- `runs` and `events` are rebuilt as https://www.sqlite.org/lang_altertable.html section 7
-- describes (its 12 steps). The store runs migrations with foreign_keys OFF (step 1: DROP TABLE
-- would otherwise cascade into traces and events) inside one transaction (step 2), and checks
-- PRAGMA foreign_key_check before the commit (steps 10-11).

-- Steps 3-4: no views or triggers refer to these tables; their indexes are recreated below.
-- Step 4: the new runs, with the wider CHECK and two new columns.
CREATE TABLE new_runs (
  id          INTEGER PRIMARY KEY AUTOINCREMENT,
  name        TEXT    NOT NULL,
  scenario    TEXT    NOT NULL DEFAULT '',
  status      TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'completed', 'diverged',
                                                 'stopped', 'failed', 'interrupted', 'faulted')),
  pace        TEXT    NOT NULL CHECK (pace IN ('fast', 'realtime')),
  controller  TEXT    NOT NULL,
  backend     TEXT    NOT NULL,
  config      TEXT    NOT NULL,
  dt          REAL    NOT NULL,
  total_steps INTEGER NOT NULL,
  steps_done  INTEGER NOT NULL DEFAULT 0,
  created_at  TEXT    NOT NULL,
  started_at  TEXT,
  finished_at TEXT,
  metrics     TEXT,
  e_rl        REAL,
  e_rms       REAL,
  e_max       REAL,
  error       TEXT,
  version     TEXT    NOT NULL,
  suite_id    INTEGER REFERENCES suites (id) ON DELETE SET NULL,
  finals      TEXT,
  events_dropped INTEGER NOT NULL DEFAULT 0,
  stage       TEXT,
  timing      TEXT
);
-- Step 5: copy every row (ids kept, so traces and events still point at their runs).
INSERT INTO new_runs (id, name, scenario, status, pace, controller, backend, config, dt, total_steps, steps_done,
                      created_at, started_at, finished_at, metrics, e_rl, e_rms, e_max, error, version, suite_id,
                      finals, events_dropped)
  SELECT id, name, scenario, status, pace, controller, backend, config, dt, total_steps, steps_done, created_at,
         started_at, finished_at, metrics, e_rl, e_rms, e_max, error, version, suite_id, finals, events_dropped
  FROM runs;
-- Steps 6-7: drop the old table, rename the new one into its place.
DROP TABLE runs;
ALTER TABLE new_runs RENAME TO runs;
-- Step 8: the indexes the old table had.
CREATE INDEX runs_by_created ON runs (created_at);
CREATE INDEX runs_by_status ON runs (status);
CREATE INDEX runs_by_suite ON runs (suite_id);

-- The same for events (kind 'estop').
CREATE TABLE new_events (
  id         INTEGER PRIMARY KEY,
  run_id     INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  t          REAL,
  kind       TEXT    NOT NULL CHECK (kind IN ('param', 'stop', 'warning', 'status', 'estop')),
  payload    TEXT    NOT NULL,
  created_at TEXT    NOT NULL
);
INSERT INTO new_events (id, run_id, t, kind, payload, created_at)
  SELECT id, run_id, t, kind, payload, created_at FROM events;
DROP TABLE events;
ALTER TABLE new_events RENAME TO events;
CREATE INDEX events_by_run ON events (run_id, id);
