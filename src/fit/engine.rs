//! The per-channel fitting procedure of the seed for the four models, with the two presets.
//!
//! For every model: the red channel fits the shape (ni, σ, γ for STD; ni, σ for GGX and
//! Beckmann; ni, B, C for Löw) together with its factors; green and blue then fit only their
//! factors with the shape fixed (design.md, "Fitting").
//!
//! - `paper`: the seed's GA ([`super::ga`]) on the red shape — with ρs,R fixed to 1 for
//!   Cook–Torrance (Löw's red A is a GA parameter) and ρ by the seed's normal-incidence rule —
//!   then the GA again on the green and blue factors alone, each evaluation O(log N) through
//!   [`SortedL1`] (the same sum, reordered).
//! - `fast`: the model is linear in ρ and the specular factor once the shape is fixed, so for any
//!   shape the L1-optimal factors are computed exactly ([`super::lad`]) and the search runs over
//!   the shape alone, scored by the ε of all three channels (option `shape_on_all_channels`; the
//!   seed scores red alone, which on red-plastic picks a broad lobe that explains red's diffuse
//!   and fails green and blue — ε 1.53e-2 against 1.40e-2 for the paper GA): a small population of random points in the unit cube of a search space
//!   (ni linear, σ logarithmic, t = 1/γ ∈ [0, 1/γmin) linear with t = 0 exactly Beckmann — so STD
//!   contains GGX (t = ½) and Beckmann; Löw's B on a log1p scale), then Nelder–Mead from the best
//!   few, side by side, a run stopping when its best point meets a better run's ([`MERGE_DIST`]),
//!   each stopped when the best ε stops improving; a run's exact solves start from those of the
//!   nearest shapes it has evaluated ([`super::nearby`]). STD's search is also started from the GGX and
//!   Beckmann optima, and STD's result is the best of its own optimum and those two shapes by the
//!   total ε, which guarantees ε(STD) ≤ ε(GGX), ε(Beckmann) (up to round-off between the STD code
//!   path at γ = 2 and the GGX one). t below 1e-7 (γ above 1e7) is snapped to 0 (Beckmann): the
//!   two differ there by |ΔG1| ≲ 1.5e-8 (std-math.md §4).
//!
//! Models run concurrently (`rayon::join`): with `fast`, GGX and Beckmann side by side, STD as
//! soon as both are done, Löw alongside all of them; with `paper`, where no model needs
//! another's result, all four side by side. Each model has
//! its own context and evaluation count, and nothing a model computes depends on the others'
//! timing, so results are bit-identical whatever the thread count. A model's `wall_s` is its own
//! span from start to end; spans overlap, so they do not add up to the material's wall time, and
//! STD's excludes the GGX and Beckmann fits it starts from (their evaluations are added to STD's
//! count only when they were not asked for).
//!
//! Owns: the procedure, warnings on degenerate inputs. Must not touch: the formulas (`brdf`), the
//! file format (`merl`), async runtimes.

use super::api::{
    Bounds, Comparison, FitError, FitOptions, Lookup, ModelFit, Preset, Progress, RhoRule,
};
use super::ga::{self, GaConfig, Range};
use super::kernel;
use super::lad::{self, Item, Lad, SortedL1};
use super::metrics::{self, Score};
use super::nearby::Nearby;
use super::nm::{self, NmConfig};
use super::rng::{Purpose, StreamKey};
use super::samples::{Geometry, SampleSpec};
use crate::brdf::{Beckmann, Distribution, Ggx, ModelKind, ModelParams, Smith, Std};
use crate::merl::{self, Merl};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// The sample set of a material with its measured values: pairs whose cell is invalid are gone.
pub(crate) struct Prepared {
    /// Geometry of the pairs at which the model is evaluated.
    pub geom: Geometry,
    /// Measured values per channel (1/sr).
    pub m: [Vec<f64>; 3],
    /// Index of each pair's incidence angle in the spec's list.
    pub inc: Vec<u16>,
    /// Pairs in the set before invalid cells were dropped.
    pub n_candidates: usize,
}

fn mv(d: &[f64; 3]) -> merl::Vec3 {
    merl::Vec3::new(d[0], d[1], d[2])
}

impl Prepared {
    /// Every `step`-th pair: the coarse set of the fast preset's global phase.
    pub(crate) fn subsample(&self, step: usize) -> Prepared {
        let keep: Vec<usize> = (0..self.geom.len()).step_by(step.max(1)).collect();
        Prepared {
            geom: self.geom.select(&keep),
            m: std::array::from_fn(|c| keep.iter().map(|&k| self.m[c][k]).collect()),
            inc: keep.iter().map(|&k| self.inc[k]).collect(),
            n_candidates: self.n_candidates,
        }
    }
}

/// Look the set up in the table once; in cell-centre mode the model directions are the centre of
/// each pair's cell.
pub(crate) fn prepare(
    table: &Merl,
    spec: &SampleSpec,
    comparison: Comparison,
    lookup: Lookup,
) -> Prepared {
    let ins = spec.incidence_dirs();
    let outs = spec.outgoing_dirs();
    let mut geom = Geometry::default();
    let mut index = HashMap::new();
    let mut m: [Vec<f64>; 3] = Default::default();
    let mut inc = Vec::new();
    for (j, i) in ins.iter().enumerate() {
        for o in &outs {
            let (iv, ov) = (mv(i), mv(o));
            let value = match lookup {
                Lookup::Nearest => table.lookup(iv, ov),
                Lookup::Trilinear => table.lookup_trilinear(iv, ov),
            };
            let Some(v) = value else { continue };
            if !v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                continue;
            }
            let pushed = match comparison {
                Comparison::ExactPair => geom.push(i, o, &mut index),
                Comparison::CellCentre => {
                    let Some(cell) = merl::cell_of(iv, ov) else {
                        continue;
                    };
                    let (ci, co) = merl::cell_centre_dirs(cell);
                    geom.push(&[ci.x, ci.y, ci.z], &[co.x, co.y, co.z], &mut index)
                }
            };
            if pushed {
                for c in 0..3 {
                    m[c].push(v[c]);
                }
                inc.push(j as u16);
            }
        }
    }
    Prepared {
        geom,
        m,
        inc,
        n_candidates: ins.len() * outs.len(),
    }
}

