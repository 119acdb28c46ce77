//! The picture cache: every plot, render, difference image and page is made once, on its first
//! request, and stored under `<data dir>/cache/` by a key that hashes everything it is made
//! from (the kind of picture, the material's sha256, the fit's parameters, the request's
//! settings and [`CACHE_VERSION`]). A second request is a file read; the key is also the
//! `ETag`, so `If-None-Match` answers 304 without reading anything. Requests for a picture
//! being made wait for that one computation instead of starting their own.
//!
//! Owns: the cache's files, its in-flight table, its counters and the cached responses'
//! headers. Must not touch: how pictures are made (the callers pass a future that makes them).

use super::error::ApiError;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::OnceCell;

/// Part of every key: raising it when a picture's drawing changes makes old files unreachable.
pub const CACHE_VERSION: u32 = 1;

type Slot = Arc<OnceCell<Arc<Vec<u8>>>>;

/// The cache of one server.
#[derive(Debug)]
pub struct Pictures {
    dir: PathBuf,
    inflight: Mutex<HashMap<String, Slot>>,
    hits: AtomicU64,
    made: AtomicU64,
    not_modified: AtomicU64,
}

/// A cache key: the sha256 of a picture's description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Key(String);

impl Key {
    /// The key of a description (its parts joined; the version is added here).
    pub fn of(parts: &[&str]) -> Key {
        let mut h = Sha256::new();
        h.update(format!("facetfit-picture-v{CACHE_VERSION}").as_bytes());
        for p in parts {
            // length-prefixed, so no two lists of parts hash alike
            h.update((p.len() as u64).to_le_bytes());
            h.update(p.as_bytes());
        }
        Key(hex::encode(h.finalize()))
    }

    /// The key as hex.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The quoted `ETag` value.
    pub fn etag(&self) -> String {
        format!("\"{}\"", self.0)
    }
}

/// How a cached response may be kept by a client.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freshness {
    /// Made from a stored fit or material, which never change: kept for a day.
    Immutable,
    /// Made from the store's current contents (summaries, pages): revalidated every time.
    Revalidate,
}

impl Pictures {
    /// The cache under `dir` (created on first write).
    pub fn new(dir: PathBuf) -> Self {
        Self {
            dir,
            inflight: Mutex::default(),
            hits: AtomicU64::new(0),
            made: AtomicU64::new(0),
            not_modified: AtomicU64::new(0),
        }
    }

    fn path(&self, key: &Key, ext: &str) -> PathBuf {
        self.dir.join(&key.0[..2]).join(format!("{}.{ext}", key.0))
    }

    /// The cached bytes of (`key`, `ext`), or `None`.
    pub async fn lookup(&self, key: &Key, ext: &str) -> Option<Vec<u8>> {
        tokio::fs::read(self.path(key, ext)).await.ok()
    }

