//! Warm starts for the exact-factor solves of a local search, taken from the problems it has
//! already solved nearby.
//!
//! A Nelder–Mead run evaluates shapes close to one another, but not in order of distance: a
//! reflection lands across the simplex from the shape evaluated last, a contraction falls back
//! between them. The band solver ([`super::lad::lad_box_warm`]) takes one pass over the data
//! when its reference line is near the new optimum, and several passes or the full descent when
//! it is not. So each run keeps the last [`CAP`] shapes it solved with their solver states
//! ([`Nearby`]). A new shape starts from the state of the nearest of them, and each channel's
//! reference is the affine extrapolation of the optimal lines at the d + 1 nearest: with λ the
//! barycentric coordinates of the new shape u in their simplex (Σ λᵢ = 1, Σ λᵢ uᵢ = u), the
//! guess is Σ λᵢ (aᵢ, bᵢ), exact wherever the optimal factors are affine in the shape
//! parameters. There is no guess when that simplex is degenerate or u lies far outside it (some
//! |λᵢ| > [`MAX_WEIGHT`]).
//!
//! The start only moves where the solver begins; the solves are exact, so factors and ε do not
//! depend on it, and as each run keeps its own history, nothing depends on the threads' timing.
//!
//! Owns: the history and the prediction. Must not touch: the solvers (`lad`), the search (`nm`).

use super::lad::Warm;
use std::collections::VecDeque;

/// Shapes a run remembers: enough to hold the simplex and the points a Nelder–Mead run moves
/// between, few enough that the nearest-shape search costs nothing beside a solve.
pub(crate) const CAP: usize = 16;

/// Largest barycentric weight of a guess: beyond it u lies far outside the simplex of the
/// nearest shapes, or the simplex is nearly flat, and an extrapolation is no better than the
/// nearest state.
const MAX_WEIGHT: f64 = 3.0;

/// The shapes one local search has solved, with their per-channel solver states, oldest first.
#[derive(Debug, Clone, Default)]
pub(crate) struct Nearby {
    seen: VecDeque<(Vec<f64>, [Warm; 3])>,
}

impl Nearby {
    /// The warm start for the solves at shape `u`: the state of the nearest shape solved (the
    /// most recent among equals) with each channel's guess; a cold start when none was.
    pub(crate) fn start(&self, u: &[f64]) -> [Warm; 3] {
        let mut order: Vec<(f64, usize)> = self
            .seen
            .iter()
            .enumerate()
            .map(|(i, (x, _))| (dist2(x, u), i))
            .collect();
        order.sort_by(|p, q| p.0.total_cmp(&q.0).then(q.1.cmp(&p.1)));
        let Some(&(_, nearest)) = order.first() else {
            return Default::default();
        };
        let mut warm = self.seen[nearest].1;
        let d = u.len();
        if order.len() <= d {
            return warm;
        }
        let corners: Vec<&(Vec<f64>, [Warm; 3])> =
            order[..=d].iter().map(|&(_, i)| &self.seen[i]).collect();
        let Some(lam) = barycentric(
            &corners.iter().map(|c| c.0.as_slice()).collect::<Vec<_>>(),
            u,
        ) else {
            return warm;
        };
        for (c, w) in warm.iter_mut().enumerate() {
            let mut g = (0.0, 0.0);
            for (l, corner) in lam.iter().zip(&corners) {
                let Some((a, b)) = corner.1[c].line else {
                    g = (f64::NAN, f64::NAN);
                    break;
                };
                g.0 += l * a;
                g.1 += l * b;
            }
            w.guess = (g.0.is_finite() && g.1.is_finite()).then_some(g);
        }
        warm
    }

    /// Remember shape `u` with the solver states its solves left (a guess is never kept).
    pub(crate) fn record(&mut self, u: &[f64], warm: &[Warm; 3]) {
        if self.seen.len() == CAP {
            self.seen.pop_front();
        }
        let mut w = *warm;
        for x in &mut w {
            x.guess = None;
        }
        self.seen.push_back((u.to_vec(), w));
    }
}

fn dist2(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum()
}

