-- 0006: the controller plugin a run used (file path and hex SHA-256 of the shared library), so a
-- result can be traced to the exact code. NULL for the built-in controllers.
ALTER TABLE runs ADD COLUMN plugin_file TEXT;
ALTER TABLE runs ADD COLUMN plugin_sha256 TEXT;
