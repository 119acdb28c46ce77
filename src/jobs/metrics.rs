//! In-process metrics the worker pool records (fit durations per model, job run durations,
//! attempt outcomes); the API renders them with the database's job counts as Prometheus text.
//!
//! Owns: the counters. Must not touch: the database, HTTP.

use std::collections::BTreeMap;
use std::sync::Mutex;

/// Upper bounds (seconds) of the duration histogram buckets: from interactive fast fits to
/// paper-preset runs.
pub const BUCKETS_S: [f64; 10] = [0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0];

/// A cumulative Prometheus histogram over [`BUCKETS_S`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Histogram {
    /// Observations at or below each bound (cumulative), same order as [`BUCKETS_S`].
    pub buckets: [u64; BUCKETS_S.len()],
    /// Observations.
    pub count: u64,
    /// Sum of observations, s.
    pub sum: f64,
}

impl Histogram {
    /// Record one duration in seconds (non-finite or negative values are not recorded).
    pub fn observe(&mut self, secs: f64) {
        if !secs.is_finite() || secs < 0.0 {
            return;
        }
        for (b, bound) in self.buckets.iter_mut().zip(BUCKETS_S) {
            if secs <= bound {
                *b += 1;
            }
        }
        self.count += 1;
        self.sum += secs;
    }
}

/// The worker pool's metrics.
#[derive(Debug, Default)]
pub struct Metrics {
    inner: Mutex<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    fit_seconds: BTreeMap<String, Histogram>,
    job_seconds: Histogram,
    attempts: BTreeMap<&'static str, u64>,
}

impl Metrics {
    /// Record a stored fit's wall time under its model.
    pub fn observe_fit(&self, model: &str, secs: f64) {
        if let Ok(mut m) = self.inner.lock() {
            m.fit_seconds
                .entry(model.to_string())
                .or_default()
                .observe(secs);
        }
    }

    /// Record one attempt's run time and outcome (`succeeded`, `retried`, `failed`,
    /// `cancelled`, `released`).
    pub fn observe_attempt(&self, outcome: &'static str, secs: f64) {
        if let Ok(mut m) = self.inner.lock() {
            m.job_seconds.observe(secs);
            *m.attempts.entry(outcome).or_default() += 1;
        }
    }

    /// Snapshot: fit histograms per model, the attempt-duration histogram, attempts by outcome.
    pub fn snapshot(
        &self,
    ) -> (
        BTreeMap<String, Histogram>,
        Histogram,
        BTreeMap<&'static str, u64>,
    ) {
        match self.inner.lock() {
            Ok(m) => (
                m.fit_seconds.clone(),
                m.job_seconds.clone(),
                m.attempts.clone(),
            ),
            Err(_) => Default::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_is_cumulative() {
        let mut h = Histogram::default();
        for s in [0.05, 0.3, 0.3, 7.0, 1000.0, f64::NAN] {
            h.observe(s);
        }
        assert_eq!(h.count, 5);
        assert_eq!(h.buckets[0], 1); // ≤ 0.1
        assert_eq!(h.buckets[2], 3); // ≤ 0.5
        assert_eq!(h.buckets[6], 4); // ≤ 10
        assert_eq!(h.buckets[9], 4); // ≤ 300: 1000 s is only in +Inf (the count)
        assert!((h.sum - 1007.65).abs() < 1e-9);
    }
}
