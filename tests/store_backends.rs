//! One store test suite, run against both back-ends: each test is a function of a `Store`,
//! run once on a SQLite data directory and once on a throw-away PostgreSQL cluster
//! (`tests/pg_support`). Materials with their bytes, the job queue's transitions (insert and
//! dedupe, quota, claim, heartbeat, release, fits stored once, complete, fail and retry,
//! cancel, lease takeover and recovery), concurrent claims, listings, tokens and scenes.

mod pg_support;

use facetfit::store::{
    FitFilter, JobFilter, JobStatus, NewFit, NewJob, NewSceneMaterial, NewToken, Store, StoreError,
};
use pg_support::PgCluster;
use std::sync::Arc;

/// `name_sqlite` and `name_postgres`, each running `name(store)`.
macro_rules! both_backends {
    ($($name:ident),* $(,)?) => {
        mod sqlite {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    let dir = tempfile::tempdir().unwrap();
                    let store = facetfit::store::Store::open(dir.path()).await.unwrap();
                    assert!(!store.is_shared());
                    super::$name(store).await;
                }
            )*
        }
        mod postgres {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $name() {
                    let Some(cluster) = super::PgCluster::start() else {
                        return;
                    };
                    let store = facetfit::store::Store::connect(&cluster.url()).await.unwrap();
                    assert!(store.is_shared());
                    super::$name(store.clone()).await;
                    store.close().await;
                }
            )*
        }
    };
}

both_backends!(
    materials_round_trip_with_their_bytes,
    identical_requests_dedupe_and_the_quota_counts_active_jobs,
    a_job_runs_through_claim_heartbeat_fits_and_completion,
    a_fit_is_stored_once_across_jobs_and_retries,
    failures_retry_then_fail_and_cancels_stop,
    an_expired_lease_is_taken_over_and_recovery_requeues,
    concurrent_claims_take_each_job_once,
    listings_filter_and_page,
    tokens_and_usage,
    scenes_round_trip_and_page,
);

/// A material of `n` bytes whose sha256 is `sha` (any 64 hex digits: the store does not hash).
async fn material(store: &Store, sha: &str, n: usize, owner: Option<&str>) {
    let bytes: Vec<u8> = (0..n).map(|i| (i * 7 % 251) as u8).collect();
    store.put_object(sha, Arc::new(bytes)).await.unwrap();
    store
        .insert_material(sha, Some("m"), n as i64, owner)
        .await
        .unwrap();
}

fn sha(c: char) -> String {
    c.to_string().repeat(64)
}

