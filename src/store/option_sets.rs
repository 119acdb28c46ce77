//! Option sets: each distinct normalised option set a fit can run with (the `fit_key` of jobs
//! and fits), named by a short key and carrying its seed, so the fits table shows and filters on
//! both, and `GET /v1/options/{key}` resolves a key to the whole set.
//!
//! Owns: the `option_sets` table and the key's definition. Must not touch: what the options
//! mean (they are the JSON the jobs layer hands in; only the `seed` member is read).

use super::{Store, StoreError, now_ms};
use sha2::{Digest, Sha256};

/// Hex digits of an options key: 48 bits, so a lab's few thousand option sets meet a collision
/// with odds below 1e-7, while a key still fits in a table column.
pub const OPTIONS_KEY_DIGITS: usize = 12;

/// One option set and its short names.
#[derive(Debug, Clone, PartialEq, Eq, sqlx::FromRow)]
pub struct OptionSet {
    /// The normalised options without the model list (canonical JSON).
    pub fit_key: String,
    /// The first [`OPTIONS_KEY_DIGITS`] hex digits of the sha256 of `fit_key`.
    pub options_key: String,
    /// The seed of every random stream, as decimal digits.
    pub seed: String,
}

impl OptionSet {
    /// The key and seed of `fit_key`. A set without a readable `seed` member has seed 0, the
    /// default every request is normalised with.
    pub fn of(fit_key: &str) -> Self {
        let digest = hex::encode(Sha256::digest(fit_key.as_bytes()));
        let seed = serde_json::from_str::<serde_json::Value>(fit_key)
            .ok()
            .and_then(|v| v.get("seed").and_then(serde_json::Value::as_u64))
            .unwrap_or(0);
        OptionSet {
            fit_key: fit_key.to_string(),
            options_key: digest[..OPTIONS_KEY_DIGITS].to_string(),
            seed: seed.to_string(),
        }
    }
}

/// Whether `s` has the shape of an options key (lowercase hex of the right length).
pub fn is_options_key(s: &str) -> bool {
    s.len() == OPTIONS_KEY_DIGITS && s.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

impl Store {
    /// Record the option set `fit_key` (nothing when it is known already).
    pub async fn register_option_set(&self, fit_key: &str) -> Result<OptionSet, StoreError> {
        let set = OptionSet::of(fit_key);
        on_db!(self, pool => sqlx::query(
            "INSERT INTO option_sets (fit_key, options_key, seed, created_at) \
             VALUES ($1, $2, $3, $4) ON CONFLICT (fit_key) DO NOTHING",
        )
        .bind(&set.fit_key)
        .bind(&set.options_key)
        .bind(&set.seed)
        .bind(now_ms())
        .execute(pool)
        .await
        .map(|_| ()))?;
        Ok(set)
    }

    /// Record the option sets of jobs and fits stored before the table existed (or by a
    /// version that did not write it). Runs at start-up; a no-op once every set is known.
    pub(crate) async fn register_unknown_option_sets(&self) -> Result<u64, StoreError> {
        let unknown: Vec<String> = on_db!(self, pool => sqlx::query_scalar(
            "SELECT fit_key FROM jobs WHERE fit_key NOT IN (SELECT fit_key FROM option_sets) \
             UNION SELECT fit_key FROM fits WHERE fit_key NOT IN (SELECT fit_key FROM option_sets)",
        )
        .fetch_all(pool)
        .await)?;
        for key in &unknown {
            self.register_option_set(key).await?;
        }
        Ok(unknown.len() as u64)
    }

    /// The option set named `options_key`.
    pub async fn option_set(&self, options_key: &str) -> Result<Option<OptionSet>, StoreError> {
        Ok(on_db!(self, pool => sqlx::query_as(
            "SELECT fit_key, options_key, seed FROM option_sets WHERE options_key = $1",
        )
        .bind(options_key)
        .fetch_optional(pool)
        .await)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_is_the_start_of_the_sha256_and_the_seed_is_read_exactly() {
        // sha256("abc") is the FIPS 180-2 example ba7816bf8f01cfea…
        assert_eq!(OptionSet::of("abc").options_key, "ba7816bf8f01");
        assert_eq!(OptionSet::of("abc").seed, "0");
        let big = OptionSet::of(r#"{"preset":"fast","seed":18446744073709551615}"#);
        assert_eq!(big.seed, "18446744073709551615");
        assert!(is_options_key(&big.options_key));
        assert!(!is_options_key("BA7816BF8F01"));
        assert!(!is_options_key("ba7816bf8f0"));
    }

    #[tokio::test]
    async fn sets_of_older_rows_are_registered_at_open_and_resolve_by_key() {
        let dir = tempfile::tempdir().unwrap();
        let key = r#"{"preset":"paper","seed":7}"#;
        {
            let store = Store::open(dir.path()).await.unwrap();
            let sha = "ef".repeat(32);
            store.insert_material(&sha, None, 1, None).await.unwrap();
            // a fit written the way an older version wrote it: no option_sets row
            sqlx::query(
                "INSERT INTO fits (material_sha256, model, preset, fit_key, params, eps, rmse, \
                 n_pairs, wall_s, evaluations, warnings, created_at) \
                 VALUES ($1, 'ggx', 'paper', $2, '{}', 0.1, 0.1, 1, 0.1, 1, '[]', 0)",
            )
            .bind(&sha)
            .bind(key)
            .execute(store.sqlite())
            .await
            .unwrap();
            assert_eq!(
                store
                    .option_set(&OptionSet::of(key).options_key)
                    .await
                    .unwrap(),
                None
            );
            store.close().await;
        }
        let store = Store::open(dir.path()).await.unwrap();
        let set = OptionSet::of(key);
        assert_eq!(
            store.option_set(&set.options_key).await.unwrap(),
            Some(set.clone())
        );
        assert_eq!(set.seed, "7");
        assert_eq!(store.register_unknown_option_sets().await.unwrap(), 0);
    }
}
