//! The PostgreSQL schema (migrations/postgres) against the SQLite one (migrations/sqlite, as
//! `Store::open` leaves it), on a throw-away cluster: the same tables with the same columns,
//! nullability and indexes, each SQLite type in its PostgreSQL counterpart, plus the `objects`
//! table of material bytes; the same rows written to both decode into the same store structs;
//! and a job that becomes queued is announced on `facetfit_jobs`.

mod pg_support;

use facetfit::store::{FitRow, JobRow, JobStatus, MaterialRow, OptionSet, Store, TokenRow};
use pg_support::PgCluster;
use sqlx::postgres::{PgListener, PgPool};
use sqlx::sqlite::SqlitePool;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// (table, column) → (type, nullable).
type Columns = BTreeMap<(String, String), (String, bool)>;

/// The integer columns that are flags: BOOLEAN in PostgreSQL.
const FLAGS: [(&str, &str); 3] = [
    ("jobs", "cancel_requested"),
    ("tokens", "admin"),
    ("scene_materials", "queued"),
];

async fn sqlite_schema(pool: &SqlitePool) -> (Columns, BTreeSet<String>) {
    let tables: Vec<String> = sqlx::query_scalar(
        "SELECT name FROM sqlite_master WHERE type = 'table' \
         AND name NOT LIKE 'sqlite_%' AND name NOT LIKE '_sqlx%'",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    let mut cols = Columns::new();
    for t in tables {
        let rows: Vec<(String, String, i64, i64)> =
            sqlx::query_as("SELECT name, type, \"notnull\", pk FROM pragma_table_info(?)")
                .bind(&t)
                .fetch_all(pool)
                .await
                .unwrap();
        for (name, ty, notnull, pk) in rows {
            cols.insert((t.clone(), name), (ty, notnull == 0 && pk == 0));
        }
    }
    let indexes = sqlx::query_scalar(
        "SELECT name FROM sqlite_master WHERE type = 'index' AND sql IS NOT NULL",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    (cols, indexes.into_iter().collect())
}

async fn pg_schema(pool: &PgPool) -> (Columns, BTreeSet<String>) {
    let rows: Vec<(String, String, String, String)> = sqlx::query_as(
        "SELECT table_name::text, column_name::text, data_type::text, is_nullable::text \
         FROM information_schema.columns WHERE table_schema = 'public' \
         AND table_name NOT LIKE '_sqlx%'",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    let cols = rows
        .into_iter()
        .map(|(t, c, ty, nullable)| ((t, c), (ty, nullable == "YES")))
        .collect();
    // the indexes the migration names; those of PRIMARY KEY and UNIQUE constraints are
    // implicit, as SQLite's autoindexes are
    let indexes: Vec<String> = sqlx::query_scalar(
        "SELECT i.indexname::text FROM pg_indexes i WHERE i.schemaname = 'public' \
         AND NOT EXISTS (SELECT 1 FROM pg_constraint c WHERE c.conname = i.indexname)",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    (cols, indexes.into_iter().collect())
}

/// PostgreSQL's name of the type a SQLite column of `table` is kept in.
fn pg_type(table: &str, column: &str, sqlite: &str) -> &'static str {
    if FLAGS.contains(&(table, column)) {
        return "boolean";
    }
    match sqlite {
        "INTEGER" => "bigint",
        "TEXT" => "text",
        "REAL" => "double precision",
        other => panic!("{table}.{column}: unexpected SQLite type {other}"),
    }
}

async fn migrated_pg(cluster: &PgCluster, db: &str) -> PgPool {
    let url = cluster.create_database(db);
    let pool = PgPool::connect(&url).await.unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("migrations/postgres");
    sqlx::migrate::Migrator::new(dir.as_path())
        .await
        .unwrap()
        .run(&pool)
        .await
        .unwrap();
    pool
}

async fn migrated_sqlite(dir: &Path) -> SqlitePool {
    Store::open(dir).await.unwrap().close().await;
    let url = format!("sqlite://{}", dir.join("facetfit.sqlite3").display());
    SqlitePool::connect(&url).await.unwrap()
}

#[tokio::test]
async fn the_postgres_schema_is_the_sqlite_schema_in_postgres_types() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let pg = migrated_pg(&cluster, "schema").await;
    let dir = tempfile::tempdir().unwrap();
    let lite = migrated_sqlite(dir.path()).await;
    let (lite_cols, lite_indexes) = sqlite_schema(&lite).await;
    let (mut pg_cols, pg_indexes) = pg_schema(&pg).await;

    // the bytes of materials: the one table SQLite keeps as files
    let objects: BTreeMap<_, _> = pg_cols
        .extract_if(.., |(t, _), _| t == "objects")
        .map(|((_, c), v)| (c, v))
        .collect();
    assert_eq!(
        objects,
        BTreeMap::from([
            ("sha256".to_string(), ("text".to_string(), false)),
            ("data".to_string(), ("bytea".to_string(), false)),
        ])
    );

    let expected: Columns = lite_cols
        .iter()
        .map(|((t, c), (ty, nullable))| {
            (
                (t.clone(), c.clone()),
                (pg_type(t, c, ty).to_string(), *nullable),
            )
        })
        .collect();
    assert_eq!(pg_cols, expected);
    assert!(
        expected.len() > 50,
        "only {} columns compared",
        expected.len()
    );
    assert_eq!(pg_indexes, lite_indexes);
    assert!(lite_indexes.contains("jobs_dedupe") && lite_indexes.contains("jobs_claim"));
}

/// One row per table, as literal SQL both back-ends accept.
const ROWS: &[&str] = &[
    "INSERT INTO materials (sha256, name, bytes, created_at, owner) \
     VALUES ('aaaa', 'gold', 123, 1000, 'alice')",
    "INSERT INTO jobs (material_sha256, options, fit_key, request_hash, preset, \
     pending_models, status, attempts, max_attempts, run_after, lease_owner, lease_expires_at, \
     cancel_requested, progress, created_at, started_at, interruptions, owner) \
     VALUES ('aaaa', '{\"models\":[\"ggx\"]}', '{\"seed\":7}', 'rh', 'fast', '[\"ggx\"]', \
     'running', 1, 3, 0, 'node-1', 99000, TRUE, '{}', 2000, 2100, 2, 'alice')",
    "INSERT INTO option_sets (fit_key, options_key, seed, created_at) \
     VALUES ('{\"seed\":7}', '0123456789ab', '18446744073709551615', 1500)",
    "INSERT INTO fits (material_sha256, model, preset, fit_key, job_id, params, eps, rmse, \
     n_pairs, wall_s, evaluations, warnings, created_at, owner) \
     VALUES ('aaaa', 'ggx', 'fast', '{\"seed\":7}', 1, '{}', 0.125, 0.0625, 4000, 1.5, 900, \
     '[]', 3000, 'alice')",
    "INSERT INTO tokens (name, secret_sha256, admin, created_at, max_active_jobs) \
     VALUES ('alice', 'ffff', TRUE, 500, 4)",
];

const FITS: &str = "SELECT f.*, o.options_key, o.seed FROM fits f \
                    LEFT JOIN option_sets o ON o.fit_key = f.fit_key";
const TOKENS: &str = "SELECT id, name, admin, created_at, revoked_at, max_active_jobs, \
                      max_stored_bytes FROM tokens";

#[tokio::test]
async fn the_same_rows_decode_the_same_from_both() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let pg = migrated_pg(&cluster, "rows").await;
    let dir = tempfile::tempdir().unwrap();
    let lite = migrated_sqlite(dir.path()).await;
    for sql in ROWS {
        sqlx::raw_sql(sqlx::AssertSqlSafe(*sql))
            .execute(&pg)
            .await
            .unwrap();
        sqlx::raw_sql(sqlx::AssertSqlSafe(*sql))
            .execute(&lite)
            .await
            .unwrap();
    }
    let m_pg: Vec<MaterialRow> = sqlx::query_as("SELECT * FROM materials")
        .fetch_all(&pg)
        .await
        .unwrap();
    let m_lite: Vec<MaterialRow> = sqlx::query_as("SELECT * FROM materials")
        .fetch_all(&lite)
        .await
        .unwrap();
    assert_eq!(m_pg, m_lite);
    assert_eq!(m_pg[0].bytes, 123);

    let j_pg: Vec<JobRow> = sqlx::query_as("SELECT * FROM jobs")
        .fetch_all(&pg)
        .await
        .unwrap();
    let j_lite: Vec<JobRow> = sqlx::query_as("SELECT * FROM jobs")
        .fetch_all(&lite)
        .await
        .unwrap();
    assert_eq!(j_pg, j_lite);
    assert_eq!(j_pg[0].id, 1);
    assert_eq!(j_pg[0].status, JobStatus::Running);
    assert!(j_pg[0].cancel_requested);
    assert_eq!(j_pg[0].interruptions, 2);

    let f_pg: Vec<FitRow> = sqlx::query_as(FITS).fetch_all(&pg).await.unwrap();
    let f_lite: Vec<FitRow> = sqlx::query_as(FITS).fetch_all(&lite).await.unwrap();
    assert_eq!(f_pg, f_lite);
    assert_eq!(f_pg[0].eps, 0.125);
    assert_eq!(f_pg[0].seed.as_deref(), Some("18446744073709551615"));

    let o_pg: Vec<OptionSet> = sqlx::query_as("SELECT * FROM option_sets")
        .fetch_all(&pg)
        .await
        .unwrap();
    let o_lite: Vec<OptionSet> = sqlx::query_as("SELECT * FROM option_sets")
        .fetch_all(&lite)
        .await
        .unwrap();
    assert_eq!(o_pg, o_lite);

    let t_pg: Vec<TokenRow> = sqlx::query_as(TOKENS).fetch_all(&pg).await.unwrap();
    let t_lite: Vec<TokenRow> = sqlx::query_as(TOKENS).fetch_all(&lite).await.unwrap();
    assert_eq!(t_pg, t_lite);
    assert!(t_pg[0].admin);

    // a status outside the enum is refused by the schema in both
    let bad = "UPDATE jobs SET status = 'lost'";
    assert!(
        sqlx::raw_sql(sqlx::AssertSqlSafe(bad))
            .execute(&pg)
            .await
            .is_err()
    );
    assert!(
        sqlx::raw_sql(sqlx::AssertSqlSafe(bad))
            .execute(&lite)
            .await
            .is_err()
    );
    // material bytes round-trip through the objects table
    let bytes: Vec<u8> = (0..=255u8).cycle().take(70_000).collect();
    sqlx::query("INSERT INTO objects (sha256, data) VALUES ('aaaa', $1)")
        .bind(&bytes)
        .execute(&pg)
        .await
        .unwrap();
    let back: Vec<u8> = sqlx::query_scalar("SELECT data FROM objects WHERE sha256 = 'aaaa'")
        .fetch_one(&pg)
        .await
        .unwrap();
    assert_eq!(back, bytes);
}

#[tokio::test]
async fn a_job_that_becomes_queued_is_announced() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let pg = migrated_pg(&cluster, "notify").await;
    let url = format!("postgres://postgres@127.0.0.1:{}/notify", cluster.port());
    let mut listener = PgListener::connect(&url).await.unwrap();
    listener.listen("facetfit_jobs").await.unwrap();
    sqlx::raw_sql(sqlx::AssertSqlSafe(ROWS[0]))
        .execute(&pg)
        .await
        .unwrap();
    let insert = |hash: &'static str, status: &'static str| {
        let pg = pg.clone();
        async move {
            sqlx::query_scalar::<_, i64>(
                "INSERT INTO jobs (material_sha256, options, fit_key, request_hash, preset, \
                 pending_models, status, run_after, created_at) \
                 VALUES ('aaaa', '{}', '{}', $1, 'fast', '[]', $2, 0, 0) RETURNING id",
            )
            .bind(hash)
            .bind(status)
            .fetch_one(&pg)
            .await
            .unwrap()
        }
    };
    // a job inserted as succeeded is not announced, so the first notice is the queued one's
    let done = insert("a", "succeeded").await;
    let queued = insert("b", "queued").await;
    assert_ne!(done, queued);
    let n = listener.recv().await.unwrap();
    assert_eq!(n.channel(), "facetfit_jobs");
    assert_eq!(n.payload(), queued.to_string());
    // running → queued (a retry or a released lease) is announced again
    for sql in [
        "UPDATE jobs SET status = 'running' WHERE id = $1",
        "UPDATE jobs SET status = 'queued' WHERE id = $1",
    ] {
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(queued)
            .execute(&pg)
            .await
            .unwrap();
    }
    let again = listener.recv().await.unwrap();
    assert_eq!(again.payload(), queued.to_string());
    // updates that leave a queued job queued are not: the next notice is the next job's
    for sql in [
        "UPDATE jobs SET progress = '{}' WHERE id = $1",
        "UPDATE jobs SET status = 'queued', run_after = 5 WHERE id = $1",
    ] {
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(queued)
            .execute(&pg)
            .await
            .unwrap();
    }
    let next = insert("c", "queued").await;
    assert_eq!(listener.recv().await.unwrap().payload(), next.to_string());
}
