//! The fast engine's fit with a conductor Fresnel term (option `fresnel: conductor`,
//! docs/conventions.md, Fresnel): per channel F(|i·h|, η_c + iκ_c) in place of the seed's
//! F(|i·h|, ni).
//!
//! How, for one model:
//! 1. the dielectric fit, exactly as a dielectric request runs it (STD from the dielectric GGX
//!    and Beckmann optima that its conductor anchors carry): the anchor;
//! 2. the shape search of [`super::fast`] in a space with one more coordinate, κ (η takes ni's
//!    place, linear in the η bounds; κ linear in the κ bounds, so κ = 0, the dielectric face, is
//!    in the space), every channel with red's (η, κ), started from the anchor at κ = 0 and
//!    η = ni (clamped into the η bounds) and, for STD, from the GGX and Beckmann conductor
//!    shapes;
//! 3. each channel's own (η_c, κ_c) by a 2-D Nelder–Mead on the full set, with Q_k (the shape
//!    without its Fresnel factor) computed once and the channel's factors solved exactly at every
//!    evaluation;
//! 4. the shape (σ, γ or B, C) and every channel's index together by Nelder–Mead on the full set
//!    from step 3's result, with small initial steps: a shape found with red's index in every
//!    channel is off the optimum when the channels' indices differ, and with the indices fixed
//!    the shape does not move (Löw's B and C trade with F; on an L1 objective Nelder–Mead stalls
//!    at such a kink with steps of 1 % of the ranges, not with 0.2 %);
//! 5. the result is the best by total ε of steps 4, 3 and 2 (red's index in every channel), the
//!    anchor (with its own factors, so that its ε is the dielectric fit's bit for bit) and, for
//!    STD, the GGX and Beckmann conductor fits' shapes: so ε(conductor) ≤ ε(dielectric) whenever
//!    ni lies in the η bounds (always with the default bounds), and ε(STD) ≤ ε(GGX),
//!    ε(Beckmann) as for the dielectric.
//!
//! Owns: these steps. Must not touch: the search of a shape (`fast.rs`), the factor solvers.

use super::context::{Candidate, Ctx, FactorRule, Scratch, solve};
use super::fast;
use super::kernel::shape::{Shape, fill_q};
use super::nm::{NmConfig, Simplex};
use super::options::{FitError, FitOptions, Fresnel};
use crate::brdf::{ModelKind, fresnel_conductor};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Evaluation budget of one channel's (η, κ) search.
const CHANNEL_EVALS: u64 = 150;
/// Iterations per dimension without a relative improvement of [`CHANNEL_FTOL`] before a
/// channel's search stops.
const CHANNEL_PATIENCE: u32 = 4;
/// A channel's search counts an iteration as an improvement above this relative fall of ε.
const CHANNEL_FTOL: f64 = 1e-9;
/// The initial simplex step of a channel's search, in the unit square of (η, κ).
const CHANNEL_STEP: f64 = 0.05;
/// Evaluation budget of the joint polish of the shape and the channels' indices.
const SHAPE_EVALS: u64 = 600;
/// Iterations per dimension without improvement before the joint polish stops.
const SHAPE_PATIENCE: u32 = 3;
/// The initial simplex step of the joint polish, in the unit cube of the search space (see the
/// module doc, step 4).
const SHAPE_STEP: f64 = 0.002;

/// The conductor fit of one model (fast engine); `deps` are the GGX and Beckmann conductor
/// candidates STD starts from. See the module doc.
pub(super) fn fit(ctx: &Ctx, kind: ModelKind, deps: &[&Candidate]) -> Result<Candidate, FitError> {
    let anchor = dielectric_fit(ctx, kind, deps)?;
    let bd = ctx.opts.bounds;
    let mut starts = vec![Shape {
        ni: anchor.shape.ni.clamp(bd.eta[0], bd.eta[1]),
        kappa: 0.0,
        ..anchor.shape
    }];
    starts.extend(deps.iter().map(|c| c.shape));
    let (shape, warm) = ctx.fast_red(kind, &starts)?;
    // (candidate, whether its factors are solved again for its channels' shapes)
    let mut options: Vec<(Candidate, bool)> = Vec::new();
    let red = [[shape.ni, shape.kappa]; 3];
    if let Some(own) = channel_indices(ctx, kind, &shape, red)? {
        options.push((shape_polish(ctx, &own), true));
        options.push((own, true));
    }
    if let Some((shared, _)) = ctx.exact_factors(kind, &shape, &warm) {
        options.push((shared, false));
    }
    // the dielectric optimum as it is, so that its ε is the dielectric fit's bit for bit (a
    // second solve of the same shape may settle elsewhere on a flat stretch of the L1 optimum);
    // solved again only when ni had to be clamped into the η bounds
    let clamped = starts[0].ni != anchor.shape.ni;
    let mut base = anchor.clone();
    base.shape.ni = starts[0].ni;
    options.push((base, clamped));
    for d in deps {
        let mut c = (*d).clone();
        c.kind = kind;
        options.push((c, true));
    }
    let mut best: Option<(Candidate, f64)> = None;
    for (c, again) in options {
        let scored = if again {
            refactor(ctx, c)
        } else {
            ctx.finish(&c).map(|(_, s)| (c, s.eps))
        };
        let Some((mut c, eps)) = scored else {
            continue;
        };
        if best.as_ref().is_none_or(|b| eps < b.1) {
            c.anchor = Some(Box::new(anchor.clone()));
            best = Some((c, eps));
        }
    }
    best.map(|b| b.0)
        .ok_or_else(|| FitError::NotFittable(format!("model {kind}: no evaluable shape found")))
}

