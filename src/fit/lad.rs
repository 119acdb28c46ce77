//! Exact L1-optimal linear factors.
//!
//! With the lobe's shape fixed, a model is linear in its diffuse and specular factors:
//! f_k = a + b·s_k with a = ρ/π and b = ρs (or Löw's A). Minimising Σ|m_k − a − b·s_k| is a
//! two-parameter least-absolute-deviations (LAD) regression:
//! - one factor (a fixed): an exact weighted median of (m_k − a)/s_k with weights s_k;
//! - both factors: Wesolowsky's (1981) direct descent — the line is pinned through one data point
//!   and its slope set by an exact weighted median; the point that median lands on becomes the
//!   next pin, until the sum stops decreasing. The optimum of a convex piecewise-linear function
//!   is reached at a vertex that is optimal along both lines through its two pins, so the
//!   result is exact (tested against brute force over all lines through two points);
//! - with a, b ≥ 0: if the unconstrained optimum is infeasible, the constrained one lies on the
//!   boundary (convexity), where each side is a one-factor problem with a clamped median.
//!
//! - a sequence of nearby problems (the shapes a local search visits) is solved on a band: the
//!   points near a reference line (the last optimum's, or a caller's guess of the next one)
//!   within a trust box of the factors keep
//!   their residual's sign in the box, so their part of the sum is linear there and a lower bound
//!   everywhere; the reduced problem on the band's few points has the same optimum whenever its
//!   own lies in the box ([`lad_box_warm`]; one pass over the data instead of a few per descent
//!   step; the full descent runs when the box cannot be placed);
//! - an optimum at a corner of the box (a = 0 with the specular factor at its bound) is confirmed
//!   by the signs of the residuals alone, and one on a face by one weighted median and one pass.
//!
//! Weighted medians use a three-way quickselect: O(N) expected, no sort.
//!
//! Owns: these solvers. Must not touch: models, files.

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

/// A fitted pair of factors and its L1 sum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lad {
    /// Offset a (the diffuse ρ/π).
    pub a: f64,
    /// Slope b (the specular factor).
    pub b: f64,
    /// Σ|m − a − b s|.
    pub sum_abs: f64,
    /// The data point the line was last pinned through (warm start for a nearby problem).
    pub pivot: u32,
}

/// Σ|m − a − b s|, in the crate's fixed chunk order.
pub(crate) fn l1(m: &[f64], s: &[f64], a: f64, b: f64) -> f64 {
    super::metrics::fixed_order_sum_seq(m.len(), |k| (m[k] - a - b * s[k]).abs())
}

/// b ≥ 0 minimising Σ|r − b s| (s ≥ 0): the clamped weighted median of r/s with weights s.
pub(crate) fn factor_nonneg(r: &[f64], s: &[f64], scratch: &mut Vec<Item>) -> f64 {
    factor_median(r, s, 0.0, scratch).map_or(0.0, |(b, _)| b.max(0.0))
}

/// The b minimising Σ|m − a − b s| for a fixed a (s ≥ 0): the weighted median of (m − a)/s with
/// weights s over s > 0, and the index of the point it lands on. `None` when every s is 0.
fn factor_median(m: &[f64], s: &[f64], a: f64, scratch: &mut Vec<Item>) -> Option<(f64, u32)> {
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
    scratch.clear();
    scratch.extend(r.iter().enumerate().map(|(k, v)| Item {
        v: *v,
        w: 1.0,
        k: k as u32,
    }));
    weighted_median(scratch).map_or(0.0, |(a, _)| a.max(0.0))
}

