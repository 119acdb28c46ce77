//! The fit context: one model's fit of one material, shared by both presets. It holds the
//! prepared data, the resolved options, the factor rules (which factors are fixed, and the box
//! of the free ones), the evaluation count and progress reporting, and turns a candidate shape
//! with its factors into reported parameters and their score.
//!
//! Owns: [`Ctx`], [`Candidate`], the factor solves of a shape. Must not touch: the search
//! strategies (`fast.rs`, `paper.rs`), the orchestration of models (`run.rs`).

use super::kernel::shape::{Shape, fill_shape, shape_l1};
use super::lad::{self, Item, Lad};
use super::metrics::{self, Score};
use super::options::{FitOptions, Fresnel, Progress};
use super::prepare::Prepared;
use super::samples::Geometry;
use crate::brdf::{FresnelTerm, ModelKind, ModelParams, Smith};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Per-evaluation scratch buffers, one per sequential search.
#[derive(Default)]
pub(crate) struct Scratch {
    /// The shape s_k.
    pub s: Vec<f64>,
    pub(super) lam: Vec<f64>,
    pub(super) items: Vec<Item>,
    /// One selection buffer per channel, for the three channels' solves run side by side.
    pub(super) items3: [Vec<Item>; 3],
    pub(super) resid: Vec<f64>,
    /// Warm start of the two-factor solver: the last pin and slope.
    pub(super) pivot: Option<u32>,
    pub(super) hint: Option<f64>,
}

impl Scratch {
    /// Fill `self.s` with the shape of `sh`; false when the shape is not evaluable.
    pub(super) fn fill(&mut self, kind: ModelKind, sh: &Shape, g: &Geometry, smith: Smith) -> bool {
        fill_shape(kind, sh, g, smith, &mut self.lam, &mut self.s)
    }

    /// Σ_k |m_k − a − b·s_k| of the shape of `sh` without storing it; `None` when the shape is
    /// not evaluable.
    pub(super) fn l1_sum(
        &mut self,
        kind: ModelKind,
        sh: &Shape,
        g: &Geometry,
        smith: Smith,
        mab: (&[f64], f64, f64),
    ) -> Option<f64> {
        shape_l1(kind, sh, g, smith, (&mut self.lam, &mut self.s), mab)
    }
}

/// Which factors are fixed, and the box of the free ones.
#[derive(Debug, Clone, Copy)]
pub(super) struct FactorRule {
    pub(super) a_fix: Option<f64>,
    pub(super) b_fix: Option<f64>,
    pub(super) a_max: f64,
    pub(super) b_max: f64,
}

impl FactorRule {
    /// Both factors free (the fast preset's default).
    pub(super) fn free(&self) -> bool {
        self.a_fix.is_none() && self.b_fix.is_none()
    }
}

