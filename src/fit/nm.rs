//! Nelder–Mead simplex minimisation: the fast preset's local polish.
//!
//! Standard coefficients (reflection 1, expansion 2, contraction ½, shrink ½). It stops when the
//! evaluation budget is spent, when the best value has not improved by more than `ftol`
//! (relative) over `patience` consecutive iterations ("stop when the best ε stops improving"), or
//! when the simplex has collapsed. Deterministic: no randomness. [`Simplex`] advances one
//! iteration at a time; [`minimize_merged`] runs several starts side by side (in parallel, one
//! iteration each per round) and stops a run that has come within a distance of a better one,
//! which decides only on values, so the result does not depend on the threads.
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

/// A simplex under minimisation, advanced one iteration at a time, so that a caller can run
/// several side by side and stop one that has met another ([`minimize_merged`]).
#[derive(Debug, Clone)]
pub(crate) struct Simplex {
    pts: Vec<Vec<f64>>,
    vals: Vec<f64>,
    best_seen: f64,
    stale: u32,
    evals: u64,
    cfg: NmConfig,
    done: bool,
}

/// One evaluation: counted, and NaN read as +∞ so that ordering stays total.
fn eval(f: &mut dyn FnMut(&[f64]) -> f64, x: &[f64], evals: &mut u64) -> f64 {
    *evals += 1;
    let v = f(x);
    if v.is_nan() { f64::INFINITY } else { v }
}

impl Simplex {
    /// The initial simplex: `x0` and `x0 + step[j]·e_j` (d + 1 evaluations).
    pub(crate) fn new(
        f: &mut dyn FnMut(&[f64]) -> f64,
        x0: &[f64],
        step: &[f64],
        cfg: NmConfig,
    ) -> Simplex {
        let d = x0.len();
        let mut evals = 0u64;
        let mut pts: Vec<Vec<f64>> = Vec::with_capacity(d + 1);
        let mut vals: Vec<f64> = Vec::with_capacity(d + 1);
        pts.push(x0.to_vec());
        vals.push(eval(f, x0, &mut evals));
        for j in 0..d {
            let mut p = x0.to_vec();
            p[j] += step[j];
            vals.push(eval(f, &p, &mut evals));
            pts.push(p);
        }
        Simplex {
            pts,
            vals,
            best_seen: f64::INFINITY,
            stale: 0,
            evals,
            cfg,
            done: false,
        }
    }

    /// Whether a stopping rule has ended the minimisation.
    pub(crate) fn done(&self) -> bool {
        self.done
    }

    /// End the minimisation where it stands (its best point stays its result).
    pub(crate) fn stop(&mut self) {
        self.done = true;
    }

    /// The best vertex and its value (the first of equal values). Nelder–Mead never drops its
    /// best vertex, so this is also the best point evaluated so far.
    pub(crate) fn best(&self) -> (&[f64], f64) {
        let mut b = 0;
        for i in 1..self.vals.len() {
            if self.vals[i] < self.vals[b] {
                b = i;
            }
        }
        (&self.pts[b], self.vals[b])
    }

    /// One iteration (reflection, then expansion, contraction or shrink); false, evaluating
    /// nothing, once a stopping rule holds.
    pub(crate) fn iterate(&mut self, f: &mut dyn FnMut(&[f64]) -> f64) -> bool {
        if self.done || self.evals >= self.cfg.max_evals {
            self.done = true;
            return false;
        }
        let d = self.pts.len() - 1;
        let cfg = self.cfg;
        // order
        let mut idx: Vec<usize> = (0..=d).collect();
        idx.sort_by(|&a, &b| self.vals[a].total_cmp(&self.vals[b]).then(a.cmp(&b)));
        let mut pts: Vec<Vec<f64>> = idx.iter().map(|&i| self.pts[i].clone()).collect();
        let mut vals: Vec<f64> = idx.iter().map(|&i| self.vals[i]).collect();
        let fb = vals[0];
        if fb < self.best_seen - cfg.ftol * fb.abs() {
            self.best_seen = fb;
            self.stale = 0;
        } else {
            self.stale += 1;
            if self.stale >= cfg.patience {
                (self.pts, self.vals, self.done) = (pts, vals, true);
                return false;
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
            (self.pts, self.vals, self.done) = (pts, vals, true);
            return false;
        }
        let evals = &mut self.evals;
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
        let fr = eval(f, &xr, evals);
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = eval(f, &xe, evals);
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
                let v = eval(f, &x, evals);
                (x, v)
            } else {
                let x = along(0.5);
                let v = eval(f, &x, evals);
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
                    vals[i] = eval(f, &p, evals);
                    pts[i] = p;
                }
            }
        }
        (self.pts, self.vals) = (pts, vals);
        true
    }

    /// The best point, its value and the evaluations spent.
    pub(crate) fn outcome(&self) -> NmOutcome {
        let (x, f) = self.best();
        NmOutcome {
            x: x.to_vec(),
            f,
            evaluations: self.evals,
        }
    }
}

/// Minimise `f` from `x0` with an initial simplex of axis steps `step` (one run alone; the
/// engine runs its polishes through [`minimize_merged`]).
#[cfg(test)]
pub(crate) fn minimize(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    cfg: NmConfig,
) -> NmOutcome {
    let mut s = Simplex::new(f, x0, step, cfg);
    while s.iterate(f) {}
    s.outcome()
}

