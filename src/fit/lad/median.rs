//! Weighted medians and the one-factor L1 solves built on them.
//!
//! A weighted median of (v_k, w_k) minimises Σ w_k·|v_k − x|; with one factor fixed the L1 fit of
//! the other is such a median (of (m − a)/s weighted by s, or of m − b·s). Selection is a
//! three-way quickselect: O(N) expected, no sort.
//!
//! Owns: [`Item`], [`weighted_median`], the one-factor solves. Must not touch: the two-factor
//! strategies (descent, box, band, warm start).

/// One entry of a weighted-median problem.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Item {
    /// Value.
    pub v: f64,
    /// Weight (≥ 0).
    pub w: f64,
    /// Index of the data point it came from.
    pub k: u32,
}

/// The weighted median: an x minimising Σ w·|v − x| (the smallest value at which the cumulative
/// weight reaches half the total), with the index of the item attaining it. `None` when the total
/// weight is zero. Reorders `items`.
pub(crate) fn weighted_median(items: &mut [Item]) -> Option<(f64, u32)> {
    let total: f64 = items.iter().map(|it| it.w).sum();
    if total.is_nan() || total <= 0.0 || !total.is_finite() {
        return None;
    }
    let target = 0.5 * total;
    let mut acc = 0.0;
    let (mut lo, mut hi) = (0usize, items.len());
    loop {
        let len = hi - lo;
        if len <= 24 {
            let s = &mut items[lo..hi];
            s.sort_unstable_by(|a, b| a.v.total_cmp(&b.v));
            for it in s.iter() {
                acc += it.w;
                if acc >= target {
                    return Some((it.v, it.k));
                }
            }
            // round-off: the last item carries the remainder
            return s.last().map(|it| (it.v, it.k));
        }
        // median of three as pivot
        let (x, y, z) = (items[lo].v, items[lo + len / 2].v, items[hi - 1].v);
        let pivot = if (x <= y) == (y <= z) {
            y
        } else if (y <= x) == (x <= z) {
            x
        } else {
            z
        };
        // three-way partition: [lo, lt) < pivot, [lt, gt) == pivot, [gt, hi) > pivot
        let (mut lt, mut i, mut gt) = (lo, lo, hi);
        let (mut wl, mut we) = (0.0, 0.0);
        while i < gt {
            let v = items[i].v;
            if v < pivot {
                wl += items[i].w;
                items.swap(lt, i);
                lt += 1;
                i += 1;
            } else if v > pivot {
                gt -= 1;
                items.swap(i, gt);
            } else {
                we += items[i].w;
                i += 1;
            }
        }
        if acc + wl >= target && lt > lo {
            hi = lt;
        } else if acc + wl + we >= target || gt == hi {
            return Some((pivot, items[lt].k));
        } else {
            acc += wl + we;
            lo = gt;
        }
    }
}

/// b ≥ 0 minimising Σ|r − b s| (s ≥ 0): the clamped weighted median of r/s with weights s.
pub(crate) fn factor_nonneg(r: &[f64], s: &[f64], scratch: &mut Vec<Item>) -> f64 {
    factor_median(r, s, 0.0, scratch).map_or(0.0, |(b, _)| b.max(0.0))
}

/// The b minimising Σ|m − a − b s| for a fixed a (s ≥ 0): the weighted median of (m − a)/s with
/// weights s over s > 0, and the index of the point it lands on. `None` when every s is 0.
pub(super) fn factor_median(
    m: &[f64],
    s: &[f64],
    a: f64,
    scratch: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    scratch.clear();
    scratch.extend(
        m.iter()
            .zip(s)
            .enumerate()
            .filter(|(_, (_, s))| **s > 0.0)
            .map(|(k, (m, s))| Item {
                v: (m - a) / s,
                w: *s,
                k: k as u32,
            }),
    );
    weighted_median(scratch)
}

/// a ≥ 0 minimising Σ|r − a|: the clamped median.
pub(crate) fn offset_nonneg(r: &[f64], scratch: &mut Vec<Item>) -> f64 {
    median(r.iter().copied(), scratch).map_or(0.0, |(a, _)| a.max(0.0))
}

/// The median of `values` (each weight 1) and the index of the value attaining it; `None` when
/// there is none.
pub(crate) fn median(
    values: impl Iterator<Item = f64>,
    scratch: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    scratch.clear();
    scratch.extend(values.enumerate().map(|(k, v)| Item {
        v,
        w: 1.0,
        k: k as u32,
    }));
    weighted_median(scratch)
}
