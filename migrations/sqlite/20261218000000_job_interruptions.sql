-- Interruptions of a job: attempts that ended because the server stopped (a crash found by
-- start-up recovery or an expired lease taken over, or a shutdown) rather than because the fit
-- failed. They do not use up attempts; past a bound they fail the job.
ALTER TABLE jobs ADD COLUMN interruptions INTEGER NOT NULL DEFAULT 0;
