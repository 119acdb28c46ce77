//! Nelder–Mead simplex minimisation: the fast preset's local polish.
//!
//! Standard coefficients (reflection 1, expansion 2, contraction ½, shrink ½). It stops when the
//! evaluation budget is spent, when the best value has not improved by more than `ftol`
//! (relative) over `patience` consecutive iterations ("stop when the best ε stops improving"), or
//! when the simplex has collapsed. Deterministic: no randomness, sequential.
//!
//! Owns: the simplex method. Must not touch: what the objective computes or its bounds (the
//! caller maps the search space).

/// Stopping rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NmConfig {
    /// Evaluation budget.
    pub max_evals: u64,
    /// Iterations without relative improvement > `ftol` before stopping.
    pub patience: u32,
    /// Relative improvement threshold.
    pub ftol: f64,
}

/// The result of a minimisation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NmOutcome {
    /// Best point.
    pub x: Vec<f64>,
    /// Its value.
    pub f: f64,
    /// Evaluations spent.
    pub evaluations: u64,
}

/// Minimise `f` from `x0` with an initial simplex of axis steps `step`.
pub(crate) fn minimize(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    cfg: NmConfig,
) -> NmOutcome {
    let d = x0.len();
    let mut evals = 0u64;
    let mut eval = |x: &[f64], evals: &mut u64| {
        *evals += 1;
        let v = f(x);
        if v.is_nan() { f64::INFINITY } else { v }
    };
    let mut pts: Vec<Vec<f64>> = Vec::with_capacity(d + 1);
    let mut vals: Vec<f64> = Vec::with_capacity(d + 1);
    pts.push(x0.to_vec());
    vals.push(eval(x0, &mut evals));
    for j in 0..d {
        let mut p = x0.to_vec();
        p[j] += step[j];
        vals.push(eval(&p, &mut evals));
        pts.push(p);
    }
    let mut best_seen = f64::INFINITY;
    let mut stale = 0u32;
    while evals < cfg.max_evals {
        // order
        let mut idx: Vec<usize> = (0..=d).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]).then(a.cmp(&b)));
        pts = idx.iter().map(|&i| pts[i].clone()).collect();
        vals = idx.iter().map(|&i| vals[i]).collect();
        let fb = vals[0];
        if fb < best_seen - cfg.ftol * fb.abs() {
            best_seen = fb;
            stale = 0;
        } else {
            stale += 1;
            if stale >= cfg.patience {
                break;
            }
        }
        let spread = vals[d] - vals[0];
        let diam = pts[1..]
            .iter()
            .map(|p| {
                p.iter()
                    .zip(&pts[0])
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if (spread <= 1e-15 * vals[0].abs() && diam < 1e-9) || diam < 1e-12 {
            break;
        }
        // centroid of all but the worst
        let mut c = vec![0.0; d];
        for p in &pts[..d] {
            for j in 0..d {
                c[j] += p[j] / d as f64;
            }
        }
        let along =
            |t: f64| -> Vec<f64> { (0..d).map(|j| c[j] + t * (pts[d][j] - c[j])).collect() };
        let xr = along(-1.0);
        let fr = eval(&xr, &mut evals);
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = eval(&xe, &mut evals);
            if fe < fr {
                pts[d] = xe;
                vals[d] = fe;
            } else {
                pts[d] = xr;
                vals[d] = fr;
            }
        } else if fr < vals[d - 1] {
            pts[d] = xr;
            vals[d] = fr;
        } else {
            let (xc, fc) = if fr < vals[d] {
                let x = along(-0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            } else {
                let x = along(0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            };
            if fc < vals[d].min(fr) {
                pts[d] = xc;
                vals[d] = fc;
            } else {
                // shrink towards the best
                for i in 1..=d {
                    let p: Vec<f64> = (0..d)
                        .map(|j| pts[0][j] + 0.5 * (pts[i][j] - pts[0][j]))
                        .collect();
                    vals[i] = eval(&p, &mut evals);
                    pts[i] = p;
                }
            }
        }
    }
    let mut b = 0;
    for i in 1..vals.len() {
        if vals[i] < vals[b] {
            b = i;
        }
    }
    NmOutcome {
        x: pts[b].clone(),
        f: vals[b],
        evaluations: evals,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let out = minimize(
            &mut f,
            &[-1.2, 1.0],
            &[0.1, 0.1],
            NmConfig {
                max_evals: 2000,
                patience: 50,
                ftol: 1e-12,
            },
        );
        assert!(
            (out.x[0] - 1.0).abs() < 1e-4 && (out.x[1] - 1.0).abs() < 1e-4,
            "{out:?}"
        );
        assert!(out.evaluations <= 2000 + 3);
    }

    #[test]
    fn stops_when_the_best_stops_improving() {
        // a flat function: no improvement at all, so it stops after `patience` iterations
        let mut n = 0u64;
        let mut f = |_: &[f64]| {
            n += 1;
            1.0
        };
        let out = minimize(
            &mut f,
            &[0.0, 0.0, 0.0],
            &[1.0, 1.0, 1.0],
            NmConfig {
                max_evals: 10_000,
                patience: 5,
                ftol: 1e-9,
            },
        );
        assert!(out.evaluations < 100, "{}", out.evaluations);
        assert_eq!(out.f, 1.0);
    }
}
