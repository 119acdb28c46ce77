//! The solvers against brute force and against each other.

use super::boxed::{lad_box, lad_nonneg};
use super::descent::{l1_and_optimal, lad_line};
use super::median::{Item, factor_nonneg, weighted_median};
use super::warm::{Finish, SUB_MIN, Warm, solve_warm};
use super::{Lad, l1};
use crate::fit::paper::SortedL1;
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
/// the reported sum must be that of the reported factors, which must be feasible. Returns the
/// solve and the strategy that finished it.
fn warm_step(
    m: &[f64],
    s: &[f64],
    (a_max, b_max): (f64, f64),
    warm: &mut Warm,
    sc: &mut Vec<Item>,
    (seed, t): (u64, i32),
) -> (Lad, Finish) {
    let (got, finish) = solve_warm(m, s, a_max, b_max, warm, sc);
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
    (got, finish)
}

/// Finished without the full descent, by the band or a face solve.
fn on_band_or_face(f: Finish) -> bool {
    matches!(f, Finish::Band | Finish::Face)
}

#[test]
fn warm_band_solves_match_the_full_solver_along_a_search() {
    // a local search's sequence of nearby problems: the shape's scale and spread drift, as
    // a Nelder–Mead polish moves σ; free optima, optima on the a = 0 face (neg) and on the
    // upper faces of a small box, on sets large enough for the every-8th-point reference
    let (mut solves, mut banded) = (0, 0);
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
            let (_, finish) = warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
            banded += usize::from(on_band_or_face(finish));
            solves += 1;
        }
    }
    // the exact fallback must not be the only path tested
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
            let (_, finish) = warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
            banded += usize::from(on_band_or_face(finish));
            assert!(warm.guess.is_none(), "a solve consumes its guess");
            solves += 1;
        }
    }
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
    let (mut solves, mut banded) = (0, 0);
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
        let (_, finish) = warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, 0));
        banded += usize::from(finish != Finish::Descent);
        solves += 1;
    }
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
    let (mut solves, mut boundary) = (0, 0);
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
            let (got, finish) = warm_step(&m, &s, (a_max, b_max), &mut warm, &mut sc, (seed, t));
            boundary += usize::from(matches!(finish, Finish::Corner | Finish::Face));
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

#[test]
fn sorted_evaluator_takes_ratios_that_overflow() {
    // r/s = ±1e320 overflows: a spike of ±1e160 over a shape value of 1e-160. The sums stay
    // exact: Σ|r − b s| = 2e160 + the rest, as the direct sum gives it.
    let (mut m, mut s) = data(500, 7, false);
    m[3] = 1e160;
    s[3] = 1e-160;
    m[11] = -1e160;
    s[11] = 1e-160;
    let direct = |b: f64| l1(&m, &s, 0.0, b);
    let sorted = SortedL1::new(&m, &s);
    for x in [0.0, 0.3, 1.7, 10.0] {
        let (got, want) = (sorted.eval(x), direct(x));
        assert!(got.is_finite(), "{x}: {got}");
        assert!((got - want).abs() <= 1e-14 * want, "{x}: {got} vs {want}");
    }
}
