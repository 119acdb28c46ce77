//! API tokens: the `tokens` table, a new token's secret (32 bytes from the operating system's
//! random source) and the sha256 the table keeps in its place, and the per-owner usage the
//! quotas are checked against (jobs queued plus running, bytes of materials stored).
//!
//! Owns: token rows and their SQL. Must not touch: HTTP, what a token is allowed to do (the
//! api layer decides that).

use super::{JobStatus, Store, StoreError, now_ms};
use serde::Serialize;
use sha2::{Digest, Sha256};

/// The prefix of every token secret, so a leaked one is recognisable in a log or a paste.
pub const SECRET_PREFIX: &str = "ff_";

/// A stored token (never its secret).
#[derive(Debug, Clone, PartialEq, Serialize, sqlx::FromRow)]
pub struct TokenRow {
    /// Row id.
    pub id: i64,
    /// Unique name; the owner recorded on what the token creates.
    pub name: String,
    /// May delete and cancel what others own.
    pub admin: bool,
    /// Creation time, Unix ms.
    pub created_at: i64,
    /// Revocation time, Unix ms; a revoked token authenticates nothing.
    pub revoked_at: Option<i64>,
    /// Jobs queued plus running at a time; `None`: the server's default.
    pub max_active_jobs: Option<i64>,
    /// Bytes of materials stored; `None`: the server's default.
    pub max_stored_bytes: Option<i64>,
}

/// A token to create.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewToken {
    /// Its name (see [`is_token_name`]).
    pub name: String,
    /// Admin rights.
    pub admin: bool,
    /// Quota override, jobs.
    pub max_active_jobs: Option<i64>,
    /// Quota override, bytes.
    pub max_stored_bytes: Option<i64>,
}

/// Whether `name` can name a token: 1–64 ASCII letters, digits, `.`, `_` or `-`, and not `me`
/// (which `?owner=me` reserves for the caller).
pub fn is_token_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
        && name != "me"
}

/// The sha256 (lowercase hex) under which a secret is stored and looked up.
pub fn secret_hash(secret: &str) -> String {
    hex::encode(Sha256::digest(secret.as_bytes()))
}

/// A new secret: [`SECRET_PREFIX`] and 32 bytes from the operating system's random source, in
/// lowercase hex.
pub fn new_secret() -> Result<String, StoreError> {
    use rand::TryRng;
    let mut bytes = [0u8; 32];
    rand::rngs::SysRng
        .try_fill_bytes(&mut bytes)
        .map_err(|e| StoreError::Io(std::io::Error::other(e.to_string())))?;
    Ok(format!("{SECRET_PREFIX}{}", hex::encode(bytes)))
}

/// What an owner uses now, as the quotas count it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Usage {
    /// Jobs queued or running.
    pub active_jobs: i64,
    /// Bytes of the materials the owner stored first.
    pub stored_bytes: i64,
}

impl Store {
    /// Create a token; returns its row and its secret (which is stored only as a hash, so this
    /// is the one time it is known). A taken name is a [`StoreError::Conflict`].
    pub async fn create_token(&self, token: &NewToken) -> Result<(TokenRow, String), StoreError> {
        if !is_token_name(&token.name) {
            return Err(StoreError::BadId(format!(
                "'{}' cannot name a token: use 1–64 letters, digits, '.', '_' or '-' (not 'me')",
                token.name
            )));
        }
        let secret = new_secret()?;
        let row: Option<TokenRow> = on_db!(self, pool => sqlx::query_as(
            "INSERT INTO tokens (name, secret_sha256, admin, created_at, max_active_jobs, \
             max_stored_bytes) VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (name) DO NOTHING \
             RETURNING id, name, admin, created_at, revoked_at, max_active_jobs, max_stored_bytes",
        )
        .bind(&token.name)
        .bind(secret_hash(&secret))
        .bind(token.admin)
        .bind(now_ms())
        .bind(token.max_active_jobs)
        .bind(token.max_stored_bytes)
        .fetch_optional(pool)
        .await)?;
        match row {
            Some(row) => Ok((row, secret)),
            None => Err(StoreError::Conflict(format!(
                "a token named '{}' exists already; choose another name or revoke it",
                token.name
            ))),
        }
    }

