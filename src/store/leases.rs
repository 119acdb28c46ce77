//! Leases on running jobs: the claim, the heartbeat, and what happens to a job whose attempt
//! the server's stopping interrupted — a shutdown's release, the takeover of an expired lease,
//! and start-up recovery of the leases of a process that died.
//!
//! An interrupted attempt is not the job's fault: it goes back to the queue without using an
//! attempt and counts an interruption instead. A job whose fits keep taking the process down
//! would come back for ever, so a crash that brings its interruptions to the bound fails it.
//!
//! Owns: every transition of a lease. Must not touch: what a job computes.

use super::{BeginWrite, Db, JobRow, JobStatus, Store, StoreError, now_ms};

/// How many jobs an interruption put back in the queue and how many it failed (bound reached).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Interrupted {
    /// Back to `queued`, the attempt not counted.
    pub requeued: u64,
    /// `failed`: their interruptions reached the bound.
    pub failed: u64,
}

/// The `error` of a job failed by the interruption bound (a SQL expression over the row before
/// the update, so `interruptions + 1` is the count including this one).
const BOUND_ERROR: &str = "COALESCE(error || '; ', '') || 'the server stopped ' || \
     (interruptions + 1) || CASE WHEN interruptions = 0 THEN ' time' ELSE ' times' END || \
     ' while fitting this job; it may crash the fit: look for what \
     killed the process (out of memory, a crash) in the system log before submitting it again'";

/// The end of the running jobs' attempts whose lease expired, or whose owner starts with
/// `$pattern` (`Some("prefix%")`: a dead process of this node): back to `queued` without
/// counting the attempt, one interruption more; `failed` with the reason when that
/// interruption is the `$max`-th. Run in transaction `$tx` with `$greatest`, the back-end's
/// larger-of-two function (SQLite `MAX`, PostgreSQL `GREATEST`); evaluates to [`Interrupted`].
macro_rules! interrupt_stopped {
    ($tx:expr, $greatest:literal, $now:expr, $pattern:expr, $max:expr) => {{
        // $1 now, $2 the owner pattern, $3 running, $4 the new status, $5 the bound
        let stopped = "status = $3 AND (lease_expires_at < $1 \
                       OR ($2 IS NOT NULL AND lease_owner LIKE $2))";
        let failed = sqlx::query(sqlx::AssertSqlSafe(format!(
            "UPDATE jobs SET status = $4, lease_owner = NULL, lease_expires_at = NULL, \
             finished_at = $1, attempts = {}(attempts - 1, 0), \
             interruptions = interruptions + 1, error = {BOUND_ERROR} \
             WHERE {stopped} AND interruptions + 1 >= $5",
            $greatest
        )))
        .bind($now)
        .bind($pattern)
        .bind(JobStatus::Running)
        .bind(JobStatus::Failed)
        .bind($max)
        .execute(&mut *$tx)
        .await?
        .rows_affected();
        let requeued = sqlx::query(sqlx::AssertSqlSafe(format!(
            "UPDATE jobs SET status = $4, lease_owner = NULL, lease_expires_at = NULL, \
             run_after = $1, attempts = {}(attempts - 1, 0), interruptions = interruptions + 1 \
             WHERE {stopped}",
            $greatest
        )))
        .bind($now)
        .bind($pattern)
        .bind(JobStatus::Running)
        .bind(JobStatus::Queued)
        .execute(&mut *$tx)
        .await?
        .rows_affected();
        Interrupted { requeued, failed }
    }};
}

/// The claim's choice of a queued job, fair across owners (see [`Store::claim_job`]); `$4` is
/// `running`, `$5` `queued`, `$3` now. The owners' standing (jobs running, last start) is
/// computed once per owner with a due job, not once per queued job: per queued job it made a
/// claim quadratic in one owner's backlog.
macro_rules! claim_choice {
    () => {
        "SELECT q.id FROM jobs q JOIN \
           (SELECT w.owner, \
              (SELECT COUNT(*) FROM jobs r \
                WHERE r.owner IS NOT DISTINCT FROM w.owner AND r.status = $4) AS running, \
              (SELECT COALESCE(MAX(c.started_at), 0) FROM jobs c \
                WHERE c.owner IS NOT DISTINCT FROM w.owner AND c.started_at IS NOT NULL) \
                AS last_start \
            FROM (SELECT DISTINCT owner FROM jobs WHERE status = $5 AND run_after <= $3) w) o \
           ON o.owner IS NOT DISTINCT FROM q.owner \
         WHERE q.status = $5 AND q.run_after <= $3 \
         ORDER BY o.running, o.last_start, q.run_after, q.id LIMIT 1"
    };
}

