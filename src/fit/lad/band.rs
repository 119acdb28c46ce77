//! The band solve: for a problem near one already solved, the points whose residual keeps its
//! sign throughout a trust box of the factors contribute a linear term there (and a lower bound
//! of it everywhere), so the exact problem on the band's few remaining points has the same
//! optimum whenever that optimum lies in the box. One pass over the data selects the band;
//! the reduced descent then runs on a few hundred points instead of all of them.
//!
//! Owns: the trust box, the band pass, the reduced descent and face solves, and the walk that
//! re-centres, moves or narrows a box that missed. Must not touch: the warm-start state
//! (`warm.rs`), the full-data solvers.

use super::Lad;
use super::boxed::{Face, face_optimal};
use super::descent::{add_sign, pins_optimal};
use super::median::{Item, weighted_median};

/// Up to four [`lad_band`] solves from `from`: after each miss the box is re-centred on the
/// reduced optimum (or, when the reduced problem is unbounded along a line, moved that way and
/// doubled along it; grown eightfold when it has no optimum at all), and with `shrink` narrowed
/// tenfold along the crowding factor, up to six times, when it held too many points. `None` when
/// none succeeded.
#[allow(clippy::too_many_arguments)]
pub(super) fn band_walk(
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
pub(super) fn radius_floor(a: f64, b: f64) -> (f64, f64) {
    let scale = a.abs() + b.abs();
    let f = if scale > 0.0 { 1e-6 * scale } else { 1e-12 };
    (f, f)
}

/// The points of a two-factor problem near a reference line (a0, b0), and what the others add.
/// A point whose residual r = m − a0 − b0·s satisfies |r| ≥ A + B·s keeps the sign of r for
/// every line (a0 + x, b0 + y) with |x| ≤ A and |y| ≤ B, so its term |r − x − y·s| equals
/// sign(r)·(r − x − y·s) in that box, and is at least that everywhere (|z| ≥ sign(r)·z).
#[derive(Debug, Default)]
pub(super) struct Band {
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
pub(super) struct TrustBox {
    a0: f64,
    b0: f64,
    ra: f64,
    rb: f64,
}

/// What [`lad_band`] found.
pub(super) enum BandOutcome {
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
pub(super) enum Crowd {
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
pub(super) fn lad_band(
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
pub(super) fn band_pass(m: &[f64], s: &[f64], tb: TrustBox, band: &mut Band) -> Result<(), Crowd> {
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
pub(super) fn band_value(band: &Band, x: f64, y: f64) -> f64 {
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
pub(super) fn linear_item(c: f64) -> Option<Item> {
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
pub(super) enum BandLine {
    /// The minimiser (x, y) of F, a vertex through the band points `j` and `k`.
    Vertex { x: f64, y: f64, j: usize, k: usize },
    /// F decreases without bound along a line; (x, y) is just outside the trust box that way.
    Escape { x: f64, y: f64 },
}

/// The unconstrained minimiser of F by pinned descent on the band's points; `None` when the
/// slope is undetermined (every weight zero).
pub(super) fn band_line(band: &Band, ra: f64, rb: f64, items: &mut Vec<Item>) -> Option<BandLine> {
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
pub(super) fn band_face_slope(band: &Band, xf: f64, items: &mut Vec<Item>) -> f64 {
    band_face_slope_at(band, xf, items).map_or(0.0, |(y, _)| y)
}

/// [`band_face_slope`] with the band index of the item it lands on (`u32::MAX` for ±∞).
pub(super) fn band_face_slope_at(
    band: &Band,
    xf: f64,
    items: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    band_face_median(
        band,
        -band.g1,
        |r, s| (s > 0.0).then(|| ((r - xf) / s, s)),
        items,
    )
}

/// The weighted median of one item per band point (`item` maps (r, s) to a value and weight, or
/// skips the point) with the linear term c·t, and the band index of the item it lands on.
pub(super) fn band_face_median(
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
pub(super) fn band_face_offset(band: &Band, yf: f64, items: &mut Vec<Item>) -> f64 {
    band_face_offset_at(band, yf, items).map_or(0.0, |(x, _)| x)
}

/// [`band_face_offset`] with the band index of the item it lands on (`u32::MAX` for ±∞).
pub(super) fn band_face_offset_at(
    band: &Band,
    yf: f64,
    items: &mut Vec<Item>,
) -> Option<(f64, u32)> {
    band_face_median(band, -band.g0, |r, s| Some((r - yf * s, 1.0)), items)
}

/// The optimum on `face` of the reduced problem, when it is also the constrained optimum (the
/// optimality condition of the box problem holds there: a subgradient of F whose component along
/// the face is 0 and whose other component points into the box) and lies in the trust box;
/// `None` when that cannot be shown, so the caller solves the free problem first.
pub(super) fn band_on_face(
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
