//! Exact L1-optimal linear factors.
//!
//! With the lobe's shape fixed, a model is linear in its diffuse and specular factors:
//! f_k = a + b·s_k with a = ρ/π and b = ρs (or Löw's A). Minimising Σ|m_k − a − b·s_k| is a
//! two-parameter least-absolute-deviations (LAD) regression:
//! - one factor (a fixed): an exact weighted median of (m_k − a)/s_k with weights s_k
//!   ([`median`]);
//! - both factors: Wesolowsky's (1981) direct descent — the line is pinned through one data point
//!   and its slope set by an exact weighted median; the point that median lands on becomes the
//!   next pin, until the sum stops decreasing. The optimum of a convex piecewise-linear function
//!   is reached at a vertex that is optimal along both lines through its two pins, so the
//!   result is exact (tested against brute force over all lines through two points;
//!   [`descent`]);
//! - with a, b ≥ 0: if the unconstrained optimum is infeasible, the constrained one lies on the
//!   boundary (convexity), where each side is a one-factor problem with a clamped median
//!   ([`boxed`]);
//! - a sequence of nearby problems (the shapes a local search visits) is solved on a band: the
//!   points near a reference line (the last optimum's, or a caller's guess of the next one)
//!   within a trust box of the factors keep
//!   their residual's sign in the box, so their part of the sum is linear there and a lower bound
//!   everywhere; the reduced problem on the band's few points has the same optimum whenever its
//!   own lies in the box ([`band`]; one pass over the data instead of a few per descent step);
//!   [`warm`] orders these strategies for a sequence, with the full descent last;
//! - an optimum at a corner of the box (a = 0 with the specular factor at its bound) is confirmed
//!   by the signs of the residuals alone, and one on a face by one weighted median and one pass.
//!
//! Weighted medians use a three-way quickselect: O(N) expected, no sort.
//!
//! The public face is [`Lad`], [`l1`], the one-factor solves, [`lad_box`] (cold) and
//! [`lad_box_warm`] (a sequence); the files below are one idea each.
//!
//! Owns: these solvers. Must not touch: models, files, the search that calls them.

mod band;
mod boxed;
mod descent;
mod median;
#[cfg(test)]
mod tests;
mod warm;

pub(crate) use boxed::lad_box;
pub(crate) use median::{Item, factor_nonneg, offset_nonneg};
pub(crate) use warm::{Warm, lad_box_warm};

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
