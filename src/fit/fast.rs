//! The `fast` preset (the default) and `thorough`, the same engine spending more ([`Effort`]).
//! For a fixed shape the model is linear in ρ/π and the
//! specular factor, so both are solved exactly per channel ([`super::lad`]) and only the shape
//! is searched, scored by the ε of all three channels (option `shape_on_all_channels`; the shape
//! is common to them, and a red-only score can pick a broad lobe that explains red's diffuse and
//! fails green and blue).
//!
//! The search runs in the unit cube of a search space: ni linear, σ logarithmic, t = 1/γ ∈
//! [0, 1/γmin) linear with t = 0 exactly Beckmann (so STD contains GGX at t = ½ and Beckmann),
//! Löw's B on a log1p scale. Stratified points ([`super::screen`]) are screened on a coarse set
//! (every [`COARSE_STEP`]-th pair), Nelder–Mead runs from the best point of each distinct region
//! on that set side by side, a run stopping as soon as its best point comes within
//! [`MERGE_DIST`] of a better run's (both are descending into one basin), then Nelder–Mead on
//! the full set from the best coarse optimum; each run stops when ε stops improving. A run's
//! factor solves start from those of the nearest shapes it has evaluated ([`super::nearby`]).
//! STD's search also starts from the GGX optimum and from it moved to the face γ = γmin (the
//! best of these also on the full set; thorough: every one, and the Beckmann optimum), and
//! STD's result is the best of its own optimum and the GGX and Beckmann shapes by the total ε,
//! which guarantees ε(STD) ≤ ε(GGX), ε(Beckmann). t below [`T_SNAP`] (γ above 1e7) is
//! snapped to 0 (Beckmann): the two differ there by |ΔG1| ≲ 1.5e-8 (docs/std-math.md §4).
//!
//! Owns: the search space, the screen, the polishes and STD's nesting. Must not touch: the
//! factor solvers (`lad/`), the kernel, the orchestration of models (`run.rs`).

use super::context::{Candidate, Ctx, FactorRule, Scratch, model_tag, solve, solve3_warm};
use super::kernel::shape::Shape;
use super::lad::{self, Lad};
use super::nearby::Nearby;
use super::nm::{self, NmConfig};
use super::options::{Bounds, FitError, Fresnel, Preset};
use super::prepare::Prepared;
use super::rng::StreamKey;
use super::screen::{distinct_best, stratified};
use crate::brdf::ModelKind;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Smallest t = 1/γ kept distinct from 0 (Beckmann).
pub(super) const T_SNAP: f64 = 1e-7;

/// Fast search space: unit cube → shape. A point with one coordinate more than
/// [`fast_dim`] is a conductor's (`super::conductor`): its first coordinate is η in the η
/// bounds and its last κ, linear in the κ bounds (κ = 0, the dielectric face, is in the space).
pub(super) fn decode_fast(kind: ModelKind, u: &[f64], b: &Bounds) -> Shape {
    let cl = |x: f64| x.clamp(0.0, 1.0);
    let lin = |[lo, hi]: [f64; 2], x: f64| (lo + (hi - lo) * cl(x)).clamp(lo, hi);
    let conductor = u.len() > fast_dim(kind);
    let (ni, kappa) = match u.last() {
        Some(&k) if conductor => (lin(b.eta, u[0]), lin(b.kappa, k)),
        _ => (b.ni[0] + (b.ni[1] - b.ni[0]) * cl(u[0]), 0.0),
    };
    let mut sh = Shape {
        ni,
        kappa,
        sigma: 0.0,
        gamma: None,
        b: 0.0,
        c: 0.0,
    };
    match kind {
        ModelKind::Low => {
            sh.b = (cl(u[1]) * b.b_max.ln_1p()).exp_m1().min(b.b_max);
            sh.c = cl(u[2]) * b.c_max;
        }
        _ => {
            let (l0, l1) = (b.sigma[0].ln(), b.sigma[1].ln());
            sh.sigma = (l0 + (l1 - l0) * cl(u[1]))
                .exp()
                .clamp(b.sigma[0], b.sigma[1]);
            sh.gamma = match kind {
                ModelKind::Ggx => Some(2.0),
                ModelKind::Std => {
                    let t = cl(u[2]) * t_max(b);
                    if t < T_SNAP { None } else { Some(1.0 / t) }
                }
                _ => None,
            };
        }
    }
    sh
}