/// Step 1: the dielectric fit as a dielectric request runs it, in a context of its own whose
/// evaluations are added to this one's.
fn dielectric_fit(ctx: &Ctx, kind: ModelKind, deps: &[&Candidate]) -> Result<Candidate, FitError> {
    let dctx = Ctx {
        prep: ctx.prep,
        coarse: ctx.coarse,
        opts: FitOptions {
            fresnel: Fresnel::Dielectric,
            ..ctx.opts.clone()
        },
        smith: ctx.smith,
        rho_fixed: ctx.rho_fixed,
        progress: ctx.progress,
        cancel: ctx.cancel,
        evals: AtomicU64::new(0),
        best_bits: AtomicU64::new(f64::INFINITY.to_bits()),
    };
    let anchors: Vec<&Candidate> = deps.iter().filter_map(|c| c.anchor.as_deref()).collect();
    let out = fast::fit(&dctx, kind, &anchors);
    ctx.evals
        .fetch_add(dctx.evals.load(Ordering::Relaxed), Ordering::Relaxed);
    out
}

/// The candidate with its factors solved again for its channels' shapes, and its ε as
/// reported ([`Ctx::finish`]); `None` when not evaluable.
fn refactor(ctx: &Ctx, mut cand: Candidate) -> Option<(Candidate, f64)> {
    solve_channels(ctx, &mut cand)?;
    let eps = ctx.finish(&cand)?.1.eps;
    Some((cand, eps))
}

/// Solve every channel's exact factors for its shape into `cand`; the sum over the channels of
/// Σ_k |m_k − a − b·s_k|, or `None` when not evaluable.
fn solve_channels(ctx: &Ctx, cand: &mut Candidate) -> Option<f64> {
    let shapes = ctx.channel_shapes(cand)?;
    let mut sc = Scratch::default();
    let mut total = 0.0;
    for (c, s) in shapes.all().into_iter().enumerate() {
        sc.s.clear();
        sc.s.extend_from_slice(s);
        let lad = solve(&ctx.prep.m[c], channel_rule(ctx, cand.kind, c), &mut sc);
        (cand.a[c], cand.b[c]) = (lad.a, lad.b);
        total += lad.sum_abs;
    }
    Some(total)
}

/// The factor rule of channel `c` (red's factor may be fixed by the options).
fn channel_rule(ctx: &Ctx, kind: ModelKind, c: usize) -> FactorRule {
    let fix = if c == 0 { ctx.red_b_fix(kind) } else { None };
    ctx.rule(kind, c, fix)
}