fn job(sha: &str, hash: &str, models: &[&str], max_attempts: i64) -> NewJob {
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

fn fit(model: &str, eps: f64) -> NewFit {
    NewFit {
        model: model.into(),
        params: format!(r#"{{"model":"{model}"}}"#),
        eps,
        rmse: eps * 2.0,
        n_pairs: 1234,
        wall_s: 0.25,
        evaluations: 77,
        warnings: "[]".into(),
    }
}

async fn materials_round_trip_with_their_bytes(store: Store) {
    let a = sha('a');
    let bytes: Vec<u8> = (0..100_000u32).map(|i| (i % 256) as u8).collect();
    store.put_object(&a, Arc::new(bytes.clone())).await.unwrap();
    let (row, new) = store
        .insert_material(&a, Some("first"), 100_000, Some("alice"))
        .await
        .unwrap();
    assert!(new);
    let (again, new) = store
        .insert_material(&a, Some("second"), 100_000, Some("bob"))
        .await
        .unwrap();
    assert!(!new);
    assert_eq!(again, row, "a re-upload returns the first row");
    assert_eq!(row.name.as_deref(), Some("first"));
    assert_eq!(store.read_object(&a).await.unwrap(), bytes);
    assert_eq!(store.get_material(&a).await.unwrap(), Some(row.clone()));

    // an upload that arrived in pieces
    let b = sha('b');
    let mut temp = store.object_temp().await.unwrap();
    temp.write(b"pieces ").await.unwrap();
    temp.write(b"of bytes").await.unwrap();
    store.put_object_temp(&b, temp).await.unwrap();
    store.insert_material(&b, None, 15, None).await.unwrap();
    assert_eq!(store.read_object(&b).await.unwrap(), b"pieces of bytes");

    let (page, total) = store.list_materials(1, 0).await.unwrap();
    assert_eq!(total, 2);
    assert_eq!(page.len(), 1);
    let (rest, _) = store.list_materials(10, 1).await.unwrap();
    assert_eq!(rest.len(), 1);
    assert_ne!(rest[0].sha256, page[0].sha256);

    // a queued job holds its material
    let (j, _) = store.insert_job(&job(&a, "h", &["ggx"], 1)).await.unwrap();
    assert!(matches!(
        store.delete_material(&a).await,
        Err(StoreError::Conflict(_))
    ));
    store.request_cancel(j.id).await.unwrap();
    assert!(store.delete_material(&a).await.unwrap());
    assert_eq!(store.get_material(&a).await.unwrap(), None);
    assert!(store.read_object(&a).await.is_err(), "the bytes go too");
    assert_eq!(store.get_job(j.id).await.unwrap(), None, "and its jobs");
    assert!(!store.delete_material(&a).await.unwrap());
    assert!(matches!(
        store.read_object("../etc/passwd").await,
        Err(StoreError::BadId(_))
    ));
}

async fn identical_requests_dedupe_and_the_quota_counts_active_jobs(store: Store) {
    let m = sha('c');
    material(&store, &m, 10, None).await;
    let (a, new_a) = store.insert_job(&job(&m, "h1", &["ggx"], 1)).await.unwrap();
    let (b, new_b) = store.insert_job(&job(&m, "h1", &["ggx"], 1)).await.unwrap();
    assert!(new_a && !new_b);
    assert_eq!(a.id, b.id);
    assert_eq!(a.status, JobStatus::Queued);
    assert_eq!(store.job_by_request("h1").await.unwrap().unwrap().id, a.id);
    // nothing left to fit: inserted as succeeded
    let (done, _) = store.insert_job(&job(&m, "h2", &[], 1)).await.unwrap();
    assert_eq!(done.status, JobStatus::Succeeded);
    assert!(done.finished_at.is_some());

    let owned = |hash: &str| NewJob {
        owner: Some("alice".into()),
        max_active_jobs: Some(2),
        ..job(&m, hash, &["ggx"], 1)
    };
    assert!(store.insert_job(&owned("q1")).await.unwrap().1);
    assert!(store.insert_job(&owned("q2")).await.unwrap().1);
    assert!(matches!(
        store.insert_job(&owned("q3")).await,
        Err(StoreError::ActiveJobsQuota)
    ));
    assert_eq!(store.usage("alice").await.unwrap().active_jobs, 2);
    let counts = store.job_counts().await.unwrap();
    assert_eq!(counts.len(), JobStatus::ALL.len());
    let n = |st| counts.iter().find(|(s, _)| *s == st).unwrap().1;
    assert_eq!((n(JobStatus::Queued), n(JobStatus::Succeeded)), (3, 1));

    // a failed job does not block an identical new request
    let c = store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
    assert_eq!(
        c.id, a.id,
        "the oldest job of the owner with nothing running"
    );
    assert_eq!(
        store.fail_job(a.id, "w", "boom", 0).await.unwrap(),
        Some(JobStatus::Failed)
    );
    let (again, new) = store.insert_job(&job(&m, "h1", &["ggx"], 1)).await.unwrap();
    assert!(new);
    assert_ne!(again.id, a.id);
}

async fn a_job_runs_through_claim_heartbeat_fits_and_completion(store: Store) {
    let m = sha('d');
    material(&store, &m, 10, Some("alice")).await;
    let (j, _) = store
        .insert_job(&NewJob {
            owner: Some("alice".into()),
            ..job(&m, "h", &["ggx", "beckmann"], 2)
        })
        .await
        .unwrap();
    assert!(store.claim_job("w2", 60_000, 20).await.unwrap().is_some());
    assert!(
        store.claim_job("w3", 60_000, 20).await.unwrap().is_none(),
        "one job"
    );
    let running = store.get_job(j.id).await.unwrap().unwrap();
    assert_eq!(running.status, JobStatus::Running);
    assert_eq!(running.lease_owner.as_deref(), Some("w2"));
    assert_eq!(running.attempts, 1);
    assert!(running.started_at.is_some());

    assert_eq!(
        store
            .heartbeat(j.id, "w2", 60_000, Some(r#"{"gen":3}"#))
            .await
            .unwrap(),
        Some(false)
    );
    assert_eq!(
        store.heartbeat(j.id, "other", 60_000, None).await.unwrap(),
        None
    );
    let beat = store.get_job(j.id).await.unwrap().unwrap();
    assert_eq!(beat.progress.as_deref(), Some(r#"{"gen":3}"#));

    // one model as it finishes, the rest at completion
    assert_eq!(
        store
            .store_model_fit(j.id, "w2", &fit("ggx", 0.5))
            .await
            .unwrap(),
        Some(true)
    );
    assert_eq!(
        store
            .store_model_fit(j.id, "w2", &fit("ggx", 0.4))
            .await
            .unwrap(),
        Some(false),
        "no longer pending"
    );
    assert_eq!(
        store
            .store_model_fit(j.id, "other", &fit("beckmann", 0.4))
            .await
            .unwrap(),
        None,
        "not the lease holder"
    );
    let stored = store
        .complete_job(j.id, "w2", &[fit("ggx", 0.3), fit("beckmann", 0.25)])
        .await
        .unwrap();
    assert_eq!(stored, Some(vec!["beckmann".to_string()]));
    let done = store.get_job(j.id).await.unwrap().unwrap();
    assert_eq!(done.status, JobStatus::Succeeded);
    assert_eq!(done.pending_models, "[]");
    assert_eq!(done.lease_owner, None);

    let fits = store.fits_of_job(&done).await.unwrap();
    let got: Vec<(&str, f64, Option<&str>)> = fits
        .iter()
        .map(|f| (f.model.as_str(), f.eps, f.owner.as_deref()))
        .collect();
    assert_eq!(
        got,
        vec![
            ("ggx", 0.5, Some("alice")),
            ("beckmann", 0.25, Some("alice"))
        ]
    );
    assert_eq!(fits[0].rmse, 1.0);
    assert_eq!(fits[0].options_key.as_deref().map(str::len), Some(12));
    assert_eq!(fits[0].seed.as_deref(), Some("1"));
    assert_eq!(store.get_fit(fits[1].id).await.unwrap().unwrap(), fits[1]);
    assert_eq!(
        store
            .fitted_models(&m, r#"{"preset":"fast","seed":1}"#)
            .await
            .unwrap(),
        vec!["beckmann", "ggx"]
    );
    let set = store
        .option_set(fits[0].options_key.as_deref().unwrap())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(set.fit_key, r#"{"preset":"fast","seed":1}"#);
}

async fn a_fit_is_stored_once_across_jobs_and_retries(store: Store) {
    let m = sha('e');
    material(&store, &m, 10, None).await;
    // two jobs asking for the same (material, model, options): both run, one fit row
    let (a, _) = store.insert_job(&job(&m, "ha", &["ggx"], 1)).await.unwrap();
    let (b, _) = store.insert_job(&job(&m, "hb", &["ggx"], 1)).await.unwrap();
    let ca = store.claim_job("wa", 60_000, 20).await.unwrap().unwrap();
    let cb = store.claim_job("wb", 60_000, 20).await.unwrap().unwrap();
    assert_eq!((ca.id, cb.id), (a.id, b.id));
    let sa = store
        .complete_job(a.id, "wa", &[fit("ggx", 0.1)])
        .await
        .unwrap();
    let sb = store
        .complete_job(b.id, "wb", &[fit("ggx", 0.2)])
        .await
        .unwrap();
    assert_eq!(sa, Some(vec!["ggx".to_string()]));
    assert_eq!(sb, Some(vec![]), "the fit of the first is kept");
    let (fits, total) = store.list_fits(&FitFilter::default(), 10, 0).await.unwrap();
    assert_eq!(total, 1);
    assert_eq!((fits[0].eps, fits[0].job_id), (0.1, Some(a.id)));
    // a completion after the lease is lost writes nothing
    assert_eq!(
        store
            .complete_job(a.id, "wa", &[fit("ggx", 0.3)])
            .await
            .unwrap(),
        None
    );
    assert_eq!(
        store
            .list_fits(&FitFilter::default(), 10, 0)
            .await
            .unwrap()
            .1,
        1
    );
}

async fn failures_retry_then_fail_and_cancels_stop(store: Store) {
    let m = sha('f');
    material(&store, &m, 10, None).await;
    let (j, _) = store.insert_job(&job(&m, "h", &["ggx"], 2)).await.unwrap();
    store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
    assert_eq!(
        store.fail_job(j.id, "w", "first", 0).await.unwrap(),
        Some(JobStatus::Queued)
    );
    assert_eq!(store.fail_job(j.id, "w", "again", 0).await.unwrap(), None);
    let retry = store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
    assert_eq!((retry.id, retry.attempts), (j.id, 2));
    assert_eq!(retry.error.as_deref(), Some("first"));
    assert_eq!(
        store.fail_job(j.id, "w", "second", 0).await.unwrap(),
        Some(JobStatus::Failed)
    );
    let failed = store.get_job(j.id).await.unwrap().unwrap();
    assert_eq!(failed.error.as_deref(), Some("second"));
    assert!(failed.finished_at.is_some());
    // a back-off keeps a retried job out of claims
    let (k, _) = store.insert_job(&job(&m, "k", &["ggx"], 3)).await.unwrap();
    store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
    store.fail_job(k.id, "w", "later", 3_600_000).await.unwrap();
    assert!(store.claim_job("w", 60_000, 20).await.unwrap().is_none());

    // cancel: a queued job at once, a running one by its flag
    let (q, _) = store.insert_job(&job(&m, "q", &["ggx"], 1)).await.unwrap();
    let c = store.request_cancel(q.id).await.unwrap().unwrap();
    assert_eq!(c.status, JobStatus::Cancelled);
    let (r, _) = store.insert_job(&job(&m, "r", &["ggx"], 1)).await.unwrap();
    store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
    let flagged = store.request_cancel(r.id).await.unwrap().unwrap();
    assert_eq!(flagged.status, JobStatus::Running);
    assert!(flagged.cancel_requested);
    assert_eq!(
        store.heartbeat(r.id, "w", 60_000, None).await.unwrap(),
        Some(true)
    );
    assert!(store.cancel_running(r.id, "w").await.unwrap());
    assert_eq!(
        store.get_job(r.id).await.unwrap().unwrap().status,
        JobStatus::Cancelled
    );
    assert_eq!(store.request_cancel(9_999).await.unwrap(), None);
}

async fn an_expired_lease_is_taken_over_and_recovery_requeues(store: Store) {
    let m = sha('1');
    material(&store, &m, 10, None).await;
    let (j, _) = store.insert_job(&job(&m, "h", &["ggx"], 1)).await.unwrap();
    // a lease that ends before it begins: expired at once, no waiting
    let first = store.claim_job("dead:1", -1, 20).await.unwrap().unwrap();
    assert_eq!((first.attempts, first.interruptions), (1, 0));
    let taken = store
        .claim_job("live:1", 60_000, 20)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(taken.id, j.id);
    assert_eq!(
        (taken.attempts, taken.interruptions),
        (1, 1),
        "the dead worker's attempt is an interruption, not an attempt"
    );
    assert_eq!(
        store.heartbeat(j.id, "dead:1", 60_000, None).await.unwrap(),
        None
    );

    // a shutdown's release: back to the queue, not counted
    assert!(store.release_job(j.id, "live:1").await.unwrap());
    assert!(!store.release_job(j.id, "live:1").await.unwrap());
    let released = store.get_job(j.id).await.unwrap().unwrap();
    assert_eq!(released.status, JobStatus::Queued);
    assert_eq!((released.attempts, released.interruptions), (0, 2));

    // start-up recovery of this node's dead process; another node's live lease is kept
    let (k, _) = store.insert_job(&job(&m, "k", &["ggx"], 1)).await.unwrap();
    store
        .claim_job("node-a:7", 60_000, 20)
        .await
        .unwrap()
        .unwrap();
    store
        .claim_job("node-b:1", 60_000, 20)
        .await
        .unwrap()
        .unwrap();
    let done = store.recover_leases("node-a:", 20).await.unwrap();
    assert_eq!((done.requeued, done.failed), (1, 0));
    let queued = store
        .list_jobs(
            &JobFilter {
                status: Some(JobStatus::Queued),
                ..JobFilter::default()
            },
            10,
            None,
        )
        .await
        .unwrap()
        .0;
    assert_eq!(queued.len(), 1);
    let running = store
        .list_jobs(
            &JobFilter {
                status: Some(JobStatus::Running),
                ..JobFilter::default()
            },
            10,
            None,
        )
        .await
        .unwrap()
        .0;
    assert_eq!(running.len(), 1);
    assert_eq!(running[0].lease_owner.as_deref(), Some("node-b:1"));
    assert!(queued[0].id == j.id || queued[0].id == k.id);

    // the interruption bound fails a job that keeps taking its process down
    let b = store.recover_leases("node-b:", 1).await.unwrap();
    assert_eq!((b.requeued, b.failed), (0, 1));
    let failed = store.get_job(running[0].id).await.unwrap().unwrap();
    assert_eq!(failed.status, JobStatus::Failed);
    assert!(failed.error.unwrap().contains("the server stopped"));
}

async fn concurrent_claims_take_each_job_once(store: Store) {
    let m = sha('2');
    material(&store, &m, 10, None).await;
    let mut ids = Vec::new();
    for i in 0..24 {
        let (j, _) = store
            .insert_job(&job(&m, &format!("h{i}"), &["ggx"], 1))
            .await
            .unwrap();
        ids.push(j.id);
    }
    let mut tasks = Vec::new();
    for w in 0..6 {
        let store = store.clone();
        tasks.push(tokio::spawn(async move {
            let mut got = Vec::new();
            while let Some(j) = store.claim_job(&format!("w{w}"), 60_000, 20).await.unwrap() {
                got.push(j.id);
            }
            got
        }));
    }
    let mut claimed = Vec::new();
    for t in tasks {
        claimed.extend(t.await.unwrap());
    }
    claimed.sort();
    assert_eq!(claimed, ids, "every job claimed, none twice");
}

async fn listings_filter_and_page(store: Store) {
    let (m1, m2) = (sha('3'), sha('4'));
    material(&store, &m1, 10, None).await;
    material(&store, &m2, 10, None).await;
    let mut ids = Vec::new();
    for (i, m) in [&m1, &m2, &m1, &m2, &m1].into_iter().enumerate() {
        let owner = (i % 2 == 0).then(|| "alice".to_string());
        let (j, _) = store
            .insert_job(&NewJob {
                owner,
                ..job(m, &format!("h{i}"), &["ggx"], 1)
            })
            .await
            .unwrap();
        ids.push(j.id);
    }
    let all = JobFilter::default();
    let (p1, next) = store.list_jobs(&all, 2, None).await.unwrap();
    assert_eq!(
        p1.iter().map(|j| j.id).collect::<Vec<_>>(),
        vec![ids[4], ids[3]]
    );
    let (p2, next2) = store.list_jobs(&all, 2, next).await.unwrap();
    assert_eq!(
        p2.iter().map(|j| j.id).collect::<Vec<_>>(),
        vec![ids[2], ids[1]]
    );
    let (p3, next3) = store.list_jobs(&all, 2, next2).await.unwrap();
    assert_eq!((p3.len(), next3), (1, None));
    let of_m2 = JobFilter {
        material: Some(m2.clone()),
        ..all.clone()
    };
    assert_eq!(store.list_jobs(&of_m2, 10, None).await.unwrap().0.len(), 2);
    let anonymous = JobFilter {
        owner: Some(None),
        ..all.clone()
    };
    let anon: Vec<i64> = store
        .list_jobs(&anonymous, 10, None)
        .await
        .unwrap()
        .0
        .iter()
        .map(|j| j.id)
        .collect();
    assert_eq!(anon, vec![ids[3], ids[1]]);
    let alices = JobFilter {
        owner: Some(Some("alice".into())),
        ..all
    };
    assert_eq!(store.list_jobs(&alices, 10, None).await.unwrap().0.len(), 3);

    // fits: one per job, filtered by material, model and job
    for &id in &ids {
        let j = store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        assert_eq!(j.id, id);
        store
            .complete_job(id, "w", &[fit("ggx", 0.1)])
            .await
            .unwrap();
    }
    let by = |f: FitFilter| {
        let store = store.clone();
        async move { store.list_fits(&f, 10, 0).await.unwrap() }
    };
    // a fit is stored once per (material, model, options): two materials, two fits
    assert_eq!(by(FitFilter::default()).await.1, 2);
    let (f1, n1) = by(FitFilter {
        material: Some(m1.clone()),
        ..FitFilter::default()
    })
    .await;
    assert_eq!((n1, f1[0].job_id), (1, Some(ids[0])));
    assert_eq!(
        by(FitFilter {
            model: Some("beckmann".into()),
            ..FitFilter::default()
        })
        .await
        .1,
        0
    );
    assert_eq!(
        by(FitFilter {
            job: Some(ids[1]),
            seed: Some("1".into()),
            ..FitFilter::default()
        })
        .await
        .1,
        1
    );
    let (page, total) = store.list_fits(&FitFilter::default(), 1, 1).await.unwrap();
    assert_eq!((page.len(), total), (1, 2));
}

async fn tokens_and_usage(store: Store) {
    let (row, secret) = store
        .create_token(&NewToken {
            name: "alice".into(),
            admin: true,
            max_active_jobs: Some(3),
            max_stored_bytes: None,
        })
        .await
        .unwrap();
    assert!(row.admin);
    assert_eq!(row.max_active_jobs, Some(3));
    assert_eq!(
        store.token_by_secret(&secret).await.unwrap(),
        Some(row.clone())
    );
    assert_eq!(store.token_by_secret("ff_nope").await.unwrap(), None);
    assert!(matches!(
        store
            .create_token(&NewToken {
                name: "alice".into(),
                ..NewToken::default()
            })
            .await,
        Err(StoreError::Conflict(_))
    ));
    let (bob, _) = store
        .create_token(&NewToken {
            name: "bob".into(),
            ..NewToken::default()
        })
        .await
        .unwrap();
    let names: Vec<String> = store
        .list_tokens()
        .await
        .unwrap()
        .into_iter()
        .map(|t| t.name)
        .collect();
    assert_eq!(names, vec!["alice", "bob"]);
    assert!(!bob.admin);
    assert!(store.revoke_token("bob").await.unwrap());
    assert!(!store.revoke_token("carol").await.unwrap());
    let revoked = store.list_tokens().await.unwrap().pop().unwrap();
    assert!(revoked.revoked_at.is_some());

    material(&store, &sha('5'), 300, Some("alice")).await;
    material(&store, &sha('6'), 45, Some("alice")).await;
    material(&store, &sha('7'), 1000, Some("bob")).await;
    let u = store.usage("alice").await.unwrap();
    assert_eq!((u.active_jobs, u.stored_bytes), (0, 345));
    let none = store.usage("carol").await.unwrap();
    assert_eq!((none.active_jobs, none.stored_bytes), (0, 0));
}

async fn scenes_round_trip_and_page(store: Store) {
    let (a, b) = (sha('5'), sha('6'));
    material(&store, &a, 10, None).await;
    material(&store, &b, 10, None).await;
    let (j, _) = store.insert_job(&job(&a, "hs", &["ggx"], 1)).await.unwrap();
    let new = [
        NewSceneMaterial {
            alias: "bottle".into(),
            material_sha256: a.clone(),
            fit_key: "k1".into(),
            models: r#"["ggx","beckmann"]"#.into(),
            job_id: Some(j.id),
            queued: true,
        },
        NewSceneMaterial {
            alias: "cup".into(),
            material_sha256: b.clone(),
            fit_key: "k2".into(),
            models: r#"["ggx"]"#.into(),
            job_id: None,
            queued: false,
        },
    ];
    let (scene, rows) = store
        .insert_scene("shelf", "mitsuba3", r#"{"name":"shelf"}"#, &new)
        .await
        .unwrap();
    assert_eq!(
        (scene.name.as_str(), scene.renderer.as_str()),
        ("shelf", "mitsuba3")
    );
    assert_eq!(
        store.get_scene(scene.id).await.unwrap(),
        Some(scene.clone())
    );
    assert_eq!(store.get_scene(scene.id + 100).await.unwrap(), None);
    let read = store.scene_materials(scene.id).await.unwrap();
    assert_eq!(read, rows);
    let fields: Vec<_> = read
        .iter()
        .map(|r| {
            (
                r.position,
                r.alias.as_str(),
                r.material_sha256.as_str(),
                r.fit_key.as_str(),
                r.models.as_str(),
                r.job_id,
                r.queued,
            )
        })
        .collect();
    assert_eq!(
        fields,
        [
            (
                0,
                "bottle",
                a.as_str(),
                "k1",
                new[0].models.as_str(),
                Some(j.id),
                true
            ),
            (1, "cup", b.as_str(), "k2", r#"["ggx"]"#, None, false),
        ]
    );
    // a repeated alias within a scene is refused by the schema
    let twice = [new[1].clone(), new[1].clone()];
    assert!(
        store
            .insert_scene("bad", "gltf", "{}", &twice)
            .await
            .is_err()
    );
    // newest first, paged
    let second = store
        .insert_scene("two", "gltf", "{}", &new[1..])
        .await
        .unwrap()
        .0;
    let (page, next) = store.list_scenes(1, None).await.unwrap();
    assert_eq!(page, [second]);
    let (page, next) = store.list_scenes(1, next).await.unwrap();
    assert_eq!(page, [scene]);
    assert_eq!(next, None);
}
