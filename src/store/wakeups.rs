//! Wake-ups of idle workers on a shared PostgreSQL store: a `LISTEN` on the channel the jobs
//! table's trigger (migrations/postgres) notifies whenever a job becomes queued. A missed
//! notice costs only latency: workers poll as well.
//!
//! Owns: the listening connection. Must not touch: claims (`leases.rs`).

use super::{Db, Store, StoreError};
use sqlx::postgres::PgListener;

/// The channel of queued jobs.
const CHANNEL: &str = "facetfit_jobs";

/// A connection listening for queued jobs.
pub struct JobWakeups {
    listener: PgListener,
}

impl std::fmt::Debug for JobWakeups {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JobWakeups").finish_non_exhaustive()
    }
}

impl JobWakeups {
    /// Wait for the next queued job; returns its id. After a lost connection the listener
    /// reconnects and listens again (notices sent meanwhile are missed; polling finds them).
    pub async fn next(&mut self) -> Result<Option<i64>, StoreError> {
        let n = self.listener.recv().await?;
        Ok(n.payload().parse().ok())
    }
}

impl Store {
    /// Listen for queued jobs: `Some` on PostgreSQL, `None` on SQLite (one process owns the
    /// queue there and wakes its own workers).
    pub async fn job_wakeups(&self) -> Result<Option<JobWakeups>, StoreError> {
        let Db::Postgres(pool) = &self.db else {
            return Ok(None);
        };
        let mut listener = PgListener::connect_with(pool).await?;
        listener.listen(CHANNEL).await?;
        Ok(Some(JobWakeups { listener }))
    }
}