pub(super) fn t_max(b: &Bounds) -> f64 {
    // γ > γmin strictly
    (1.0 / b.gamma[0]) * (1.0 - 1e-9)
}

/// Inverse of [`decode_fast`] (for starting STD from the GGX and Beckmann optima), in a
/// conductor's space when `conductor`.
pub(super) fn encode_fast(kind: ModelKind, sh: &Shape, b: &Bounds, conductor: bool) -> Vec<f64> {
    let unlin = |[lo, hi]: [f64; 2], x: f64| (x - lo) / (hi - lo);
    let mut u = encode_dielectric(kind, sh, b);
    if conductor {
        u[0] = unlin(b.eta, sh.ni);
        u.push(unlin(b.kappa, sh.kappa));
    }
    u
}

fn encode_dielectric(kind: ModelKind, sh: &Shape, b: &Bounds) -> Vec<f64> {
    let u0 = (sh.ni - b.ni[0]) / (b.ni[1] - b.ni[0]);
    match kind {
        ModelKind::Low => vec![u0, sh.b.ln_1p() / b.b_max.ln_1p(), sh.c / b.c_max],
        _ => {
            let (l0, l1) = (b.sigma[0].ln(), b.sigma[1].ln());
            let u1 = (sh.sigma.ln() - l0) / (l1 - l0);
            let mut u = vec![u0, u1];
            if kind == ModelKind::Std {
                u.push(sh.gamma.map_or(0.0, |g| (1.0 / g) / t_max(b)));
            }
            u
        }
    }
}

pub(super) fn fast_dim(kind: ModelKind) -> usize {
    match kind {
        ModelKind::Std | ModelKind::Low => 3,
        _ => 2,
    }
}

