//! Storage on one of two back-ends: the embedded SQLite database of a data directory (sqlx,
//! WAL, `busy_timeout`, migrations in `migrations/sqlite`) with the material bytes
//! content-addressed by sha256 under that directory, or a shared PostgreSQL database
//! (migrations in `migrations/postgres`) holding the bytes too, so every machine needs only its
//! URL. Each method runs the SQL of the store's back-end: one text where both accept it
//! (`$N` parameters), a text per back-end where they differ.
//!
//! Owns: SQL and files in the data directory. Must not touch: fitting internals, HTTP. Values are
//! stored as the strings and JSON the layers above hand in; this module decides no policy beyond
//! the job queue's state transitions, which must be atomic and so live next to their SQL.

/// Run `$body` with `$pool` bound to the store's pool, whichever back-end it is: the body is
/// compiled once per back-end, so one SQL text serves both.
macro_rules! on_db {
    ($store:expr, $pool:ident => $body:expr) => {
        match &$store.db {
            $crate::store::Db::Sqlite($pool) => $body,
            $crate::store::Db::Postgres($pool) => $body,
        }
    };
}

mod job_list;
mod leases;
mod lock;
mod objects;
mod option_sets;
mod queue;
mod scenes;
mod tokens;
mod wakeups;

pub use job_list::JobFilter;
pub use leases::Interrupted;
pub use lock::{DataDirLock, LOCK_FILE};
pub use objects::{ObjectTemp, is_sha256_hex};
pub use option_sets::{OPTIONS_KEY_DIGITS, OptionSet, is_options_key};
pub use queue::{JobStatus, NewJob, UnknownJobStatus};
pub use scenes::{NewSceneMaterial, SceneMaterialRow, SceneRow};
pub use tokens::{NewToken, SECRET_PREFIX, TokenRow, Usage, is_token_name, secret_hash};
pub use wakeups::JobWakeups;

use serde::Serialize;
use sqlx::postgres::{PgPool, PgPoolOptions, Postgres};
use sqlx::sqlite::{
    Sqlite, SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions,
    SqliteSynchronous,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// The pool of the store's back-end.
#[derive(Debug, Clone)]
pub(crate) enum Db {
    /// The data directory's SQLite database.
    Sqlite(SqlitePool),
    /// A shared PostgreSQL database.
    Postgres(PgPool),
}

/// A transaction that writes: SQLite's takes the write lock at its start (`BEGIN IMMEDIATE`,
/// so two writers never deadlock upgrading), PostgreSQL's locks the rows it touches.
pub(crate) trait BeginWrite {
    /// The back-end.
    type Db: sqlx::Database;
    /// Begin.
    fn begin_write(
        &self,
    ) -> impl Future<Output = Result<sqlx::Transaction<'static, Self::Db>, sqlx::Error>> + Send;
}

impl BeginWrite for SqlitePool {
    type Db = Sqlite;
    fn begin_write(
        &self,
    ) -> impl Future<Output = Result<sqlx::Transaction<'static, Sqlite>, sqlx::Error>> + Send {
        self.begin_with("BEGIN IMMEDIATE")
    }
}

impl BeginWrite for PgPool {
    type Db = Postgres;
    fn begin_write(
        &self,
    ) -> impl Future<Output = Result<sqlx::Transaction<'static, Postgres>, sqlx::Error>> + Send
    {
        self.begin()
    }
}

/// Errors of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database failed (I/O, constraint, busy past the timeout).
    #[error("database error: {0}")]
    Db(#[from] sqlx::Error),
    /// A migration failed at start-up.
    #[error("database migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// Reading or writing the data directory failed.
    #[error("data directory I/O error: {0}")]
    Io(#[from] std::io::Error),
    /// An identifier that cannot name anything in this store.
    #[error("{0}")]
    BadId(String),
    /// The operation conflicts with the current state (e.g. deleting a material a job runs on).
    #[error("{0}")]
    Conflict(String),
    /// Another process holds the data directory's lock.
    #[error(
        "the data directory {data_dir} is in use by another facetfit process ({holder}); \
         one process per data directory: stop it or choose another --data-dir"
    )]
    InUse {
        /// The data directory.
        data_dir: String,
        /// Who holds it: PID and listen address.
        holder: String,
    },
    /// A queued job was not inserted: its owner has as many jobs queued or running as
    /// [`NewJob::max_active_jobs`] allows.
    #[error("the owner's quota of jobs queued or running is used up")]
    ActiveJobsQuota,
    /// A blocking task panicked or was cancelled.
    #[error("background task failed: {0}")]
    Task(String),
}

