-- 0007: named controller presets a user saved from a run or the form (POST /api/gain-presets),
-- offered in the New-experiment form and accepted by the API as `controller.preset`.
CREATE TABLE presets (
  name       TEXT PRIMARY KEY,                -- unique, 1-80 characters
  controller TEXT NOT NULL,                   -- controller type the params belong to
  params     TEXT NOT NULL,                   -- JSON object {"name": value}, validated at the edge
  created_at TEXT NOT NULL
);