/// The shape parameters of a lobe (what the red channel fits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shape {
    /// Refractive index.
    pub ni: f64,
    /// Roughness σ (Cook–Torrance).
    pub sigma: f64,
    /// STD γ; `None` is γ = ∞ (Beckmann).
    pub gamma: Option<f64>,
    /// Löw's B.
    pub b: f64,
    /// Löw's C.
    pub c: f64,
}

/// The distribution of a Cook–Torrance shape; `None` for Löw or an invalid shape.
pub(crate) fn distribution(kind: ModelKind, sh: &Shape) -> Option<Distribution> {
    match kind {
        ModelKind::Std => match sh.gamma {
            Some(g) => Std::isotropic(sh.sigma, g).ok().map(Into::into),
            None => Beckmann::isotropic(sh.sigma).ok().map(Into::into),
        },
        ModelKind::Ggx => Ggx::isotropic(sh.sigma).ok().map(Into::into),
        ModelKind::Beckmann => Beckmann::isotropic(sh.sigma).ok().map(Into::into),
        ModelKind::Low => None,
    }
}

/// Per-evaluation scratch buffers, one per sequential search.
#[derive(Default)]
pub(crate) struct Scratch {
    /// The shape s_k.
    pub s: Vec<f64>,
    lam: Vec<f64>,
    items: Vec<Item>,
    /// One selection buffer per channel, for the three channels' solves run side by side.
    items3: [Vec<Item>; 3],
    resid: Vec<f64>,
    /// Warm start of the two-factor solver: the last pin and slope.
    pivot: Option<u32>,
    hint: Option<f64>,
}

/// Fill `sc.s` with the shape of `sh`; false when the shape is not evaluable.
pub(crate) fn fill_shape(
    kind: ModelKind,
    sh: &Shape,
    g: &Geometry,
    smith: Smith,
    sc: &mut Scratch,
) -> bool {
    if kind == ModelKind::Low {
        kernel::low_shape(g, sh.ni, sh.b, sh.c, &mut sc.s);
        return true;
    }
    match distribution(kind, sh) {
        Some(d) => {
            kernel::ct_shape(g, &d, sh.ni, smith, &mut sc.lam, &mut sc.s);
            true
        }
        None => false,
    }
}

/// Σ_k |m_k − a − b·s_k| of the shape of `sh` without storing it (the `paper` objective's
/// case: both factors fixed), bit for bit [`kernel::l1_sum`] after [`fill_shape`]; `None` when the
/// shape is not evaluable.
pub(crate) fn shape_l1(
    kind: ModelKind,
    sh: &Shape,
    g: &Geometry,
    smith: Smith,
    sc: &mut Scratch,
    mab: (&[f64], f64, f64),
) -> Option<f64> {
    if kind == ModelKind::Low {
        return Some(kernel::low_l1(g, sh.ni, sh.b, sh.c, &mut sc.s, mab));
    }
    let d = distribution(kind, sh)?;
    Some(kernel::ct_l1(
        g,
        &d,
        sh.ni,
        smith,
        &mut sc.lam,
        &mut sc.s,
        mab,
    ))
}

