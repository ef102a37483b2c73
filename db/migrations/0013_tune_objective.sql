-- 0013: a tuning job's robustness limit and objective (POST /api/tune: max_ms_db, objective,
-- fixed) and the loop margins the probe measured on its result.
ALTER TABLE tune_jobs ADD COLUMN options TEXT NOT NULL DEFAULT '{}';  -- JSON {"max_ms_db", "objective": {"step_emax_weight"}, "fixed"}
ALTER TABLE tune_jobs ADD COLUMN margins TEXT;                       -- JSON margins of the result (GET /api/runs/{id}/loop's)
