//! Wesolowsky's (1981) direct descent for the unconstrained two-factor problem: the line is
//! pinned through one data point and its slope set by an exact weighted median of the slopes to
//! every other point; the point that median lands on becomes the next pin, until the sum stops
//! decreasing. The optimum of the convex piecewise-linear sum is a vertex that is optimal along
//! both lines through its two pins, which the subgradient test ([`pins_optimal`]) confirms in
//! the same pass as the sum.
//!
//! Owns: the descent and the vertex optimality test. Must not touch: the box constraints and the
//! band (`boxed.rs`, `band.rs`).

use super::median::{Item, median, weighted_median};
use super::{Lad, l1};
use crate::fit::metrics;

thread_local! {
    /// [`slope_median`]'s slope and weight buffers, one pair per thread.
    static SLOPES: std::cell::RefCell<(Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Relative half-width of the window around a slope hint that [`slope_median`] bins.
pub(super) const WINDOW: f64 = 0.05;

/// Bins of that window (each 0.08 % of the hint wide): fine enough that the bin holding the
/// median keeps a small share of the items, so the final selection is cheap.
pub(super) const BINS: usize = 128;

/// The weighted median of the slopes (m_k − m_j)/(s_k − s_j) with weights |s_k − s_j| over
/// k with s_k ≠ s_j. With a `hint` of where it lies, one vectorised pass stores every slope and
/// weight in per-thread buffers, a second sums the weights into [`BINS`] bins of the window
/// hint·(1 ± [`WINDOW`]) (and below / above it), the cumulative weights name the bin that holds
/// the median, and a third keeps only that bin's items; two sentinel items standing for the
/// weight below and above the bin make that small selection exact. When the median is outside
/// the window, all items are selected from the stored slopes; without a hint they are computed
/// here.
pub(super) fn slope_median(
    m: &[f64],
    s: &[f64],
    j: usize,
    hint: Option<f64>,
    scratch: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    let (mj, sj) = (m[j], s[j]);
    let n = m.len().min(s.len());
    let (m, s) = (&m[..n], &s[..n]);
    let hint = hint.filter(|h| h.is_finite());
    let hinted = hint.is_some();
    if let Some(h) = hint {
        let d = WINDOW * h.abs() + 1e-300;
        let lo = h - d;
        let scale = BINS as f64 / (2.0 * d);
        // bin of slope t: 0 below the window, 1..=BINS inside, BINS + 1 above (NaN → 0, but
        // no slope is NaN: s_k ≠ s_j and both are finite)
        let bin =
            |t: f64| -> usize { ((t - lo) * scale + 1.0).clamp(0.0, BINS as f64 + 1.0) as usize };
        let found = SLOPES.with_borrow_mut(|(tv, wv)| {
            // the slopes and weights first, in a branch-free pass the compiler vectorises
            // (s_k = s_j gives weight 0, and such items are never selected)
            tv.clear();
            wv.clear();
            tv.extend(m.iter().zip(s).map(|(mk, sk)| (mk - mj) / (sk - sj)));
            wv.extend(s.iter().map(|sk| (sk - sj).abs()));
            let mut hist = [0.0f64; BINS + 2];
            let mut w_all = 0.0;
            for (t, w) in tv.iter().zip(wv.iter()) {
                w_all += w;
                hist[bin(*t).min(BINS + 1)] += w;
            }
            let half = 0.5 * w_all;
            if !(hist[0] < half && hist[BINS + 1] < half && scale.is_finite()) {
                return None;
            }
            let mut below = hist[0];
            let mut b = 1;
            while b <= BINS && below + hist[b] < half {
                below += hist[b];
                b += 1;
            }
            if b > BINS {
                return None;
            }
            let above: f64 = hist[b + 1..].iter().sum();
            scratch.clear();
            for (k, (t, w)) in tv.iter().zip(wv.iter()).enumerate() {
                if *w > 0.0 && bin(*t).min(BINS + 1) == b {
                    scratch.push(Item {
                        v: *t,
                        w: *w,
                        k: k as u32,
                    });
                }
            }
            Some((below, above))
        });
        if let Some((below, above)) = found
            && !scratch.is_empty()
        {
            scratch.push(Item {
                v: f64::NEG_INFINITY,
                w: below,
                k: u32::MAX,
            });
            scratch.push(Item {
                v: f64::INFINITY,
                w: above,
                k: u32::MAX,
            });
            if let Some(r) = weighted_median(scratch)
                && r.1 != u32::MAX
            {
                return Some(r);
            }
        }
    }
    scratch.clear();
    if hinted {
        // the hinted pass already holds every slope and weight (w > 0 exactly when s_k ≠ s_j)
        SLOPES.with_borrow(|(tv, wv)| {
            scratch.extend(
                tv.iter()
                    .zip(wv)
                    .enumerate()
                    .filter(|(_, (_, w))| **w > 0.0)
                    .map(|(k, (t, w))| Item {
                        v: *t,
                        w: *w,
                        k: k as u32,
                    }),
            )
        });
    } else {
        scratch.extend(
            m.iter()
                .zip(s)
                .enumerate()
                .filter(|(_, (_, sk))| **sk != sj)
                .map(|(k, (mk, sk))| Item {
                    v: (mk - mj) / (sk - sj),
                    w: (sk - sj).abs(),
                    k: k as u32,
                }),
        );
    }
    weighted_median(scratch)
}

/// Σ|m − a − b s| (bit-identical to [`l1`]) and whether the line through the data points `j`
/// and `k` (s_j ≠ s_k) is an optimum of the unconstrained LAD problem: 0 must lie in the
/// subdifferential Σ_{r≠0} −sign(r_i)(1, s_i) + λ_j(1, s_j) + λ_k(1, s_k) with λ ∈ [−1, 1],
/// i.e. the 2×2 system for (λ_j, λ_k) has a solution in the unit box. Any other exactly-zero
/// residual makes the answer `false` (the caller then confirms by another descent step).
pub(super) fn l1_and_optimal(
    m: &[f64],
    s: &[f64],
    a: f64,
    b: f64,
    j: usize,
    k: usize,
) -> (f64, bool) {
    const CHUNK: usize = metrics::CHUNK;
    let n = m.len();
    let (mut total, mut g0, mut g1) = (0.0, 0.0, 0.0);
    let mut ties = false;
    let mut c = 0;
    while c < n {
        let mut acc = 0.0;
        for i in c..(c + CHUNK).min(n) {
            let r = m[i] - a - b * s[i];
            acc += r.abs();
            if i != j && i != k {
                ties |= add_sign(r, s[i], &mut g0, &mut g1);
            }
        }
        total += acc;
        c += CHUNK;
    }
    if ties || j == k || j >= n || k >= n {
        return (total, false);
    }
    (total, pins_optimal(g0, g1, s[j], s[k]))
}

/// Add sign(r)·(1, s) to (g0, g1); true when r is exactly 0 (a tie: its sign is free).
#[inline]
pub(super) fn add_sign(r: f64, s: f64, g0: &mut f64, g1: &mut f64) -> bool {
    if r > 0.0 {
        *g0 += 1.0;
        *g1 += s;
    } else if r < 0.0 {
        *g0 -= 1.0;
        *g1 -= s;
    }
    r == 0.0
}

/// The subgradient condition at a vertex pinned through two points with shapes sj ≠ sk, given
/// (g0, g1) = Σ sign(r)·(1, s) over every other point: the multipliers (λj, λk) solving
/// λj + λk = g0, λj·sj + λk·sk = g1 lie in [−1, 1] (up to round-off).
pub(super) fn pins_optimal(g0: f64, g1: f64, sj: f64, sk: f64) -> bool {
    if sj == sk {
        return false;
    }
    let lk = (g1 - g0 * sj) / (sk - sj);
    let lj = g0 - lk;
    let tol = 1.0 + 1e-12;
    lj.abs() <= tol && lk.abs() <= tol
}

/// Unconstrained two-factor LAD by Wesolowsky's descent, pinned first through `start`; `hint`
/// is a guess of the slope (the previous solution of a nearby problem) that speeds up the
/// weighted medians without changing their result. After each step the subgradient condition at
/// the new vertex is checked in the same pass as the sum, which spares the final confirming step.
pub(crate) fn lad_line(
    m: &[f64],
    s: &[f64],
    start: Option<u32>,
    hint: Option<f64>,
    scratch: &mut Vec<Item>,
) -> Lad {
    lad_line_from(m, s, start, hint, scratch).0
}

/// [`lad_line`] with the other pin of the returned line (its `pivot` is the first).
pub(super) fn lad_line_from(
    m: &[f64],
    s: &[f64],
    start: Option<u32>,
    hint: Option<f64>,
    scratch: &mut Vec<Item>,
) -> (Lad, u32) {
    let n = m.len();
    let mut hint = hint;
    let mut pivot = match start {
        Some(p) if (p as usize) < n => p,
        _ => {
            // pin through the point whose value is the median of m (the b = 0 solution)
            median(m.iter().copied(), scratch).map_or(0, |(_, k)| k)
        }
    };
    let mut best: Option<(Lad, u32)> = None;
    for _ in 0..100 {
        let (mj, sj) = (m[pivot as usize], s[pivot as usize]);
        let Some((b, next)) = slope_median(m, s, pivot as usize, hint, scratch) else {
            // every s equal: the slope is undetermined; b = 0, a = median
            let a = median(m.iter().copied(), scratch).map_or(0.0, |(a, _)| a);
            return (
                Lad {
                    a,
                    b: 0.0,
                    sum_abs: l1(m, s, a, 0.0),
                    pivot,
                },
                pivot,
            );
        };
        let a = mj - b * sj;
        hint = Some(b);
        let (sum_abs, optimal) = l1_and_optimal(m, s, a, b, pivot as usize, next as usize);
        match best {
            Some((prev, _)) if sum_abs >= prev.sum_abs => break,
            _ => {
                best = Some((
                    Lad {
                        a,
                        b,
                        sum_abs,
                        pivot: next,
                    },
                    pivot,
                ))
            }
        }
        if optimal {
            break;
        }
        pivot = next;
    }
    best.unwrap_or((
        Lad {
            a: 0.0,
            b: 0.0,
            sum_abs: l1(m, s, 0.0, 0.0),
            pivot: 0,
        },
        0,
    ))
}