/// The barycentric coordinates λ of `u` in the simplex of the d + 1 `corners` (Σ λᵢ = 1 and
/// Σ λᵢ cornerᵢ = u), by Gaussian elimination with partial pivoting; `None` when the simplex
/// is degenerate or a weight exceeds [`MAX_WEIGHT`] in size.
fn barycentric(corners: &[&[f64]], u: &[f64]) -> Option<Vec<f64>> {
    let n = corners.len();
    if n != u.len() + 1 {
        return None;
    }
    // row 0: Σ λᵢ = 1; row r: Σ λᵢ cornerᵢ[r − 1] = u[r − 1]; the last column is the right side
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|r| {
            let mut row: Vec<f64> = corners
                .iter()
                .map(|c| if r == 0 { 1.0 } else { c[r - 1] })
                .collect();
            row.push(if r == 0 { 1.0 } else { u[r - 1] });
            row
        })
        .collect();
    for col in 0..n {
        let piv = (col..n).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        a.swap(col, piv);
        // a pivot this small against coordinates in [0, 1]: the corners are (nearly) in one
        // hyperplane, and the weights would be huge anyway
        if a[col][col].abs() < 1e-12 {
            return None;
        }
        let pivot_row = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * p;
                }
            }
        }
    }
    let lam: Vec<f64> = (0..n).map(|r| a[r][n] / a[r][r]).collect();
    lam.iter()
        .all(|l| l.is_finite() && l.abs() <= MAX_WEIGHT)
        .then_some(lam)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A solver state whose line is an affine function of the shape, tagged by its pins.
    fn state(u: &[f64], tag: u32) -> [Warm; 3] {
        std::array::from_fn(|c| {
            let c = c as f64;
            Warm {
                pins: Some((tag, tag + 1)),
                line: Some((
                    0.1 + c + 0.5 * u[0] - 0.25 * u[1] + 2.0 * u[2],
                    1.0 - u[0] + 3.0 * u[1] * (1.0 + c) + 0.1 * u[2],
                )),
                ..Default::default()
            }
        })
    }

    #[test]
    fn guesses_are_exact_where_the_optimal_factors_are_affine_in_the_shape() {
        let pts = [
            [0.2, 0.3, 0.4],
            [0.25, 0.3, 0.4],
            [0.2, 0.36, 0.4],
            [0.2, 0.3, 0.47],
            [0.9, 0.9, 0.9],
        ];
        let mut nb = Nearby::default();
        for (i, p) in pts.iter().enumerate() {
            nb.record(p, &state(p, 10 * i as u32));
        }
        // a point beyond the first four, as a reflection through the first lands: the far
        // fifth is not used
        let u = [0.19, 0.29, 0.39];
        let w = nb.start(&u);
        let want = state(&u, 0);
        for c in 0..3 {
            let (g, e) = (w[c].guess.expect("a guess"), want[c].line.expect("a line"));
            assert!(
                (g.0 - e.0).abs() < 1e-12 && (g.1 - e.1).abs() < 1e-12,
                "{g:?} vs {e:?}"
            );
            // the rest of the state is the nearest shape's (the first)
            assert_eq!(w[c].pins, Some((0, 1)));
        }
    }

    #[test]
    fn no_guess_from_a_flat_simplex_or_far_outside_it() {
        let mut nb = Nearby::default();
        // four points on one plane (u[2] = 0.4): the nearest state, no guess
        for (i, p) in [
            [0.2, 0.3, 0.4],
            [0.3, 0.3, 0.4],
            [0.2, 0.4, 0.4],
            [0.3, 0.4, 0.4],
        ]
        .iter()
        .enumerate()
        {
            nb.record(p, &state(p, 10 * i as u32));
        }
        let w = nb.start(&[0.29, 0.41, 0.45]);
        assert!(w.iter().all(|x| x.guess.is_none()));
        assert_eq!(w[0].pins, Some((30, 31)));
        // a proper simplex, but the point lies far beyond it: weights above MAX_WEIGHT
        let mut nb = Nearby::default();
        for (i, p) in [
            [0.2, 0.3, 0.4],
            [0.21, 0.3, 0.4],
            [0.2, 0.31, 0.4],
            [0.2, 0.3, 0.41],
        ]
        .iter()
        .enumerate()
        {
            nb.record(p, &state(p, 10 * i as u32));
        }
        let w = nb.start(&[0.5, 0.3, 0.4]);
        assert!(w.iter().all(|x| x.guess.is_none()));
        assert_eq!(w[0].pins, Some((10, 11)));
        // too few shapes for a simplex: the nearest state
        let mut nb = Nearby::default();
        nb.record(&[0.5, 0.5, 0.5], &state(&[0.5, 0.5, 0.5], 7));
        let w = nb.start(&[0.4, 0.5, 0.5]);
        assert!(w[1].guess.is_none() && w[1].pins == Some((7, 8)));
    }

    #[test]
    fn a_run_remembers_its_last_shapes_and_starts_cold_without_any() {
        let mut nb = Nearby::default();
        let w = nb.start(&[0.5, 0.5]);
        assert!(w.iter().all(|x| x.line.is_none() && x.pins.is_none()));
        for i in 0..=CAP as u32 {
            let p = [i as f64 / 100.0, 0.0, 0.0];
            let mut st = state(&p, i);
            // a guess left in a state is not kept
            st[0].guess = Some((1.0, 1.0));
            nb.record(&p, &st);
        }
        assert_eq!(nb.seen.len(), CAP);
        assert!(nb.seen.iter().all(|(_, w)| w[0].guess.is_none()));
        // the shape at 0 was forgotten: the nearest is now the one at 0.01
        let w = nb.start(&[0.0, 0.0, 0.0]);
        assert_eq!(w[0].pins, Some((1, 2)));
        // among equals, the most recent
        nb.record(&[0.0, 0.0, 0.0], &state(&[0.0; 3], 50));
        nb.record(&[0.0, 0.0, 0.0], &state(&[0.0; 3], 60));
        assert_eq!(nb.start(&[0.0, 0.0, 0.0])[0].pins, Some((60, 61)));
    }
}
