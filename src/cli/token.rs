//! `facetfit token create|list|revoke`: manage the API tokens of a data directory, or of the
//! shared PostgreSQL database of `--database-url` (the server may be running; the database is
//! shared through its locking). A new token's secret is
//! printed once, alone on stdout so a script can capture it; only its sha256 is stored.
//!
//! Owns: the token subcommands' arguments and printing. Must not touch: SQL (it calls
//! [`crate::store`]).

use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `facetfit token`.
#[derive(Debug, clap::Args)]
pub struct TokenArgs {
    /// Directory of the SQLite database the server uses.
    #[arg(
        long,
        env = "FACETFIT_DATA_DIR",
        default_value = "./facetfit-data",
        global = true
    )]
    pub data_dir: PathBuf,
    /// The shared PostgreSQL database of a `serve --database-url` (instead of --data-dir).
    #[arg(long, env = "FACETFIT_DATABASE_URL", global = true)]
    pub database_url: Option<String>,
    #[command(subcommand)]
    pub command: TokenCommand,
}

/// The token subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum TokenCommand {
    /// Create a token and print its secret (shown only this once).
    Create {
        /// The token's name: the owner recorded on what it creates.
        #[arg(long)]
        name: String,
        /// May delete and cancel what other tokens own.
        #[arg(long)]
        admin: bool,
        /// Jobs queued plus running at a time (default: the server's --quota-jobs).
        #[arg(long)]
        max_jobs: Option<u32>,
        /// Bytes of materials stored (default: the server's --quota-bytes).
        #[arg(long)]
        max_bytes: Option<u64>,
    },
    /// List the tokens (never their secrets).
    List,
    /// Revoke a token: requests with it are refused from now on.
    Revoke {
        /// The token's name.
        name: String,
    },
}

/// Run `facetfit token`.
pub fn run(args: TokenArgs) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("building the async runtime")?;
    rt.block_on(async move {
        let store = match &args.database_url {
            Some(url) => crate::store::Store::connect(url)
                .await
                .context("connecting to the database of --database-url")?,
            None => crate::store::Store::open(&args.data_dir)
                .await
                .with_context(|| {
                    format!("opening the data directory {}", args.data_dir.display())
                })?,
        };
        let out = command(&store, args.command).await;
        store.close().await;
        out
    })
}

async fn command(store: &crate::store::Store, cmd: TokenCommand) -> anyhow::Result<()> {
    match cmd {
        TokenCommand::Create {
            name,
            admin,
            max_jobs,
            max_bytes,
        } => {
            let max_stored_bytes = max_bytes
                .map(i64::try_from)
                .transpose()
                .context("--max-bytes is too large")?;
            let (row, secret) = store
                .create_token(&crate::store::NewToken {
                    name,
                    admin,
                    max_active_jobs: max_jobs.map(i64::from),
                    max_stored_bytes,
                })
                .await?;
            eprintln!(
                "token '{}'{} created; its secret follows, shown only this once (pass it as \
                 'Authorization: Bearer <secret>'):",
                row.name,
                if row.admin { " (admin)" } else { "" }
            );
            println!("{secret}");
        }
        TokenCommand::List => {
            let rows = store.list_tokens().await?;
            println!(
                "{:<24} {:<5} {:<10} {:<10} {:>9} {:>13}",
                "name", "admin", "created", "revoked", "max_jobs", "max_bytes"
            );
            for r in rows {
                let day = |ms: i64| civil_date(ms);
                println!(
                    "{:<24} {:<5} {:<10} {:<10} {:>9} {:>13}",
                    r.name,
                    if r.admin { "yes" } else { "no" },
                    day(r.created_at),
                    r.revoked_at.map_or_else(|| "-".to_string(), day),
                    r.max_active_jobs
                        .map_or_else(|| "default".to_string(), |n| n.to_string()),
                    r.max_stored_bytes
                        .map_or_else(|| "default".to_string(), |n| n.to_string()),
                );
            }
        }
        TokenCommand::Revoke { name } => {
            if !store.revoke_token(&name).await? {
                anyhow::bail!("no token named '{name}'; `facetfit token list` shows the names");
            }
            eprintln!("token '{name}' revoked");
        }
    }
    Ok(())
}

/// The UTC date (YYYY-MM-DD) of a Unix time in milliseconds (Howard Hinnant's civil-from-days).
fn civil_date(ms: i64) -> String {
    let z = ms.div_euclid(86_400_000) + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn civil_dates_match_known_days() {
        assert_eq!(super::civil_date(0), "1970-01-01");
        // 2026-12-24T00:00:00Z
        assert_eq!(super::civil_date(1_798_070_400_000), "2026-12-24");
        assert_eq!(super::civil_date(951_782_400_000), "2000-02-29");
    }
}
