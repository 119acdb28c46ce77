//! Warnings attached to a fit: degenerate data, and parameters at their bounds.
//!
//! Owns: the texts and their conditions. Must not touch: the search.

use super::context::Ctx;
use super::prepare::Prepared;
use crate::brdf::{ModelKind, ModelParams};

/// The notes on a material's data that every model's fit carries: most pairs on invalid cells,
/// too few incidence angles, a black material.
pub(super) fn data_notes(prep: &Prepared) -> Vec<String> {
    let n = prep.geom.len();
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
    notes
}

/// A fit's warnings: the data's notes `extra`, then parameters at their bounds and a missing
/// specular lobe.
pub(super) fn fit_warnings(ctx: &Ctx, p: &ModelParams, extra: &[String]) -> Vec<String> {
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
