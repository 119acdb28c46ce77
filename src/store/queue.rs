//! The job queue: the status enum (stored as its name, in SQLite and PostgreSQL), insert (with
//! the identical-request dedupe index), each finished model's fit (stored in the transaction
//! that removes it from the job's pending models), completion (the rest and the status in one
//! transaction, so a fit is stored exactly once), bounded retries and cancel. Claims,
//! heartbeats and interruptions are in `leases`.
//!
//! Owns: every job state transition but the leases'. Must not touch: what a job computes.

use super::{BeginWrite, FitRow, JobRow, NewFit, Store, StoreError, now_ms};
use sqlx::encode::IsNull;
use sqlx::error::BoxDynError;
use sqlx::postgres::{PgArgumentBuffer, PgTypeInfo, PgValueRef, Postgres};
use sqlx::sqlite::{Sqlite, SqliteArgumentsBuffer, SqliteTypeInfo, SqliteValueRef};

/// The states of a job. `queued → running → succeeded | failed | cancelled`, with
/// `running → queued` on a retry or an interruption (a shutdown, a crash, an expired lease).
///
/// The database stores a status as its name ([`JobStatus::as_str`]); rows are decoded into
/// this type here, so no layer above compares status strings. The API shows the same names.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
#[schema(
    description = "Status of a job: `queued → running → succeeded | failed | cancelled`, and \
                   `running → queued` on a retry or an interruption (a shutdown, a crash, \
                   an expired lease)."
)]
pub enum JobStatus {
    /// Waiting for a worker.
    Queued,
    /// A worker holding a lease is fitting it.
    Running,
    /// Every requested model has a stored fit.
    Succeeded,
    /// Failed on every allowed attempt; the error is recorded.
    Failed,
    /// Cancelled by a user.
    Cancelled,
}

impl JobStatus {
    /// All states, in lifecycle order.
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    /// The name stored in the database and shown by the API.
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    /// Whether no further transition happens.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

impl std::fmt::Display for JobStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A stored status name that is not a [`JobStatus`] (the database was written by something
/// else than this schema's code).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the database holds the job status '{0}', which is none of queued, running, succeeded, \
     failed, cancelled; it was not written by this version of facetfit"
)]
pub struct UnknownJobStatus(pub String);

impl TryFrom<&str> for JobStatus {
    type Error = UnknownJobStatus;
    fn try_from(s: &str) -> Result<Self, Self::Error> {
        Self::ALL
            .into_iter()
            .find(|st| st.as_str() == s)
            .ok_or_else(|| UnknownJobStatus(s.to_string()))
    }
}

impl sqlx::Type<Sqlite> for JobStatus {
    fn type_info() -> SqliteTypeInfo {
        <str as sqlx::Type<Sqlite>>::type_info()
    }
}

impl<'r> sqlx::Decode<'r, Sqlite> for JobStatus {
    fn decode(value: SqliteValueRef<'r>) -> Result<Self, BoxDynError> {
        let name = <&str as sqlx::Decode<Sqlite>>::decode(value)?;
        Ok(JobStatus::try_from(name)?)
    }
}

impl sqlx::Encode<'_, Sqlite> for JobStatus {
    fn encode_by_ref(&self, buf: &mut SqliteArgumentsBuffer) -> Result<IsNull, BoxDynError> {
        <&str as sqlx::Encode<Sqlite>>::encode_by_ref(&self.as_str(), buf)
    }
}

impl sqlx::Type<Postgres> for JobStatus {
    fn type_info() -> PgTypeInfo {
        <str as sqlx::Type<Postgres>>::type_info()
    }
}

impl<'r> sqlx::Decode<'r, Postgres> for JobStatus {
    fn decode(value: PgValueRef<'r>) -> Result<Self, BoxDynError> {
        let name = <&str as sqlx::Decode<Postgres>>::decode(value)?;
        Ok(JobStatus::try_from(name)?)
    }
}