thread_local! {
    /// [`slope_median`]'s slope and weight buffers, one pair per thread.
    static SLOPES: std::cell::RefCell<(Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Relative half-width of the window around a slope hint that [`slope_median`] bins.
const WINDOW: f64 = 0.05;
/// Bins of that window (each 0.08 % of the hint wide; on the NBRDF materials ±5 % holds ~40 %
/// of the items, so a bin holds a few hundred of 49,160).
const BINS: usize = 128;

/// The weighted median of the slopes (m_k − m_j)/(s_k − s_j) with weights |s_k − s_j| over
/// k with s_k ≠ s_j. With a `hint` of where it lies, one vectorised pass stores every slope and
/// weight in per-thread buffers, a second sums the weights into [`BINS`] bins of the window
/// hint·(1 ± [`WINDOW`]) (and below / above it), the cumulative weights name the bin that holds
/// the median, and a third keeps only that bin's items; two sentinel items standing for the
/// weight below and above the bin make that small selection exact. When the median is outside
/// the window, all items are selected from the stored slopes; without a hint they are computed
/// here.
fn slope_median(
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
fn l1_and_optimal(m: &[f64], s: &[f64], a: f64, b: f64, j: usize, k: usize) -> (f64, bool) {
    const CHUNK: usize = super::metrics::CHUNK;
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
fn add_sign(r: f64, s: f64, g0: &mut f64, g1: &mut f64) -> bool {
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
fn pins_optimal(g0: f64, g1: f64, sj: f64, sk: f64) -> bool {
    if sj == sk {
        return false;
    }
    let lk = (g1 - g0 * sj) / (sk - sj);
    let lj = g0 - lk;
    let tol = 1.0 + 1e-12;
    lj.abs() <= tol && lk.abs() <= tol
}

/// Warm start of the two-factor solver for a sequence of nearby problems (the shapes a local
/// search visits): the last optimal line, the trust box around it that [`lad_band`] tries first,
/// and the two data points the line passed through.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Warm {
    /// The last line's two pins (j, k).
    pub pins: Option<(u32, u32)>,
    /// The last slope.
    pub hint: Option<f64>,
    /// The last optimum (a, b).
    pub line: Option<(f64, f64)>,
    /// Half-widths (in a and in b) of the trust box of the next solve.
    pub radius: (f64, f64),
    /// A prediction of the next optimum (off the faces), used once as the band's reference in
    /// place of the line through the last pins: [`super::nearby`] extrapolates it from the
    /// optima of nearby problems. A solve consumes it.
    pub guess: Option<(f64, f64)>,
}

/// [`lad_box`] warm-started from `warm`, which it updates. When the previous optimum was a
/// corner of the box, one pass checks whether it still is ([`corner_optimal`]), and the face it
/// left along is solved on all the points ([`face_full`]). With a previous optimum, the problem
/// is then solved exactly on the points near that line, or near the guess when `warm` holds one
/// ([`lad_band`]): one pass over the data
/// instead of a few per descent step. When the reduced optimum misses the trust box, the box is
/// re-centred, moved or narrowed ([`band_walk`]); an optimum on a face is looked for on that
/// face over all the points, then the box is tried around the solution on every 8th point; when
/// that fails too Wesolowsky's descent runs on all the data, first trying the line through the
/// last pins: when the subgradient condition holds there, one pass is the whole solve. The first
/// problem of a sequence is solved from the every-8th-point solution: on its face when that
/// solution lies beyond a bound, else on the band around it, else by the descent from its pins.
pub(crate) fn lad_box_warm(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    warm: &mut Warm,
    scratch: &mut Vec<Item>,
) -> Lad {
    let n = m.len();
    // consumed by every solve, whichever path finishes it
    let guess = warm.guess.take();
    if let Some(last) = warm.line {
        let mut face = Face::of(last, a_max, b_max);
        // at a corner one pass decides whether the optimum stayed there, and names the face it
        // left along, which is looked on first
        let mut from_corner = None;
        match corner_optimal(m, s, last, a_max, b_max) {
            Ok(lad) => {
                #[cfg(test)]
                BOUNDARY_SOLVES.with(|c| c.set(c.get() + 1));
                return lad;
            }
            Err(Some(f)) => {
                face = Some(f);
                from_corner = Some(face_full(m, s, f, a_max, b_max, scratch));
            }
            Err(None) => {}
        }
        // the reference line: on a face or a corner, the last optimum (it lies on the face);
        // else the guess when there is one; else the line through the last optimum's two pins
        // on the new data when they are distinct (it follows a change of the shape's scale),
        // else the last optimum
        let reference = match (guess.filter(|_| face.is_none()), warm.pins) {
            (Some(g), _) => g,
            (None, Some((j, k)))
                if face.is_none()
                    && (j as usize) < n
                    && (k as usize) < n
                    && s[j as usize] != s[k as usize] =>
            {
                let (j, k) = (j as usize, k as usize);
                let b = (m[k] - m[j]) / (s[k] - s[j]);
                (m[j] - b * s[j], b)
            }
            _ => last,
        };
        let walk = |from: (f64, f64), shrink: bool, scratch: &mut Vec<Item>| {
            band_walk(m, s, a_max, b_max, face, from, warm.radius, shrink, scratch)
        };
        let found = from_corner
            .flatten()
            .map(|lad| (lad, None))
            .or_else(|| walk(reference, true, scratch))
            .or_else(|| {
                // still on the face, or at one of its ends, but beyond the box
                face.filter(|_| from_corner.is_none())
                    .and_then(|f| face_full(m, s, f, a_max, b_max, scratch))
                    .map(|lad| (lad, None))
            })
            .or_else(|| {
                // a second reference: the exact solution on every 8th point, its box narrowed
                // when crowded like the first's (on cherry-235 this halved the solves left to
                // the descent, 300 -> 146 of 1,830 warm solves)
                (n >= SUB_MIN).then(|| {
                    let sub = sub_line(m, s, Some(reference.1), scratch).0;
                    walk((sub.a, sub.b), true, scratch)
                })?
            });
        if let Some((lad, pins)) = found {
            settle(warm, lad, pins, reference, warm.radius);
            #[cfg(test)]
            BAND_SOLVES.with(|c| c.set(c.get() + 1));
            return lad;
        }
    }
    if warm.line.is_none() && warm.pins.is_none() && n >= SUB_MIN {
        // a cold start: the descent on every 8th point first (an eighth of the cost a step),
        // whose pins lie near the full data's optimal line and whose slope brackets the full
        // descent's weighted medians
        let (sub, j) = sub_line(m, s, None, scratch);
        let full = |i: u32| i.saturating_mul(SUB_STEP as u32);
        warm.pins = Some((full(j), full(sub.pivot)));
        warm.hint = Some(sub.b);
        // the full data's optimum is near the subsample's: solve on the band around it, in a
        // box of a tenth of the subsample's mean residual (in a, and in b·mean(s)). The band
        // solve is exact when it succeeds; else the descent runs from the pins
        let box0 = residual_box(
            COLD_BOX,
            &sub,
            s.iter().step_by(SUB_STEP),
            n.div_ceil(SUB_STEP),
        );
        let from = (sub.a.clamp(0.0, a_max), sub.b.clamp(0.0, b_max));
        // a subsample's optimum beyond a bound: the full data's is most likely on that face
        let face = Face::of(from, a_max, b_max);
        if let Some(lad) = face.and_then(|f| face_full(m, s, f, a_max, b_max, scratch)) {
            // (face_full counts its own successes in the tests)
            settle(warm, lad, None, from, box0);
            return lad;
        }
        if let Some((lad, pins)) = band_walk(m, s, a_max, b_max, face, from, box0, true, scratch) {
            settle(warm, lad, pins, from, box0);
            #[cfg(test)]
            BAND_SOLVES.with(|c| c.set(c.get() + 1));
            return lad;
        }
    }
    let mut free = None;
    if let Some((j, k)) = warm.pins
        && (j as usize) < n
        && (k as usize) < n
        && s[j as usize] != s[k as usize]
    {
        let (j, k) = (j as usize, k as usize);
        let b = (m[k] - m[j]) / (s[k] - s[j]);
        let a = m[j] - b * s[j];
        let (sum_abs, optimal) = l1_and_optimal(m, s, a, b, j, k);
        if optimal {
            free = Some((
                Lad {
                    a,
                    b,
                    sum_abs,
                    pivot: k as u32,
                },
                j as u32,
            ));
        } else {
            warm.hint = Some(b);
        }
    }
    let (free, from) = match free {
        Some(f) => f,
        None => lad_line_from(m, s, warm.pins.map(|p| p.1), warm.hint, scratch),
    };
    warm.pins = Some((from, free.pivot));
    warm.hint = Some(free.b);
    let lad = lad_box_from_free(m, s, a_max, b_max, free, scratch);
    warm.line = Some((lad.a, lad.b));
    // the first box: 2 % of the mean residual in a, and in b·mean(s) (about 5 % of the points)
    warm.radius = residual_box(0.02, &lad, s.iter(), n);
    lad
}

/// A trust box around `lad` of `frac` × its mean absolute residual in a, and the same in
/// b·mean(s), over the `n` points whose shapes are `s` (at least the radius floor).
fn residual_box<'a>(
    frac: f64,
    lad: &Lad,
    s: impl Iterator<Item = &'a f64>,
    n: usize,
) -> (f64, f64) {
    let floor = radius_floor(lad.a, lad.b);
    let ma = lad.sum_abs / n.max(1) as f64;
    let sm = s.sum::<f64>() / n.max(1) as f64;
    (
        (frac * ma).max(floor.0),
        (frac * ma / sm.max(1e-300)).max(floor.1),
    )
}

/// Which bound a factor of the box [0, max] is at: −1 at 0, +1 at the upper end, `None` inside.
fn bound_side(x: f64, max: f64) -> Option<f64> {
    if x == 0.0 {
        Some(-1.0)
    } else if x == max {
        Some(1.0)
    } else {
        None
    }
}

/// At a corner `(a, b)` of the box a ∈ [0, a_max], b ∈ [0, b_max], one pass: `Ok` with the L1
/// sum when the corner is the box problem's optimum, else `Err` with the face to look on next
/// (the one whose fixed factor's condition held), if any. With no residual exactly 0 the
/// gradient there is −Σ sign(r)·(1, s) = −(g0, g1), and a corner minimises the convex sum over
/// the box iff that gradient points into the box along both factors: g0 ≤ 0 at a = 0, g0 ≥ 0 at
/// a = a_max, and likewise g1 for b. A zero residual (a kink through the corner) is left to the
/// other solvers (`Err(None)`). `(a, b)` must be a corner.
fn corner_optimal(
    m: &[f64],
    s: &[f64],
    (a, b): (f64, f64),
    a_max: f64,
    b_max: f64,
) -> Result<Lad, Option<Face>> {
    let (Some(a_side), Some(b_side)) = (bound_side(a, a_max), bound_side(b, b_max)) else {
        return Err(None);
    };
    let (mut sum_abs, mut g0, mut g1) = (0.0, 0.0, 0.0);
    for (mi, si) in m.iter().zip(s) {
        let r = mi - a - b * si;
        sum_abs += r.abs();
        if add_sign(r, *si, &mut g0, &mut g1) {
            return Err(None);
        }
    }
    match (a_side * g0 >= 0.0, b_side * g1 >= 0.0) {
        (true, true) => Ok(Lad {
            a,
            b,
            sum_abs,
            pivot: 0,
        }),
        (true, false) => Err(Some(Face::of_a(a_side))),
        (false, true) => Err(Some(Face::of_b(b_side))),
        (false, false) => Err(None),
    }
}

/// The optimality condition of the box problem at a point of `face` (not a corner) whose one
/// zero residual has shape `sk`, given (q0, q1) = Σ sign(e)·(1, s) over the other points:
/// a subgradient g = −(q0, q1) − λ·(1, sk), λ ∈ [−1, 1], whose component along the face is 0 and
/// whose other component does not point out of the box (g_a ≥ 0 at a = 0, ≤ 0 at a_max, …).
fn face_optimal(face: Face, q0: f64, q1: f64, sk: f64) -> bool {
    let tol = 1.0 + 1e-12;
    match face {
        Face::ALo | Face::AHi => {
            if sk <= 0.0 {
                return false;
            }
            let lambda = -q1 / sk;
            let ga = -q0 - lambda;
            lambda.abs() <= tol
                && if face == Face::ALo {
                    ga >= 0.0
                } else {
                    ga <= 0.0
                }
        }
        Face::BLo | Face::BHi => {
            let lambda = -q0;
            let gb = -q1 - lambda * sk;
            lambda.abs() <= tol
                && if face == Face::BLo {
                    gb >= 0.0
                } else {
                    gb <= 0.0
                }
        }
    }
}

/// The box optimum when it lies on `face` or at one of its ends, over all the points: one
/// weighted median and one pass, where the descent takes a few of each and the face solve after
/// it one more. `None` when the optimality condition fails there (the optimum left the face).
/// Metals and black materials keep a = 0 while the slope moves beyond any trust box, and a
/// specular factor at its upper bound (nickel's) turns faces into corners and back.
fn face_full(
    m: &[f64],
    s: &[f64],
    face: Face,
    a_max: f64,
    b_max: f64,
    items: &mut Vec<Item>,
) -> Option<Lad> {
    let a_face = matches!(face, Face::ALo | Face::AHi);
    // the free factor on the face: a weighted median of the residuals of the fixed one
    let (a, b, k) = if a_face {
        let a = if face == Face::ALo { 0.0 } else { a_max };
        let (b, k) = factor_median(m, s, a, items)?;
        (a, b, k as usize)
    } else {
        let b = if face == Face::BLo { 0.0 } else { b_max };
        items.clear();
        items.extend(m.iter().zip(s).enumerate().map(|(k, (mi, si))| Item {
            v: mi - b * si,
            w: 1.0,
            k: k as u32,
        }));
        let (a, k) = weighted_median(items)?;
        (a, b, k as usize)
    };
    // past an end of the face the 1-D optimum is that end (convexity): a corner
    let (free, max) = if a_face { (b, b_max) } else { (a, a_max) };
    if free <= 0.0 || free >= max {
        let end = free.clamp(0.0, max);
        let corner = if a_face { (a, end) } else { (end, b) };
        let lad = corner_optimal(m, s, corner, a_max, b_max).ok();
        #[cfg(test)]
        if lad.is_some() {
            BOUNDARY_SOLVES.with(|c| c.set(c.get() + 1));
        }
        return lad;
    }
    // the point k the median landed on has residual 0 (up to round-off): its sign is free, the
    // others' are summed
    let (mut sum_abs, mut q0, mut q1) = (0.0, 0.0, 0.0);
    for (i, (mi, si)) in m.iter().zip(s).enumerate() {
        let e = mi - a - b * si;
        sum_abs += e.abs();
        if i != k && add_sign(e, *si, &mut q0, &mut q1) {
            return None;
        }
    }
    let optimal = face_optimal(face, q0, q1, s[k]);
    #[cfg(test)]
    if optimal {
        BOUNDARY_SOLVES.with(|c| c.set(c.get() + 1));
    }
    optimal.then_some(Lad {
        a,
        b,
        sum_abs,
        pivot: k as u32,
    })
}

/// A band solve's result becomes the warm start of the next: the next box is twice this
/// solve's move from `reference`, shrinking by half at most per solve from `radius`.
fn settle(
    warm: &mut Warm,
    lad: Lad,
    pins: Option<(u32, u32)>,
    reference: (f64, f64),
    radius: (f64, f64),
) {
    let floor = radius_floor(lad.a, lad.b);
    warm.radius = (
        (2.0 * (lad.a - reference.0).abs())
            .max(0.5 * radius.0)
            .max(floor.0),
        (2.0 * (lad.b - reference.1).abs())
            .max(0.5 * radius.1)
            .max(floor.1),
    );
    warm.line = Some((lad.a, lad.b));
    if let Some(p) = pins {
        warm.pins = Some(p);
    }
    warm.hint = Some(lad.b);
}

/// A cold start's first box around the every-8th-point solution, as a fraction of that
/// solution's mean absolute residual: with 0.05 and with 0.3 the band solve succeeded on 83 %
/// and 84 % of the cold starts of the 20 NBRDF materials (measured before the face solve came
/// first, so those on a face counted as misses); 0.1 lies between.
const COLD_BOX: f64 = 0.1;

/// Fewest points for which [`lad_box_warm`] tries a reference from every 8th point.
const SUB_MIN: usize = 2048;

/// [`lad_box_warm`]'s every-8th-point reference and cold start.
const SUB_STEP: usize = 8;

/// The unconstrained optimum on every [`SUB_STEP`]-th point, with its other pin (indices into
/// the subsample: ×[`SUB_STEP`] in the data).
fn sub_line(m: &[f64], s: &[f64], hint: Option<f64>, scratch: &mut Vec<Item>) -> (Lad, u32) {
    SUB.with_borrow_mut(|(ms, ss)| {
        ms.clear();
        ss.clear();
        ms.extend(m.iter().step_by(SUB_STEP));
        ss.extend(s.iter().step_by(SUB_STEP));
        lad_line_from(ms, ss, None, hint, scratch)
    })
}

thread_local! {
    /// [`lad_box_warm`]'s every-8th-point buffers, one pair per thread.
    static SUB: std::cell::RefCell<(Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

#[cfg(test)]
thread_local! {
    /// Solves [`lad_box_warm`] finished on a band (tests check the path is taken).
    static BAND_SOLVES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
    /// Solves finished by a corner check or a full-data face solve ([`corner_optimal`],
    /// [`face_full`]).
    static BOUNDARY_SOLVES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Up to four [`lad_band`] solves from `from`: after each miss the box is re-centred on the
/// reduced optimum (or, when the reduced problem is unbounded along a line, moved that way and
/// doubled along it; grown eightfold when it has no optimum at all), and with `shrink` narrowed
/// tenfold along the crowding factor, up to six times, when it held too many points. `None` when
/// none succeeded.
#[allow(clippy::too_many_arguments)]
fn band_walk(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    face: Option<Face>,
    from: (f64, f64),
    radius: (f64, f64),
    shrink: bool,
    scratch: &mut Vec<Item>,
) -> Option<(Lad, Option<(u32, u32)>)> {
    let ((mut a0, mut b0), (mut ra, mut rb)) = (from, radius);
    let (mut tries, mut shrinks) = (0, 0);
    while tries < 4 {
        let tb = TrustBox { a0, b0, ra, rb };
        match lad_band(m, s, tb, a_max, b_max, face, scratch) {
            BandOutcome::Solved(lad, pins) => return Some((lad, pins)),
            BandOutcome::Outside(Some((x, y))) => {
                // the true optimum is most likely near the reduced one
                a0 += x;
                b0 += y;
            }
            BandOutcome::Escape(x, y, along) => {
                // further that way, in a box larger that way
                a0 += x;
                b0 += y;
                match along {
                    Crowd::A => ra *= 2.0,
                    Crowd::B => rb *= 2.0,
                }
            }
            BandOutcome::Outside(None) => {
                ra *= 8.0;
                rb *= 8.0;
            }
            // a pass that stops at a quarter of the points is cheap: narrow the box tenfold
            // along the factor that let most of them in
            BandOutcome::Wide(crowd) if shrink && shrinks < 6 => {
                match crowd {
                    Crowd::A => ra *= 0.1,
                    Crowd::B => rb *= 0.1,
                }
                shrinks += 1;
                continue;
            }
            BandOutcome::Wide(_) => return None,
        }
        tries += 1;
    }
    None
}

/// Smallest trust box: a relative 1e-6 of the line's size (a box of zero width holds nothing).
fn radius_floor(a: f64, b: f64) -> (f64, f64) {
    let scale = a.abs() + b.abs();
    let f = if scale > 0.0 { 1e-6 * scale } else { 1e-12 };
    (f, f)
}

/// The points of a two-factor problem near a reference line (a0, b0), and what the others add.
/// A point whose residual r = m − a0 − b0·s satisfies |r| ≥ A + B·s keeps the sign of r for
/// every line (a0 + x, b0 + y) with |x| ≤ A and |y| ≤ B, so its term |r − x − y·s| equals
/// sign(r)·(r − x − y·s) in that box, and is at least that everywhere (|z| ≥ sign(r)·z).
#[derive(Debug, Default)]
struct Band {
    /// Residuals of the points kept (the first `len`; the buffer is as long as the data).
    r: Vec<f64>,
    /// Their shapes.
    s: Vec<f64>,
    /// Their indices in the data.
    k: Vec<u32>,
    /// Points kept.
    len: usize,
    /// Σ |r| over the points left out.
    out_abs: f64,
    /// Σ sign(r) over the points left out.
    g0: f64,
    /// Σ sign(r)·s over the points left out.
    g1: f64,
}

impl Band {
    /// Residuals of the points kept.
    fn r(&self) -> &[f64] {
        &self.r[..self.len]
    }

    /// Their shapes.
    fn s(&self) -> &[f64] {
        &self.s[..self.len]
    }

    /// Their indices in the data.
    fn k(&self) -> &[u32] {
        &self.k[..self.len]
    }
}

thread_local! {
    /// [`lad_band`]'s buffers, one per thread.
    static BAND: std::cell::RefCell<Band> = std::cell::RefCell::new(Band::default());
}

/// A trust box of the two factors: the reference line (a0, b0) and the half-widths `ra`, `rb`
/// around it.
#[derive(Debug, Clone, Copy)]
struct TrustBox {
    a0: f64,
    b0: f64,
    ra: f64,
    rb: f64,
}

/// What [`lad_band`] found.
enum BandOutcome {
    /// The exact optimum, with its two pins (data indices) when it is a vertex of the free
    /// problem.
    Solved(Lad, Option<(u32, u32)>),
    /// The optimum of the reduced problem (x, y from the reference line) is outside the trust
    /// box, or it has none.
    Outside(Option<(f64, f64)>),
    /// The reduced problem decreases without bound along a line; (x, y) is a point just outside
    /// the trust box that way, which is mostly along `Crowd`'s factor.
    Escape(f64, f64, Crowd),
    /// Too many points are near the line for the reduced problem to pay, most of them let in by
    /// the half-width of this factor.
    Wide(Crowd),
}

/// One of the two factors of the trust box.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Crowd {
    /// a (the offset, ρ/π).
    A,
    /// b (the slope, the specular factor).
    B,
}

/// Two-factor LAD in the box a ∈ [0, a_max], b ∈ [0, b_max], solved exactly on the points near
/// the line (a0, b0) (a [`Band`] for the [`TrustBox`] `tb`). The reduced objective
/// F(x, y) = Σ_band |r − x − y·s| + Σ_out sign(r)·(r − x − y·s) is convex, equal to the full one
/// in the trust box and below it everywhere; so a minimiser of F over the feasible set that lies
/// in the trust box minimises the full objective there too: f(z) ≥ F(z) ≥ F(x*) = f(x*). F is
/// minimised by the same descent and face rules as the full problem (Wesolowsky's pinned weighted
/// medians; the linear part is one more item at ±∞), on the band's points only.
fn lad_band(
    m: &[f64],
    s: &[f64],
    tb: TrustBox,
    a_max: f64,
    b_max: f64,
    face: Option<Face>,
    items: &mut Vec<Item>,
) -> BandOutcome {
    let TrustBox { a0, b0, ra, rb } = tb;
    BAND.with_borrow_mut(|band| {
        let n = m.len().min(s.len());
        if let Err(crowd) = band_pass(&m[..n], &s[..n], tb, band) {
            return BandOutcome::Wide(crowd);
        }
        if let Some(face) = face
            && let Some(out) = band_on_face(band, face, tb, a_max, b_max, items)
        {
            return out;
        }
        let (mut x, mut y, mut pins) = match band_line(band, ra, rb, items) {
            None => return BandOutcome::Outside(None),
            Some(BandLine::Escape { x, y }) => return BandOutcome::Escape(x, y, Crowd::B),
            Some(BandLine::Vertex { x, y, j, k }) => (x, y, Some((band.k()[j], band.k()[k]))),
        };
        let (mut a, mut b) = (a0 + x, b0 + y);
        if !(a >= 0.0 && b >= 0.0 && a <= a_max && b <= b_max) {
            // only the faces the free optimum violates can hold the constrained one (convexity);
            // on a face the fixed factor is exactly the bound
            pins = None;
            let mut best = (f64::INFINITY, x, y, a, b);
            for (violated, af) in [(a < 0.0, 0.0), (a > a_max, a_max)] {
                if violated {
                    let xf = af - a0;
                    let bf = (b0 + band_face_slope(band, xf, items)).clamp(0.0, b_max);
                    let f = band_value(band, xf, bf - b0);
                    if f < best.0 {
                        best = (f, xf, bf - b0, af, bf);
                    }
                }
            }
            for (violated, bf) in [(b < 0.0, 0.0), (b > b_max, b_max)] {
                if violated {
                    let yf = bf - b0;
                    let af = (a0 + band_face_offset(band, yf, items)).clamp(0.0, a_max);
                    let f = band_value(band, af - a0, yf);
                    if f < best.0 {
                        best = (f, af - a0, yf, af, bf);
                    }
                }
            }
            if !best.0.is_finite() {
                return BandOutcome::Outside(None);
            }
            (_, x, y, a, b) = best;
        }
        if !(x.abs() <= ra && y.abs() <= rb) {
            return BandOutcome::Outside(Some((x, y)));
        }
        let sum_abs = band.out_abs + band_value(band, x, y);
        BandOutcome::Solved(
            Lad {
                a,
                b,
                sum_abs,
                pivot: pins.map_or(0, |p| p.1),
            },
            pins,
        )
    })
}

/// Fill `band` with the points near the line (a0, b0); `Err` when more than a quarter of the
/// data is, naming the half-width that let most of them in.
///
/// Branch-free: a band point is a few percent of the data in no predictable order, so every
/// point is written at the band's end and the end moves on only for band points, and the left-out
/// sums add 0 for band points (exact: x + 0 = x for the nonnegative start and these sums). The
/// quarter is checked once a block, then the band cut back to its first quarter, so the result,
/// the crowd included, is what a point-by-point pass gives.
fn band_pass(m: &[f64], s: &[f64], tb: TrustBox, band: &mut Band) -> Result<(), Crowd> {
    const BLOCK: usize = 256;
    let TrustBox { a0, b0, ra, rb } = tb;
    let n = m.len().min(s.len());
    let cap = n / 4;
    // buffers as long as the data (grown once: they are never shortened)
    if band.r.len() < n {
        band.r.resize(n, 0.0);
        band.s.resize(n, 0.0);
        band.k.resize(n, 0);
    }
    let (mut out_abs, mut g0, mut g1) = (0.0, 0.0, 0.0);
    let mut len = 0usize;
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        for i in start..end {
            let (mi, si) = (m[i], s[i]);
            let r = mi - a0 - b0 * si;
            let out = r.abs() >= ra + rb * si;
            // |r| > 0 when out (ra > 0), so the sign is that of a nonzero number
            let sg = match (out, r > 0.0) {
                (false, _) => 0.0,
                (true, true) => 1.0,
                (true, false) => -1.0,
            };
            out_abs += if out { r.abs() } else { 0.0 };
            g0 += sg;
            g1 += sg * si;
            // len ≤ i < n: in bounds
            band.r[len] = r;
            band.s[len] = si;
            band.k[len] = i as u32;
            len += usize::from(!out);
        }
        if len > cap {
            // which half-width let most of the first quarter in
            let by_a = band.r[..cap].iter().filter(|r| r.abs() < ra).count();
            band.len = 0;
            return Err(if 2 * by_a >= cap { Crowd::A } else { Crowd::B });
        }
        start = end;
    }
    band.len = len;
    band.out_abs = out_abs;
    band.g0 = g0;
    band.g1 = g1;
    Ok(())
}

/// F(x, y) without the constant Σ_out |r|.
fn band_value(band: &Band, x: f64, y: f64) -> f64 {
    let near: f64 = band
        .r()
        .iter()
        .zip(band.s())
        .map(|(r, s)| (r - x - y * s).abs())
        .sum();
    near - band.g0 * x - band.g1 * y
}

/// The item at ±∞ standing for a linear term c·t of a weighted-median objective in t:
/// c·t = c·|t − (−∞)| + const for c > 0, and −c·|t − ∞| + const for c < 0.
fn linear_item(c: f64) -> Option<Item> {
    (c != 0.0).then(|| Item {
        v: if c > 0.0 {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        },
        w: c.abs(),
        k: u32::MAX,
    })
}

/// Where [`band_line`]'s descent ended.
enum BandLine {
    /// The minimiser (x, y) of F, a vertex through the band points `j` and `k`.
    Vertex { x: f64, y: f64, j: usize, k: usize },
    /// F decreases without bound along a line; (x, y) is just outside the trust box that way.
    Escape { x: f64, y: f64 },
}

/// The unconstrained minimiser of F by pinned descent on the band's points; `None` when the
/// slope is undetermined (every weight zero).
fn band_line(band: &Band, ra: f64, rb: f64, items: &mut Vec<Item>) -> Option<BandLine> {
    let (r, s) = (band.r(), band.s());
    let nb = r.len();
    // pin first through the point nearest the reference line
    let mut j = (0..nb).min_by(|&p, &q| r[p].abs().total_cmp(&r[q].abs()))?;
    let mut best: Option<(f64, f64, f64, usize, usize)> = None;
    for _ in 0..100 {
        let (rj, sj) = (r[j], s[j]);
        items.clear();
        items.extend((0..nb).filter(|&i| s[i] != sj).map(|i| Item {
            v: (r[i] - rj) / (s[i] - sj),
            w: (s[i] - sj).abs(),
            k: i as u32,
        }));
        // along the line through point j, x = r_j − y·s_j: the left-out points add
        // −g0·x − g1·y = (g0·s_j − g1)·y + const
        items.extend(linear_item(band.g0 * sj - band.g1));
        let (y, k) = weighted_median(items)?;
        if k == u32::MAX {
            // F decreases without bound along this line: a point just outside the trust box that
            // way, from which the caller looks again
            let ye = if y > 0.0 { 2.0 * rb } else { -2.0 * rb };
            let xe = (rj - ye * sj).clamp(-2.0 * ra, 2.0 * ra);
            return Some(BandLine::Escape { x: xe, y: ye });
        }
        let k = k as usize;
        let x = rj - y * sj;
        // F and the subgradient condition at the vertex (j, k), as in [`l1_and_optimal`], with
        // the left-out points counted by their fixed signs
        let (mut f, mut q0, mut q1, mut ties) = (0.0, band.g0, band.g1, false);
        for i in 0..nb {
            let e = r[i] - x - y * s[i];
            f += e.abs();
            if i != j && i != k {
                ties |= add_sign(e, s[i], &mut q0, &mut q1);
            }
        }
        f -= band.g0 * x + band.g1 * y;
        if best.is_some_and(|b| f >= b.0) {
            break;
        }
        best = Some((f, x, y, j, k));
        if !ties && pins_optimal(q0, q1, s[j], s[k]) {
            break;
        }
        j = k;
    }
    best.map(|(_, x, y, j, k)| BandLine::Vertex { x, y, j, k })
}

/// The y minimising F(xf, y): a weighted median of (r − xf)/s (weights s, over s > 0) with the
/// left-out points' −g1·y; ±∞ when F decreases without bound that way.
fn band_face_slope(band: &Band, xf: f64, items: &mut Vec<Item>) -> f64 {
    band_face_slope_at(band, xf, items).map_or(0.0, |(y, _)| y)
}

/// [`band_face_slope`] with the band index of the item it lands on (`u32::MAX` for ±∞).
fn band_face_slope_at(band: &Band, xf: f64, items: &mut Vec<Item>) -> Option<(f64, u32)> {
    band_face_median(
        band,
        -band.g1,
        |r, s| (s > 0.0).then(|| ((r - xf) / s, s)),
        items,
    )
}

/// The weighted median of one item per band point (`item` maps (r, s) to a value and weight, or
/// skips the point) with the linear term c·t, and the band index of the item it lands on.
fn band_face_median(
    band: &Band,
    c: f64,
    item: impl Fn(f64, f64) -> Option<(f64, f64)>,
    items: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    items.clear();
    items.extend(
        band.r()
            .iter()
            .zip(band.s())
            .enumerate()
            .filter_map(|(i, (r, s))| item(*r, *s).map(|(v, w)| Item { v, w, k: i as u32 })),
    );
    items.extend(linear_item(c));
    weighted_median(items)
}

/// The x minimising F(x, yf): the median of r − yf·s with the left-out points' −g0·x.
fn band_face_offset(band: &Band, yf: f64, items: &mut Vec<Item>) -> f64 {
    band_face_offset_at(band, yf, items).map_or(0.0, |(x, _)| x)
}

/// [`band_face_offset`] with the band index of the item it lands on (`u32::MAX` for ±∞).
fn band_face_offset_at(band: &Band, yf: f64, items: &mut Vec<Item>) -> Option<(f64, u32)> {
    band_face_median(band, -band.g0, |r, s| Some((r - yf * s, 1.0)), items)
}

/// A face of the box a ∈ [0, a_max], b ∈ [0, b_max] that an optimum lies on (not a corner).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Face {
    /// a = 0.
    ALo,
    /// a = a_max.
    AHi,
    /// b = 0.
    BLo,
    /// b = b_max.
    BHi,
}

impl Face {
    /// The face a = 0 (`side` −1) or a = a_max (+1), as [`bound_side`] names the side.
    fn of_a(side: f64) -> Face {
        if side < 0.0 { Face::ALo } else { Face::AHi }
    }

    /// The face b = 0 (`side` −1) or b = b_max (+1).
    fn of_b(side: f64) -> Face {
        if side < 0.0 { Face::BLo } else { Face::BHi }
    }

    /// The face a line (a, b) lies on, if exactly one of its factors is at a bound.
    fn of((a, b): (f64, f64), a_max: f64, b_max: f64) -> Option<Face> {
        let fa = bound_side(a, a_max).map(Face::of_a);
        let fb = bound_side(b, b_max).map(Face::of_b);
        match (fa, fb) {
            (Some(f), None) | (None, Some(f)) => Some(f),
            _ => None,
        }
    }
}

/// The optimum on `face` of the reduced problem, when it is also the constrained optimum (the
/// optimality condition of the box problem holds there: a subgradient of F whose component along
/// the face is 0 and whose other component points into the box) and lies in the trust box;
/// `None` when that cannot be shown, so the caller solves the free problem first.
fn band_on_face(
    band: &Band,
    face: Face,
    tb: TrustBox,
    a_max: f64,
    b_max: f64,
    items: &mut Vec<Item>,
) -> Option<BandOutcome> {
    let TrustBox { a0, b0, ra, rb } = tb;
    let (r, s) = (band.r(), band.s());
    let a_face = matches!(face, Face::ALo | Face::AHi);
    // the face point and the band index of the zero residual the 1-D median put there
    let (a, b, k) = if a_face {
        let a = if face == Face::ALo { 0.0 } else { a_max };
        let (y, k) = band_face_slope_at(band, a - a0, items)?;
        if k == u32::MAX {
            // unbounded along the face within the band: look again further that way
            return Some(BandOutcome::Escape(a - a0, 2.0 * rb.copysign(y), Crowd::B));
        }
        let b = b0 + y;
        if !(b > 0.0 && b < b_max) {
            return None;
        }
        (a, b, k as usize)
    } else {
        let b = if face == Face::BLo { 0.0 } else { b_max };
        let (x, k) = band_face_offset_at(band, b - b0, items)?;
        if k == u32::MAX {
            return Some(BandOutcome::Escape(2.0 * ra.copysign(x), b - b0, Crowd::A));
        }
        let a = a0 + x;
        if !(a > 0.0 && a < a_max) {
            return None;
        }
        (a, b, k as usize)
    };
    let (x, y) = (a - a0, b - b0);
    if !(x.abs() <= ra && y.abs() <= rb) {
        return Some(BandOutcome::Outside(Some((x, y))));
    }
    // Σ sign(e)·(1, s) over nonzero residuals, the left-out points by their fixed signs
    let (mut near, mut q0, mut q1) = (0.0, band.g0, band.g1);
    for i in 0..r.len() {
        let e = r[i] - x - y * s[i];
        near += e.abs();
        if i != k && add_sign(e, s[i], &mut q0, &mut q1) {
            return None;
        }
    }
    let ok = face_optimal(face, q0, q1, s[k]);
    ok.then(|| {
        BandOutcome::Solved(
            Lad {
                a,
                b,
                sum_abs: band.out_abs + near - band.g0 * x - band.g1 * y,
                pivot: band.k()[k],
            },
            None,
        )
    })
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
fn lad_line_from(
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
            scratch.clear();
            scratch.extend(m.iter().enumerate().map(|(k, v)| Item {
                v: *v,
                w: 1.0,
                k: k as u32,
            }));
            weighted_median(scratch).map_or(0, |(_, k)| k)
        }
    };
    let mut best: Option<(Lad, u32)> = None;
    for _ in 0..100 {
        let (mj, sj) = (m[pivot as usize], s[pivot as usize]);
        let Some((b, next)) = slope_median(m, s, pivot as usize, hint, scratch) else {
            // every s equal: the slope is undetermined; b = 0, a = median
            let a = {
                scratch.clear();
                scratch.extend(m.iter().enumerate().map(|(k, v)| Item {
                    v: *v,
                    w: 1.0,
                    k: k as u32,
                }));
                weighted_median(scratch).map_or(0.0, |(a, _)| a)
            };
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

/// Two-factor LAD with a ≥ 0 and b ≥ 0 (the box without upper ends).
#[cfg(test)]
pub(crate) fn lad_nonneg(m: &[f64], s: &[f64], start: Option<u32>, scratch: &mut Vec<Item>) -> Lad {
    lad_box(m, s, f64::INFINITY, f64::INFINITY, start, None, scratch)
}

/// Two-factor LAD in the box a ∈ [0, a_max], b ∈ [0, b_max] (s ≥ 0 expected). Exact: when the
/// unconstrained optimum lies outside the box, the constrained one lies on its boundary
/// (convexity), and on each edge the one-factor optimum is the clamped (weighted) median.
pub(crate) fn lad_box(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    start: Option<u32>,
    hint: Option<f64>,
    scratch: &mut Vec<Item>,
) -> Lad {
    let free = lad_line(m, s, start, hint, scratch);
    lad_box_from_free(m, s, a_max, b_max, free, scratch)
}

/// The box solution given the unconstrained one.
fn lad_box_from_free(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    free: Lad,
    scratch: &mut Vec<Item>,
) -> Lad {
    if free.a >= 0.0 && free.b >= 0.0 && free.a <= a_max && free.b <= b_max {
        return free;
    }
    let mut best = Lad {
        a: 0.0,
        b: 0.0,
        sum_abs: f64::INFINITY,
        pivot: free.pivot,
    };
    let mut consider = |a: f64, b: f64, scratch_sum: f64| {
        if scratch_sum < best.sum_abs {
            best.a = a;
            best.b = b;
            best.sum_abs = scratch_sum;
        }
    };
    // only the faces the free optimum violates can hold the constrained one: from the
    // constrained optimum x*, the segment towards the free optimum must leave the box at once
    let mut r = Vec::with_capacity(m.len());
    let a_faces = [(free.a < 0.0, 0.0), (free.a > a_max, a_max)];
    for (violated, a) in a_faces {
        if violated {
            r.clear();
            r.extend(m.iter().map(|v| v - a));
            let b = factor_nonneg(&r, s, scratch).min(b_max);
            consider(a, b, l1(m, s, a, b));
        }
    }
    let b_faces = [(free.b < 0.0, 0.0), (free.b > b_max, b_max)];
    for (violated, b) in b_faces {
        if violated {
            r.clear();
            r.extend(m.iter().zip(s).map(|(v, s)| v - b * s));
            let a = offset_nonneg(&r, scratch).min(a_max);
            consider(a, b, l1(m, s, a, b));
        }
    }
    best
}

/// Σ|r − b s| as a function of b in O(log N) per evaluation, for searches over one factor with
/// everything else fixed (the paper preset's green and blue channels). Exact up to round-off:
/// Σ_{s=0}|r| + Σ_{t<b} s(b − t) + Σ_{t≥b} s(t − b), with t = r/s sorted and prefix sums.
pub(crate) struct SortedL1 {
    t: Vec<f64>,
    cum_w: Vec<f64>,
    cum_wt: Vec<f64>,
    zero_part: f64,
}

impl SortedL1 {
    /// Build from residuals r and shape s (s ≥ 0).
    pub(crate) fn new(r: &[f64], s: &[f64]) -> Self {
        let mut zero_part = 0.0;
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(r.len());
        for (r, s) in r.iter().zip(s) {
            if *s > 0.0 {
                pts.push((r / s, *s));
            } else {
                zero_part += r.abs();
            }
        }
        pts.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut cum_w = Vec::with_capacity(pts.len() + 1);
        let mut cum_wt = Vec::with_capacity(pts.len() + 1);
        let (mut w, mut wt) = (0.0, 0.0);
        cum_w.push(0.0);
        cum_wt.push(0.0);
        for (t, s) in &pts {
            w += s;
            wt += s * t;
            cum_w.push(w);
            cum_wt.push(wt);
        }
        SortedL1 {
            t: pts.into_iter().map(|p| p.0).collect(),
            cum_w,
            cum_wt,
            zero_part,
        }
    }

    /// Σ|r − b s|.
    pub(crate) fn eval(&self, b: f64) -> f64 {
        let j = self.t.partition_point(|t| *t < b);
        let n = self.t.len();
        let (wl, wtl) = (self.cum_w[j], self.cum_wt[j]);
        let (wr, wtr) = (self.cum_w[n] - wl, self.cum_wt[n] - wtl);
        (self.zero_part + (b * wl - wtl) + (wtr - b * wr)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::rng::{Purpose, StreamKey};

    fn data(n: usize, seed: u64, neg: bool) -> (Vec<f64>, Vec<f64>) {
        let mut r = StreamKey {
            seed,
            model: 9,
            channel: 0,
        }
        .stream(0, Purpose::Init, 0);
        let s: Vec<f64> = (0..n)
            .map(|_| {
                let u = r.uniform();
                if u < 0.2 { 0.0 } else { u * u * 5.0 }
            })
            .collect();
        let m: Vec<f64> = s
            .iter()
            .map(|s| {
                let noise = (r.uniform() - 0.5) * 0.4;
                let a = if neg { -0.3 } else { 0.05 };
                a + 0.7 * s + noise * (1.0 + s)
            })
            .collect();
        (m, s)
    }

    fn brute_line(m: &[f64], s: &[f64]) -> f64 {
        // the optimum interpolates two points with distinct s (or is the b = 0 median line)
        let mut best = f64::INFINITY;
        for j in 0..m.len() {
            for k in j + 1..m.len() {
                if s[j] != s[k] {
                    let b = (m[k] - m[j]) / (s[k] - s[j]);
                    best = best.min(l1(m, s, m[j] - b * s[j], b));
                }
            }
        }
        best
    }

    #[test]
    fn weighted_median_matches_brute_force() {
        for seed in 0..50 {
            let (m, s) = data(61 + seed as usize, seed, false);
            let mut items: Vec<Item> = m
                .iter()
                .zip(&s)
                .enumerate()
                .map(|(k, (v, w))| Item {
                    v: *v,
                    w: *w,
                    k: k as u32,
                })
                .collect();
            let (x, k) = weighted_median(&mut items).unwrap_or((f64::NAN, 0));
            assert_eq!(m[k as usize], x);
            let cost = |x: f64| {
                m.iter()
                    .zip(&s)
                    .map(|(v, w)| w * (v - x).abs())
                    .sum::<f64>()
            };
            let brute = m.iter().map(|&v| cost(v)).fold(f64::INFINITY, f64::min);
            assert!(cost(x) <= brute * (1.0 + 1e-12) + 1e-15, "seed {seed}");
        }
        assert!(weighted_median(&mut []).is_none());
    }

    #[test]
    fn two_factor_lad_is_exact_against_brute_force() {
        for seed in 0..30 {
            let (m, s) = data(80 + seed as usize, 100 + seed, true);
            let mut sc = Vec::new();
            let fit = lad_line(&m, &s, None, None, &mut sc);
            let brute = brute_line(&m, &s);
            assert!(
                fit.sum_abs <= brute * (1.0 + 1e-12),
                "seed {seed}: {} vs {brute}",
                fit.sum_abs
            );
            // warm starts from any pin reach the same optimum
            let warm = lad_line(
                &m,
                &s,
                Some(seed as u32),
                Some(0.5 + seed as f64 * 0.01),
                &mut sc,
            );
            assert!((warm.sum_abs - fit.sum_abs).abs() <= 1e-12 * brute);
        }
    }

    #[test]
    fn the_optimality_check_agrees_with_brute_force_over_all_vertices() {
        for seed in 0..10 {
            let (m, s) = data(40, 400 + seed, seed % 2 == 0);
            let brute = brute_line(&m, &s);
            let mut n_opt = 0;
            for j in 0..m.len() {
                for k in 0..m.len() {
                    if j == k || s[j] == s[k] {
                        continue;
                    }
                    let b = (m[k] - m[j]) / (s[k] - s[j]);
                    let a = m[j] - b * s[j];
                    let (sum, optimal) = l1_and_optimal(&m, &s, a, b, j, k);
                    assert_eq!(sum.to_bits(), l1(&m, &s, a, b).to_bits());
                    if optimal {
                        n_opt += 1;
                        assert!(sum <= brute * (1.0 + 1e-12), "seed {seed}: ({j}, {k})");
                    }
                }
            }
            // the optimal vertex (both orders of its two pins) is recognised
            assert!(n_opt >= 2, "seed {seed}: {n_opt}");
        }
    }

    #[test]
    fn nonnegative_lad_is_exact_against_a_grid_search() {
        for seed in 0..20 {
            let (m, s) = data(70, 200 + seed, seed % 2 == 0);
            let mut sc = Vec::new();
            let fit = lad_nonneg(&m, &s, None, &mut sc);
            assert!(fit.a >= 0.0 && fit.b >= 0.0);
            assert!((l1(&m, &s, fit.a, fit.b) - fit.sum_abs).abs() < 1e-12);
            // brute force over the feasible vertices: lines through two points, and the two
            // boundary one-factor problems solved by checking every breakpoint
            let mut best = f64::INFINITY;
            for j in 0..m.len() {
                for k in j + 1..m.len() {
                    if s[j] != s[k] {
                        let b = (m[k] - m[j]) / (s[k] - s[j]);
                        let a = m[j] - b * s[j];
                        if a >= 0.0 && b >= 0.0 {
                            best = best.min(l1(&m, &s, a, b));
                        }
                    }
                }
                best = best.min(l1(&m, &s, m[j].max(0.0), 0.0));
                if s[j] > 0.0 {
                    best = best.min(l1(&m, &s, 0.0, (m[j] / s[j]).max(0.0)));
                }
            }
            best = best.min(l1(&m, &s, 0.0, 0.0));
            assert!(
                fit.sum_abs <= best * (1.0 + 1e-12),
                "seed {seed}: {} vs {best}",
                fit.sum_abs
            );
        }
    }

    #[test]
    fn box_lad_is_exact_against_a_grid_search() {
        for seed in 0..20 {
            let (m, s) = data(60, 300 + seed, seed % 2 == 0);
            let mut sc = Vec::new();
            let (amax, bmax) = (0.04, 0.5);
            let fit = lad_box(&m, &s, amax, bmax, None, None, &mut sc);
            assert!((0.0..=amax).contains(&fit.a) && (0.0..=bmax).contains(&fit.b));
            // dense grid plus every breakpoint line: nothing feasible is better
            let mut best = f64::INFINITY;
            for ia in 0..=200 {
                for ib in 0..=200 {
                    let (a, b) = (amax * ia as f64 / 200.0, bmax * ib as f64 / 200.0);
                    best = best.min(l1(&m, &s, a, b));
                }
            }
            for j in 0..m.len() {
                for k in j + 1..m.len() {
                    if s[j] != s[k] {
                        let b = (m[k] - m[j]) / (s[k] - s[j]);
                        let a = m[j] - b * s[j];
                        if (0.0..=amax).contains(&a) && (0.0..=bmax).contains(&b) {
                            best = best.min(l1(&m, &s, a, b));
                        }
                    }
                }
            }
            assert!(
                fit.sum_abs <= best * (1.0 + 1e-12),
                "seed {seed}: {} vs {best}",
                fit.sum_abs
            );
        }
    }

    /// One warm solve of a sequence, checked against the full solver (sums to 1e-12 relative);
    /// the reported sum must be that of the reported factors, which must be feasible.
    fn warm_step(
        m: &[f64],
        s: &[f64],
        (a_max, b_max): (f64, f64),
        warm: &mut Warm,
        sc: &mut Vec<Item>,
        (seed, t): (u64, i32),
    ) -> Lad {
        let got = lad_box_warm(m, s, a_max, b_max, warm, sc);
        let want = lad_box(m, s, a_max, b_max, None, None, sc);
        let tol = 1e-12 * want.sum_abs;
        assert!(
            (got.sum_abs - want.sum_abs).abs() <= tol,
            "seed {seed} step {t}: {} vs {}",
            got.sum_abs,
            want.sum_abs
        );
        assert!((l1(m, s, got.a, got.b) - got.sum_abs).abs() <= tol);
        assert!((0.0..=a_max).contains(&got.a) && (0.0..=b_max).contains(&got.b));
        got
    }

    #[test]
    fn warm_band_solves_match_the_full_solver_along_a_search() {
        // a local search's sequence of nearby problems: the shape's scale and spread drift, as
        // a Nelder–Mead polish moves σ; free optima, optima on the a = 0 face (neg) and on the
        // upper faces of a small box, on sets large enough for the every-8th-point reference
        let before = BAND_SOLVES.with(|c| c.get());
        let mut solves = 0;
        for (seed, neg, a_max, b_max) in [
            (1, false, f64::INFINITY, f64::INFINITY),
            (2, true, f64::INFINITY, f64::INFINITY),
            (3, false, 0.03, 0.69),
            (4, true, f64::INFINITY, 0.5),
        ] {
            let (m, s0) = data(4000 + seed as usize, 500 + seed, neg);
            let mut warm = Warm::default();
            let mut sc = Vec::new();
            for t in 0..40 {
                // steps of varying size, back and forth, like reflections and contractions
                let u = 0.02 * ((t as f64 * 0.7).sin() + 0.3 * (t as f64 * 2.3).cos());
                let s: Vec<f64> = s0.iter().map(|x| x * (1.0 + u) + u * x * x * 0.1).collect();
                warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
                solves += 1;
            }
        }
        let banded = BAND_SOLVES.with(|c| c.get()) - before;
        // (74 of 160 when written: the exact fallback must not be the only path tested)
        assert!(
            4 * banded >= solves,
            "{banded} of {solves} solves on a band"
        );
    }

    #[test]
    fn a_guessed_reference_is_used_once_and_the_solve_stays_exact() {
        // the solve after a jump of the shape's scale, from the state of the problem before it
        // with a guess of the new optimum: near it (most such solves end on the band at the
        // first box) and far off it (the result must be exact all the same)
        let (mut solves, mut banded) = (0, 0);
        for (seed, neg, off) in [(11, false, 1e-3), (12, true, 1e-3), (13, false, 0.5)] {
            let (m, s0) = data(6000, 700 + seed, neg);
            let mut sc = Vec::new();
            let (a_max, b_max) = (f64::INFINITY, f64::INFINITY);
            for t in 0..6 {
                let mut warm = Warm::default();
                warm_step(&m, &s0, (a_max, b_max), &mut warm, &mut sc, (seed, -1));
                let u = 0.05 * (t as f64 + 1.0);
                let s: Vec<f64> = s0.iter().map(|x| x * (1.0 + u) + u * x * x * 0.1).collect();
                let want = lad_box(&m, &s, a_max, b_max, None, None, &mut sc);
                warm.guess = Some((want.a * (1.0 + off), want.b * (1.0 - off)));
                let before = BAND_SOLVES.with(|c| c.get());
                warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
                banded += BAND_SOLVES.with(|c| c.get()) - before;
                assert!(warm.guess.is_none(), "a solve consumes its guess");
                solves += 1;
            }
        }
        // (18 of 18 when written)
        assert!(
            3 * banded >= 2 * solves,
            "{banded} of {solves} guessed solves on a band"
        );
    }

    #[test]
    fn cold_starts_solve_on_the_band_around_the_every_8th_point_solution() {
        // the first solve of a sequence: free optima, optima on the a = 0 face (neg) and in a
        // small box, each checked against the full solver; most must be finished by the band
        // or face solve around the subsample's line (the descent is only the fallback)
        let count = || BAND_SOLVES.with(|c| c.get()) + BOUNDARY_SOLVES.with(|c| c.get());
        let before = count();
        let mut solves = 0;
        for seed in 0..24u64 {
            let neg = seed % 2 == 1;
            let (a_max, b_max) = match seed % 3 {
                0 => (f64::INFINITY, f64::INFINITY),
                1 => (f64::INFINITY, 0.69),
                _ => (0.03, f64::INFINITY),
            };
            let (m, s) = data(SUB_MIN + 500 * seed as usize, 900 + seed, neg);
            let mut warm = Warm::default();
            let mut sc = Vec::new();
            warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, 0));
            solves += 1;
        }
        // (21 of 24 when written; without the face solve, 12: those on the face a = 0 fell back)
        let banded = count() - before;
        assert!(
            4 * banded >= 3 * solves,
            "{banded} of {solves} cold starts on a band or face"
        );
    }

    #[test]
    fn warm_solves_follow_an_optimum_between_a_face_and_a_corner() {
        // a = 0 binds (the data's offset is negative) and b_max is set at the face optimum of the
        // undrifted data, so as the shape's scale drifts the optimum moves from the face a = 0
        // to the corner (0, b_max) and back, as nickel's does; and likewise on the upper face
        // of a, where a_max cuts the free offset
        let before = BOUNDARY_SOLVES.with(|c| c.get());
        let mut solves = 0;
        for (seed, neg) in [(6, true), (7, false)] {
            let (m, s0) = data(5000, 600 + seed, neg);
            let mut sc = Vec::new();
            let (a_max, b_max) = if neg {
                (
                    f64::INFINITY,
                    lad_box(&m, &s0, f64::INFINITY, f64::INFINITY, None, None, &mut sc).b,
                )
            } else {
                let free = lad_box(&m, &s0, f64::INFINITY, f64::INFINITY, None, None, &mut sc);
                let a_max = 0.5 * free.a;
                (
                    a_max,
                    lad_box(&m, &s0, a_max, f64::INFINITY, None, None, &mut sc).b,
                )
            };
            let mut warm = Warm::default();
            let (mut corners, mut faces) = (0, 0);
            for t in 0..40 {
                let u = 0.03 * (t as f64 * 0.9).sin();
                let s: Vec<f64> = s0.iter().map(|x| x * (1.0 + u)).collect();
                let got = warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
                if got.b == b_max {
                    corners += 1;
                } else {
                    faces += 1;
                }
                solves += 1;
            }
            // the sequence does cross between the corner and the face
            assert!(
                corners >= 5 && faces >= 5,
                "seed {seed}: {corners} corners, {faces} on the face"
            );
        }
        let boundary = BOUNDARY_SOLVES.with(|c| c.get()) - before;
        assert!(
            4 * boundary >= solves,
            "{boundary} of {solves} solves by the corner check or the face solve"
        );
    }

    #[test]
    fn one_factor_and_sorted_evaluator_agree_with_direct_sums() {
        let (m, s) = data(500, 7, false);
        let mut sc = Vec::new();
        let b = factor_nonneg(&m, &s, &mut sc);
        let direct = |b: f64| l1(&m, &s, 0.0, b);
        for db in [-1e-3, 1e-3, -0.1, 0.1] {
            assert!(direct(b) <= direct((b + db).max(0.0)) + 1e-12);
        }
        let sorted = SortedL1::new(&m, &s);
        for x in [0.0, 0.3, b, 1.7, 10.0] {
            assert!((sorted.eval(x) - direct(x)).abs() < 1e-10 * direct(x).max(1.0));
        }
    }
}
