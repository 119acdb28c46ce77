//! The seed's two error metrics over a sample set of N pairs:
//! ε = (Σ|ΔR| + Σ|ΔG| + Σ|ΔB|) / (3N) (eq. 4) and
//! RMSE = (√(ΣΔR²/N) + √(ΣΔG²/N) + √(ΣΔB²/N)) / 3 (eq. 5), on BRDF values.
//!
//! Sums run in a fixed order — sequentially inside fixed-size chunks, then over the chunk sums in
//! chunk order — so a figure is bit-identical whatever the thread count.
//!
//! Both figures are finite for every finite Δ (docs/conventions.md, Metrics). The plain sums
//! Σ|Δ| and ΣΔ² are used whenever they are usable; when Σ|Δ| overflows, or ΣΔ² overflows or
//! underflows (it is 0 while some Δ ≠ 0, or subnormal), that figure is computed again by scaled
//! accumulation: with M = max|Δ|, Σ|Δ| = M·Σ|Δ/M| and ΣΔ² = M²·Σ(Δ/M)², so every term is at most
//! 1. On data whose plain sums are finite and normal the figures are the plain ones, bit for bit.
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

/// max_k f(k) of non-negative terms (0 for none); exact, so the order does not matter.
fn max_of(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    (0..n).into_par_iter().map(&f).reduce(|| 0.0, f64::max)
}

/// ε and RMSE of a model whose value in channel c at pair k is `model(c, k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Normalised distance ε (seed eq. 4).
    pub eps: f64,
    /// RMSE (seed eq. 5).
    pub rmse: f64,
    /// Σ|Δ| per channel, the plain sum (+∞ where it exceeds the double range; ε is then
    /// computed with scaled sums).
    pub l1: [f64; 3],
    /// Pairs used.
    pub n: usize,
}