impl sqlx::Encode<'_, Postgres> for JobStatus {
    fn encode_by_ref(&self, buf: &mut PgArgumentBuffer) -> Result<IsNull, BoxDynError> {
        <&str as sqlx::Encode<Postgres>>::encode_by_ref(&self.as_str(), buf)
    }
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    /// Material sha256.
    pub material_sha256: String,
    /// Normalised options JSON.
    pub options: String,
    /// Normalised options without the model list.
    pub fit_key: String,
    /// sha256 of (material, options).
    pub request_hash: String,
    /// Preset name.
    pub preset: String,
    /// JSON array of models to fit; empty means every model is stored already and the job is
    /// inserted as succeeded.
    pub pending_models: Vec<String>,
    /// Claims allowed.
    pub max_attempts: i64,
    /// The token name that queued it; `None` when the server runs without authentication.
    pub owner: Option<String>,
    /// The most jobs `owner` may have queued or running: a queued job past it is not
    /// inserted ([`StoreError::ActiveJobsQuota`]); `None`: no bound.
    pub max_active_jobs: Option<i64>,
}

/// The identical-request lookup. Its status list is spelt out as the predicate of the partial
/// index `jobs_dedupe` (migrations/sqlite): SQLite searches a partial index only when the
/// query's terms match the index's literally, and bound statuses would scan every job.
const JOB_BY_REQUEST: &str = "SELECT * FROM jobs WHERE request_hash = $1 \
     AND status IN ('queued', 'running', 'succeeded') ORDER BY id DESC LIMIT 1";

/// Job `id` if `owner` holds its lease and it runs, read in transaction `$tx` (a macro, so
/// it serves the transaction of either back-end). The row is read by an update that changes
/// nothing, so in PostgreSQL it stays locked until the transaction ends: a takeover of the
/// lease waits for this transaction rather than interleaving with it.
macro_rules! held_job {
    ($tx:expr, $id:expr, $owner:expr) => {
        sqlx::query_as::<_, JobRow>(
            "UPDATE jobs SET lease_owner = lease_owner \
             WHERE id = $1 AND lease_owner = $2 AND status = $3 RETURNING *",
        )
        .bind($id)
        .bind($owner)
        .bind(JobStatus::Running)
        .fetch_optional(&mut *$tx)
        .await?
    };
}

/// Insert `fit` as a fit of `job` in transaction `$tx`; a fit of the same (material, model,
/// options key) stored earlier is kept. Evaluates to whether a row was written.
macro_rules! insert_fit {
    ($tx:expr, $job:expr, $fit:expr, $now:expr) => {
        sqlx::query(
            "INSERT INTO fits (material_sha256, model, preset, fit_key, job_id, params, eps, \
             rmse, n_pairs, wall_s, evaluations, warnings, created_at, owner) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14) \
             ON CONFLICT DO NOTHING",
        )
        .bind(&$job.material_sha256)
        .bind(&$fit.model)
        .bind(&$job.preset)
        .bind(&$job.fit_key)
        .bind($job.id)
        .bind(&$fit.params)
        .bind($fit.eps)
        .bind($fit.rmse)
        .bind($fit.n_pairs)
        .bind($fit.wall_s)
        .bind($fit.evaluations)
        .bind(&$fit.warnings)
        .bind($now)
        .bind(&$job.owner)
        .execute(&mut *$tx)
        .await?
        .rows_affected()
            == 1
    };
}