    /// Every token, oldest first.
    pub async fn list_tokens(&self) -> Result<Vec<TokenRow>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(
            "SELECT id, name, admin, created_at, revoked_at, max_active_jobs, max_stored_bytes \
             FROM tokens ORDER BY id",
        )
        .fetch_all(pool)
        .await)?)
    }

    /// Revoke the token `name`. Returns false when there is no such token; revoking a revoked
    /// token keeps its first revocation time.
    pub async fn revoke_token(&self, name: &str) -> Result<bool, StoreError> {
        let n = on_db!(self, pool => {
            sqlx::query("UPDATE tokens SET revoked_at = COALESCE(revoked_at, $1) WHERE name = $2")
                .bind(now_ms())
                .bind(name)
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(n == 1)
    }

    /// The token whose secret is `secret`, revoked or not (the caller tells the two apart).
    pub async fn token_by_secret(&self, secret: &str) -> Result<Option<TokenRow>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(
            "SELECT id, name, admin, created_at, revoked_at, max_active_jobs, max_stored_bytes \
             FROM tokens WHERE secret_sha256 = $1",
        )
        .bind(secret_hash(secret))
        .fetch_optional(pool)
        .await)?)
    }

    /// What `owner` uses now: its queued and running jobs and the bytes of its materials.
    pub async fn usage(&self, owner: &str) -> Result<Usage, StoreError> {
        let active_jobs: i64 = on_db!(self, pool => {
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE owner = $1 AND status IN ($2, $3)")
                .bind(owner)
                .bind(JobStatus::Queued)
                .bind(JobStatus::Running)
                .fetch_one(pool)
                .await
        })?;
        // SUM of BIGINT is NUMERIC in PostgreSQL: the cast keeps it an integer in both
        let stored_bytes: i64 = on_db!(self, pool => {
            sqlx::query_scalar(
                "SELECT CAST(COALESCE(SUM(bytes), 0) AS BIGINT) FROM materials WHERE owner = $1",
            )
            .bind(owner)
            .fetch_one(pool)
            .await
        })?;
        Ok(Usage {
            active_jobs,
            stored_bytes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_token_is_found_by_its_secret_only_and_revocation_is_recorded() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let (row, secret) = store
            .create_token(&NewToken {
                name: "alice".into(),
                ..NewToken::default()
            })
            .await
            .unwrap();
        assert!(secret.starts_with(SECRET_PREFIX));
        assert_eq!(secret.len(), SECRET_PREFIX.len() + 64);
        let stored: String = sqlx::query_scalar("SELECT secret_sha256 FROM tokens")
            .fetch_one(store.sqlite())
            .await
            .unwrap();
        assert_eq!(stored, hex::encode(Sha256::digest(secret.as_bytes())));
        assert_ne!(stored, secret);
        assert_eq!(store.token_by_secret(&secret).await.unwrap(), Some(row));
        assert_eq!(store.token_by_secret("ff_00").await.unwrap(), None);
        let again = store
            .create_token(&NewToken {
                name: "alice".into(),
                ..NewToken::default()
            })
            .await;
        assert!(matches!(again, Err(StoreError::Conflict(_))));
        assert!(store.revoke_token("alice").await.unwrap());
        assert!(!store.revoke_token("bob").await.unwrap());
        let revoked = store.token_by_secret(&secret).await.unwrap().unwrap();
        assert!(revoked.revoked_at.is_some());
    }

    #[test]
    fn token_names_are_plain_and_me_is_reserved() {
        assert!(is_token_name("ci-bot.2"));
        for bad in ["", "me", "a b", "../x", &"x".repeat(65)] {
            assert!(!is_token_name(bad), "{bad}");
        }
    }
}
