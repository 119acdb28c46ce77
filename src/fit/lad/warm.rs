//! Warm starts for a sequence of nearby problems: the shapes a local search visits differ
//! little, and so do their optimal factors. [`lad_box_warm`] keeps the last solve's state in
//! [`Warm`] and finishes each solve by the first of three strategies that succeeds:
//!
//! 1. [`follow`] — from the last optimum: a corner is confirmed or left along one face in one
//!    pass, the band around a reference line (the last pins redrawn on the new shape, or the
//!    caller's guess) is walked, the face is solved over all the points, and last the band
//!    around the solution on every 8th point is tried;
//! 2. [`cold_start`] — the first problem of a sequence: the solution on every 8th point, then
//!    its face when it lies beyond a bound, else the band around it;
//! 3. [`descend`] — Wesolowsky's descent on all the data, from the last pins (one pass when
//!    the line through them is optimal already), then the box.
//!
//! Every strategy is exact: the first two return only a point whose optimality they have
//! verified, and the descent is the reference solver.
//!
//! Owns: [`Warm`] and the order of the strategies. Must not touch: the solvers themselves
//! (`band.rs`, `boxed.rs`, `descent.rs`).

use super::Lad;
use super::band::{band_walk, radius_floor};
use super::boxed::{Face, corner_optimal, face_full, lad_box_from_free};
use super::descent::{l1_and_optimal, lad_line_from};
use super::median::Item;

/// Warm start of the two-factor solver for a sequence of nearby problems (the shapes a local
/// search visits): the last optimal line, the trust box around it that the band solve tries
/// first, and the two data points the line passed through.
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
    /// place of the line through the last pins: [`crate::fit::nearby`] extrapolates it from the
    /// optima of nearby problems. A solve consumes it.
    pub guess: Option<(f64, f64)>,
}

/// The strategy that finished a warm-started solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Finish {
    /// The last optimum, a corner of the box, is still optimal.
    Corner,
    /// One face solved over all the points (or one of its ends, a corner).
    Face,
    /// The exact problem on a band of points within a trust box.
    Band,
    /// The full descent.
    Descent,
}

/// The box solve of `super::lad_box`, warm-started from `warm`, which it updates for the next
/// problem of the sequence.
pub(crate) fn lad_box_warm(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    warm: &mut Warm,
    scratch: &mut Vec<Item>,
) -> Lad {
    solve_warm(m, s, a_max, b_max, warm, scratch).0
}

/// [`lad_box_warm`] with the strategy that finished the solve.
pub(super) fn solve_warm(
    m: &[f64],
    s: &[f64],
    a_max: f64,
    b_max: f64,
    warm: &mut Warm,
    scratch: &mut Vec<Item>,
) -> (Lad, Finish) {
    let bx = Box2 { m, s, a_max, b_max };
    // the guess serves this solve only, whichever strategy finishes it
    let guess = warm.guess.take();
    if let Some(last) = warm.line {
        if let Some(done) = follow(bx, warm, last, guess, scratch) {
            return done;
        }
    } else if warm.pins.is_none()
        && m.len() >= SUB_MIN
        && let Some(done) = cold_start(bx, warm, scratch)
    {
        return done;
    }
    (descend(bx, warm, scratch), Finish::Descent)
}

/// One problem: the data, the shapes and the upper ends of the factor box.
#[derive(Clone, Copy)]
struct Box2<'a> {
    m: &'a [f64],
    s: &'a [f64],
    a_max: f64,
    b_max: f64,
}