/// The three channels' L1-optimal free factors for the shape in `sc.s`, each warm-started from
/// and updating its `warm`. The solves are independent, so they run side by side: on an
/// otherwise idle pool this halves the wall time of a sequential Nelder–Mead.
pub(super) fn solve3_warm(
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
pub(super) fn solve(m: &[f64], rule: FactorRule, sc: &mut Scratch) -> Lad {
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

pub(super) fn model_tag(kind: ModelKind) -> u64 {
    match kind {
        ModelKind::Std => 0,
        ModelKind::Ggx => 1,
        ModelKind::Beckmann => 2,
        ModelKind::Low => 3,
    }
}

/// A fitted model before scoring: shape and the factors of each channel.
#[derive(Debug, Clone)]
pub(super) struct Candidate {
    pub(super) kind: ModelKind,
    pub(super) shape: Shape,
    pub(super) a: [f64; 3],
    pub(super) b: [f64; 3],
    /// The factor solver's state at this shape (fast preset): STD solves again at the GGX and
    /// Beckmann shapes, from theirs.
    pub(super) warm: [lad::Warm; 3],
    /// A conductor's own (η, κ) per channel, in place of the shape's (`ni`, `kappa`) shared by
    /// the channels; `None`: the shape's.
    pub(super) channel_fresnel: Option<[[f64; 2]; 3]>,
    /// The dielectric optimum a conductor fit starts from and nests (fast preset): STD's
    /// conductor fit runs the dielectric STD fit from its GGX and Beckmann anchors.
    pub(super) anchor: Option<Box<Candidate>>,
}

impl Candidate {
    /// The shape of channel `c`: the common one, with the channel's own Fresnel when it has one.
    pub(super) fn channel_shape(&self, c: usize) -> Shape {
        match self.channel_fresnel {
            Some(f) => Shape {
                ni: f[c][0],
                kappa: f[c][1],
                ..self.shape
            },
            None => self.shape,
        }
    }
}

/// The shape s_k of each channel of a candidate ([`Ctx::channel_shapes`]): one vector shared
/// by the channels, and a channel's own where its Fresnel term differs (a conductor's).
pub(super) struct ChannelShapes {
    shared: Vec<f64>,
    own: [Option<Vec<f64>>; 2],
}

impl ChannelShapes {
    /// The shape of each channel, red, green, blue.
    pub(super) fn all(&self) -> [&[f64]; 3] {
        [
            &self.shared,
            self.own[0].as_deref().unwrap_or(&self.shared),
            self.own[1].as_deref().unwrap_or(&self.shared),
        ]
    }
}

pub(super) struct Ctx<'a> {
    pub(super) prep: &'a Prepared,
    /// The coarse set of the fast preset's global phase (every 4th pair), when the set is large.
    pub(super) coarse: Option<&'a Prepared>,
    pub(super) opts: FitOptions,
    pub(super) smith: Smith,
    /// a = ρ/π fixed by the seed's rule, per channel.
    pub(super) rho_fixed: Option<[f64; 3]>,
    pub(super) progress: &'a (dyn Fn(&Progress) + Sync),
    pub(super) cancel: &'a AtomicBool,
    pub(super) evals: AtomicU64,
    pub(super) best_bits: AtomicU64,
}

impl Ctx<'_> {
    pub(super) fn n(&self) -> f64 {
        self.prep.geom.len() as f64
    }

    pub(super) fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    pub(super) fn rule(&self, kind: ModelKind, channel: usize, b_fix: Option<f64>) -> FactorRule {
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
    pub(super) fn red_b_fix(&self, kind: ModelKind) -> Option<f64> {
        (kind != ModelKind::Low && self.opts.fit_red_ks == Some(false)).then_some(1.0)
    }

    /// Emit a progress report; `best_eps` is `f64::MAX` until a finite ε is known (nothing
    /// non-finite leaves the crate).
    pub(super) fn report(&self, kind: ModelKind, channel: u8, generation: u32, best: f64) {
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
    pub(super) fn red_eps(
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
        if !sc.fill(kind, sh, &prep.geom, self.smith) {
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
    pub(super) fn note_eps(&self, kind: ModelKind, e: u64, eps: f64) -> f64 {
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

    /// Params and score of a candidate, the score computed from the params as reported. This is
    /// where every fitted parameter leaves the search, so −0.0 (a factor solved to zero) becomes
    /// +0.0 here.
    pub(super) fn finish(&self, cand: &Candidate) -> Option<(ModelParams, Score)> {
        let bd = &self.opts.bounds;
        let rho: [f64; 3] = std::array::from_fn(|c| (cand.a[c] * PI).clamp(0.0, bd.rho_max));
        let sh = &cand.shape;
        let params = match cand.kind {
            ModelKind::Low => ModelParams::low(rho, cand.b, sh.ni, sh.b, sh.c),
            kind => ModelParams::cook_torrance(
                kind,
                rho,
                cand.b,
                sh.ni,
                sh.sigma,
                match kind {
                    ModelKind::Ggx => Some(2.0),
                    ModelKind::Beckmann => None,
                    _ => sh.gamma,
                },
            ),
        }
        .with_fresnel(self.fresnel_term(cand))
        .without_negative_zeros();
        let shapes = self.channel_shapes(cand)?;
        let s = shapes.all();
        let a: [f64; 3] = std::array::from_fn(|c| rho[c] / PI);
        let score = metrics::score(&self.prep.m, |c, k| a[c] + cand.b[c] * s[c][k]);
        (score.eps.is_finite() && score.rmse.is_finite()).then_some((params, score))
    }

    /// The Fresnel term a candidate reports: the option's form, with the candidate's indices.
    fn fresnel_term(&self, cand: &Candidate) -> FresnelTerm {
        match self.opts.fresnel {
            Fresnel::Dielectric => FresnelTerm::Dielectric { ni: cand.shape.ni },
            Fresnel::Conductor => {
                let f: [Shape; 3] = std::array::from_fn(|c| cand.channel_shape(c));
                FresnelTerm::Conductor {
                    eta: f.map(|s| s.ni),
                    kappa: f.map(|s| s.kappa),
                }
            }
        }
    }

    /// The shape s_k of every channel of a candidate on the full set: one fill shared by the
    /// channels unless they have Fresnel terms of their own; `None` when not evaluable.
    pub(super) fn channel_shapes(&self, cand: &Candidate) -> Option<ChannelShapes> {
        let mut sc = Scratch::default();
        let shapes: [Shape; 3] = std::array::from_fn(|c| cand.channel_shape(c));
        if !sc.fill(cand.kind, &shapes[0], &self.prep.geom, self.smith) {
            return None;
        }
        let shared = std::mem::take(&mut sc.s);
        let mut own = [None, None];
        for c in 1..3 {
            if shapes[c] != shapes[0] {
                if !sc.fill(cand.kind, &shapes[c], &self.prep.geom, self.smith) {
                    return None;
                }
                own[c - 1] = Some(std::mem::take(&mut sc.s));
            }
        }
        Some(ChannelShapes { shared, own })
    }
}