/// Milliseconds since the Unix epoch: every timestamp in the database.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// A stored material (its bytes are the object named `sha256`).
#[derive(Debug, Clone, PartialEq, Serialize, sqlx::FromRow)]
pub struct MaterialRow {
    /// sha256 of the bytes, lowercase hex: the material's id.
    pub sha256: String,
    /// The name given at upload (`?name=`), if any.
    pub name: Option<String>,
    /// Size in bytes.
    pub bytes: i64,
    /// Upload time, Unix ms.
    pub created_at: i64,
    /// The token that uploaded the bytes first; `None`: uploaded without authentication.
    pub owner: Option<String>,
}

/// A job row, as stored.
#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct JobRow {
    /// Job id.
    pub id: i64,
    /// The material fitted.
    pub material_sha256: String,
    /// Normalised FitOptions JSON (all requested models).
    pub options: String,
    /// Normalised options without the model list.
    pub fit_key: String,
    /// sha256 of (material, normalised options).
    pub request_hash: String,
    /// Preset name.
    pub preset: String,
    /// JSON array of the models still to fit.
    pub pending_models: String,
    /// Status, stored as its name.
    pub status: JobStatus,
    /// Attempts so far: claims, less those the server's stopping interrupted.
    pub attempts: i64,
    /// Claims allowed before the job fails for good.
    pub max_attempts: i64,
    /// Not claimable before this time (retry back-off), Unix ms.
    pub run_after: i64,
    /// Worker holding the lease.
    pub lease_owner: Option<String>,
    /// Lease expiry, Unix ms.
    pub lease_expires_at: Option<i64>,
    /// A cancel was requested while running.
    pub cancel_requested: bool,
    /// JSON progress of the running fit.
    pub progress: Option<String>,
    /// Last error (kept when a retry succeeds later, for the record).
    pub error: Option<String>,
    /// Creation time, Unix ms.
    pub created_at: i64,
    /// First claim, Unix ms.
    pub started_at: Option<i64>,
    /// Terminal time, Unix ms.
    pub finished_at: Option<i64>,
    /// Attempts ended by the server stopping (crash or shutdown) rather than by the fit; they
    /// are not counted in `attempts`.
    pub interruptions: i64,
    /// The token that queued it; `None`: queued without authentication.
    pub owner: Option<String>,
}

/// A fit to store (one model of one job).
#[derive(Debug, Clone, PartialEq)]
pub struct NewFit {
    /// Model name.
    pub model: String,
    /// JSON ModelParams.
    pub params: String,
    /// ε.
    pub eps: f64,
    /// RMSE.
    pub rmse: f64,
    /// Pairs used.
    pub n_pairs: i64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Evaluations spent.
    pub evaluations: i64,
    /// JSON array of warnings.
    pub warnings: String,
}

#[cfg(test)]
impl NewFit {
    /// A fit of `model` with fixed numbers, for tests of what is stored where.
    pub(crate) fn for_test(model: &str) -> Self {
        NewFit {
            model: model.into(),
            params: "{}".into(),
            eps: 0.1,
            rmse: 0.2,
            n_pairs: 10,
            wall_s: 0.5,
            evaluations: 100,
            warnings: "[]".into(),
        }
    }
}

/// A stored fit.
#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct FitRow {
    /// Fit id.
    pub id: i64,
    /// Material.
    pub material_sha256: String,
    /// Model name.
    pub model: String,
    /// Preset name.
    pub preset: String,
    /// Normalised options without the model list.
    pub fit_key: String,
    /// Job that produced it.
    pub job_id: Option<i64>,
    /// JSON ModelParams.
    pub params: String,
    /// ε.
    pub eps: f64,
    /// RMSE.
    pub rmse: f64,
    /// Pairs used.
    pub n_pairs: i64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Evaluations spent.
    pub evaluations: i64,
    /// JSON array of warnings.
    pub warnings: String,
    /// Time stored, Unix ms.
    pub created_at: i64,
    /// The short key of `fit_key` (see [`OptionSet`]); `None` only where a query does not join
    /// the option sets.
    #[sqlx(default)]
    pub options_key: Option<String>,
    /// The seed of `fit_key`, decimal; `None` as for `options_key`.
    #[sqlx(default)]
    pub seed: Option<String>,
    /// The owner of the job that stored it; `None`: stored without authentication.
    pub owner: Option<String>,
}

