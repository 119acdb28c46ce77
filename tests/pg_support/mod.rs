//! A throw-away PostgreSQL cluster for the tests: `initdb` into a temporary directory, `pg_ctl
//! start` on a free port of 127.0.0.1 with its unix socket in that directory, and on drop
//! `pg_ctl stop -m immediate` and the directory removed.
//!
//! The binaries are Debian's (`/usr/lib/postgresql/<version>/bin`, the newest version found;
//! `FACETFIT_PG_BIN` names another directory). `initdb` refuses to run as root, so as root the
//! directory is given to the `postgres` user and both commands run through `runuser`.
//!
//! Where PostgreSQL is missing, [`PgCluster::start`] says what is missing and returns `None` so
//! the test passes, unless `FACETFIT_PG_TESTS=required` (set by `.ci/run`), where it panics.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The OS user that owns the cluster when the tests run as root.
const PG_USER: &str = "postgres";

/// A running throw-away cluster; dropping it stops the server and removes its directory.
pub struct PgCluster {
    bin: PathBuf,
    dir: PathBuf,
    port: u16,
    as_postgres: bool,
}

/// The directory of `initdb`, `pg_ctl` and `postgres`, if any.
fn pg_bin_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("FACETFIT_PG_BIN") {
        let dir = PathBuf::from(dir);
        return dir.join("initdb").is_file().then_some(dir);
    }
    let mut found: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let version: u32 = e.file_name().to_str()?.parse().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").is_file().then_some((version, bin))
        })
        .collect();
    found.sort();
    found.pop().map(|(_, bin)| bin)
}

fn required() -> bool {
    std::env::var("FACETFIT_PG_TESTS").is_ok_and(|v| v == "required")
}

fn running_as_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// A port of 127.0.0.1 that was free a moment ago.
fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    listener.local_addr().expect("local address").port()
}

fn check(what: &str, out: std::io::Result<Output>) -> Result<(), String> {
    match out {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "{what} failed ({}): {}{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )),
        Err(e) => Err(format!("{what} did not start: {e}")),
    }
}

impl PgCluster {
    /// Start a new cluster, or `None` (after saying why) where PostgreSQL is not installed and
    /// `FACETFIT_PG_TESTS` is not `required`.
    pub fn start() -> Option<Self> {
        let Some(bin) = pg_bin_dir() else {
            let msg = "PostgreSQL is not installed: no /usr/lib/postgresql/*/bin/initdb \
                       (apt-get install -y postgresql, or set FACETFIT_PG_BIN)";
            if required() {
                panic!("FACETFIT_PG_TESTS=required but {msg}");
            }
            eprintln!("skipping a PostgreSQL test: {msg}");
            return None;
        };
        match Self::start_in(bin) {
            Ok(cluster) => Some(cluster),
            Err(e) => panic!("the throw-away PostgreSQL cluster did not start: {e}"),
        }
    }

    fn start_in(bin: PathBuf) -> Result<Self, String> {
        let as_postgres = running_as_root();
        let dir = tempfile::Builder::new()
            .prefix("facetfit-pg-")
            .tempdir_in(std::env::temp_dir())
            .map_err(|e| format!("temporary directory: {e}"))?
            .keep();
        let mut cluster = PgCluster {
            bin,
            dir,
            port: 0,
            as_postgres,
        };
        if as_postgres {
            check(
                "chown",
                Command::new("chown")
                    .arg(format!("{PG_USER}:"))
                    .arg(&cluster.dir)
                    .output(),
            )?;
        }
        let data = cluster.data_dir();
        check(
            "initdb",
            cluster
                .command("initdb")
                .args(["-A", "trust", "-U", "postgres", "-E", "UTF8", "--locale=C"])
                .arg("--no-sync")
                .arg("-D")
                .arg(&data)
                .output(),
        )?;
        // the port may be taken between its choice and the server's bind: try a few
        let mut last = String::new();
        for _ in 0..5 {
            cluster.port = free_port();
            let opts = format!(
                "-p {} -k {} -c listen_addresses=127.0.0.1 -F",
                cluster.port,
                cluster.dir.display()
            );
            let started = check(
                "pg_ctl start",
                cluster
                    .command("pg_ctl")
                    .arg("-D")
                    .arg(&data)
                    .arg("-l")
                    .arg(cluster.dir.join("server.log"))
                    .args(["-w", "-o", &opts, "start"])
                    .output(),
            );
            match started {
                Ok(()) => return Ok(cluster),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// `bin/<tool>`, run as the cluster's owner.
    fn command(&self, tool: &str) -> Command {
        let path = self.bin.join(tool);
        if self.as_postgres {
            let mut c = Command::new("runuser");
            c.args(["-u", PG_USER, "--"]).arg(path);
            c
        } else {
            Command::new(path)
        }
    }

    fn data_dir(&self) -> PathBuf {
        self.dir.join("data")
    }

    /// The directory holding the cluster and its unix socket.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The TCP port on 127.0.0.1.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The directory of the PostgreSQL binaries (`psql` is there too).
    pub fn bin(&self) -> &Path {
        &self.bin
    }

    /// The URL of the `postgres` database over TCP.
    pub fn url(&self) -> String {
        format!("postgres://postgres@127.0.0.1:{}/postgres", self.port)
    }

    /// The URL of the `postgres` database over the unix socket in [`PgCluster::dir`].
    pub fn socket_url(&self) -> String {
        format!(
            "postgres://postgres@localhost:{}/postgres?host={}",
            self.port,
            self.dir.display()
        )
    }

    /// Create database `name` and return its TCP URL: one per test keeps tests apart.
    pub fn create_database(&self, name: &str) -> String {
        let out = Command::new(self.bin.join("psql"))
            .args([
                "-h",
                "127.0.0.1",
                "-p",
                &self.port.to_string(),
                "-U",
                "postgres",
            ])
            .args(["-d", "postgres", "-v", "ON_ERROR_STOP=1", "-c"])
            .arg(format!("CREATE DATABASE \"{name}\""))
            .output();
        if let Err(e) = check("CREATE DATABASE", out) {
            panic!("{e}");
        }
        format!("postgres://postgres@127.0.0.1:{}/{name}", self.port)
    }
}

impl Drop for PgCluster {
    fn drop(&mut self) {
        let data = self.data_dir();
        if let Err(e) = check(
            "pg_ctl stop",
            self.command("pg_ctl")
                .arg("-D")
                .arg(&data)
                .args(["-w", "-m", "immediate", "stop"])
                .output(),
        ) {
            eprintln!("{e}");
        }
        if let Err(e) = std::fs::remove_dir_all(&self.dir) {
            eprintln!("removing {}: {e}", self.dir.display());
        }
    }
}
