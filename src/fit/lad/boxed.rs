//! The box a ∈ [0, a_max], b ∈ [0, b_max]: when the free optimum is infeasible the constrained
//! one lies on a face the free optimum violates (convexity), where the problem has one factor.
//! A corner of the box is confirmed by the residuals' signs alone ([`corner_optimal`]) and a
//! point of a face by one weighted median and one pass ([`face_full`]).
//!
//! Owns: faces, corners and the boxed solve from a free optimum. Must not touch: the band and the
//! warm-start state.

use super::descent::{add_sign, lad_line};
use super::median::{Item, factor_median, factor_nonneg, median, offset_nonneg};
use super::{Lad, l1};

/// Which bound a factor of the box [0, max] is at: −1 at 0, +1 at the upper end, `None` inside.
pub(super) fn bound_side(x: f64, max: f64) -> Option<f64> {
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
pub(super) fn corner_optimal(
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
pub(super) fn face_optimal(face: Face, q0: f64, q1: f64, sk: f64) -> bool {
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
pub(super) fn face_full(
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
        let (a, k) = median(m.iter().zip(s).map(|(mi, si)| mi - b * si), items)?;
        (a, b, k as usize)
    };
    // past an end of the face the 1-D optimum is that end (convexity): a corner
    let (free, max) = if a_face { (b, b_max) } else { (a, a_max) };
    if free <= 0.0 || free >= max {
        let end = free.clamp(0.0, max);
        let corner = if a_face { (a, end) } else { (end, b) };
        return corner_optimal(m, s, corner, a_max, b_max).ok();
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
    optimal.then_some(Lad {
        a,
        b,
        sum_abs,
        pivot: k as u32,
    })
}

/// A face of the box a ∈ [0, a_max], b ∈ [0, b_max] that an optimum lies on (not a corner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Face {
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
    pub(super) fn of((a, b): (f64, f64), a_max: f64, b_max: f64) -> Option<Face> {
        let fa = bound_side(a, a_max).map(Face::of_a);
        let fb = bound_side(b, b_max).map(Face::of_b);
        match (fa, fb) {
            (Some(f), None) | (None, Some(f)) => Some(f),
            _ => None,
        }
    }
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
pub(super) fn lad_box_from_free(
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