/// The fit columns with the options key and seed of their option set (macros, so `concat!`
/// builds each query as one static string).
macro_rules! fit_columns {
    () => {
        "SELECT f.*, o.options_key, o.seed FROM fits f \
         LEFT JOIN option_sets o ON o.fit_key = f.fit_key "
    };
}

/// The fits table's filter, shared by the page and its count (bound as $1 … $6).
macro_rules! fit_filter {
    () => {
        "WHERE ($1 IS NULL OR f.material_sha256 = $1) \
         AND ($2 IS NULL OR f.model = $2) AND ($3 IS NULL OR f.preset = $3) \
         AND ($4 IS NULL OR o.options_key = $4) AND ($5 IS NULL OR o.seed = $5) \
         AND ($6 IS NULL OR f.job_id = $6) "
    };
}

/// Filters of the fits table; `None` matches everything.
#[derive(Debug, Clone, Default)]
pub struct FitFilter {
    /// Material sha256.
    pub material: Option<String>,
    /// Model name.
    pub model: Option<String>,
    /// Preset name.
    pub preset: Option<String>,
    /// Options key ([`OptionSet::options_key`]).
    pub options_key: Option<String>,
    /// Seed, decimal.
    pub seed: Option<String>,
    /// The job that stored the fit.
    pub job: Option<i64>,
}

/// The store: of one data directory (SQLite) or of a PostgreSQL database shared by several
/// processes. Cheap to clone (a pool handle and two paths).
#[derive(Debug, Clone)]
pub struct Store {
    pub(crate) db: Db,
    /// SQLite: the material bytes. PostgreSQL: only the temporaries of uploads, in `scratch`.
    objects: objects::Objects,
    data_dir: PathBuf,
    /// PostgreSQL: this process's node id and the temporary directory of its uploads.
    shared: Option<Arc<Shared>>,
}

/// What a store on PostgreSQL keeps per process.
#[derive(Debug)]
struct Shared {
    node_id: String,
    _scratch: tempfile::TempDir,
}

