-- Scenes: a named set of materials for one renderer (POST /v1/scenes). The manifest is kept as
-- given (normalised JSON); each material row holds its alias in the scene, the options key its
-- fits are stored under (the jobs and fits `fit_key`), the models the scene needs, and the job
-- that fits them (NULL when every model was stored already and nothing had to run).

CREATE TABLE scenes (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT NOT NULL,
    renderer    TEXT NOT NULL,
    manifest    TEXT NOT NULL,
    created_at  INTEGER NOT NULL
);

CREATE TABLE scene_materials (
    scene_id         INTEGER NOT NULL REFERENCES scenes (id) ON DELETE CASCADE,
    position         INTEGER NOT NULL,
    alias            TEXT NOT NULL,
    material_sha256  TEXT NOT NULL REFERENCES materials (sha256) ON DELETE CASCADE,
    fit_key          TEXT NOT NULL,
    -- JSON array of the model names the scene needs of this material
    models           TEXT NOT NULL,
    job_id           INTEGER REFERENCES jobs (id) ON DELETE SET NULL,
    -- whether this scene's request queued the job (false: an identical job or stored fits)
    queued           INTEGER NOT NULL DEFAULT 0,
    PRIMARY KEY (scene_id, position),
    UNIQUE (scene_id, alias)
);

CREATE INDEX scene_materials_material ON scene_materials (material_sha256);