impl Ctx<'_> {
    /// The dimension of the search space: one more (κ) for a conductor (`super::conductor`).
    pub(super) fn space_dim(&self, kind: ModelKind) -> usize {
        fast_dim(kind) + usize::from(self.opts.fresnel == Fresnel::Conductor)
    }

    /// Nelder–Mead in the unit cube of the fast search space on `prep`, from each of `starts`
    /// (a point and its initial simplex step), side by side; a run whose best point comes
    /// within [`MERGE_DIST`] of a better run's stops there ([`nm::minimize_merged`]). A run's
    /// factor solves start from those of the nearest shapes it has evaluated ([`Nearby`]). Returns
    /// each run's best point (clamped into the cube) and value, in the order of `starts`.
    pub(super) fn polish_all(
        &self,
        kind: ModelKind,
        prep: &Prepared,
        starts: &[(&[f64], f64)],
        histories: Vec<Nearby>,
        cfg: NmConfig,
    ) -> Vec<Polished> {
        let bd = self.opts.bounds;
        let b_fix = self.red_b_fix(kind);
        // each run's solves start from those of the nearest shapes it has evaluated
        type State = (Scratch, Nearby);
        let f = |st: &mut State, u: &[f64]| {
            let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).abs()).sum();
            let (sc, nearby) = st;
            let mut warm = nearby.start(u);
            let e = self.red_eps(kind, prep, &decode_fast(kind, u, &bd), b_fix, sc, &mut warm);
            if e.is_finite() {
                nearby.record(u, &warm);
            }
            e * (1.0 + outside)
        };
        let runs: Vec<(Vec<f64>, Vec<f64>)> = starts
            .iter()
            .map(|(x0, step)| {
                let x0: Vec<f64> = x0.iter().map(|x| x.clamp(0.0, 1.0)).collect();
                // step inwards from faces so the simplex is not flattened by the clamp
                let steps = x0
                    .iter()
                    .map(|x| if *x + step > 1.0 { -step } else { *step })
                    .collect();
                (x0, steps)
            })
            .collect();
        let mut states: Vec<State> = histories
            .into_iter()
            .map(|h| (Scratch::default(), h))
            .collect();
        let out = nm::minimize_merged(&mut states, &f, &runs, cfg, MERGE_DIST, &|| {
            self.cancelled()
        });
        out.into_iter()
            .zip(states)
            .map(|(o, (_, h))| Polished {
                x: o.x.iter().map(|x| x.clamp(0.0, 1.0)).collect(),
                f: o.f,
                nearby: h,
            })
            .collect()
    }

    /// The score of each of `points` (unit cube) on `prep`, side by side, with the factor
    /// solver's state there.
    fn screen_points(
        &self,
        kind: ModelKind,
        prep: &Prepared,
        points: &[Vec<f64>],
    ) -> Vec<(f64, [lad::Warm; 3])> {
        let bd = self.opts.bounds;
        let b_fix = self.red_b_fix(kind);
        points
            .par_iter()
            .map(|u| {
                let mut sc = Scratch::default();
                let mut warm = [lad::Warm::default(); 3];
                let sh = decode_fast(kind, u, &bd);
                let e = self.red_eps(kind, prep, &sh, b_fix, &mut sc, &mut warm);
                (e, warm)
            })
            .collect()
    }

    /// The fast preset's red-channel shape search: stratified points and the anchors on the
    /// coarse set, Nelder–Mead from the best of distinct regions on the coarse set, then
    /// Nelder–Mead on the full set from the best coarse optimum (thorough: the best of each
    /// distinct region) and from the anchors. Returns the shape with the
    /// factor solver's state there.
    pub(super) fn fast_red(
        &self,
        kind: ModelKind,
        anchors: &[Shape],
    ) -> Result<(Shape, [lad::Warm; 3]), FitError> {
        let d = self.space_dim(kind);
        let bd = self.opts.bounds;
        // a conductor's screen draws streams of its own (tags 4..8)
        let key = StreamKey {
            seed: self.opts.seed,
            model: model_tag(kind) + 4 * u64::from(d > fast_dim(kind)),
            channel: 0,
        };
        let coarse = self.coarse.unwrap_or(self.prep);
        let pop = self.opts.population.unwrap_or(24);
        let mut starts: Vec<Vec<f64>> = anchors
            .iter()
            .map(|sh| encode_fast(kind, sh, &bd, d > fast_dim(kind)))
            .collect();
        if kind == ModelKind::Std
            && let Some(first) = starts.first()
        {
            // one more anchor: the first (GGX's optimum; for a conductor the dielectric STD
            // optimum) moved to the face γ = γmin, where a heavy-tailed basin can lie that
            // neither two-parameter fit leads to and the screen rarely reaches (blue-acrylic:
            // ε 9 % lower at γ ≈ 1.504, ni ≈ 1.15, ρs ≈ 1.9, which seeds 1–4 missed without it)
            let mut u = first.clone();
            u[2] = 1.0;
            starts.push(u);
        }
        let n_anchors = starts.len();
        starts.extend(stratified(&key, d, pop));
        let screened = self.screen_points(kind, coarse, &starts);
        let vals: Vec<f64> = screened.iter().map(|v| v.0).collect();
        if self.cancelled() {
            return Err(FitError::Cancelled);
        }
        self.report(
            kind,
            0,
            0,
            vals.iter().copied().fold(f64::INFINITY, f64::min),
        );
        // every anchor is polished on the coarse set but a Beckmann shape (STD's start at
        // t = 0): that lies on the face STD's other starts reach along t, and it stays a
        // candidate for STD's result as it is; polishing it changed no fit of the 20 NBRDF
        // materials × seeds 0–2 and cost STD about a fifth of its time
        let effort = Effort::of(self.opts.preset);
        let mut chosen: Vec<usize> = (0..n_anchors)
            .filter(|&i| effort.all_anchors || i >= anchors.len() || anchors[i].gamma.is_some())
            .collect();
        // with anchors (STD from the GGX and Beckmann optima) one screened start is enough,
        // since the anchors already cover the basins the two-parameter fits found
        let n_screened = self.opts.polish_starts.unwrap_or(2);
        let n_screened = if n_anchors > 0 {
            n_screened.min(effort.anchored_screened)
        } else {
            n_screened
        };
        let (pts, pvals) = (&starts[n_anchors..], &vals[n_anchors..]);
        chosen.extend(
            distinct_best(pts, pvals, n_screened.max(1), DISTINCT_DIST)
                .into_iter()
                .map(|i| i + n_anchors),
        );
        if chosen.is_empty() {
            // nothing evaluable: polish from the first screened point, to report its failure
            chosen.push(n_anchors.min(starts.len() - 1));
        }
        let budget = self.opts.polish_evals.unwrap_or(300);
        let coarse_cfg = NmConfig {
            max_evals: budget,
            patience: effort.coarse_patience * d as u32,
            ftol: COARSE_FTOL,
        };
        let coarse_starts: Vec<(&[f64], f64)> = chosen
            .iter()
            .map(|&i| {
                (
                    starts[i].as_slice(),
                    if i < n_anchors { 0.03 } else { 0.08 },
                )
            })
            .collect();
        // a run's first solve is at its start, which was screened: from that solve's state
        let histories = chosen
            .iter()
            .map(|&i| {
                let mut h = Nearby::default();
                if screened[i].0.is_finite() {
                    h.record(&starts[i], &screened[i].1);
                }
                h
            })
            .collect();
        let mut phase_a = self.polish_all(kind, coarse, &coarse_starts, histories, coarse_cfg);
        if self.cancelled() {
            return Err(FitError::Cancelled);
        }
        phase_a.sort_by(|a, b| a.f.total_cmp(&b.f));
        let mut best = phase_a.first().cloned().unwrap_or_else(|| Polished {
            x: starts[0].clone(),
            f: f64::INFINITY,
            nearby: Nearby::default(),
        });
        if self.coarse.is_some() {
            // the full set, from the best distinct coarse optima and from the anchors. The
            // anchors (STD: the GGX and Beckmann shapes) also stay candidates for STD's result
            // as they are (nesting)
            let xs: Vec<Vec<f64>> = phase_a.iter().map(|p| p.x.clone()).collect();
            let fs: Vec<f64> = phase_a.iter().map(|p| p.f).collect();
            let mut tops: Vec<&Polished> =
                distinct_best(&xs, &fs, effort.fine_starts, DISTINCT_DIST)
                    .into_iter()
                    .map(|i| &phase_a[i])
                    .collect();
            if tops.is_empty() {
                tops.extend(phase_a.first());
            }
            let fine_cfg = NmConfig {
                max_evals: (budget / 4).max(8),
                patience: effort.fine_patience * d as u32,
                ftol: FINE_FTOL,
            };
            let mut fine_starts: Vec<(&[f64], f64)> =
                tops.iter().map(|t| (t.x.as_slice(), 0.01)).collect();
            // STD's best anchor is polished on the full set too, in STD's space: the coarse set
            // samples a narrow peak sparsely, and its optima near an anchor can lie in another
            // basin than the full set's (chrome: from the GGX optimum at γ = 2 the full set
            // descends to σ ≈ 0.0051, γ ≈ 1.81, 1.4 % lower, which no coarse optimum led to)
            // (fast: the best anchor on the coarse set is enough, the others' full-set polishes
            // changed no fit of the 20 NBRDF materials × seeds 0–3; thorough: every anchor)
            let mut by_value: Vec<usize> = (0..n_anchors).collect();
            by_value.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
            let n_fine = if effort.all_anchors { n_anchors } else { 1 };
            fine_starts.extend(
                by_value
                    .iter()
                    .take(n_fine)
                    .map(|&a| (starts[a].as_slice(), 0.03)),
            );
            // a fine run starts cold: the coarse run's states (their trust boxes settled on the
            // coarse set's optima) mostly miss the full set's optima, and each miss costs a
            // full descent, more than a cold start
            let histories = fine_starts.iter().map(|_| Nearby::default()).collect();
            let fine = self.polish_all(kind, self.prep, &fine_starts, histories, fine_cfg);
            best.f = f64::INFINITY;
            for p in fine {
                if p.f < best.f {
                    best = p;
                }
            }
            if self.cancelled() {
                return Err(FitError::Cancelled);
            }
        }
        self.report(
            kind,
            0,
            1 + (self.evals.load(Ordering::Relaxed) / 32).min(u32::MAX as u64 - 1) as u32,
            best.f,
        );
        Ok((decode_fast(kind, &best.x, &bd), best.nearby.start(&best.x)))
    }

    /// Exact factors of every channel for a shape (fast preset, and scoring alternatives): a
    /// candidate with each channel's ε. Free factors are solved side by side from `warm`, the
    /// solver's state at a nearby shape.
    pub(super) fn exact_factors(
        &self,
        kind: ModelKind,
        sh: &Shape,
        warm: &[lad::Warm; 3],
    ) -> Option<(Candidate, [f64; 3])> {
        let mut sc = Scratch::default();
        self.evals.fetch_add(1, Ordering::Relaxed);
        if !sc.fill(kind, sh, &self.prep.geom, self.smith) {
            return None;
        }
        let rules: [FactorRule; 3] = std::array::from_fn(|c| {
            let fix = if c == 0 { self.red_b_fix(kind) } else { None };
            self.rule(kind, c, fix)
        });
        let mut warm = *warm;
        let lads: [Lad; 3] = if rules.iter().all(FactorRule::free) {
            solve3_warm(self.prep, &rules, &mut sc, &mut warm)
        } else {
            std::array::from_fn(|c| solve(&self.prep.m[c], rules[c], &mut sc))
        };
        let cand = Candidate {
            kind,
            shape: *sh,
            a: lads.map(|l| l.a),
            b: lads.map(|l| l.b),
            warm,
            channel_fresnel: None,
            anchor: None,
        };
        Some((cand, lads.map(|l| l.sum_abs / self.n())))
    }
}