impl Store {
    /// The live or succeeded job of an identical request, if any.
    pub async fn job_by_request(&self, request_hash: &str) -> Result<Option<JobRow>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(JOB_BY_REQUEST)
            .bind(request_hash)
            .fetch_optional(pool)
            .await)?)
    }

    /// Insert a job unless an identical request is queued, running or succeeded. Returns the
    /// job and whether it was inserted (false: the existing one). A queued job is inserted only
    /// while its owner has fewer than `max_active_jobs` jobs queued or running, counted in the
    /// same statement, so concurrent requests cannot pass the quota together.
    pub async fn insert_job(&self, job: &NewJob) -> Result<(JobRow, bool), StoreError> {
        // the fits this job stores carry its options key and seed (a set no job ends up
        // using is a harmless row)
        self.register_option_set(&job.fit_key).await?;
        let now = now_ms();
        let (status, finished) = if job.pending_models.is_empty() {
            (JobStatus::Succeeded, Some(now))
        } else {
            (JobStatus::Queued, None)
        };
        let pending = serde_json::to_string(&job.pending_models)
            .map_err(|e| StoreError::Conflict(e.to_string()))?;
        let quota = job
            .max_active_jobs
            .filter(|_| status == JobStatus::Queued && job.owner.is_some());
        let inserted: Option<JobRow> = on_db!(self, pool => sqlx::query_as(
            "INSERT INTO jobs (material_sha256, options, fit_key, request_hash, preset, \
             pending_models, status, max_attempts, run_after, created_at, finished_at, owner) \
             SELECT $1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12 \
             WHERE $13 IS NULL OR (SELECT COUNT(*) FROM jobs \
               WHERE owner = $12 AND status IN ($14, $15)) < $13 \
             ON CONFLICT DO NOTHING RETURNING *",
        )
        .bind(&job.material_sha256)
        .bind(&job.options)
        .bind(&job.fit_key)
        .bind(&job.request_hash)
        .bind(&job.preset)
        .bind(pending)
        .bind(status)
        .bind(job.max_attempts)
        .bind(now)
        .bind(now)
        .bind(finished)
        .bind(&job.owner)
        .bind(quota)
        .bind(JobStatus::Queued)
        .bind(JobStatus::Running)
        .fetch_optional(pool)
        .await)?;
        match inserted {
            Some(row) => Ok((row, true)),
            None => match self.job_by_request(&job.request_hash).await? {
                Some(row) => Ok((row, false)),
                None if quota.is_some() => Err(StoreError::ActiveJobsQuota),
                None => Err(StoreError::Conflict(
                    "the identical job changed state during the insert; retry".into(),
                )),
            },
        }
    }

    /// One job.
    pub async fn get_job(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        Ok(
            on_db!(self, pool => sqlx::query_as("SELECT * FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_optional(pool)
            .await)?,
        )
    }

    /// Store the fit of one finished model of job `id` and remove the model from its pending
    /// models, in one transaction, if `owner` still holds the job. A fit of the same
    /// (material, model, options key) stored earlier is kept and not duplicated. Returns
    /// `Some(true)` when the fit is stored now, `Some(false)` when nothing was written (the
    /// model was no longer pending, or another job stored the same fit), `None` when the lease
    /// was lost.
    pub async fn store_model_fit(
        &self,
        id: i64,
        owner: &str,
        fit: &NewFit,
    ) -> Result<Option<bool>, StoreError> {
        let now = now_ms();
        on_db!(self, pool => {
            let mut tx = pool.begin_write().await?;
            let Some(job) = held_job!(tx, id, owner) else {
                return Ok(None);
            };
            let mut pending = pending_of(&job)?;
            let Some(at) = pending.iter().position(|m| *m == fit.model) else {
                return Ok(Some(false));
            };
            pending.remove(at);
            let stored = insert_fit!(tx, &job, fit, now);
            let pending = serde_json::to_string(&pending)
                .map_err(|e| StoreError::Conflict(e.to_string()))?;
            sqlx::query("UPDATE jobs SET pending_models = $1 WHERE id = $2")
                .bind(pending)
                .bind(id)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(Some(stored))
        })
    }

    /// Store those of `fits` whose model is still pending and mark the job succeeded,
    /// atomically, if `owner` still holds it. A fit of the same (material, model, options key)
    /// stored earlier is kept and not duplicated. Returns the models stored now (the others
    /// were stored model by model), or `None` when the lease was lost (nothing is written).
    pub async fn complete_job(
        &self,
        id: i64,
        owner: &str,
        fits: &[NewFit],
    ) -> Result<Option<Vec<String>>, StoreError> {
        let now = now_ms();
        on_db!(self, pool => {
            let mut tx = pool.begin_write().await?;
            let Some(job) = held_job!(tx, id, owner) else {
                return Ok(None);
            };
            let pending = pending_of(&job)?;
            let mut stored = Vec::new();
            for fit in fits.iter().filter(|f| pending.contains(&f.model)) {
                if insert_fit!(tx, &job, fit, now) {
                    stored.push(fit.model.clone());
                }
            }
            sqlx::query(
                "UPDATE jobs SET status = $1, lease_owner = NULL, lease_expires_at = NULL, \
                 pending_models = '[]', finished_at = $2 WHERE id = $3",
            )
            .bind(JobStatus::Succeeded)
            .bind(now)
            .bind(id)
            .execute(&mut *tx)
            .await?;
            tx.commit().await?;
            Ok(Some(stored))
        })
    }

    /// Record a failed attempt: back to `queued` after `retry_delay_ms` while attempts remain,
    /// else `failed`. Returns the new status, or `None` when the lease was lost.
    pub async fn fail_job(
        &self,
        id: i64,
        owner: &str,
        error: &str,
        retry_delay_ms: i64,
    ) -> Result<Option<JobStatus>, StoreError> {
        let now = now_ms();
        Ok(on_db!(self, pool => sqlx::query_scalar(
            "UPDATE jobs SET \
               status = CASE WHEN attempts < max_attempts THEN $6 ELSE $7 END, \
               run_after = $1, error = $2, lease_owner = NULL, lease_expires_at = NULL, \
               finished_at = CASE WHEN attempts < max_attempts THEN NULL ELSE $3 END \
             WHERE id = $4 AND lease_owner = $5 AND status = $8 RETURNING status",
        )
        .bind(now + retry_delay_ms)
        .bind(error)
        .bind(now)
        .bind(id)
        .bind(owner)
        .bind(JobStatus::Queued)
        .bind(JobStatus::Failed)
        .bind(JobStatus::Running)
        .fetch_optional(pool)
        .await)?)
    }

    /// Mark a running job cancelled (its fit stopped on the cancel flag).
    pub async fn cancel_running(&self, id: i64, owner: &str) -> Result<bool, StoreError> {
        Ok(on_db!(self, pool => sqlx::query(
            "UPDATE jobs SET status = $1, lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = $2 WHERE id = $3 AND lease_owner = $4 AND status = $5",
        )
        .bind(JobStatus::Cancelled)
        .bind(now_ms())
        .bind(id)
        .bind(owner)
        .bind(JobStatus::Running)
        .execute(pool)
        .await
        .map(|r| r.rows_affected()))?
            == 1)
    }

    /// Ask for a job to stop: a queued job is cancelled at once, a running one gets the cancel
    /// flag its worker reads on the next heartbeat. Returns the job after the change (`None`:
    /// no such job); terminal jobs are returned unchanged.
    pub async fn request_cancel(&self, id: i64) -> Result<Option<JobRow>, StoreError> {
        on_db!(self, pool => {
            let mut tx = pool.begin_write().await?;
            sqlx::query(
                "UPDATE jobs SET status = $1, finished_at = $2, cancel_requested = TRUE \
                 WHERE id = $3 AND status = $4",
            )
            .bind(JobStatus::Cancelled)
            .bind(now_ms())
            .bind(id)
            .bind(JobStatus::Queued)
            .execute(&mut *tx)
            .await?;
            sqlx::query("UPDATE jobs SET cancel_requested = TRUE WHERE id = $1 AND status = $2")
                .bind(id)
                .bind(JobStatus::Running)
                .execute(&mut *tx)
                .await?;
            let row = sqlx::query_as("SELECT * FROM jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(row)
        })
    }

    /// Jobs per status (every status present, zero included).
    pub async fn job_counts(&self) -> Result<Vec<(JobStatus, i64)>, StoreError> {
        let rows: Vec<(JobStatus, i64)> = on_db!(self, pool => {
            sqlx::query_as("SELECT status, COUNT(*) FROM jobs GROUP BY status")
                .fetch_all(pool)
                .await
        })?;
        Ok(JobStatus::ALL
            .into_iter()
            .map(|st| {
                let n = rows.iter().find(|(s, _)| *s == st).map_or(0, |(_, n)| *n);
                (st, n)
            })
            .collect())
    }

    /// The fits a job asked for (its models under its options key), stored by it or earlier.
    pub async fn fits_of_job(&self, job: &JobRow) -> Result<Vec<FitRow>, StoreError> {
        let models: Vec<String> = serde_json::from_str::<serde_json::Value>(&job.options)
            .ok()
            .and_then(|v| v.get("models").cloned())
            .and_then(|m| serde_json::from_value(m).ok())
            .unwrap_or_default();
        let all = self
            .fits_for_key(&job.material_sha256, &job.fit_key)
            .await?;
        Ok(all
            .into_iter()
            .filter(|f| models.contains(&f.model))
            .collect())
    }
}

/// The models job `job` still has to fit.
fn pending_of(job: &JobRow) -> Result<Vec<String>, StoreError> {
    serde_json::from_str(&job.pending_models).map_err(|e| {
        StoreError::Conflict(format!(
            "job {}'s pending models are not a list of names ({e})",
            job.id
        ))
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub(crate) async fn store_with_material() -> (tempfile::TempDir, Store, String) {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let sha = "ef".repeat(32);
        store.insert_material(&sha, None, 1, None).await.unwrap();
        (dir, store, sha)
    }

    pub(crate) fn job(sha: &str, hash: &str, models: &[&str], max_attempts: i64) -> NewJob {
        NewJob {
            material_sha256: sha.into(),
            options: format!(
                r#"{{"models":{},"preset":"fast","seed":1}}"#,
                serde_json::to_string(models).unwrap()
            ),
            fit_key: r#"{"preset":"fast","seed":1}"#.into(),
            request_hash: hash.into(),
            preset: "fast".into(),
            pending_models: models.iter().map(|s| s.to_string()).collect(),
            max_attempts,
            owner: None,
            max_active_jobs: None,
        }
    }

    #[tokio::test]
    async fn a_queued_job_past_its_owners_quota_is_not_inserted() {
        let (_d, store, sha) = store_with_material().await;
        let owned = |hash: &str, models: &[&str]| NewJob {
            owner: Some("alice".into()),
            max_active_jobs: Some(2),
            ..job(&sha, hash, models, 1)
        };
        for h in ["q1", "q2"] {
            assert!(store.insert_job(&owned(h, &["ggx"])).await.unwrap().1);
        }
        let over = store.insert_job(&owned("q3", &["ggx"])).await;
        assert!(matches!(over, Err(StoreError::ActiveJobsQuota)), "{over:?}");
        // an identical request is its job, a job with nothing to fit is no active job, and
        // another owner has a quota of its own
        let (same, new) = store.insert_job(&owned("q1", &["ggx"])).await.unwrap();
        assert!(!new);
        assert_eq!(same.status, JobStatus::Queued);
        let (done, _) = store.insert_job(&owned("q4", &[])).await.unwrap();
        assert_eq!(done.status, JobStatus::Succeeded);
        let bob = NewJob {
            owner: Some("bob".into()),
            ..owned("q5", &["ggx"])
        };
        assert!(store.insert_job(&bob).await.unwrap().1);
        let active: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE owner = 'alice' AND status = 'queued'",
        )
        .fetch_one(store.sqlite())
        .await
        .unwrap();
        assert_eq!(active, 2);
    }

    #[tokio::test]
    async fn identical_requests_dedupe_until_the_job_fails() {
        let (_d, store, sha) = store_with_material().await;
        let (a, new_a) = store
            .insert_job(&job(&sha, "h1", &["ggx"], 1))
            .await
            .unwrap();
        let (b, new_b) = store
            .insert_job(&job(&sha, "h1", &["ggx"], 1))
            .await
            .unwrap();
        assert!(new_a && !new_b);
        assert_eq!(a.id, b.id);
        let claimed = store.claim_job("w1", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(claimed.id, a.id);
        let st = store.fail_job(a.id, "w1", "boom", 0).await.unwrap();
        assert_eq!(
            st,
            Some(JobStatus::Failed),
            "1 attempt allowed: failed for good"
        );
        let failed = store.get_job(a.id).await.unwrap().unwrap();
        assert_eq!(failed.error.as_deref(), Some("boom"));
        // a failed job does not block a new identical request
        let (c, new_c) = store
            .insert_job(&job(&sha, "h1", &["ggx"], 1))
            .await
            .unwrap();
        assert!(new_c);
        assert_ne!(c.id, a.id);
    }

    #[tokio::test]
    async fn claim_heartbeat_complete_stores_each_fit_once() {
        let (_d, store, sha) = store_with_material().await;
        let (j, _) = store
            .insert_job(&job(&sha, "h", &["ggx", "std"], 3))
            .await
            .unwrap();
        assert!(store.claim_job("w2", 60_000, 20).await.unwrap().is_some());
        assert!(
            store.claim_job("w3", 60_000, 20).await.unwrap().is_none(),
            "one claim per job"
        );
        assert_eq!(
            store
                .heartbeat(j.id, "w2", 60_000, Some(r#"{"generation":3}"#))
                .await
                .unwrap(),
            Some(false)
        );
        assert_eq!(
            store.heartbeat(j.id, "other", 60_000, None).await.unwrap(),
            None
        );
        let row = store.get_job(j.id).await.unwrap().unwrap();
        assert_eq!(row.progress.as_deref(), Some(r#"{"generation":3}"#));
        assert_eq!(
            store
                .complete_job(
                    j.id,
                    "w2",
                    &[NewFit::for_test("ggx"), NewFit::for_test("std")]
                )
                .await
                .unwrap(),
            Some(vec!["ggx".to_string(), "std".to_string()])
        );
        assert_eq!(
            store
                .complete_job(j.id, "w2", &[NewFit::for_test("ggx")])
                .await
                .unwrap(),
            None,
            "no lease"
        );
        let row = store.get_job(j.id).await.unwrap().unwrap();
        assert_eq!(row.status, JobStatus::Succeeded);
        assert_eq!(store.fits_of_job(&row).await.unwrap().len(), 2);
        // a second job on the same key storing an overlapping fit does not duplicate it
        let (k, _) = store
            .insert_job(&job(&sha, "h2", &["ggx", "low"], 3))
            .await
            .unwrap();
        store.claim_job("w2", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(
            store
                .complete_job(
                    k.id,
                    "w2",
                    &[NewFit::for_test("ggx"), NewFit::for_test("low")]
                )
                .await
                .unwrap(),
            Some(vec!["low".to_string()]),
            "the GGX fit of the same key is kept"
        );
        let models = store.fitted_models(&sha, &row.fit_key).await.unwrap();
        assert_eq!(models, vec!["ggx", "low", "std"]);
    }

    #[tokio::test]
    async fn each_model_is_stored_with_its_removal_from_pending_by_the_lease_owner_only() {
        let (_d, store, sha) = store_with_material().await;
        let (j, _) = store
            .insert_job(&job(&sha, "h", &["ggx", "std", "low"], 3))
            .await
            .unwrap();
        store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        let pending = |store: Store| async move {
            store.get_job(j.id).await.unwrap().unwrap().pending_models
        };
        assert_eq!(
            store
                .store_model_fit(j.id, "other", &NewFit::for_test("std"))
                .await
                .unwrap(),
            None,
            "not its lease"
        );
        assert_eq!(pending(store.clone()).await, r#"["ggx","std","low"]"#);
        assert!(
            store
                .fitted_models(&sha, &j.fit_key)
                .await
                .unwrap()
                .is_empty()
        );
        assert_eq!(
            store
                .store_model_fit(j.id, "w", &NewFit::for_test("std"))
                .await
                .unwrap(),
            Some(true)
        );
        assert_eq!(pending(store.clone()).await, r#"["ggx","low"]"#);
        assert_eq!(
            store
                .store_model_fit(j.id, "w", &NewFit::for_test("std"))
                .await
                .unwrap(),
            Some(false),
            "stored once"
        );
        // the lease is lost (a takeover): the old owner stores nothing
        sqlx::query("UPDATE jobs SET lease_expires_at = 0")
            .execute(store.sqlite())
            .await
            .unwrap();
        let again = store.claim_job("w2", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(
            again.pending_models, r#"["ggx","low"]"#,
            "a resumed job fits the rest"
        );
        assert_eq!(
            store
                .store_model_fit(j.id, "w", &NewFit::for_test("low"))
                .await
                .unwrap(),
            None
        );
        assert_eq!(
            store
                .store_model_fit(j.id, "w2", &NewFit::for_test("low"))
                .await
                .unwrap(),
            Some(true)
        );
        // completion stores what is left, and nothing twice
        assert_eq!(
            store
                .complete_job(
                    j.id,
                    "w2",
                    &[
                        NewFit::for_test("ggx"),
                        NewFit::for_test("std"),
                        NewFit::for_test("low")
                    ]
                )
                .await
                .unwrap(),
            Some(vec!["ggx".to_string()])
        );
        let row = store.get_job(j.id).await.unwrap().unwrap();
        assert_eq!(
            (row.status, row.pending_models.as_str()),
            (JobStatus::Succeeded, "[]")
        );
        let fits = store.fits_of_job(&row).await.unwrap();
        assert_eq!(fits.len(), 3);
        assert!(fits.iter().all(|f| f.job_id == Some(j.id)));
    }

    #[tokio::test]
    async fn retries_are_bounded_and_back_off() {
        let (_d, store, sha) = store_with_material().await;
        let (j, _) = store
            .insert_job(&job(&sha, "h", &["ggx"], 2))
            .await
            .unwrap();
        store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        let st = store.fail_job(j.id, "w", "first", 60_000).await.unwrap();
        assert_eq!(st, Some(JobStatus::Queued));
        assert!(
            store.claim_job("w", 60_000, 20).await.unwrap().is_none(),
            "not claimable during the back-off"
        );
        sqlx::query("UPDATE jobs SET run_after = 0")
            .execute(store.sqlite())
            .await
            .unwrap();
        let again = store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(again.attempts, 2);
        let st = store.fail_job(j.id, "w", "second", 0).await.unwrap();
        assert_eq!(st, Some(JobStatus::Failed));
        assert!(store.claim_job("w", 60_000, 20).await.unwrap().is_none());
        let row = store.get_job(j.id).await.unwrap().unwrap();
        assert_eq!(row.error.as_deref(), Some("second"));
        assert!(row.finished_at.is_some());
    }

    #[tokio::test]
    async fn cancel_queued_at_once_running_by_flag() {
        let (_d, store, sha) = store_with_material().await;
        let (a, _) = store
            .insert_job(&job(&sha, "ha", &["ggx"], 3))
            .await
            .unwrap();
        let (b, _) = store
            .insert_job(&job(&sha, "hb", &["std"], 3))
            .await
            .unwrap();
        store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        let b_row = store.request_cancel(b.id).await.unwrap().unwrap();
        assert_eq!(b_row.status, JobStatus::Cancelled);
        let a_row = store.request_cancel(a.id).await.unwrap().unwrap();
        assert_eq!(a_row.status, JobStatus::Running);
        assert_eq!(
            store.heartbeat(a.id, "w", 60_000, None).await.unwrap(),
            Some(true)
        );
        assert!(store.cancel_running(a.id, "w").await.unwrap());
        assert!(store.request_cancel(999).await.unwrap().is_none());
        let counts = store.job_counts().await.unwrap();
        assert!(counts.contains(&(JobStatus::Cancelled, 2)));
        assert!(counts.contains(&(JobStatus::Queued, 0)));
    }

    #[test]
    fn status_names_parse_back_and_match_the_wire() {
        for st in JobStatus::ALL {
            assert_eq!(JobStatus::try_from(st.as_str()), Ok(st));
            assert_eq!(
                serde_json::to_value(st).unwrap(),
                serde_json::Value::from(st.as_str())
            );
        }
        let err = JobStatus::try_from("paused").unwrap_err();
        assert_eq!(err, UnknownJobStatus("paused".into()));
        assert!(err.to_string().contains("'paused'"), "{err}");
    }

    #[tokio::test]
    async fn the_identical_request_lookup_searches_the_dedupe_index() {
        let (_d, store, _) = store_with_material().await;
        let plan: Vec<(i64, i64, i64, String)> = sqlx::query_as(sqlx::AssertSqlSafe(format!(
            "EXPLAIN QUERY PLAN {JOB_BY_REQUEST}"
        )))
        .bind("h")
        .fetch_all(store.sqlite())
        .await
        .unwrap();
        assert!(
            plan.iter()
                .any(|(.., d)| d.contains("USING INDEX jobs_dedupe")),
            "{plan:?}"
        );
    }

    #[tokio::test]
    async fn a_job_with_nothing_to_fit_is_born_succeeded() {
        let (_d, store, sha) = store_with_material().await;
        let (j, new) = store.insert_job(&job(&sha, "h", &[], 3)).await.unwrap();
        assert!(new);
        assert_eq!(j.status, JobStatus::Succeeded);
        assert!(store.claim_job("w", 60_000, 20).await.unwrap().is_none());
    }
}
