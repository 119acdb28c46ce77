-- Lab-wide access: API tokens and the owner of every material, job and fit.
-- A token's secret is never stored, only the sha256 of it (lowercase hex). Quotas are NULL
-- where the server's defaults apply. `owner` is the name of the token that created the row;
-- NULL is the anonymous owner of a server running without authentication.

CREATE TABLE tokens (
    id                INTEGER PRIMARY KEY AUTOINCREMENT,
    name              TEXT NOT NULL UNIQUE,
    secret_sha256     TEXT NOT NULL UNIQUE,
    admin             INTEGER NOT NULL DEFAULT 0,
    created_at        INTEGER NOT NULL,
    revoked_at        INTEGER,
    -- jobs queued plus running at a time
    max_active_jobs   INTEGER,
    -- bytes of the materials this token uploaded first
    max_stored_bytes  INTEGER
);

ALTER TABLE materials ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE fits ADD COLUMN owner TEXT;

CREATE INDEX jobs_owner ON jobs (owner, status);
CREATE INDEX materials_owner ON materials (owner);