thread_local! {
    /// The `paper` objective's buffers, one per worker thread: an evaluation of the default set
    /// would otherwise allocate and free 0.4 MB 300,000 times per model.
    static PAPER_SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Which factors are fixed, and the box of the free ones.
#[derive(Debug, Clone, Copy)]
struct FactorRule {
    a_fix: Option<f64>,
    b_fix: Option<f64>,
    a_max: f64,
    b_max: f64,
}

impl FactorRule {
    /// Both factors free (the fast preset's default).
    fn free(&self) -> bool {
        self.a_fix.is_none() && self.b_fix.is_none()
    }
}

/// The three channels' L1-optimal free factors for the shape in `sc.s`, each warm-started from
/// and updating its `warm`. The solves are independent, so they run side by side: on an
/// otherwise idle pool this halves the wall time of a sequential Nelder–Mead.
fn solve3_warm(
    prep: &Prepared,
    rules: &[FactorRule; 3],
    sc: &mut Scratch,
    warm: &mut [lad::Warm; 3],
) -> [Lad; 3] {
    let s = &sc.s;
    let [i0, i1, i2] = &mut sc.items3;
    let [w0, w1, w2] = warm;
    let one = |c: usize, w: &mut lad::Warm, items: &mut Vec<Item>| {
        let r = &rules[c];
        lad::lad_box_warm(&prep.m[c], s, r.a_max, r.b_max, w, items)
    };
    let (l0, (l1, l2)) = rayon::join(
        || one(0, w0, i0),
        || rayon::join(|| one(1, w1, i1), || one(2, w2, i2)),
    );
    [l0, l1, l2]
}

/// The L1-optimal factors of one channel for the shape in `sc.s`.
fn solve(m: &[f64], rule: FactorRule, sc: &mut Scratch) -> Lad {
    let s = &sc.s;
    let lad = match (rule.a_fix, rule.b_fix) {
        (None, None) => lad::lad_box(
            m,
            s,
            rule.a_max,
            rule.b_max,
            sc.pivot,
            sc.hint,
            &mut sc.items,
        ),
        (Some(a), None) => {
            sc.resid.clear();
            sc.resid.extend(m.iter().map(|v| v - a));
            let b = lad::factor_nonneg(&sc.resid, s, &mut sc.items).min(rule.b_max);
            Lad {
                a,
                b,
                sum_abs: lad::l1(m, s, a, b),
                pivot: 0,
            }
        }
        (None, Some(b)) => {
            sc.resid.clear();
            sc.resid.extend(m.iter().zip(s).map(|(v, s)| v - b * s));
            let a = lad::offset_nonneg(&sc.resid, &mut sc.items).min(rule.a_max);
            Lad {
                a,
                b,
                sum_abs: lad::l1(m, s, a, b),
                pivot: 0,
            }
        }
        (Some(a), Some(b)) => Lad {
            a,
            b,
            sum_abs: lad::l1(m, s, a, b),
            pivot: 0,
        },
    };
    if rule.free() {
        sc.pivot = Some(lad.pivot);
        sc.hint = Some(lad.b);
    }
    lad
}

fn model_tag(kind: ModelKind) -> u64 {
    match kind {
        ModelKind::Std => 0,
        ModelKind::Ggx => 1,
        ModelKind::Beckmann => 2,
        ModelKind::Low => 3,
    }
}

/// Smallest t = 1/γ kept distinct from 0 (Beckmann).
const T_SNAP: f64 = 1e-7;

/// Fast search space: unit cube → shape.
fn decode_fast(kind: ModelKind, u: &[f64], b: &Bounds) -> Shape {
    let cl = |x: f64| x.clamp(0.0, 1.0);
    let ni = b.ni[0] + (b.ni[1] - b.ni[0]) * cl(u[0]);
    let mut sh = Shape {
        ni,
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

fn t_max(b: &Bounds) -> f64 {
    // γ > γmin strictly
    (1.0 / b.gamma[0]) * (1.0 - 1e-9)
}

/// Inverse of [`decode_fast`] (for seeding STD from the GGX and Beckmann optima).
fn encode_fast(kind: ModelKind, sh: &Shape, b: &Bounds) -> Vec<f64> {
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

fn fast_dim(kind: ModelKind) -> usize {
    match kind {
        ModelKind::Std | ModelKind::Low => 3,
        _ => 2,
    }
}

/// A fitted model before scoring: shape and the factors of each channel.
#[derive(Debug, Clone)]
struct Candidate {
    kind: ModelKind,
    shape: Shape,
    a: [f64; 3],
    b: [f64; 3],
    /// The factor solver's state at this shape (fast preset): STD solves again at the GGX and
    /// Beckmann shapes, from theirs.
    warm: [lad::Warm; 3],
}

struct Ctx<'a> {
    prep: &'a Prepared,
    /// The coarse set of the fast preset's global phase (every 4th pair), when the set is large.
    coarse: Option<&'a Prepared>,
    opts: FitOptions,
    smith: Smith,
    /// a = ρ/π fixed by the seed's rule, per channel.
    rho_fixed: Option<[f64; 3]>,
    progress: &'a (dyn Fn(&Progress) + Sync),
    cancel: &'a AtomicBool,
    evals: AtomicU64,
    best_bits: AtomicU64,
}

impl Ctx<'_> {
    fn n(&self) -> f64 {
        self.prep.geom.len() as f64
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    fn rule(&self, kind: ModelKind, channel: usize, b_fix: Option<f64>) -> FactorRule {
        let bd = &self.opts.bounds;
        FactorRule {
            a_fix: self.rho_fixed.map(|r| r[channel]),
            b_fix,
            a_max: bd.rho_max / PI,
            b_max: if kind == ModelKind::Low {
                bd.a_max
            } else {
                bd.ks_max
            },
        }
    }

    /// The red factor fixed by the options (Cook–Torrance with `fit_red_ks` false: 1).
    fn red_b_fix(&self, kind: ModelKind) -> Option<f64> {
        (kind != ModelKind::Low && self.opts.fit_red_ks == Some(false)).then_some(1.0)
    }

    /// Emit a progress report; `best_eps` is `f64::MAX` until a finite ε is known (nothing
    /// non-finite leaves the crate).
    fn report(&self, kind: ModelKind, channel: u8, generation: u32, best: f64) {
        (self.progress)(&Progress {
            model: kind,
            channel,
            generation,
            evaluations: self.evals.load(Ordering::Relaxed),
            best_eps: if best.is_finite() { best } else { f64::MAX },
        });
    }

    /// Red-channel ε of a shape with its factors solved under `rule`; +∞ when not evaluable or
    /// cancelled.
    fn red_eps(
        &self,
        kind: ModelKind,
        prep: &Prepared,
        sh: &Shape,
        b_fix: Option<f64>,
        sc: &mut Scratch,
        warm: &mut [lad::Warm; 3],
    ) -> f64 {
        if self.cancelled() {
            return f64::INFINITY;
        }
        let e = self.evals.fetch_add(1, Ordering::Relaxed) + 1;
        if !fill_shape(kind, sh, &prep.geom, self.smith, sc) {
            return f64::INFINITY;
        }
        let channels = if self.opts.shape_on_all_channels == Some(true) {
            3
        } else {
            1
        };
        let rules: [FactorRule; 3] =
            std::array::from_fn(|c| self.rule(kind, c, if c == 0 { b_fix } else { None }));
        if channels == 3 && rules.iter().all(FactorRule::free) {
            // add the sums in channel order, so the result does not depend on the threads
            let [l0, l1, l2] = solve3_warm(prep, &rules, sc, warm);
            let eps =
                ((l0.sum_abs + l1.sum_abs) + l2.sum_abs) / (3 * prep.geom.len().max(1)) as f64;
            return self.note_eps(kind, e, eps);
        }
        let mut total = 0.0;
        for (c, w) in warm.iter_mut().enumerate().take(channels) {
            let rule = rules[c];
            total += if rule.free() {
                lad::lad_box_warm(&prep.m[c], &sc.s, rule.a_max, rule.b_max, w, &mut sc.items)
                    .sum_abs
            } else {
                solve(&prep.m[c], rule, sc).sum_abs
            };
        }
        let eps = total / (channels * prep.geom.len().max(1)) as f64;
        self.note_eps(kind, e, eps)
    }

    /// Record ε of evaluation number `e` in the best so far, with a progress report every 32.
    fn note_eps(&self, kind: ModelKind, e: u64, eps: f64) -> f64 {
        if eps.is_finite() {
            let prev = self.best_bits.fetch_min(eps.to_bits(), Ordering::Relaxed);
            if e.is_multiple_of(32) {
                self.report(
                    kind,
                    0,
                    (e / 32) as u32,
                    f64::from_bits(prev.min(eps.to_bits())),
                );
            }
        }
        eps
    }

    // ---------------------------------------------------------------- fast preset

    /// Nelder–Mead in the unit cube of the fast search space on `prep`, from each of `starts`
    /// (a point and its initial simplex step), side by side; a run whose best point comes
    /// within [`MERGE_DIST`] of a better run's stops there ([`nm::minimize_merged`]). A run's
    /// factor solves start from those of the nearest shapes it has evaluated ([`Nearby`]). Returns
    /// each run's best point (clamped into the cube) and value, in the order of `starts`.
    fn polish_all(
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

    /// The fast preset's red-channel shape search: random points and the seeds on the coarse
    /// set, Nelder–Mead from the best few on the coarse set, then Nelder–Mead on the full set
    /// from the best coarse optimum. Returns the shape with the factor solver's state there.
    fn fast_red(
        &self,
        kind: ModelKind,
        seeds: &[Shape],
    ) -> Result<(Shape, [lad::Warm; 3]), FitError> {
        let d = fast_dim(kind);
        let bd = self.opts.bounds;
        let key = StreamKey {
            seed: self.opts.seed,
            model: model_tag(kind),
            channel: 0,
        };
        let coarse = self.coarse.unwrap_or(self.prep);
        let pop = self.opts.population.unwrap_or(24);
        let n_seeds = seeds.len();
        let mut starts: Vec<Vec<f64>> = seeds.iter().map(|sh| encode_fast(kind, sh, &bd)).collect();
        starts.extend((0..pop).map(|i| {
            let mut s = key.stream(0, Purpose::Starts, i as u64);
            (0..d).map(|_| s.uniform()).collect::<Vec<f64>>()
        }));
        let b_fix = self.red_b_fix(kind);
        let screened: Vec<(f64, [lad::Warm; 3])> = starts
            .par_iter()
            .map(|u| {
                let mut sc = Scratch::default();
                let mut warm = [lad::Warm::default(); 3];
                let e = self.red_eps(
                    kind,
                    coarse,
                    &decode_fast(kind, u, &bd),
                    b_fix,
                    &mut sc,
                    &mut warm,
                );
                (e, warm)
            })
            .collect();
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
        let mut order: Vec<usize> = (n_seeds..starts.len()).collect();
        order.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]).then(a.cmp(&b)));
        let mut chosen: Vec<usize> = (0..n_seeds).collect();
        // with seeds (STD from the GGX and Beckmann optima) one random start is enough;
        // GGX and Beckmann (two shape parameters) use half of them, rounded up: with the default
        // patience a second start changed no ε on the 20 NBRDF materials
        let n_random = self.opts.polish_starts.unwrap_or(2);
        let n_random = match kind {
            _ if n_seeds > 0 => n_random.min(1),
            ModelKind::Ggx | ModelKind::Beckmann => n_random.div_ceil(2),
            _ => n_random,
        };
        chosen.extend(order.iter().take(n_random));
        if chosen.is_empty() {
            chosen.extend(order.first());
        }
        let budget = self.opts.polish_evals.unwrap_or(300);
        let coarse_cfg = NmConfig {
            max_evals: budget,
            patience: coarse_patience(kind) * d as u32,
            ftol: COARSE_FTOL,
        };
        let coarse_starts: Vec<(&[f64], f64)> = chosen
            .iter()
            .map(|&i| (starts[i].as_slice(), if i < n_seeds { 0.03 } else { 0.08 }))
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
            // the full set, from the best distinct coarse optima. The seeds (STD: the GGX and
            // Beckmann shapes) are optima of the full set already and stay candidates for STD's
            // result (nesting); polishing the better of them again on the full set as well
            // improved STD's ε by at most 0.56 % on the 20 NBRDF materials (specular-red-phenolic;
            // chrome 0.16 %, the others ≤ 0.014 %), for 13 % of the median material's wall time
            let mut tops: Vec<&Polished> = Vec::new();
            for p in &phase_a {
                if tops.len() < FINE_STARTS && !tops.iter().any(|t| t.x == p.x) {
                    tops.push(p);
                }
            }
            let fine_cfg = NmConfig {
                max_evals: (budget / 4).max(8),
                patience: 2 * d as u32,
                ftol: 1e-8,
            };
            let fine_starts: Vec<(&[f64], f64)> =
                tops.iter().map(|t| (t.x.as_slice(), 0.01)).collect();
            // a fine run starts cold: from the coarse run's states (the pins renumbered), the
            // trust boxes, settled on the coarse set's optima, missed the full set's so often
            // that the descents this added cost 5 times the cold starts saved (cherry-235,
            // teflon)
            let histories = tops.iter().map(|_| Nearby::default()).collect();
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
    fn exact_factors(
        &self,
        kind: ModelKind,
        sh: &Shape,
        warm: &[lad::Warm; 3],
    ) -> Option<(Candidate, [f64; 3])> {
        let mut sc = Scratch::default();
        self.evals.fetch_add(1, Ordering::Relaxed);
        if !fill_shape(kind, sh, &self.prep.geom, self.smith, &mut sc) {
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
        };
        Some((cand, lads.map(|l| l.sum_abs / self.n())))
    }

    // ---------------------------------------------------------------- paper preset

    fn paper_ranges(&self, kind: ModelKind) -> (Vec<Range>, bool) {
        let bd = &self.opts.bounds;
        let mut r = vec![Range::closed(bd.ni[0], bd.ni[1])];
        match kind {
            ModelKind::Low => {
                r.push(Range::closed(0.0, bd.b_max));
                r.push(Range::closed(0.0, bd.c_max));
            }
            _ => {
                r.push(Range::closed(bd.sigma[0], bd.sigma[1]));
                if kind == ModelKind::Std {
                    r.push(Range {
                        lo: bd.gamma[0],
                        hi: bd.gamma[1],
                        open_lo: true,
                    });
                }
            }
        }
        // the red factor is a GA parameter for Löw, and for Cook–Torrance when not fixed to 1
        let factor_param = kind == ModelKind::Low || self.opts.fit_red_ks == Some(true);
        if factor_param {
            let hi = if kind == ModelKind::Low {
                bd.a_max
            } else {
                bd.ks_max
            };
            r.push(Range::closed(0.0, hi));
        }
        (r, factor_param)
    }

    fn decode_paper(kind: ModelKind, x: &[f64], factor_param: bool) -> (Shape, Option<f64>) {
        let mut sh = Shape {
            ni: x[0],
            sigma: 0.0,
            gamma: None,
            b: 0.0,
            c: 0.0,
        };
        let next = match kind {
            ModelKind::Low => {
                sh.b = x[1];
                sh.c = x[2];
                3
            }
            ModelKind::Std => {
                sh.sigma = x[1];
                sh.gamma = Some(x[2]);
                3
            }
            ModelKind::Ggx => {
                sh.sigma = x[1];
                sh.gamma = Some(2.0);
                2
            }
            ModelKind::Beckmann => {
                sh.sigma = x[1];
                2
            }
        };
        (sh, factor_param.then(|| x[next]))
    }

    fn paper_cfg(&self) -> GaConfig {
        GaConfig::seed(
            self.opts.population.unwrap_or(5000),
            self.opts.generations.unwrap_or(100),
        )
    }

    fn paper_fit(&self, kind: ModelKind) -> Result<Candidate, FitError> {
        let (ranges, factor_param) = self.paper_ranges(kind);
        let key = |channel| StreamKey {
            seed: self.opts.seed,
            model: model_tag(kind),
            channel,
        };
        let red_fix = self.red_b_fix(kind);
        let objective = |x: &[f64]| {
            let (sh, bx) = Self::decode_paper(kind, x, factor_param);
            // the GA's own evaluation counter is authoritative; do not double count here
            PAPER_SCRATCH.with_borrow_mut(|sc| {
                let rule = self.rule(kind, 0, bx.or(red_fix));
                let (m, g) = (&self.prep.m[0], &self.prep.geom);
                if let (Some(a), Some(b)) = (rule.a_fix, rule.b_fix) {
                    // the seed's case (ρ by its rule, the red factor fixed or a GA parameter):
                    // the sum alone, the shape never stored
                    return shape_l1(kind, &sh, g, self.smith, sc, (m, a, b))
                        .map_or(f64::INFINITY, |sum| sum / self.n());
                }
                if !fill_shape(kind, &sh, g, self.smith, sc) {
                    return f64::INFINITY;
                }
                solve(m, rule, sc).sum_abs / self.n()
            })
        };
        let base = self.evals.load(Ordering::Relaxed);
        let mut on_gen = |g: u32, e: u64, best: f64| {
            self.evals.store(base + e, Ordering::Relaxed);
            self.report(kind, 0, g, best);
        };
        let red = ga::run(
            &ranges,
            self.paper_cfg(),
            key(0),
            &objective,
            &mut on_gen,
            self.cancel,
        )
        .ok_or(FitError::Cancelled)?;
        let (shape, bx) = Self::decode_paper(kind, &red.best, factor_param);
        let mut sc = Scratch::default();
        if !fill_shape(kind, &shape, &self.prep.geom, self.smith, &mut sc) {
            return Err(FitError::NotFittable(
                "the GA found no evaluable shape".into(),
            ));
        }
        let red_lad = solve(&self.prep.m[0], self.rule(kind, 0, bx.or(red_fix)), &mut sc);
        let (mut a, mut b) = ([red_lad.a, 0.0, 0.0], [red_lad.b, 0.0, 0.0]);
        let s = sc.s.clone();
        for c in 1..3usize {
            let rule = self.rule(kind, c, None);
            let m = &self.prep.m[c];
            let n = self.n();
            let range = [Range::closed(0.0, rule.b_max)];
            let base = self.evals.load(Ordering::Relaxed);
            let mut on_gen = |g: u32, e: u64, best: f64| {
                self.evals.store(base + e, Ordering::Relaxed);
                self.report(kind, c as u8, g, best);
            };
            let out = match rule.a_fix {
                Some(a_fix) => {
                    let r: Vec<f64> = m.iter().map(|v| v - a_fix).collect();
                    let sorted = SortedL1::new(&r, &s);
                    let obj = |x: &[f64]| sorted.eval(x[0]) / n;
                    ga::run(
                        &range,
                        self.paper_cfg(),
                        key(c as u64),
                        &obj,
                        &mut on_gen,
                        self.cancel,
                    )
                }
                None => {
                    let obj = |x: &[f64]| {
                        let r: Vec<f64> = m.iter().zip(&s).map(|(v, s)| v - x[0] * s).collect();
                        let mut items = Vec::new();
                        let a = lad::offset_nonneg(&r, &mut items).min(rule.a_max);
                        lad::l1(m, &s, a, x[0]) / n
                    };
                    ga::run(
                        &range,
                        self.paper_cfg(),
                        key(c as u64),
                        &obj,
                        &mut on_gen,
                        self.cancel,
                    )
                }
            }
            .ok_or(FitError::Cancelled)?;
            let mut sc2 = Scratch {
                s: s.clone(),
                ..Default::default()
            };
            let lad = solve(m, self.rule(kind, c, Some(out.best[0])), &mut sc2);
            a[c] = lad.a;
            b[c] = lad.b;
        }
        Ok(Candidate {
            kind,
            shape,
            a,
            b,
            warm: Default::default(),
        })
    }

    // ---------------------------------------------------------------- scoring

    /// Params and score of a candidate, the score computed from the params as reported.
    fn finish(&self, cand: &Candidate) -> Option<(ModelParams, Score)> {
        let bd = &self.opts.bounds;
        let rho: [f64; 3] = std::array::from_fn(|c| (cand.a[c] * PI).clamp(0.0, bd.rho_max));
        let sh = &cand.shape;
        let params = match cand.kind {
            ModelKind::Low => ModelParams {
                model: ModelKind::Low,
                rho,
                ks: None,
                a: Some(cand.b),
                ni: sh.ni,
                sigma: None,
                gamma: None,
                b: Some(sh.b),
                c: Some(sh.c),
            },
            kind => ModelParams {
                model: kind,
                rho,
                ks: Some(cand.b),
                a: None,
                ni: sh.ni,
                sigma: Some(sh.sigma),
                gamma: match kind {
                    ModelKind::Ggx => Some(2.0),
                    ModelKind::Beckmann => None,
                    _ => sh.gamma,
                },
                b: None,
                c: None,
            },
        };
        let mut sc = Scratch::default();
        if !fill_shape(cand.kind, sh, &self.prep.geom, self.smith, &mut sc) {
            return None;
        }
        let a: [f64; 3] = std::array::from_fn(|c| rho[c] / PI);
        let s = &sc.s;
        let score = metrics::score(&self.prep.m, |c, k| a[c] + cand.b[c] * s[k]);
        (score.eps.is_finite() && score.rmse.is_finite()).then_some((params, score))
    }
}

/// Warnings about a fit: degenerate data, parameters at their bounds.
fn warnings(ctx: &Ctx, p: &ModelParams, extra: &[String]) -> Vec<String> {
    let mut w: Vec<String> = extra.to_vec();
    let bd = &ctx.opts.bounds;
    let at = |v: f64, lo: f64, hi: f64| {
        (v - lo).abs() <= 1e-6 * (hi - lo) || (hi - v).abs() <= 1e-6 * (hi - lo)
    };
    if at(p.ni, bd.ni[0], bd.ni[1]) {
        w.push(format!(
            "ni = {} is at a bound of [{}, {}]",
            p.ni, bd.ni[0], bd.ni[1]
        ));
    }
    if let Some(s) = p.sigma
        && at(s, bd.sigma[0], bd.sigma[1])
    {
        w.push(format!(
            "sigma = {s} is at a bound of [{}, {}]: the lobe may be beyond what the model can express",
            bd.sigma[0], bd.sigma[1]
        ));
    }
    if p.model == ModelKind::Std
        && let Some(g) = p.gamma
        && g < bd.gamma[0] * 1.001
    {
        w.push(format!("gamma = {g} is at its lower bound {}", bd.gamma[0]));
    }
    let f = p.ks.or(p.a).unwrap_or([0.0; 3]);
    if f.iter().all(|x| *x == 0.0) {
        w.push(
            "no specular lobe was found (factor 0 in every channel): the shape parameters are arbitrary"
                .into(),
        );
    }
    w
}

/// The seed's ρ rule: a = ρ/π = the mean measured value at the lowest incidence angle with valid
/// pairs (θi = 0 normally), per channel.
fn seed_rho(prep: &Prepared, notes: &mut Vec<String>, spec: &SampleSpec) -> [f64; 3] {
    let j0 = prep.inc.iter().copied().min().unwrap_or(0);
    if j0 != 0 {
        notes.push(format!(
            "no valid pair at normal incidence: the diffuse rule used theta_i = {:.2} deg",
            spec.incidence_angles()
                .get(j0 as usize)
                .copied()
                .unwrap_or(0.0)
                .to_degrees()
        ));
    }
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for k in 0..prep.inc.len() {
        if prep.inc[k] == j0 {
            n += 1;
            for (c, acc) in sum.iter_mut().enumerate() {
                *acc += prep.m[c][k];
            }
        }
    }
    std::array::from_fn(|c| sum[c] / n.max(1) as f64)
}

/// The fast preset's coarse set keeps every `COARSE_STEP`-th pair …
const COARSE_STEP: usize = 4;
/// … when the full set has at least this many pairs.
const COARSE_MIN_PAIRS: usize = 8000;

/// Full-set polishes, started from the best coarse optima.
const FINE_STARTS: usize = 1;

/// Coarse-set Nelder–Mead stops after this many iterations per dimension without a relative
/// improvement of [`COARSE_FTOL`]. STD keeps 4 (3 cost aluminium 0.33 % of ε; with merged
/// polishes 3 stops short on the γ = 40 cell-centre recovery of `tests/fit_recovery.rs`, ε
/// 2.3e-4 where 1e-6 is required); for the others
/// 3 saves ~10 % of their evaluations and, with GGX and Beckmann's single start, cost at most
/// 0.22 % of ε on the 20 NBRDF materials (nickel GGX; all other ratios ≤ 1.0008; both measured
/// with the tolerance at 1e-6).
fn coarse_patience(kind: ModelKind) -> u32 {
    if kind == ModelKind::Std { 4 } else { 3 }
}

/// Coarse-set Nelder–Mead counts an iteration as an improvement when the best ε fell by more
/// than this fraction. The full-set polish after it refines the optimum anyway: 1e-5 instead of
/// 1e-6 took 3–6 % off the median material's wall time in same-sitting A/B runs on the 20 NBRDF
/// materials, for at most +0.14 % of ε (aluminium Beckmann; every other fit within +0.04 %).
const COARSE_FTOL: f64 = 1e-5;

/// Side-by-side polishes stop a run whose best point is this close (max norm in the unit cube
/// of the search space) to a better run's best: both are descending into one basin. On the 20
/// NBRDF materials all three of STD's coarse polishes ended at one point on 14 (a replay of the
/// recorded paths gave 24 %, 32 % and 40 % fewer of their evaluations at 0.005, 0.02 and
/// 0.05); at 0.02 STD's evaluations fell 9,352 → 6,473 and Löw's 5,695 → 4,322, for ε within
/// +0.24 % (blue-acrylic Löw; every other fit within +0.09 %).
const MERGE_DIST: f64 = 0.02;

/// A polish's outcome: its best point in the unit cube, the value there, and the run's solves.
#[derive(Clone)]
struct Polished {
    x: Vec<f64>,
    f: f64,
    nearby: Nearby,
}

/// Fewest valid pairs a fit needs.
const MIN_PAIRS: usize = 16;

/// See [`super::fit_material`].
pub(crate) fn fit_material(
    table: &Merl,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    opts.validate()?;
    let opts = opts.resolved();
    let prep = prepare(table, &opts.samples, opts.comparison, opts.lookup);
    fit_prepared(&prep, &opts, progress, cancel)
}

/// Fit a prepared sample set (`opts` resolved).
pub(crate) fn fit_prepared(
    prep: &Prepared,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    let n = prep.geom.len();
    if n < MIN_PAIRS {
        return Err(FitError::NotFittable(format!(
            "only {n} of the sample set's {} pairs fall on valid cells; at least {MIN_PAIRS} are needed",
            prep.n_candidates
        )));
    }
    let mut notes = Vec::new();
    let dropped = prep.n_candidates - n;
    if dropped * 2 > prep.n_candidates {
        notes.push(format!(
            "{dropped} of {} sample pairs fell on invalid cells and were skipped",
            prep.n_candidates
        ));
    }
    let mut incs: Vec<u16> = prep.inc.clone();
    incs.sort_unstable();
    incs.dedup();
    if incs.len() < 3 {
        notes.push(format!(
            "only {} incidence angle(s) have valid pairs: the shape is poorly constrained",
            incs.len()
        ));
    }
    let max_m = prep.m.iter().flatten().copied().fold(0.0, f64::max);
    if max_m == 0.0 {
        notes.push("the material is black (every measured value is 0)".into());
    }
    let rho_fixed = match opts.rho_rule {
        Some(RhoRule::NormalIncidenceMean) => {
            let a = seed_rho(prep, &mut notes, &opts.samples);
            let a_max = opts.bounds.rho_max / PI;
            if a.iter().any(|x| *x > a_max) {
                notes.push(format!(
                    "the diffuse rule gave rho above {}; clamped",
                    opts.bounds.rho_max
                ));
            }
            Some(a.map(|x| x.min(a_max)))
        }
        _ => None,
    };
    let coarse =
        (opts.preset == Preset::Fast && n >= COARSE_MIN_PAIRS).then(|| prep.subsample(COARSE_STEP));
    // one context per model: the models run concurrently and each counts its own evaluations
    let ctx_for = || Ctx {
        prep,
        coarse: coarse.as_ref(),
        opts: opts.clone(),
        smith: opts.smith.into(),
        rho_fixed,
        progress,
        cancel,
        evals: AtomicU64::new(0),
        best_bits: AtomicU64::new(f64::INFINITY.to_bits()),
    };
    let wants = |k: ModelKind| opts.models.contains(&k);
    let fast = opts.preset == Preset::Fast;
    // STD's fast search starts from the GGX and Beckmann optima: those two are fitted whenever STD
    // is asked for, and STD waits for them; Löw (and, for `paper`, everything) runs alongside
    let need_ct = |k: ModelKind| wants(k) || (fast && wants(ModelKind::Std));
    let fit_opt = |k: ModelKind| -> Option<Result<Fitted, FitError>> {
        need_ct(k).then(|| run_model(&ctx_for(), k, &[], &notes))
    };
    let low_fit =
        || wants(ModelKind::Low).then(|| run_model(&ctx_for(), ModelKind::Low, &[], &notes));
    let ((ggx, beckmann, std), low) = if !fast {
        // `paper`: no model needs another, so all four run side by side (one GA's sequential
        // steps overlap the others' evaluations)
        let ((g, b), (std, low)) = rayon::join(
            || rayon::join(|| fit_opt(ModelKind::Ggx), || fit_opt(ModelKind::Beckmann)),
            || {
                rayon::join(
                    || {
                        wants(ModelKind::Std)
                            .then(|| run_model(&ctx_for(), ModelKind::Std, &[], &notes))
                    },
                    low_fit,
                )
            },
        );
        ((g, b, std), low)
    } else {
        rayon::join(
            || {
                let (g, b) =
                    rayon::join(|| fit_opt(ModelKind::Ggx), || fit_opt(ModelKind::Beckmann));
                // a failed GGX or Beckmann fit is reported below (it is in the list whether asked
                // for or not), so STD is skipped then
                let failed = [&g, &b].iter().any(|d| matches!(d, Some(Err(_))));
                let std = (wants(ModelKind::Std) && !failed).then(|| {
                    let deps: Vec<&Fitted> = [&g, &b]
                        .into_iter()
                        .filter_map(|d| d.as_ref().and_then(|r| r.as_ref().ok()))
                        .collect();
                    run_model(&ctx_for(), ModelKind::Std, &deps, &notes)
                });
                (g, b, std)
            },
            low_fit,
        )
    };
    let mut done: HashMap<ModelKind, Fitted> = HashMap::new();
    for (k, r) in [
        (ModelKind::Ggx, ggx),
        (ModelKind::Beckmann, beckmann),
        (ModelKind::Std, std),
        (ModelKind::Low, low),
    ] {
        if let Some(r) = r {
            done.insert(k, r?);
        }
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(FitError::Cancelled);
    }
    // STD's count includes the GGX / Beckmann fits it needed when those were not asked for
    let mut extra = 0;
    for k in [ModelKind::Ggx, ModelKind::Beckmann] {
        if !wants(k)
            && let Some(f) = done.get(&k)
        {
            extra += f.0.evaluations;
        }
    }
    if let Some(f) = done.get_mut(&ModelKind::Std) {
        f.0.evaluations += extra;
    }
    Ok(opts
        .models
        .iter()
        .filter_map(|k| done.remove(k).map(|(f, _)| f))
        .collect())
}

/// A finished model: its report and the candidate it came from (STD's seeds).
type Fitted = (ModelFit, Candidate);

/// Fit one model in its own context; `deps` are the GGX and Beckmann fits STD starts from (fast
/// preset). `wall_s` is this model's own time from its start to its end: models overlap, so the
/// times do not add up to the material's wall time, and STD's excludes the fits it starts from.
fn run_model(
    ctx: &Ctx,
    kind: ModelKind,
    deps: &[&Fitted],
    notes: &[String],
) -> Result<Fitted, FitError> {
    let t0 = Instant::now();
    let cand = match ctx.opts.preset {
        Preset::Paper => ctx.paper_fit(kind)?,
        Preset::Fast => {
            let mut seeds = Vec::new();
            for (_, c) in deps {
                let mut sh = c.shape;
                sh.gamma = if c.kind == ModelKind::Ggx {
                    Some(2.0)
                } else {
                    None
                };
                seeds.push((sh, c.warm));
            }
            let shapes: Vec<Shape> = seeds.iter().map(|s| s.0).collect();
            let own = fast_candidate(ctx, kind, &shapes)?;
            // nesting: keep the best of STD's optimum and the GGX / Beckmann shapes
            let mut best = (
                own.clone(),
                ctx.finish(&own).map_or(f64::INFINITY, |s| s.1.eps),
            );
            // (solved side by side, compared in order)
            let alternatives: Vec<Option<(Candidate, f64)>> = seeds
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
            best.0
        }
    };
    if ctx.cancelled() {
        return Err(FitError::Cancelled);
    }
    let Some((params, score)) = ctx.finish(&cand) else {
        return Err(FitError::NotFittable(format!(
            "model {kind}: the fitted parameters could not be evaluated"
        )));
    };
    let fit = ModelFit {
        warnings: warnings(ctx, &params, notes),
        params,
        eps: score.eps,
        rmse: score.rmse,
        n_pairs: score.n,
        wall_s: t0.elapsed().as_secs_f64(),
        evaluations: ctx.evals.load(Ordering::Relaxed),
        options: ctx.opts.clone(),
    };
    Ok((fit, cand))
}

/// The fast preset's fit of one model: the red shape search, then exact factors everywhere.
fn fast_candidate(ctx: &Ctx, kind: ModelKind, seeds: &[Shape]) -> Result<Candidate, FitError> {
    let (shape, warm) = ctx.fast_red(kind, seeds)?;
    let (cand, e) = ctx
        .exact_factors(kind, &shape, &warm)
        .ok_or_else(|| FitError::NotFittable(format!("model {kind}: no evaluable shape found")))?;
    for c in 1..3u8 {
        ctx.report(kind, c, 0, e[c as usize]);
    }
    Ok(cand)
}