/// Step 4: the shape's own parameters (all but the index) and every channel's (η_c, κ_c)
/// together, by Nelder–Mead in the unit cube of the fast search space and of the η and κ bounds
/// on the full set, from `cand`, with exact factors at every evaluation; the candidate at the best
/// point found. (With the indices fixed the shape hardly moves: Löw's B and C trade with F.)
fn shape_polish(ctx: &Ctx, cand: &Candidate) -> Candidate {
    let (kind, bd) = (cand.kind, ctx.opts.bounds);
    let Some(from) = cand.channel_fresnel else {
        return cand.clone();
    };
    let lin = |[lo, hi]: [f64; 2], x: f64| (lo + (hi - lo) * x.clamp(0.0, 1.0)).clamp(lo, hi);
    let unlin = |[lo, hi]: [f64; 2], x: f64| ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    let mut x0 = fast::encode_fast(kind, &cand.shape, &bd, false).split_off(1);
    let d = x0.len();
    for f in from {
        x0.extend([unlin(bd.eta, f[0]), unlin(bd.kappa, f[1])]);
    }
    let at = |u: &[f64]| {
        let mut full = vec![0.0];
        full.extend(u[..d].iter().map(|x| x.clamp(0.0, 1.0)));
        let fresnel: [[f64; 2]; 3] = std::array::from_fn(|c| {
            let v = &u[d + 2 * c..d + 2 * c + 2];
            [lin(bd.eta, v[0]), lin(bd.kappa, v[1])]
        });
        Candidate {
            shape: Shape {
                ni: fresnel[0][0],
                kappa: fresnel[0][1],
                ..fast::decode_fast(kind, &full, &bd)
            },
            channel_fresnel: Some(fresnel),
            ..cand.clone()
        }
    };
    let mut f = |u: &[f64]| {
        if ctx.cancelled() {
            return f64::INFINITY;
        }
        ctx.evals.fetch_add(1, Ordering::Relaxed);
        let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).abs()).sum();
        solve_channels(ctx, &mut at(u)).map_or(f64::INFINITY, |e| e * (1.0 + outside))
    };
    let steps = inward_steps(&x0, SHAPE_STEP);
    let cfg = NmConfig {
        max_evals: SHAPE_EVALS,
        patience: SHAPE_PATIENCE * x0.len() as u32,
        ftol: CHANNEL_FTOL,
    };
    let mut simplex = Simplex::new(&mut f, &x0, &steps, cfg);
    while simplex.iterate(&mut f) {}
    let out = simplex.outcome();
    ctx.report(kind, 0, 2, out.f / (3.0 * ctx.n()));
    at(&out.x)
}

/// Initial simplex steps from `x0` in the unit cube, inwards from the faces.
fn inward_steps(x0: &[f64], step: f64) -> Vec<f64> {
    x0.iter()
        .map(|x| if x + step > 1.0 { -step } else { step })
        .collect()
}

/// Step 3: each channel's own (η_c, κ_c) for the common shape `shape`, by Nelder–Mead in the
/// unit square of the η and κ bounds from `from` (per channel), on the full set; `Ok(None)`
/// when the shape is not evaluable.
fn channel_indices(
    ctx: &Ctx,
    kind: ModelKind,
    shape: &Shape,
    from: [[f64; 2]; 3],
) -> Result<Option<Candidate>, FitError> {
    let geom = &ctx.prep.geom;
    let mut sc = Scratch::default();
    let mut q = Vec::new();
    if !fill_q(kind, shape, geom, ctx.smith, &mut sc.lam, &mut q) {
        return Ok(None);
    }
    let bd = ctx.opts.bounds;
    let lin = |[lo, hi]: [f64; 2], x: f64| (lo + (hi - lo) * x.clamp(0.0, 1.0)).clamp(lo, hi);
    let unlin = |[lo, hi]: [f64; 2], x: f64| ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    let cfg = NmConfig {
        max_evals: CHANNEL_EVALS,
        patience: CHANNEL_PATIENCE * 2,
        ftol: CHANNEL_FTOL,
    };
    let found: Vec<[f64; 2]> = (0..3usize)
        .into_par_iter()
        .map(|c| {
            let rule = channel_rule(ctx, kind, c);
            let start = [unlin(bd.eta, from[c][0]), unlin(bd.kappa, from[c][1])];
            let steps = inward_steps(&start, CHANNEL_STEP);
            let mut sc = Scratch::default();
            let mut f = |u: &[f64]| {
                if ctx.cancelled() {
                    return f64::INFINITY;
                }
                ctx.evals.fetch_add(1, Ordering::Relaxed);
                let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).abs()).sum();
                let (eta, kappa) = (lin(bd.eta, u[0]), lin(bd.kappa, u[1]));
                sc.s.clear();
                sc.s.extend(q.iter().zip(&geom.i_dot_h).map(|(q, c)| {
                    let v = fresnel_conductor(*c, eta, kappa) * q;
                    if v.is_finite() { v } else { 0.0 }
                }));
                solve(&ctx.prep.m[c], rule, &mut sc).sum_abs * (1.0 + outside)
            };
            let mut simplex = Simplex::new(&mut f, &start, &steps, cfg);
            while simplex.iterate(&mut f) {}
            let out = simplex.outcome();
            ctx.report(kind, c as u8, 1, out.f / ctx.n());
            [lin(bd.eta, out.x[0]), lin(bd.kappa, out.x[1])]
        })
        .collect();
    if ctx.cancelled() {
        return Err(FitError::Cancelled);
    }
    Ok(Some(Candidate {
        kind,
        shape: *shape,
        a: [0.0; 3],
        b: [0.0; 3],
        warm: Default::default(),
        channel_fresnel: Some([found[0], found[1], found[2]]),
        anchor: None,
    }))
}