/// The fast preset's coarse set keeps every `COARSE_STEP`-th pair …
pub(super) const COARSE_STEP: usize = 4;
/// … when the full set has at least this many pairs.
pub(super) const COARSE_MIN_PAIRS: usize = 8000;

/// Screened points that start polishes lie at least this far apart (max norm in the unit cube):
/// a fifth of each parameter's range, so two starts do not fall in one basin (chrome's
/// Beckmann basins, σ ≈ 0.005 at ni ≈ 3 and σ ≈ 0.011 at ni ≈ 2.35, lie 0.31 apart).
pub(super) const DISTINCT_DIST: f64 = 0.2;

/// How much a search preset spends beyond its option defaults (population, `polish_starts`,
/// `polish_evals`, which the options resolve): `fast` the least that finds the better basin on
/// every material of the project's trials, `thorough` about 10× more, every distinct basin
/// polished on the full set and each polish run until it stops improving for a long while.
#[derive(Debug, Clone, Copy)]
pub(super) struct Effort {
    /// Full-set polishes, from the best coarse optima of distinct regions.
    fine_starts: usize,
    /// Screened starts of STD's coarse polishes besides its GGX and Beckmann anchors.
    anchored_screened: usize,
    /// Coarse-set patience per dimension.
    coarse_patience: u32,
    /// Full-set patience per dimension.
    fine_patience: u32,
    /// Whether every anchor of STD is polished on both sets (else the Beckmann anchor is not
    /// polished, and only the best on the full set).
    all_anchors: bool,
}

