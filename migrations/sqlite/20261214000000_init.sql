-- facetfit's SQLite schema: materials (content-addressed bytes live in objects/), the lease-based
-- job queue, and the stored fits. Timestamps are Unix milliseconds (INTEGER).

CREATE TABLE materials (
    sha256      TEXT PRIMARY KEY NOT NULL,
    name        TEXT,
    bytes       INTEGER NOT NULL,
    created_at  INTEGER NOT NULL
);

CREATE TABLE jobs (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    material_sha256  TEXT NOT NULL REFERENCES materials (sha256) ON DELETE CASCADE,
    -- normalised FitOptions JSON, as requested (all models)
    options          TEXT NOT NULL,
    -- the normalised options without the model list: the key fits are stored under
    fit_key          TEXT NOT NULL,
    -- sha256(material sha256 || normalised options): the identical-request shortcut
    request_hash     TEXT NOT NULL,
    preset           TEXT NOT NULL,
    -- JSON array: the models this job still has to fit (those not already stored)
    pending_models   TEXT NOT NULL,
    status           TEXT NOT NULL
        CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    attempts         INTEGER NOT NULL DEFAULT 0,
    max_attempts     INTEGER NOT NULL DEFAULT 3,
    run_after        INTEGER NOT NULL,
    lease_owner      TEXT,
    lease_expires_at INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    -- JSON Progress of the running fit, persisted by the heartbeat
    progress         TEXT,
    error            TEXT,
    created_at       INTEGER NOT NULL,
    started_at       INTEGER,
    finished_at      INTEGER
);

CREATE UNIQUE INDEX jobs_dedupe ON jobs (request_hash)
    WHERE status IN ('queued', 'running', 'succeeded');
CREATE INDEX jobs_claim ON jobs (status, run_after, id);
CREATE INDEX jobs_material ON jobs (material_sha256);

CREATE TABLE fits (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    material_sha256  TEXT NOT NULL REFERENCES materials (sha256) ON DELETE CASCADE,
    model            TEXT NOT NULL,
    preset           TEXT NOT NULL,
    fit_key          TEXT NOT NULL,
    job_id           INTEGER,
    -- JSON ModelParams
    params           TEXT NOT NULL,
    eps              REAL NOT NULL,
    rmse             REAL NOT NULL,
    n_pairs          INTEGER NOT NULL,
    wall_s           REAL NOT NULL,
    evaluations      INTEGER NOT NULL,
    -- JSON array of strings
    warnings         TEXT NOT NULL,
    created_at       INTEGER NOT NULL,
    UNIQUE (material_sha256, model, fit_key)
);
CREATE INDEX fits_filter ON fits (material_sha256, model, preset);
