//! Scenes: a named set of materials for one renderer, as the layers above hand it in (the
//! manifest JSON, and per material its alias, options key, models and job). A scene and its
//! materials are written in one transaction; listing pages by id like the jobs listing.
//!
//! Owns: the scenes and scene_materials SQL. Must not touch: which models a scene needs or
//! which job a material gets (jobs decides, this stores what it decided).

use super::{BeginWrite, Store, StoreError, now_ms};

/// A stored scene.
#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct SceneRow {
    /// Scene id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// The renderer's name (`mitsuba3`, … or `any`).
    pub renderer: String,
    /// The manifest as normalised JSON.
    pub manifest: String,
    /// Creation time, Unix ms.
    pub created_at: i64,
}

/// One material of a stored scene.
#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct SceneMaterialRow {
    /// The scene.
    pub scene_id: i64,
    /// Its place in the manifest, from 0.
    pub position: i64,
    /// Its alias in the scene (the material's name in exported files).
    pub alias: String,
    /// The material's sha256.
    pub material_sha256: String,
    /// The options key its fits are stored under (jobs' and fits' `fit_key`).
    pub fit_key: String,
    /// JSON array of the model names the scene needs.
    pub models: String,
    /// The job that fits them; `None` when every model was stored already.
    pub job_id: Option<i64>,
    /// Whether this scene's request queued that job.
    pub queued: bool,
}

/// A material of a scene to store.
#[derive(Debug, Clone, PartialEq)]
pub struct NewSceneMaterial {
    /// Alias.
    pub alias: String,
    /// sha256.
    pub material_sha256: String,
    /// Options key.
    pub fit_key: String,
    /// JSON array of model names.
    pub models: String,
    /// The job, if any.
    pub job_id: Option<i64>,
    /// Whether the scene's request queued it.
    pub queued: bool,
}

impl Store {
    /// Store a scene and its materials (in manifest order) in one transaction.
    pub async fn insert_scene(
        &self,
        name: &str,
        renderer: &str,
        manifest: &str,
        materials: &[NewSceneMaterial],
    ) -> Result<(SceneRow, Vec<SceneMaterialRow>), StoreError> {
        on_db!(self, pool => {
            let mut tx = pool.begin_write().await?;
            let scene: SceneRow = sqlx::query_as(
                "INSERT INTO scenes (name, renderer, manifest, created_at) \
                 VALUES ($1, $2, $3, $4) RETURNING *",
            )
            .bind(name)
            .bind(renderer)
            .bind(manifest)
            .bind(now_ms())
            .fetch_one(&mut *tx)
            .await?;
            let mut rows = Vec::with_capacity(materials.len());
            for (position, m) in materials.iter().enumerate() {
                let row: SceneMaterialRow = sqlx::query_as(
                    "INSERT INTO scene_materials (scene_id, position, alias, material_sha256, \
                     fit_key, models, job_id, queued) VALUES ($1, $2, $3, $4, $5, $6, $7, $8) \
                     RETURNING *",
                )
                .bind(scene.id)
                .bind(position as i64)
                .bind(&m.alias)
                .bind(&m.material_sha256)
                .bind(&m.fit_key)
                .bind(&m.models)
                .bind(m.job_id)
                .bind(m.queued)
                .fetch_one(&mut *tx)
                .await?;
                rows.push(row);
            }
            tx.commit().await?;
            Ok((scene, rows))
        })
    }

    /// One scene.
    pub async fn get_scene(&self, id: i64) -> Result<Option<SceneRow>, StoreError> {
        Ok(
            on_db!(self, pool => sqlx::query_as("SELECT * FROM scenes WHERE id = $1")
            .bind(id)
            .fetch_optional(pool)
            .await?),
        )
    }

    /// The materials of scene `id`, in manifest order.
    pub async fn scene_materials(&self, id: i64) -> Result<Vec<SceneMaterialRow>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(
            "SELECT * FROM scene_materials WHERE scene_id = $1 ORDER BY position",
        )
        .bind(id)
        .fetch_all(pool)
        .await?))
    }

    /// Up to `limit` scenes with ids below `before` (all, when `None`), newest first, and the
    /// id to pass as `before` for the next page (`None` on the last page).
    pub async fn list_scenes(
        &self,
        limit: i64,
        before: Option<i64>,
    ) -> Result<(Vec<SceneRow>, Option<i64>), StoreError> {
        let mut rows: Vec<SceneRow> = on_db!(self, pool => sqlx::query_as(
            "SELECT * FROM scenes WHERE ($1 IS NULL OR id < $1) ORDER BY id DESC \
             LIMIT $2",
        )
        .bind(before)
        .bind(limit.saturating_add(1))
        .fetch_all(pool)
        .await?);
        let next = if rows.len() as i64 > limit {
            rows.truncate(limit.max(0) as usize);
            rows.last().map(|r| r.id)
        } else {
            None
        };
        Ok((rows, next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_scene_round_trips_in_order_and_pages_newest_first() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let sha = "ab".repeat(32);
        store.insert_material(&sha, None, 1, None).await.unwrap();
        let m = |alias: &str, job: Option<i64>| NewSceneMaterial {
            alias: alias.into(),
            material_sha256: sha.clone(),
            fit_key: "{}".into(),
            models: r#"["ggx"]"#.into(),
            job_id: job,
            queued: job.is_some(),
        };
        let (a, rows) = store
            .insert_scene("a", "mitsuba3", "{}", &[m("zeta", None), m("alpha", None)])
            .await
            .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            store.scene_materials(a.id).await.unwrap(),
            rows,
            "read back as written"
        );
        assert_eq!(rows[0].alias, "zeta", "manifest order, not alias order");
        assert!(
            store
                .insert_scene("dup", "any", "{}", &[m("x", None), m("x", None)])
                .await
                .is_err(),
            "aliases are unique within a scene"
        );
        let (b, _) = store
            .insert_scene("b", "gltf", "{}", &[m("x", None)])
            .await
            .unwrap();
        assert_eq!(store.get_scene(b.id).await.unwrap(), Some(b.clone()));
        let (page, next) = store.list_scenes(1, None).await.unwrap();
        assert_eq!(page, vec![b.clone()]);
        assert_eq!(next, Some(b.id));
        let (page, next) = store.list_scenes(1, next).await.unwrap();
        assert_eq!(page, vec![a]);
        assert_eq!(next, None);
    }
}