impl Effort {
    pub(super) fn of(preset: Preset) -> Effort {
        match preset {
            Preset::Thorough => Effort {
                fine_starts: THOROUGH_FINE_STARTS,
                anchored_screened: THOROUGH_FINE_STARTS,
                coarse_patience: 2 * COARSE_PATIENCE,
                fine_patience: 3 * FINE_PATIENCE,
                all_anchors: true,
            },
            Preset::Fast | Preset::Paper => Effort {
                fine_starts: FINE_STARTS,
                anchored_screened: 1,
                coarse_patience: COARSE_PATIENCE,
                fine_patience: FINE_PATIENCE,
                all_anchors: false,
            },
        }
    }
}

/// The thorough preset polishes up to this many distinct coarse optima on the full set (it
/// starts 16 coarse polishes, `polish_starts`).
const THOROUGH_FINE_STARTS: usize = 16;

/// Full-set polishes, started from the best coarse optima of distinct regions (at least
/// [`DISTINCT_DIST`] apart). One is enough once the full-set polish runs to convergence
/// ([`FINE_PATIENCE`]): in a trial over the 20 NBRDF materials × 4 models × seeds 0–2, a second
/// one changed no fit by more than 0.3 %, for about 15 % more time.
pub(super) const FINE_STARTS: usize = 1;

