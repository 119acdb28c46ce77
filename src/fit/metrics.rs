//! The seed's two error metrics over a sample set of N pairs:
//! ε = (Σ|ΔR| + Σ|ΔG| + Σ|ΔB|) / (3N) (eq. 4) and
//! RMSE = (√(ΣΔR²/N) + √(ΣΔG²/N) + √(ΣΔB²/N)) / 3 (eq. 5), on BRDF values.
//!
//! Sums run in a fixed order — sequentially inside fixed-size chunks, then over the chunk sums in
//! chunk order — so a figure is bit-identical whatever the thread count.
//!
//! Owns: the metrics. Must not touch: how model values are produced.

use rayon::prelude::*;

/// Chunk size of every reduction (pairs).
pub(crate) const CHUNK: usize = 4096;

/// Σ f(k) for k in 0..n, in the fixed chunk order, the chunks computed in parallel.
pub(crate) fn fixed_order_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let n_chunks = n.div_ceil(CHUNK);
    let partial: Vec<f64> = (0..n_chunks)
        .into_par_iter()
        .map(|c| {
            let mut s = 0.0;
            for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                s += f(k);
            }
            s
        })
        .collect();
    partial.iter().sum()
}

/// Σ f(k), sequential, in the same chunk order as [`fixed_order_sum`] (bit-identical to it).
pub(crate) fn fixed_order_sum_seq(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let mut total = 0.0;
    let mut c = 0;
    while c < n {
        let mut s = 0.0;
        for k in c..(c + CHUNK).min(n) {
            s += f(k);
        }
        total += s;
        c += CHUNK;
    }
    total
}

/// ε and RMSE of a model whose value in channel c at pair k is `model(c, k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Normalised distance ε (seed eq. 4).
    pub eps: f64,
    /// RMSE (seed eq. 5).
    pub rmse: f64,
    /// Σ|Δ| per channel.
    pub l1: [f64; 3],
    /// Pairs used.
    pub n: usize,
}

/// Score a model against measured values `m[c][k]`.
pub(crate) fn score(m: &[Vec<f64>; 3], model: impl Fn(usize, usize) -> f64 + Sync) -> Score {
    let n = m[0].len();
    let mut l1 = [0.0; 3];
    let mut l2 = [0.0; 3];
    for c in 0..3 {
        l1[c] = fixed_order_sum(n, |k| (m[c][k] - model(c, k)).abs());
        l2[c] = fixed_order_sum(n, |k| {
            let d = m[c][k] - model(c, k);
            d * d
        });
    }
    let nf = n.max(1) as f64;
    Score {
        eps: (l1[0] + l1[1] + l1[2]) / (3.0 * nf),
        rmse: (l2.iter().map(|s| (s / nf).sqrt()).sum::<f64>()) / 3.0,
        l1,
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_match_the_seeds_formulas_on_a_hand_example() {
        // N = 2; Δ per channel: R (1, −1), G (0, 2), B (3, 0)
        let m = [vec![1.0, 0.0], vec![0.0, 2.0], vec![3.0, 0.0]];
        let s = score(&m, |_, _| 0.0);
        let m2 = [vec![1.0, -1.0], vec![0.0, 2.0], vec![3.0, 0.0]];
        let s2 = score(&m2, |_, _| 0.0);
        assert_eq!(s.n, 2);
        // ε = (1+1 + 0+2 + 3+0)/(3·2) = 7/6 (with R = (1, −1))
        assert!((s2.eps - 7.0 / 6.0).abs() < 1e-15);
        // RMSE = (√(2/2) + √(4/2) + √(9/2))/3
        let r = (1.0 + 2f64.sqrt() + 4.5f64.sqrt()) / 3.0;
        assert!((s2.rmse - r).abs() < 1e-15);
        assert!((s.eps - 6.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn fixed_order_sums_are_bit_identical_across_thread_counts_and_paths() {
        let n = 49_160;
        let f = |k: usize| ((k as f64) * 0.7311).sin() * 1e-3 + 1.0 / (1.0 + k as f64);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .map(|p| p.install(|| fixed_order_sum(n, f)));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .map(|p| p.install(|| fixed_order_sum(n, f)));
        let (Ok(one), Ok(two)) = (one, two) else {
            panic!("thread pools could not be built");
        };
        assert_eq!(one.to_bits(), two.to_bits());
        assert_eq!(one.to_bits(), fixed_order_sum_seq(n, f).to_bits());
        // and equal to a naive sum up to round-off
        let naive: f64 = (0..n).map(f).sum();
        assert!((one - naive).abs() < 1e-12 * naive.abs());
    }
}