/// The claim: the chosen job, running under the new lease (`$1` owner, `$2` expiry).
macro_rules! claim_update {
    ($choice:expr) => {
        concat!(
            "UPDATE jobs SET status = $4, lease_owner = $1, lease_expires_at = $2, \
             attempts = attempts + 1, cancel_requested = FALSE, \
             started_at = COALESCE(started_at, $3) WHERE id = (",
            $choice,
            ") RETURNING *"
        )
    };
}

/// The release of a lease up to the new attempt count (SQL text, see [`Store::release_job`]).
macro_rules! release {
    () => {
        "UPDATE jobs SET status = $1, lease_owner = NULL, lease_expires_at = NULL, \
         interruptions = interruptions + 1, run_after = $2, attempts = "
    };
}

/// The release's condition: `owner` holds the running job.
macro_rules! release_where {
    () => {
        " WHERE id = $3 AND lease_owner = $4 AND status = $5"
    };
}

impl Store {
    /// Claim the next runnable job for `owner` with a lease of `lease_ms`. A running job whose
    /// lease expired is first interrupted (back to `queued` uncounted, or `failed` at
    /// `max_interruptions`), then a queued job whose back-off has passed is taken, fairly
    /// across the jobs' owners: of the owners with the fewest running jobs, the one whose last
    /// claim is oldest (never claimed first), and of its jobs the first in `(run_after, id)`
    /// order. So one owner's hundred queued jobs do not hold back another owner's one. The
    /// claim counts as an attempt.
    pub async fn claim_job(
        &self,
        owner: &str,
        lease_ms: i64,
        max_interruptions: i64,
    ) -> Result<Option<JobRow>, StoreError> {
        let now = now_ms();
        let none: Option<String> = None;
        let (taken, row): (Interrupted, Option<JobRow>) = match &self.db {
            Db::Sqlite(pool) => {
                // the write lock of BEGIN IMMEDIATE makes the choice and the update one step
                let mut tx = pool.begin_write().await?;
                let taken = interrupt_stopped!(tx, "MAX", now, &none, max_interruptions);
                let row = sqlx::query_as(claim_update!(claim_choice!()))
                    .bind(owner)
                    .bind(now + lease_ms)
                    .bind(now)
                    .bind(JobStatus::Running)
                    .bind(JobStatus::Queued)
                    .fetch_optional(&mut *tx)
                    .await?;
                tx.commit().await?;
                (taken, row)
            }
            Db::Postgres(pool) => {
                // workers claim side by side: the chosen row is locked, and a row another
                // claim holds is skipped rather than waited for
                let mut tx = pool.begin_write().await?;
                let taken = interrupt_stopped!(tx, "GREATEST", now, &none, max_interruptions);
                let row = sqlx::query_as(claim_update!(concat!(
                    claim_choice!(),
                    " FOR UPDATE OF q SKIP LOCKED"
                )))
                .bind(owner)
                .bind(now + lease_ms)
                .bind(now)
                .bind(JobStatus::Running)
                .bind(JobStatus::Queued)
                .fetch_optional(&mut *tx)
                .await?;
                tx.commit().await?;
                (taken, row)
            }
        };
        if taken != Interrupted::default() {
            tracing::info!(
                requeued = taken.requeued,
                failed = taken.failed,
                "took over jobs whose lease expired"
            );
        }
        Ok(row)
    }