/// Coarse-set Nelder–Mead stops after this many iterations per dimension without a relative
/// improvement of [`COARSE_FTOL`]. Valleys along ni are long and shallow and the upper ni bound
/// is a face metals press against: a simplex there makes many iterations of contractions without
/// a new best before it turns down the valley (chrome Beckmann stopped at ni ≈ 2.96 with 3 per
/// dimension on 5 seeds of 10, ε 3 % above the valley's floor at ni ≈ 2.35).
pub(super) const COARSE_PATIENCE: u32 = 6;

/// Coarse-set Nelder–Mead counts an iteration as an improvement when the best ε fell by more
/// than this fraction. The coarse polish only has to find the basin: the full-set polish after
/// it refines the optimum to [`FINE_FTOL`].
pub(super) const COARSE_FTOL: f64 = 1e-5;

/// The full-set polish's relative improvement threshold.
const FINE_FTOL: f64 = 1e-8;

/// The full-set polish stops after this many iterations per dimension without a relative
/// improvement of [`FINE_FTOL`]. The optimum on the full set can lie far from the coarse one
/// along a shallow valley (brass Beckmann: from ni = 3, σ ≈ 0.012 on the coarse set to
/// ni ≈ 2.05, σ ≈ 0.024), and with 2 per dimension the polish stopped on the way, at ni ≈ 2.93
/// with ε 4 % above the valley's floor, on seed 1 of 0–9.
pub(super) const FINE_PATIENCE: u32 = 3;

/// Side-by-side polishes stop a run whose best point is this close (max norm in the unit cube
/// of the search space) to a better run's best: both are descending into one basin, and the
/// better one is enough. 0.02 is 2 % of each parameter's range: far below the distance between
/// distinct basins, well above where two runs into one basin meet.
pub(super) const MERGE_DIST: f64 = 0.02;

/// A polish's outcome: its best point in the unit cube, the value there, and the run's solves.
#[derive(Clone)]
pub(super) struct Polished {
    x: Vec<f64>,
    f: f64,
    nearby: Nearby,
}

/// The fast preset's fit of one model. `deps` are the GGX and Beckmann candidates STD starts
/// from: STD keeps the best of its own optimum and their shapes by the total ε (nesting).
pub(super) fn fit(ctx: &Ctx, kind: ModelKind, deps: &[&Candidate]) -> Result<Candidate, FitError> {
    let mut anchors = Vec::new();
    for c in deps {
        let mut sh = c.shape;
        sh.gamma = if c.kind == ModelKind::Ggx {
            Some(2.0)
        } else {
            None
        };
        anchors.push((sh, c.warm));
    }
    let shapes: Vec<Shape> = anchors.iter().map(|s| s.0).collect();
    let own = fast_candidate(ctx, kind, &shapes)?;
    // nesting: keep the best of STD's optimum and the GGX / Beckmann shapes
    let mut best = (
        own.clone(),
        ctx.finish(&own).map_or(f64::INFINITY, |s| s.1.eps),
    );
    // (solved side by side, compared in order)
    let alternatives: Vec<Option<(Candidate, f64)>> = anchors
        .par_iter()
        .map(|(sh, warm)| {
            let (c, _) = ctx.exact_factors(kind, sh, warm)?;
            let eps = ctx.finish(&c)?.1.eps;
            Some((c, eps))
        })
        .collect();
    for (c, eps) in alternatives.into_iter().flatten() {
        if eps < best.1 {
            best = (c, eps);
        }
    }
    Ok(best.0)
}

/// The fast preset's fit of one model: the red shape search, then exact factors everywhere.
pub(super) fn fast_candidate(
    ctx: &Ctx,
    kind: ModelKind,
    anchors: &[Shape],
) -> Result<Candidate, FitError> {
    let (shape, warm) = ctx.fast_red(kind, anchors)?;
    let (cand, e) = ctx
        .exact_factors(kind, &shape, &warm)
        .ok_or_else(|| FitError::NotFittable(format!("model {kind}: no evaluable shape found")))?;
    for c in 1..3u8 {
        ctx.report(kind, c, 0, e[c as usize]);
    }
    Ok(cand)
}