    /// [`Self::lookup`], counted as a cache hit when found.
    pub async fn cached(&self, key: &Key, ext: &str) -> Option<Vec<u8>> {
        let found = self.lookup(key, ext).await;
        if found.is_some() {
            self.hits.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// The bytes of (`key`, `ext`): from the cache, or made by `make` once (concurrent callers
    /// of the same key wait for it) and written to the cache. Errors are not cached.
    pub async fn get_or_make<F>(
        &self,
        key: &Key,
        ext: &str,
        make: F,
    ) -> Result<Arc<Vec<u8>>, ApiError>
    where
        F: Future<Output = Result<Vec<u8>, ApiError>>,
    {
        if let Some(bytes) = self.cached(key, ext).await {
            return Ok(Arc::new(bytes));
        }
        let name = format!("{}.{ext}", key.0);
        let slot = {
            let mut map = self
                .inflight
                .lock()
                .map_err(|_| ApiError::internal("cache lock poisoned"))?;
            map.entry(name.clone()).or_default().clone()
        };
        let mut made_here = false;
        let result = slot
            .get_or_try_init(|| async {
                made_here = true;
                let bytes = make.await?;
                self.store(key, ext, &bytes).await;
                Ok::<_, ApiError>(Arc::new(bytes))
            })
            .await
            .cloned();
        if let Ok(mut map) = self.inflight.lock() {
            map.remove(&name);
        }
        if result.is_ok() {
            let counter = if made_here { &self.made } else { &self.hits };
            counter.fetch_add(1, Ordering::Relaxed);
        }
        result
    }

    /// Write a file of the cache (temporary file, then rename, so a reader never sees half a
    /// file); a failure is logged and the picture is served anyway.
    pub async fn store(&self, key: &Key, ext: &str, bytes: &[u8]) {
        let path = self.path(key, ext);
        let bytes = bytes.to_vec();
        let res = tokio::task::spawn_blocking(move || -> std::io::Result<()> {
            let dir = path
                .parent()
                .ok_or_else(|| std::io::Error::other("no parent"))?;
            std::fs::create_dir_all(dir)?;
            let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
            std::io::Write::write_all(&mut tmp, &bytes)?;
            tmp.persist(&path).map_err(|e| e.error)?;
            Ok(())
        })
        .await;
        match res {
            Ok(Ok(())) => {}
            Ok(Err(e)) => tracing::warn!(error = %e, "writing a cached picture failed"),
            Err(e) => tracing::warn!(error = %e, "writing a cached picture failed"),
        }
    }

    /// `true` (and counted) when the request's `If-None-Match` names `key`.
    pub fn not_modified(&self, headers: &HeaderMap, key: &Key) -> bool {
        let etag = key.etag();
        let hit = headers
            .get_all(header::IF_NONE_MATCH)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .any(|t| {
                let t = t.trim();
                t == "*" || t == etag || t.strip_prefix("W/") == Some(etag.as_str())
            });
        if hit {
            self.not_modified.fetch_add(1, Ordering::Relaxed);
        }
        hit
    }

    /// (made, served from the cache, answered 304) since start.
    pub fn counts(&self) -> (u64, u64, u64) {
        (
            self.made.load(Ordering::Relaxed),
            self.hits.load(Ordering::Relaxed),
            self.not_modified.load(Ordering::Relaxed),
        )
    }

    /// The Prometheus lines of the cache's counters.
    pub fn write_metrics(&self, w: &mut String) {
        use std::fmt::Write;
        let (made, hits, nm) = self.counts();
        let _ = writeln!(
            w,
            "# HELP facetfit_pictures_total Pictures (plots, renders, pages) by how they were served.\n\
             # TYPE facetfit_pictures_total counter\n\
             facetfit_pictures_total{{served=\"made\"}} {made}\n\
             facetfit_pictures_total{{served=\"cached\"}} {hits}\n\
             facetfit_pictures_total{{served=\"not_modified\"}} {nm}"
        );
    }
}

/// A cached picture's response: the bytes with their type, `ETag` and `Cache-Control`.
pub fn response(
    bytes: Arc<Vec<u8>>,
    content_type: &'static str,
    key: &Key,
    freshness: Freshness,
) -> Response {
    // the only owner in the common case: no copy of the picture's bytes
    let body = Arc::try_unwrap(bytes).unwrap_or_else(|shared| shared.as_ref().clone());
    let mut r = (StatusCode::OK, body).into_response();
    headers(r.headers_mut(), content_type, key, freshness);
    r
}

/// The 304 answer to a matching `If-None-Match`.
pub fn not_modified(content_type: &'static str, key: &Key, freshness: Freshness) -> Response {
    let mut r = StatusCode::NOT_MODIFIED.into_response();
    headers(r.headers_mut(), content_type, key, freshness);
    r.headers_mut().remove(header::CONTENT_TYPE);
    r
}

fn headers(h: &mut HeaderMap, content_type: &'static str, key: &Key, freshness: Freshness) {
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Ok(v) = HeaderValue::from_str(&key.etag()) {
        h.insert(header::ETAG, v);
    }
    h.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static(match freshness {
            Freshness::Immutable => "public, max-age=86400",
            Freshness::Revalidate => "no-cache",
        }),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_separate_their_parts() {
        assert_ne!(Key::of(&["ab", "c"]), Key::of(&["a", "bc"]));
        assert_eq!(Key::of(&["x"]), Key::of(&["x"]));
        assert_eq!(Key::of(&["x"]).as_str().len(), 64);
    }

    #[tokio::test]
    async fn a_second_request_reads_the_file_and_concurrent_ones_share_one_computation() {
        let dir = tempfile::tempdir().expect("temp dir");
        let cache = Arc::new(Pictures::new(dir.path().join("cache")));
        let key = Key::of(&["test"]);
        let calls = Arc::new(AtomicU64::new(0));
        let make = |calls: Arc<AtomicU64>| async move {
            calls.fetch_add(1, Ordering::SeqCst);
            tokio::time::sleep(std::time::Duration::from_millis(50)).await;
            Ok(b"picture".to_vec())
        };
        let (a, b) = tokio::join!(
            cache.get_or_make(&key, "txt", make(calls.clone())),
            cache.get_or_make(&key, "txt", make(calls.clone())),
        );
        assert_eq!(a.expect("made").as_ref(), b"picture");
        assert_eq!(b.expect("shared").as_ref(), b"picture");
        assert_eq!(calls.load(Ordering::SeqCst), 1, "one computation for both");
        let c = cache.get_or_make(&key, "txt", make(calls.clone())).await;
        assert_eq!(c.expect("cached").as_ref(), b"picture");
        assert_eq!(calls.load(Ordering::SeqCst), 1, "the third is a file read");
        assert_eq!(cache.counts(), (1, 2, 0));
        let mut h = HeaderMap::new();
        h.insert(
            header::IF_NONE_MATCH,
            HeaderValue::from_str(&key.etag()).expect("etag"),
        );
        assert!(cache.not_modified(&h, &key));
        assert!(!cache.not_modified(&HeaderMap::new(), &key));
    }
}