    /// Extend `owner`'s lease on job `id` and persist `progress` (JSON). Returns
    /// `Some(cancel_requested)`, or `None` when the lease is lost (the job is no longer this
    /// worker's: stop working on it).
    pub async fn heartbeat(
        &self,
        id: i64,
        owner: &str,
        lease_ms: i64,
        progress: Option<&str>,
    ) -> Result<Option<bool>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_scalar(
            "UPDATE jobs SET lease_expires_at = $1, progress = COALESCE($2, progress) \
             WHERE id = $3 AND lease_owner = $4 AND status = $5 \
             RETURNING cancel_requested",
        )
        .bind(now_ms() + lease_ms)
        .bind(progress)
        .bind(id)
        .bind(owner)
        .bind(JobStatus::Running)
        .fetch_optional(pool)
        .await)?)
    }

    /// Put a running job back in the queue on a shutdown: the attempt is not counted, the
    /// interruption is. A shutdown is never the job's doing, so it does not apply the bound.
    pub async fn release_job(&self, id: i64, owner: &str) -> Result<bool, StoreError> {
        let sql = match self.db {
            Db::Sqlite(_) => concat!(release!(), "MAX(attempts - 1, 0)", release_where!()),
            Db::Postgres(_) => concat!(release!(), "GREATEST(attempts - 1, 0)", release_where!()),
        };
        Ok(on_db!(self, pool => sqlx::query(sql)
            .bind(JobStatus::Queued)
            .bind(now_ms())
            .bind(id)
            .bind(owner)
            .bind(JobStatus::Running)
            .execute(pool)
            .await
            .map(|r| r.rows_affected()))?
            == 1)
    }

    /// Start-up recovery: every running job whose lease expired, or whose lease belongs to an
    /// earlier process of this node (`owner_prefix`, which crashed), is interrupted: back to
    /// `queued` without counting the attempt, or `failed` with the reason when this brings its
    /// interruptions to `max_interruptions`.
    pub async fn recover_leases(
        &self,
        owner_prefix: &str,
        max_interruptions: i64,
    ) -> Result<Interrupted, StoreError> {
        let pattern = Some(format!("{owner_prefix}%"));
        let now = now_ms();
        Ok(match &self.db {
            Db::Sqlite(pool) => {
                let mut tx = pool.begin_write().await?;
                let done = interrupt_stopped!(tx, "MAX", now, &pattern, max_interruptions);
                tx.commit().await?;
                done
            }
            Db::Postgres(pool) => {
                let mut tx = pool.begin_write().await?;
                let done = interrupt_stopped!(tx, "GREATEST", now, &pattern, max_interruptions);
                tx.commit().await?;
                done
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::NewJob;
    use super::super::queue::tests::{job, store_with_material};
    use super::*;

    async fn expire(store: &Store, id: i64) {
        sqlx::query("UPDATE jobs SET lease_expires_at = 0 WHERE id = $1")
            .bind(id)
            .execute(store.sqlite())
            .await
            .unwrap();
    }

    #[tokio::test]
    async fn a_claim_takes_the_owner_with_fewest_running_then_oldest_last_claim() {
        let (_d, store, sha) = store_with_material().await;
        let owned = |hash: &str, owner: &str| NewJob {
            owner: Some(owner.into()),
            ..job(&sha, hash, &["ggx"], 1)
        };
        let mut a = Vec::new();
        for i in 0..3 {
            a.push(
                store
                    .insert_job(&owned(&format!("a{i}"), "a"))
                    .await
                    .unwrap()
                    .0
                    .id,
            );
        }
        let b = store.insert_job(&owned("b0", "b")).await.unwrap().0.id;
        let claim = || async { store.claim_job("w:1", 60_000, 20).await.unwrap().unwrap() };
        // nobody runs anything and nobody was claimed: the first job in id order
        assert_eq!(claim().await.id, a[0]);
        // a runs one, b none: b's job, though a's two others are older
        assert_eq!(claim().await.id, b);
        // both run one, b's queue is empty
        assert_eq!(claim().await.id, a[1]);
    }

    #[tokio::test]
    async fn a_takeover_of_an_expired_lease_counts_an_interruption_not_an_attempt() {
        let (_d, store, sha) = store_with_material().await;
        let (a, _) = store
            .insert_job(&job(&sha, "ha", &["ggx"], 1))
            .await
            .unwrap();
        let first = store
            .claim_job("dead:1", 60_000, 20)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            (first.id, first.attempts, first.interruptions),
            (a.id, 1, 0)
        );
        assert!(
            store.claim_job("w", 60_000, 20).await.unwrap().is_none(),
            "a live lease is not taken"
        );
        expire(&store, a.id).await;
        // one attempt allowed, and it was used: the takeover still runs the job
        let stolen = store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(
            (stolen.id, stolen.attempts, stolen.interruptions),
            (a.id, 1, 1)
        );
        assert_eq!(stolen.lease_owner.as_deref(), Some("w"));
        assert_eq!(
            store.heartbeat(a.id, "dead:1", 1000, None).await.unwrap(),
            None
        );
        assert_eq!(
            store.heartbeat(a.id, "w", 1000, None).await.unwrap(),
            Some(false)
        );
    }

    #[tokio::test]
    async fn recovery_requeues_without_an_attempt_and_leaves_live_leases_alone() {
        let (_d, store, sha) = store_with_material().await;
        let (b, _) = store
            .insert_job(&job(&sha, "hb", &["std"], 1))
            .await
            .unwrap();
        let (c, _) = store
            .insert_job(&job(&sha, "hc", &["low"], 3))
            .await
            .unwrap();
        assert_eq!(
            store
                .claim_job("node-x:9", 60_000, 20)
                .await
                .unwrap()
                .unwrap()
                .id,
            b.id
        );
        assert_eq!(
            store
                .claim_job("node-y:1", 60_000, 20)
                .await
                .unwrap()
                .unwrap()
                .id,
            c.id
        );
        let done = store.recover_leases("node-x:", 20).await.unwrap();
        assert_eq!(
            done,
            Interrupted {
                requeued: 1,
                failed: 0
            }
        );
        let b_row = store.get_job(b.id).await.unwrap().unwrap();
        assert_eq!(
            (b_row.status, b_row.attempts, b_row.interruptions),
            (JobStatus::Queued, 0, 1),
            "its only attempt is still available"
        );
        assert_eq!(b_row.error, None);
        let c_row = store.get_job(c.id).await.unwrap().unwrap();
        assert_eq!((c_row.status, c_row.interruptions), (JobStatus::Running, 0));
        // claimed again, it runs its first counted attempt
        let again = store
            .claim_job("node-x:10", 60_000, 20)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            (again.id, again.attempts, again.interruptions),
            (b.id, 1, 1)
        );
    }

    #[tokio::test]
    async fn the_interruption_bound_fails_the_job_with_the_reason() {
        let (_d, store, sha) = store_with_material().await;
        let (a, _) = store
            .insert_job(&job(&sha, "ha", &["ggx"], 3))
            .await
            .unwrap();
        for k in 1..3 {
            store
                .claim_job("node-x:1", 60_000, 3)
                .await
                .unwrap()
                .unwrap();
            assert_eq!(
                store.recover_leases("node-x:", 3).await.unwrap().requeued,
                1
            );
            let row = store.get_job(a.id).await.unwrap().unwrap();
            assert_eq!(
                (row.status, row.attempts, row.interruptions),
                (JobStatus::Queued, 0, k)
            );
        }
        // the third, by a takeover
        store
            .claim_job("node-x:1", 60_000, 3)
            .await
            .unwrap()
            .unwrap();
        expire(&store, a.id).await;
        assert!(store.claim_job("w", 60_000, 3).await.unwrap().is_none());
        let row = store.get_job(a.id).await.unwrap().unwrap();
        assert_eq!((row.status, row.interruptions), (JobStatus::Failed, 3));
        assert!(row.finished_at.is_some());
        let error = row.error.unwrap();
        assert!(
            error.starts_with("the server stopped 3 times while fitting this job; it may crash"),
            "{error}"
        );
        // and by recovery, with an earlier error kept in front
        let (b, _) = store
            .insert_job(&job(&sha, "hb", &["std"], 3))
            .await
            .unwrap();
        store.claim_job("w", 60_000, 1).await.unwrap().unwrap();
        store.fail_job(b.id, "w", "boom", 0).await.unwrap();
        store
            .claim_job("node-x:2", 60_000, 1)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(
            store.recover_leases("node-x:", 1).await.unwrap(),
            Interrupted {
                requeued: 0,
                failed: 1
            }
        );
        let row = store.get_job(b.id).await.unwrap().unwrap();
        assert_eq!(
            (row.status, row.attempts, row.interruptions),
            (JobStatus::Failed, 1, 1)
        );
        assert!(
            row.error
                .unwrap()
                .starts_with("boom; the server stopped 1 time while")
        );
    }

    #[tokio::test]
    async fn a_shutdown_release_counts_an_interruption_not_an_attempt() {
        let (_d, store, sha) = store_with_material().await;
        let (a, _) = store
            .insert_job(&job(&sha, "ha", &["ggx"], 3))
            .await
            .unwrap();
        store.claim_job("w", 60_000, 1).await.unwrap().unwrap();
        assert!(
            !store.release_job(a.id, "other").await.unwrap(),
            "not its lease"
        );
        assert!(store.release_job(a.id, "w").await.unwrap());
        let row = store.get_job(a.id).await.unwrap().unwrap();
        assert_eq!(
            (row.status, row.attempts, row.interruptions),
            (JobStatus::Queued, 0, 1),
            "a release is not bounded: the job is queued though the bound is 1"
        );
        assert_eq!(row.lease_owner, None);
        assert!(
            !store.release_job(a.id, "w").await.unwrap(),
            "released once"
        );
    }
}