impl Store {
    /// Open (creating if needed) the store in `data_dir`: the database `facetfit.sqlite3` in WAL
    /// mode with a 5 s busy timeout, migrated to the current schema, and the object directory.
    pub async fn open(data_dir: &Path) -> Result<Self, StoreError> {
        std::fs::create_dir_all(data_dir)?;
        let objects = objects::Objects::open(data_dir)?;
        let opts = SqliteConnectOptions::new()
            .filename(data_dir.join("facetfit.sqlite3"))
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(5))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(opts)
            .await?;
        sqlx::migrate!("migrations/sqlite").run(&pool).await?;
        let store = Self {
            db: Db::Sqlite(pool),
            objects,
            data_dir: data_dir.to_path_buf(),
            shared: None,
        };
        store.register_unknown_option_sets().await?;
        Ok(store)
    }

    /// Connect to the PostgreSQL database at `url` (`postgres://…`), migrated to the current
    /// schema. Several processes on several machines may share it; each gets a node id of its
    /// own and a temporary directory for uploads in progress.
    pub async fn connect(url: &str) -> Result<Self, StoreError> {
        let pool = PgPoolOptions::new()
            .max_connections(8)
            .acquire_timeout(Duration::from_secs(10))
            .connect(url)
            .await?;
        sqlx::migrate!("migrations/postgres").run(&pool).await?;
        let scratch = tempfile::Builder::new()
            .prefix("facetfit-uploads-")
            .tempdir()?;
        let objects = objects::Objects::open(scratch.path())?;
        use sha2::Digest;
        let seed = format!(
            "{url} {} {} {:?}",
            std::process::id(),
            now_ms(),
            scratch.path()
        );
        let node_id = format!("pg-{}", &hex::encode(sha2::Sha256::digest(seed))[..12]);
        let store = Self {
            db: Db::Postgres(pool),
            objects,
            data_dir: scratch.path().to_path_buf(),
            shared: Some(Arc::new(Shared {
                node_id,
                _scratch: scratch,
            })),
        };
        store.register_unknown_option_sets().await?;
        Ok(store)
    }

    /// Whether this store is a shared PostgreSQL database (not a data directory's SQLite).
    pub fn is_shared(&self) -> bool {
        matches!(self.db, Db::Postgres(_))
    }

    /// The SQLite pool, for tests of SQLite specifics.
    #[cfg(test)]
    pub(crate) fn sqlite(&self) -> &SqlitePool {
        match &self.db {
            Db::Sqlite(pool) => pool,
            Db::Postgres(_) => panic!("a SQLite test on a PostgreSQL store"),
        }
    }

    /// The data directory this store lives in (PostgreSQL: the temporary directory of uploads).
    pub fn data_dir(&self) -> &Path {
        &self.data_dir
    }

    /// This data directory's node id (created on first use): the prefix of the leases its
    /// processes take, so a restart recognises the leases of a process that died.
    pub fn node_id(&self) -> Result<String, StoreError> {
        if let Some(shared) = &self.shared {
            return Ok(shared.node_id.clone());
        }
        let path = self.data_dir.join("node-id");
        if let Ok(id) = std::fs::read_to_string(&path) {
            let id = id.trim().to_string();
            if !id.is_empty() && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-') {
                return Ok(id);
            }
        }
        use sha2::Digest;
        let seed = format!("{:?} {} {}", self.data_dir, std::process::id(), now_ms());
        let id = format!("node-{}", &hex::encode(sha2::Sha256::digest(seed))[..12]);
        std::fs::write(&path, &id)?;
        Ok(id)
    }

    /// Check that the database answers.
    pub async fn ping(&self) -> Result<(), StoreError> {
        on_db!(self, pool => sqlx::query("SELECT 1").execute(pool).await.map(|_| ()))?;
        Ok(())
    }

    /// Close the pool (waits for connections to be returned).
    pub async fn close(&self) {
        on_db!(self, pool => pool.close().await);
    }

    /// Write the material bytes `bytes` as object `sha`: SQLite, a file (temp file, fsync,
    /// rename) off the async runtime; PostgreSQL, a row of `objects` (kept if present).
    pub async fn put_object(
        &self,
        sha: &str,
        bytes: std::sync::Arc<Vec<u8>>,
    ) -> Result<(), StoreError> {
        if let Db::Postgres(pool) = &self.db {
            objects::check_name(sha)?;
            sqlx::query(
                "INSERT INTO objects (sha256, data) VALUES ($1, $2) ON CONFLICT DO NOTHING",
            )
            .bind(sha)
            .bind(bytes.as_slice())
            .execute(pool)
            .await?;
            return Ok(());
        }
        let objects = self.objects.clone();
        let sha = sha.to_string();
        tokio::task::spawn_blocking(move || objects.put_blocking(&sha, &bytes))
            .await
            .map_err(|e| StoreError::Task(e.to_string()))?
    }

    /// A temporary file for bytes that arrive in pieces; [`Store::put_object_temp`] makes it
    /// an object once the caller has hashed and validated what it holds.
    pub async fn object_temp(&self) -> Result<ObjectTemp, StoreError> {
        let objects = self.objects.clone();
        tokio::task::spawn_blocking(move || objects.temp_blocking())
            .await
            .map_err(|e| StoreError::Task(e.to_string()))?
    }

    /// Make `temp` the object `sha` (the caller computed the hash): SQLite, fsync and rename,
    /// no copy; PostgreSQL, its bytes written to `objects`.
    pub async fn put_object_temp(&self, sha: &str, temp: ObjectTemp) -> Result<(), StoreError> {
        let (file, path) = temp.into_parts().await?;
        if matches!(self.db, Db::Postgres(_)) {
            drop(file);
            let bytes = tokio::fs::read(&path).await;
            let _ = tokio::fs::remove_file(&path).await;
            return self.put_object(sha, std::sync::Arc::new(bytes?)).await;
        }
        let objects = self.objects.clone();
        let sha = sha.to_string();
        tokio::task::spawn_blocking(move || objects.persist_blocking(&sha, file, path))
            .await
            .map_err(|e| StoreError::Task(e.to_string()))?
    }

    /// Read the bytes of object `sha`.
    pub async fn read_object(&self, sha: &str) -> Result<Vec<u8>, StoreError> {
        match &self.db {
            Db::Sqlite(_) => Ok(tokio::fs::read(self.objects.path(sha)?).await?),
            Db::Postgres(pool) => {
                objects::check_name(sha)?;
                let data: Option<Vec<u8>> =
                    sqlx::query_scalar("SELECT data FROM objects WHERE sha256 = $1")
                        .bind(sha)
                        .fetch_optional(pool)
                        .await?;
                data.ok_or_else(|| {
                    StoreError::Io(std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        format!("no object {sha}"),
                    ))
                })
            }
        }
    }

    /// Record a material whose object is already written, owned by `owner`. Returns the row
    /// and whether it is new (false: the same bytes were uploaded before, and the first row,
    /// with its first name and first owner, is returned unchanged).
    pub async fn insert_material(
        &self,
        sha: &str,
        name: Option<&str>,
        bytes: i64,
        owner: Option<&str>,
    ) -> Result<(MaterialRow, bool), StoreError> {
        let inserted: Option<MaterialRow> = on_db!(self, pool => sqlx::query_as(
            "INSERT INTO materials (sha256, name, bytes, created_at, owner) \
             VALUES ($1, $2, $3, $4, $5) ON CONFLICT DO NOTHING RETURNING *",
        )
        .bind(sha)
        .bind(name)
        .bind(bytes)
        .bind(now_ms())
        .bind(owner)
        .fetch_optional(pool)
        .await)?;
        match inserted {
            Some(row) => Ok((row, true)),
            None => {
                let row = self
                    .get_material(sha)
                    .await?
                    .ok_or_else(|| StoreError::Conflict(format!("material {sha} vanished")))?;
                Ok((row, false))
            }
        }
    }

    /// One material.
    pub async fn get_material(&self, sha: &str) -> Result<Option<MaterialRow>, StoreError> {
        Ok(
            on_db!(self, pool => sqlx::query_as("SELECT * FROM materials WHERE sha256 = $1")
            .bind(sha)
            .fetch_optional(pool)
            .await)?,
        )
    }

    /// A page of materials, newest first, and the total count.
    pub async fn list_materials(
        &self,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<MaterialRow>, i64), StoreError> {
        let rows = on_db!(self, pool => sqlx::query_as(
            "SELECT * FROM materials ORDER BY created_at DESC, sha256 LIMIT $1 OFFSET $2",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(pool)
        .await)?;
        let total: i64 = on_db!(self, pool => sqlx::query_scalar("SELECT COUNT(*) FROM materials")
            .fetch_one(pool)
            .await)?;
        Ok((rows, total))
    }

    /// Delete a material with its jobs and fits, then its bytes. Refused while a job on it is
    /// queued or running (cancel the job first). Returns false when there is no such material.
    pub async fn delete_material(&self, sha: &str) -> Result<bool, StoreError> {
        // PostgreSQL: the material's row is locked first, which a job's insert (its foreign
        // key) waits for, so no job on it can appear between the count and the delete
        let lock = if self.is_shared() {
            "SELECT sha256 FROM materials WHERE sha256 = $1 FOR UPDATE"
        } else {
            "SELECT sha256 FROM materials WHERE sha256 = $1"
        };
        let deleted = on_db!(self, pool => {
            let mut tx = pool.begin_write().await?;
            sqlx::query(sqlx::AssertSqlSafe(lock))
                .bind(sha)
                .execute(&mut *tx)
                .await?;
            let live: i64 = sqlx::query_scalar(
                "SELECT COUNT(*) FROM jobs WHERE material_sha256 = $1 AND status IN ($2, $3)",
            )
            .bind(sha)
            .bind(JobStatus::Queued)
            .bind(JobStatus::Running)
            .fetch_one(&mut *tx)
            .await?;
            if live > 0 {
                return Err(StoreError::Conflict(format!(
                    "material {sha} has {live} queued or running job(s); cancel them \
                     (DELETE /v1/jobs/{{id}}) and delete the material again"
                )));
            }
            let deleted = sqlx::query("DELETE FROM materials WHERE sha256 = $1")
                .bind(sha)
                .execute(&mut *tx)
                .await?
                .rows_affected();
            if self.is_shared() {
                sqlx::query("DELETE FROM objects WHERE sha256 = $1")
                    .bind(sha)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await?;
            deleted
        });
        if deleted == 0 {
            return Ok(false);
        }
        if self.is_shared() {
            return Ok(true);
        }
        let objects = self.objects.clone();
        let sha = sha.to_string();
        tokio::task::spawn_blocking(move || objects.remove_blocking(&sha))
            .await
            .map_err(|e| StoreError::Task(e.to_string()))??;
        Ok(true)
    }

    /// Models already fitted for (material, options key).
    pub async fn fitted_models(
        &self,
        material: &str,
        fit_key: &str,
    ) -> Result<Vec<String>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_scalar(
            "SELECT model FROM fits WHERE material_sha256 = $1 AND fit_key = $2 ORDER BY model",
        )
        .bind(material)
        .bind(fit_key)
        .fetch_all(pool)
        .await)?)
    }

    /// The stored fits of (material, options key), all models.
    pub async fn fits_for_key(
        &self,
        material: &str,
        fit_key: &str,
    ) -> Result<Vec<FitRow>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(concat!(
            fit_columns!(),
            "WHERE f.material_sha256 = $1 AND f.fit_key = $2 ORDER BY f.id"
        ))
        .bind(material)
        .bind(fit_key)
        .fetch_all(pool)
        .await)?)
    }

    /// A page of fits matching `filter`, in id order, and the total matching count.
    pub async fn list_fits(
        &self,
        filter: &FitFilter,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<FitRow>, i64), StoreError> {
        let rows = on_db!(self, pool => sqlx::query_as(concat!(
            fit_columns!(),
            fit_filter!(),
            "ORDER BY f.id LIMIT $7 OFFSET $8"
        ))
        .bind(&filter.material)
        .bind(&filter.model)
        .bind(&filter.preset)
        .bind(&filter.options_key)
        .bind(&filter.seed)
        .bind(filter.job)
        .bind(limit)
        .bind(offset)
        .fetch_all(pool)
        .await)?;
        let total: i64 = on_db!(self, pool => sqlx::query_scalar(concat!(
            "SELECT COUNT(*) FROM fits f LEFT JOIN option_sets o ON o.fit_key = f.fit_key ",
            fit_filter!()
        ))
        .bind(&filter.material)
        .bind(&filter.model)
        .bind(&filter.preset)
        .bind(&filter.options_key)
        .bind(&filter.seed)
        .bind(filter.job)
        .fetch_one(pool)
        .await)?;
        Ok((rows, total))
    }

    /// One fit.
    pub async fn get_fit(&self, id: i64) -> Result<Option<FitRow>, StoreError> {
        Ok(
            on_db!(self, pool => sqlx::query_as(concat!(fit_columns!(), "WHERE f.id = $1"))
            .bind(id)
            .fetch_optional(pool)
            .await)?,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn material_rows_dedupe_and_objects_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let sha = "ab".repeat(32);
        let bytes = std::sync::Arc::new(vec![7u8; 1000]);
        store.put_object(&sha, bytes.clone()).await.unwrap();
        let (row, new) = store
            .insert_material(&sha, Some("a"), 1000, Some("alice"))
            .await
            .unwrap();
        assert!(new);
        let (again, new2) = store
            .insert_material(&sha, Some("b"), 1000, Some("bob"))
            .await
            .unwrap();
        assert!(!new2);
        assert_eq!(
            row, again,
            "a re-upload must return the first row unchanged"
        );
        assert_eq!(store.read_object(&sha).await.unwrap(), *bytes);
        // the object sits at its content address
        assert!(
            dir.path()
                .join("objects")
                .join("ab")
                .join("ab".repeat(31))
                .is_file()
        );
        assert!(store.delete_material(&sha).await.unwrap());
        assert!(store.get_material(&sha).await.unwrap().is_none());
        assert!(store.read_object(&sha).await.is_err());
        assert!(!store.delete_material(&sha).await.unwrap());
    }

    #[tokio::test]
    async fn object_names_must_be_sha256() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let err = store.read_object("../../etc/passwd").await.unwrap_err();
        assert!(matches!(err, StoreError::BadId(_)));
    }

    #[tokio::test]
    async fn reopening_keeps_data_and_uses_wal() {
        let dir = tempfile::tempdir().unwrap();
        {
            let store = Store::open(dir.path()).await.unwrap();
            store
                .insert_material(&"cd".repeat(32), None, 5, None)
                .await
                .unwrap();
            let mode: String = sqlx::query_scalar("PRAGMA journal_mode")
                .fetch_one(store.sqlite())
                .await
                .unwrap();
            assert_eq!(mode, "wal");
            store.close().await;
        }
        let store = Store::open(dir.path()).await.unwrap();
        let (rows, total) = store.list_materials(10, 0).await.unwrap();
        assert_eq!(total, 1);
        assert_eq!(rows[0].bytes, 5);
    }
}