/// Strategy 1, from the last optimum `last`. At a corner one pass decides whether the optimum
/// stayed there and names the face it left along, which is solved first. Then the band around
/// the reference line is walked ([`band_walk`]); an optimum still on the face but beyond the
/// box is found by the face solve over all the points; last, the band around the solution on
/// every 8th point. `None` when none of these verifies an optimum.
fn follow(
    bx: Box2,
    warm: &mut Warm,
    last: (f64, f64),
    guess: Option<(f64, f64)>,
    scratch: &mut Vec<Item>,
) -> Option<(Lad, Finish)> {
    let Box2 { m, s, a_max, b_max } = bx;
    let n = m.len();
    let mut face = Face::of(last, a_max, b_max);
    let mut from_corner = None;
    match corner_optimal(m, s, last, a_max, b_max) {
        Ok(lad) => return Some((lad, Finish::Corner)),
        Err(Some(f)) => {
            face = Some(f);
            from_corner = Some(face_full(m, s, f, a_max, b_max, scratch));
        }
        Err(None) => {}
    }
    // the reference line: on a face or a corner, the last optimum (it lies on the face);
    // else the guess when there is one; else the line through the last optimum's two pins on
    // the new data when they are distinct (it follows a change of the shape's scale), else the
    // last optimum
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
    let radius = warm.radius;
    let walk = |from: (f64, f64), scratch: &mut Vec<Item>| {
        band_walk(m, s, a_max, b_max, face, from, radius, true, scratch)
            .map(|(lad, pins)| (lad, pins, Finish::Band))
    };
    let on_face = |lad: Lad| (lad, None, Finish::Face);
    let found = from_corner
        .flatten()
        .map(on_face)
        .or_else(|| walk(reference, scratch))
        .or_else(|| {
            // still on the face, or at one of its ends, but beyond the box
            face.filter(|_| from_corner.is_none())
                .and_then(|f| face_full(m, s, f, a_max, b_max, scratch))
                .map(on_face)
        })
        .or_else(|| {
            // a second reference: the exact solution on every 8th point, its box narrowed when
            // crowded like the first's
            if n < SUB_MIN {
                return None;
            }
            let sub = sub_line(m, s, Some(reference.1), scratch).0;
            walk((sub.a, sub.b), scratch)
        });
    let (lad, pins, finish) = found?;
    settle(warm, lad, pins, reference, radius);
    Some((lad, finish))
}

/// Strategy 2, the first problem of a sequence: the descent on every 8th point first (an
/// eighth of the cost a step), whose pins lie near the full data's optimal line and whose slope
/// brackets the full descent's weighted medians. The pins and slope are kept in `warm` for the
/// descent when this strategy fails. The full data's optimum is near the subsample's: on the
/// face the subsample's optimum lies beyond, when it does, else on the band around it in a box
/// of [`COLD_BOX`] × the subsample's mean residual (in a, and in b·mean(s)).
fn cold_start(bx: Box2, warm: &mut Warm, scratch: &mut Vec<Item>) -> Option<(Lad, Finish)> {
    let Box2 { m, s, a_max, b_max } = bx;
    let n = m.len();
    let (sub, j) = sub_line(m, s, None, scratch);
    let full = |i: u32| i.saturating_mul(SUB_STEP as u32);
    warm.pins = Some((full(j), full(sub.pivot)));
    warm.hint = Some(sub.b);
    let box0 = residual_box(
        COLD_BOX,
        &sub,
        s.iter().step_by(SUB_STEP),
        n.div_ceil(SUB_STEP),
    );
    let from = (sub.a.clamp(0.0, a_max), sub.b.clamp(0.0, b_max));
    let face = Face::of(from, a_max, b_max);
    if let Some(lad) = face.and_then(|f| face_full(m, s, f, a_max, b_max, scratch)) {
        settle(warm, lad, None, from, box0);
        return Some((lad, Finish::Face));
    }
    let (lad, pins) = band_walk(m, s, a_max, b_max, face, from, box0, true, scratch)?;
    settle(warm, lad, pins, from, box0);
    Some((lad, Finish::Band))
}

/// Strategy 3, the reference solver: when the line through the last pins satisfies the
/// subgradient condition on the new data, one pass is the whole solve; else Wesolowsky's
/// descent runs from the last pins and slope. The box is applied last, and the next solve's
/// trust box is 2 % of the mean residual (about 5 % of the points).
fn descend(bx: Box2, warm: &mut Warm, scratch: &mut Vec<Item>) -> Lad {
    let Box2 { m, s, a_max, b_max } = bx;
    let n = m.len();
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

/// A band or face solve's result becomes the warm start of the next: the next box is twice
/// this solve's move from `reference`, shrinking by half at most per solve from `radius`.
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
/// solution's mean absolute residual: wide enough to hold the full data's optimum on most
/// materials, narrow enough that the band stays a small share of the points.
pub(super) const COLD_BOX: f64 = 0.1;

/// Fewest points for which the warm start tries a reference from every 8th point.
pub(super) const SUB_MIN: usize = 2048;

/// The warm start's subsample step: every 8th point.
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
    /// The every-8th-point buffers, one pair per thread.
    static SUB: std::cell::RefCell<(Vec<f64>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}