/// Score a model against measured values `m[c][k]`.
pub(crate) fn score(m: &[Vec<f64>; 3], model: impl Fn(usize, usize) -> f64 + Sync) -> Score {
    let n = m[0].len();
    let delta = |c: usize, k: usize| m[c][k] - model(c, k);
    let mut l1 = [0.0; 3];
    let mut l2 = [0.0; 3];
    for c in 0..3 {
        l1[c] = fixed_order_sum(n, |k| delta(c, k).abs());
        l2[c] = fixed_order_sum(n, |k| {
            let d = delta(c, k);
            d * d
        });
    }
    let nf = n.max(1) as f64;
    let mut eps = (l1[0] + l1[1] + l1[2]) / (3.0 * nf);
    if eps.is_infinite() {
        // Σ|Δ| beyond the double range: ε = M · Σ|Δ/M| / (3N), M = max|Δ| (finite unless the
        // model is; a NaN stays NaN above)
        let big = max_of(n, |k| (0..3).map(|c| delta(c, k).abs()).fold(0.0, f64::max));
        if big.is_finite() {
            let s: [f64; 3] =
                std::array::from_fn(|c| fixed_order_sum(n, |k| delta(c, k).abs() / big));
            eps = (s[0] + s[1] + s[2]) / (3.0 * nf) * big;
        }
    }
    let rms: [f64; 3] = std::array::from_fn(|c| {
        // ΣΔ² overflowed, or underflowed (0 while some Δ ≠ 0, or subnormal)
        let scaled = l2[c].is_infinite() || (l2[c] < f64::MIN_POSITIVE && l1[c] > 0.0);
        if !scaled {
            return (l2[c] / nf).sqrt();
        }
        let big = max_of(n, |k| delta(c, k).abs());
        if !(big > 0.0 && big.is_finite()) {
            return big;
        }
        let s = fixed_order_sum(n, |k| {
            let x = delta(c, k) / big;
            x * x
        });
        (s / nf).sqrt() * big
    });
    let mut rmse = rms.iter().sum::<f64>() / 3.0;
    if rmse.is_infinite() && rms.iter().all(|r| r.is_finite()) {
        rmse = rms.iter().map(|r| r / 3.0).sum::<f64>();
    }
    Score { eps, rmse, l1, n }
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

    /// The plain formulas, as the scorer computed them before scaled sums existed.
    fn plain(m: &[Vec<f64>; 3], f: &[Vec<f64>; 3]) -> (f64, f64) {
        let n = m[0].len();
        let l1: [f64; 3] =
            std::array::from_fn(|c| fixed_order_sum_seq(n, |k| (m[c][k] - f[c][k]).abs()));
        let l2: [f64; 3] = std::array::from_fn(|c| {
            fixed_order_sum_seq(n, |k| (m[c][k] - f[c][k]) * (m[c][k] - f[c][k]))
        });
        let nf = n as f64;
        (
            (l1[0] + l1[1] + l1[2]) / (3.0 * nf),
            l2.iter().map(|s| (s / nf).sqrt()).sum::<f64>() / 3.0,
        )
    }

    /// 10,000 pairs per channel: a smooth spread of values × `scale`, with `spikes` (value,
    /// every j-th pair) in the red channel; the model is `model_scale` × the same spread.
    fn data(scale: f64, model_scale: f64, spikes: Option<(f64, usize)>) -> [[Vec<f64>; 3]; 2] {
        let n = 10_000;
        let base = |c: usize, k: usize| 0.5 + ((k * (c + 3)) as f64 * 0.37).sin() * 0.4;
        let mut m: [Vec<f64>; 3] =
            std::array::from_fn(|c| (0..n).map(|k| scale * base(c, k)).collect());
        if let Some((v, every)) = spikes {
            for k in (0..n).step_by(every) {
                m[0][k] = v;
            }
        }
        let f = std::array::from_fn(|c| (0..n).map(|k| model_scale * base(c, k) * 0.9).collect());
        [m, f]
    }

    #[test]
    fn normal_data_keep_the_bits_of_the_plain_sums() {
        for (scale, spikes) in [
            (1.0, None),
            (1e-100, None),
            (1e100, Some((1e140, 100))),
            (1e-140, None),
        ] {
            let [m, f] = data(scale, scale, spikes);
            let s = score(&m, |c, k| f[c][k]);
            let (eps, rmse) = plain(&m, &f);
            assert_eq!(
                (s.eps.to_bits(), s.rmse.to_bits()),
                (eps.to_bits(), rmse.to_bits())
            );
        }
    }

    #[test]
    fn spikes_of_1e160_give_finite_figures_equal_to_the_hand_values() {
        // The model equals the data but for 100 red spikes Δ = V among N = 10,000 pairs:
        // RMSE = (√(100 V²/N) + 0 + 0)/3 = V/30 and ε = 100 V/(3N) = V/300, for V = 1e10 (plain
        // sums) as for V = 1e160 (ΣΔ² = 1e322 overflows: scaled).
        for v in [1e10, 1e160] {
            let [m, _] = data(1.0, 1.0, None);
            let f = m.clone();
            let mut m = m;
            for k in (0..m[0].len()).step_by(100) {
                m[0][k] = f[0][k] + v;
            }
            let s = score(&m, |c, k| f[c][k]);
            assert!((s.rmse / (v / 30.0) - 1.0).abs() < 1e-13, "{v:e}: {s:?}");
            assert!((s.eps / (v / 300.0) - 1.0).abs() < 1e-13, "{v:e}: {s:?}");
            assert_eq!(plain(&m, &f).1.is_infinite(), v > 1e154);
        }
    }

    #[test]
    fn data_near_1e_300_and_near_the_largest_double_give_true_figures() {
        // 1e-300: Δ² underflows to 0 (the plain RMSE was 0); the figures are 1e-300 × those of
        // the same data at scale 1 (exact up to the rounding of the scaling)
        let [m1, f1] = data(1.0, 1.0, None);
        let one = score(&m1, |c, k| f1[c][k]);
        for scale in [1e-300, 1e-310, 1e300, 1.5e304] {
            let [m, f] = data(scale, scale, None);
            let s = score(&m, |c, k| f[c][k]);
            let tol = if scale < 1e-308 { 1e-9 } else { 1e-13 };
            assert!(
                (s.rmse / (one.rmse * scale) - 1.0).abs() < tol,
                "{scale:e}: {s:?}"
            );
            assert!(
                (s.eps / (one.eps * scale) - 1.0).abs() < tol,
                "{scale:e}: {s:?}"
            );
        }
        let [m, f] = data(1e-300, 1e-300, None);
        assert_eq!(plain(&m, &f).1, 0.0, "the plain RMSE underflows");
        // ε's sum Σ|Δ| overflows: a hand case, all Δ = 1e308, so ε = RMSE = 1e308
        let m = [
            vec![1e308; 10_000],
            vec![1e308; 10_000],
            vec![1e308; 10_000],
        ];
        let s = score(&m, |_, _| 0.0);
        assert!(s.l1[0].is_infinite());
        assert_eq!(s.eps, 1e308);
        assert!((s.rmse / 1e308 - 1.0).abs() < 1e-15, "{}", s.rmse);
        // a non-finite model stays non-finite
        let s = score(&m, |_, _| f64::NAN);
        assert!(s.eps.is_nan() && s.rmse.is_nan());
        let s = score(&m, |_, k| if k == 7 { f64::NEG_INFINITY } else { 0.0 });
        assert!(s.eps.is_infinite() && s.rmse.is_infinite());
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
