-- 0010: the latched emergency stop of real stages. POST /api/estop latches every configured
-- stage; a latched stage refuses new runs until POST /api/estop/reset releases it. One row per
-- latched stage (deleted on release), so the latch survives a restart of the server.
CREATE TABLE stage_estops (
  stage      TEXT PRIMARY KEY,                -- the stages file's name of the stage
  latched_at TEXT NOT NULL,                   -- ISO 8601 UTC
  reason     TEXT NOT NULL,                   -- e.g. 'emergency stop'
  source     TEXT NOT NULL                    -- who latched it, e.g. 'POST /api/estop'
);
