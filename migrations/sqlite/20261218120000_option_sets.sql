-- The options a fit ran with, by a short key: every distinct normalised option set (a jobs and
-- fits `fit_key`) with a 12-hex-digit key (the start of its sha256) and its seed, so the fits
-- table can show and filter both without parsing JSON per row. Rows are written by the
-- application (SQLite has no sha256): on a job's insert, and at start-up for older data.

CREATE TABLE option_sets (
    fit_key      TEXT PRIMARY KEY NOT NULL,
    options_key  TEXT NOT NULL UNIQUE,
    -- the RNG seed as its decimal digits (an unsigned 64-bit value does not fit INTEGER)
    seed         TEXT NOT NULL,
    created_at   INTEGER NOT NULL
);

CREATE INDEX fits_job ON fits (job_id);
