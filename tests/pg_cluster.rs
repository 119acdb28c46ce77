//! The throw-away PostgreSQL cluster of `tests/pg_support`: it answers SQL over TCP and over its
//! unix socket, two run side by side, and dropping one stops its server and removes its
//! directory.

mod pg_support;

use pg_support::PgCluster;
use std::process::Command;

/// `psql -At -c sql` against `host` (127.0.0.1 or the socket directory) of `cluster`.
fn psql(cluster: &PgCluster, host: &str, db: &str, sql: &str) -> Result<String, String> {
    let out = Command::new(cluster.bin().join("psql"))
        .args([
            "-h",
            host,
            "-p",
            &cluster.port().to_string(),
            "-U",
            "postgres",
        ])
        .args(["-d", db, "-At", "-v", "ON_ERROR_STOP=1", "-c", sql])
        .output()
        .map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

#[test]
fn a_cluster_answers_and_is_gone_after_drop() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let dir = cluster.dir().to_path_buf();
    let socket_dir = dir.to_string_lossy().into_owned();
    assert_eq!(
        psql(&cluster, "127.0.0.1", "postgres", "SELECT 6 * 7").unwrap(),
        "42"
    );
    assert_eq!(
        psql(&cluster, &socket_dir, "postgres", "SELECT current_user").unwrap(),
        "postgres"
    );
    let socket = dir.join(format!(".s.PGSQL.{}", cluster.port()));
    assert!(socket.exists(), "no socket at {}", socket.display());
    assert!(cluster.url().contains(&format!(":{}/", cluster.port())));
    assert!(
        cluster
            .socket_url()
            .ends_with(&format!("?host={socket_dir}"))
    );

    // a database of its own per test
    let url = cluster.create_database("facetfit_one");
    assert!(url.ends_with("/facetfit_one"));
    assert_eq!(
        psql(
            &cluster,
            "127.0.0.1",
            "facetfit_one",
            "SELECT current_database()"
        )
        .unwrap(),
        "facetfit_one"
    );

    // a second cluster beside it: another directory, another port, its own data
    let other = PgCluster::start().expect("the first one started");
    assert_ne!(other.port(), cluster.port());
    assert_ne!(other.dir(), cluster.dir());
    psql(
        &cluster,
        "127.0.0.1",
        "postgres",
        "CREATE TABLE only_here (x int)",
    )
    .unwrap();
    let missing = psql(&other, "127.0.0.1", "postgres", "SELECT * FROM only_here").unwrap_err();
    assert!(missing.contains("only_here"), "{missing}");

    let port = cluster.port();
    drop(cluster);
    assert!(!dir.exists(), "{} is left behind", dir.display());
    // the server is stopped: its port refuses connections (pg_ctl stop -w waited for it)
    assert!(std::net::TcpStream::connect(("127.0.0.1", port)).is_err());
    // the other one still runs
    assert_eq!(
        psql(&other, "127.0.0.1", "postgres", "SELECT 1").unwrap(),
        "1"
    );
}