/// Minimise from several starts side by side, one iteration of each per round (in parallel),
/// and stop a run as soon as its best point lies within `merge_dist` (max norm) of another
/// run's best (running or finished) that is better (of equal values the later start stops):
/// the two are descending into the same basin, and the better one carries on alone, or has
/// already converged there. Each run has its own state `S` (the objective's scratch and warm
/// starts), so a run's path does not depend on the others'; which runs stop depends only on
/// values, never on timing. `stop_all` is polled between rounds (cancellation). `states` holds
/// one state per start. Returns each run's outcome in the order of `starts`.
pub(crate) fn minimize_merged<S: Send>(
    states: &mut [S],
    f: &(dyn Fn(&mut S, &[f64]) -> f64 + Sync),
    starts: &[(Vec<f64>, Vec<f64>)],
    cfg: NmConfig,
    merge_dist: f64,
    stop_all: &(dyn Fn() -> bool + Sync),
) -> Vec<NmOutcome> {
    use rayon::prelude::*;
    let mut sx: Vec<Simplex> = states
        .par_iter_mut()
        .zip(starts)
        .map(|(st, (x0, step))| Simplex::new(&mut |x| f(st, x), x0, step, cfg))
        .collect();
    while sx.iter().any(|s| !s.done()) && !stop_all() {
        sx.par_iter_mut()
            .zip(states.par_iter_mut())
            .for_each(|(s, st)| {
                s.iterate(&mut |x| f(st, x));
            });
        for j in 0..sx.len() {
            if sx[j].done() {
                continue;
            }
            let (xj, fj) = sx[j].best();
            let met = (0..sx.len()).any(|k| {
                let (xk, fk) = sx[k].best();
                k != j
                    && (fk < fj || (fk == fj && k < j))
                    && xj.iter().zip(xk).all(|(a, b)| (a - b).abs() < merge_dist)
            });
            if met {
                sx[j].stop();
            }
        }
    }
    sx.iter().map(Simplex::outcome).collect()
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

    const CFG: NmConfig = NmConfig {
        max_evals: 500,
        patience: 12,
        ftol: 1e-10,
    };

    /// Runs `starts` side by side on `f` (a counter per run as its state) and alone.
    fn merged_and_alone(
        f: fn(&[f64]) -> f64,
        starts: &[(Vec<f64>, Vec<f64>)],
        dist: f64,
    ) -> (Vec<NmOutcome>, Vec<NmOutcome>) {
        let mut counts = vec![0u64; starts.len()];
        let g = |n: &mut u64, x: &[f64]| {
            *n += 1;
            f(x)
        };
        let merged = minimize_merged(&mut counts, &g, starts, CFG, dist, &|| false);
        for (o, n) in merged.iter().zip(&counts) {
            assert_eq!(
                o.evaluations, *n,
                "each run counts only its own evaluations"
            );
        }
        let alone = starts
            .iter()
            .map(|(x0, step)| minimize(&mut |x| f(x), x0, step, CFG))
            .collect();
        (merged, alone)
    }

    fn bowl(x: &[f64]) -> f64 {
        (x[0] - 0.3).powi(2) + 3.0 * (x[1] - 0.6).powi(2) + 0.5 * (x[0] - 0.3) * (x[1] - 0.6)
    }

    #[test]
    fn runs_into_one_basin_merge_and_the_survivors_reach_the_minimum() {
        let starts = vec![
            (vec![0.9, 0.1], vec![0.08, 0.08]),
            (vec![0.1, 0.9], vec![0.08, 0.08]),
            (vec![0.5, 0.5], vec![0.08, 0.08]),
        ];
        let (merged, alone) = merged_and_alone(bowl, &starts, 0.02);
        // a run that was not stopped took its own path to the end: the same bits as alone;
        // a stopped one ended early
        let mut stopped = 0;
        for (m, a) in merged.iter().zip(&alone) {
            if m.evaluations < a.evaluations {
                stopped += 1;
                assert!(m.f >= a.f, "a run's best so far is no better than its end");
            } else {
                assert_eq!(m, a);
            }
        }
        assert!((1..3).contains(&stopped), "{merged:?} vs {alone:?}");
        let total = |v: &[NmOutcome]| v.iter().map(|o| o.evaluations).sum::<u64>();
        assert!(total(&merged) < total(&alone));
        // the survivors still reach the bowl's minimum (0 at (0.3, 0.6))
        let best = merged.iter().map(|o| o.f).fold(f64::INFINITY, f64::min);
        assert!(best < 1e-16, "{merged:?}");
    }

    fn double_well(x: &[f64]) -> f64 {
        (x[0] * x[0] - 1.0).powi(2) + x[1] * x[1] + 0.1 * x[0]
    }

    #[test]
    fn runs_in_different_basins_go_on_to_their_own_optima() {
        let starts = vec![
            (vec![-1.4, 0.3], vec![0.1, 0.1]),
            (vec![1.4, -0.3], vec![0.1, 0.1]),
        ];
        let (merged, alone) = merged_and_alone(double_well, &starts, 0.02);
        assert_eq!(merged, alone);
        assert!(merged[0].x[0] < -0.9 && merged[1].x[0] > 0.9, "{merged:?}");
    }

    #[test]
    fn a_stop_request_ends_every_run_after_the_round() {
        let starts = vec![(vec![0.9, 0.1], vec![0.08, 0.08])];
        let mut counts = vec![0u64];
        let g = |n: &mut u64, x: &[f64]| {
            *n += 1;
            bowl(x)
        };
        let out = minimize_merged(&mut counts, &g, &starts, CFG, 0.02, &|| true);
        assert_eq!(out[0].evaluations, 3, "only the initial simplex");
    }
}
