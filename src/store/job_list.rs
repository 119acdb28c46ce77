//! The jobs listing: newest first, filtered by status and material, paged by a cursor (the id
//! the next page starts below), so a page stays right while new jobs arrive at the top.
//!
//! Owns: the listing query. Must not touch: job state transitions (`queue.rs`).

use super::{JobRow, JobStatus, Store, StoreError};

/// Filters of the jobs listing; `None` matches everything.
#[derive(Debug, Clone, Default)]
pub struct JobFilter {
    /// Only jobs in this status.
    pub status: Option<JobStatus>,
    /// Only jobs of this material (sha256).
    pub material: Option<String>,
    /// Only jobs of this owner (`Some(None)`: those queued without a token).
    pub owner: Option<Option<String>>,
}

impl Store {
    /// Up to `limit` jobs matching `filter` with ids below `before` (all, when `None`), newest
    /// first, and the id to pass as `before` for the next page (`None` on the last page).
    pub async fn list_jobs(
        &self,
        filter: &JobFilter,
        limit: i64,
        before: Option<i64>,
    ) -> Result<(Vec<JobRow>, Option<i64>), StoreError> {
        // one row more than the page tells whether another page follows
        let mut rows: Vec<JobRow> = on_db!(self, pool => sqlx::query_as(
            "SELECT * FROM jobs WHERE ($1 IS NULL OR status = $1) \
             AND ($2 IS NULL OR material_sha256 = $2) AND ($3 IS NULL OR id < $3) \
             AND ($5 = FALSE OR owner IS NOT DISTINCT FROM $6) \
             ORDER BY id DESC LIMIT $4",
        )
        .bind(filter.status)
        .bind(&filter.material)
        .bind(before)
        .bind(limit.saturating_add(1))
        .bind(filter.owner.is_some())
        .bind(filter.owner.clone().flatten())
        .fetch_all(pool)
        .await)?;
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
    use crate::store::NewJob;

    #[tokio::test]
    async fn pages_follow_the_cursor_newest_first_and_filters_apply() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let (a, b) = ("aa".repeat(32), "bb".repeat(32));
        for sha in [&a, &b] {
            store.insert_material(sha, None, 1, None).await.unwrap();
        }
        let mut ids = Vec::new();
        for i in 0..5 {
            let sha = if i % 2 == 0 { &a } else { &b };
            let job = NewJob {
                material_sha256: sha.clone(),
                options: "{}".into(),
                fit_key: "{}".into(),
                request_hash: format!("h{i}"),
                preset: "fast".into(),
                // job 4 has nothing to fit: it is born succeeded
                pending_models: if i == 4 { vec![] } else { vec!["ggx".into()] },
                max_attempts: 3,
                owner: None,
                max_active_jobs: None,
            };
            ids.push(store.insert_job(&job).await.unwrap().0.id);
        }
        let all = JobFilter::default();
        let (p1, next) = store.list_jobs(&all, 2, None).await.unwrap();
        assert_eq!(
            p1.iter().map(|r| r.id).collect::<Vec<_>>(),
            [ids[4], ids[3]]
        );
        let (p2, next) = store.list_jobs(&all, 2, next).await.unwrap();
        assert_eq!(
            p2.iter().map(|r| r.id).collect::<Vec<_>>(),
            [ids[2], ids[1]]
        );
        let (p3, next) = store.list_jobs(&all, 2, next).await.unwrap();
        assert_eq!(p3.iter().map(|r| r.id).collect::<Vec<_>>(), [ids[0]]);
        assert_eq!(next, None);
        // exactly one page's worth: no next page
        let (_, next) = store.list_jobs(&all, 5, None).await.unwrap();
        assert_eq!(next, None);

        let of_a = JobFilter {
            material: Some(a.clone()),
            ..Default::default()
        };
        let (rows, _) = store.list_jobs(&of_a, 10, None).await.unwrap();
        assert_eq!(
            rows.iter().map(|r| r.id).collect::<Vec<_>>(),
            [ids[4], ids[2], ids[0]]
        );
        let done = JobFilter {
            status: Some(JobStatus::Succeeded),
            material: Some(a),
            ..Default::default()
        };
        let (rows, _) = store.list_jobs(&done, 10, None).await.unwrap();
        assert_eq!(rows.iter().map(|r| r.id).collect::<Vec<_>>(), [ids[4]]);
    }
}
