-- 0011: where a run's gains came from, and how researchers organise runs.
-- runs.preset names the gain preset the params were taken from (`controller.preset`), and
-- runs.tune_job the tuning job whose result that preset was (NULL for Table 1 gains, the
-- committed tuned sets and presets a user saved). presets.tune_job records the job that wrote a
-- preset (a preset saved again by a user is no longer the job's). runs.note is free text;
-- run_tags holds a run's tags (a set, listed in
-- alphabetical order) (PATCH /api/runs/{id}).
ALTER TABLE runs ADD COLUMN preset TEXT;
ALTER TABLE runs ADD COLUMN tune_job INTEGER REFERENCES tune_jobs (id) ON DELETE SET NULL;
ALTER TABLE runs ADD COLUMN note TEXT NOT NULL DEFAULT '';
ALTER TABLE presets ADD COLUMN tune_job INTEGER REFERENCES tune_jobs (id) ON DELETE SET NULL;
CREATE TABLE run_tags (
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  tag    TEXT    NOT NULL,                    -- 1-64 characters, no comma or control character
  PRIMARY KEY (run_id, tag)
);
CREATE INDEX run_tags_by_tag ON run_tags (tag, run_id);
-- A stopped run always says why: older stopped rows take the reason of their last stop event.
UPDATE runs SET error = 'stopped: ' || coalesce((SELECT json_extract(e.payload, '$.reason') FROM events e
                                                 WHERE e.run_id = runs.id AND e.kind = 'stop' ORDER BY e.id DESC LIMIT 1),
                                                'no reason was recorded')
  WHERE status = 'stopped' AND (error IS NULL OR error = '');
