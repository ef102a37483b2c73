-- 0003: named scalars a run's owner computes from the finished experiment (e.g. the paper
-- suite's c_hat ratio or saturation fraction), stored with the result.
ALTER TABLE runs ADD COLUMN finals TEXT;      -- JSON object {"name": number}, NULL when none
