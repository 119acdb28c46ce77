//! Orchestration: which models run, in which order and side by side, and the accounting of
//! their evaluations. With `fast`, GGX and Beckmann run side by side and STD as soon as both are
//! done (it starts from their optima), Löw alongside all of them; with `paper`, where no model
//! needs another's result, all four side by side. Each model has its own context and evaluation
//! count, and nothing a model computes depends on the others' timing, so results are
//! bit-identical whatever the thread count. A model's `wall_s` is its own span from start to
//! end; spans overlap, so they do not add up to the material's wall time, and STD's excludes the
//! GGX and Beckmann fits it starts from (their evaluations are added to STD's count only when
//! they were not asked for). Each model asked for is handed to the caller's `finished` as soon
//! as it is done, so a caller can keep it when the others are interrupted.
//!
//! Owns: the schedule of a material's models. Must not touch: the presets' algorithms, the
//! formulas, async runtimes.

use super::context::{Candidate, Ctx};
use super::options::{FitError, FitOptions, Fresnel, ModelFit, Preset, Progress, RhoRule};
use super::prepare::{Prepared, normal_incidence_rho, prepare};
use super::warnings;
use super::{conductor, fast};
use crate::brdf::ModelKind;
use crate::merl::Merl;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// Fewest valid pairs a fit needs.
const MIN_PAIRS: usize = 16;

/// See [`super::fit_material`].
pub(crate) fn fit_material(
    table: &Merl,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    finished: &Finished,
    cancel: &AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    opts.validate()?;
    let opts = opts.resolved();
    let prep = prepare(table, &opts.samples, opts.comparison, opts.lookup);
    fit_prepared(&prep, &opts, progress, finished, cancel)
}

/// Called with each model asked for as soon as its fit is done, from the thread that fitted it.
pub(crate) type Finished<'a> = dyn Fn(&ModelFit) + Sync + 'a;

/// Fit a prepared sample set (`opts` resolved): the data's notes and the ρ rule once, then every
/// model in its own context on the schedule of the preset, each handed to `finished` when done.
pub(crate) fn fit_prepared(
    prep: &Prepared,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    finished: &Finished,
    cancel: &AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    let n = prep.geom.len();
    if n < MIN_PAIRS {
        return Err(FitError::NotFittable(format!(
            "only {n} of the sample set's {} pairs fall on valid cells; at least {MIN_PAIRS} are needed",
            prep.n_candidates
        )));
    }
    check_scale(prep, opts)?;
    let mut notes = warnings::data_notes(prep);
    let rho_fixed = fixed_rho(prep, opts, &mut notes);
    let coarse = (opts.preset.is_search() && n >= fast::COARSE_MIN_PAIRS)
        .then(|| prep.subsample(fast::COARSE_STEP));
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
    let mut done = schedule(
        opts,
        &|kind, deps| run_model(&ctx_for(), kind, deps, &notes),
        finished,
    )?;
    if cancel.load(Ordering::Relaxed) {
        return Err(FitError::Cancelled);
    }
    Ok(opts
        .models
        .iter()
        .filter_map(|k| done.remove(k).map(|(f, _)| f))
        .collect())
}

/// Refuse data whose sums the fit cannot form: every sum of absolute deviations the fit takes
/// (its L1 objective, ε) is at most Σ m plus the model's own sum, so with Σ m ≤ f64::MAX / 4 in
/// every channel none of them can overflow (docs/conventions.md, Metrics). Beyond that the
/// data are brighter than any parameter set in the bounds by hundreds of orders of magnitude.
fn check_scale(prep: &Prepared, opts: &FitOptions) -> Result<(), FitError> {
    let n = prep.geom.len();
    for (c, m) in prep.m.iter().enumerate() {
        let total = super::metrics::fixed_order_sum(n, |k| m[k]);
        // (a sum of finite values ≥ 0: +∞ when it overflows, never NaN)
        if total > f64::MAX / 4.0 {
            let max = m.iter().copied().fold(0.0, f64::max);
            let bd = &opts.bounds;
            return Err(FitError::NotFittable(format!(
                "the {} channel's measured values are too large to fit: they sum to more than \
                 {:e} (a quarter of the largest double) over the sample set's {n} pairs, beyond \
                 which the fit's sums of absolute deviations can overflow; the largest is {max:e} \
                 1/sr. The bounds (rho ≤ {}, ks ≤ {}, A ≤ {}) cannot express data of this scale: \
                 check the file's units",
                crate::merl::CHANNELS[c],
                f64::MAX / 4.0,
                bd.rho_max,
                bd.ks_max,
                bd.a_max
            )));
        }
    }
    Ok(())
}

/// The seed's ρ rule when the options ask for it: a = ρ/π per channel from the measured values at
/// normal incidence, clamped to the bound (with a note when it is).
fn fixed_rho(prep: &Prepared, opts: &FitOptions, notes: &mut Vec<String>) -> Option<[f64; 3]> {
    match opts.rho_rule {
        Some(RhoRule::NormalIncidenceMean) => {
            let a = normal_incidence_rho(prep, notes, &opts.samples);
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
    }
}

/// A finished model: its report and the candidate it came from (STD's seeds).
type Fitted = (ModelFit, Candidate);

/// Fits one model, given the candidates it starts from.
type RunModel<'a> = dyn Fn(ModelKind, &[&Candidate]) -> Result<Fitted, FitError> + Sync + 'a;

/// Run the models of `opts` on the preset's schedule, handing each model asked for to
/// `finished` as soon as it is done. With `fast`, STD's search starts from the GGX and Beckmann
/// optima (thorough too): those two are fitted whenever STD is asked for, and STD waits for them; Löw runs
/// alongside. With `paper` no model needs another, so all four run side by side (one GA's
/// sequential steps overlap the others' evaluations). The first error is returned.
fn schedule(
    opts: &FitOptions,
    run: &RunModel,
    finished: &Finished,
) -> Result<HashMap<ModelKind, Fitted>, FitError> {
    let wants = |k: ModelKind| opts.models.contains(&k);
    let fast = opts.preset.is_search();
    let need_ct = |k: ModelKind| wants(k) || (fast && wants(ModelKind::Std));
    // a model asked for is reported when done; GGX and Beckmann fitted only as STD's starts
    // are not
    let report = |k: ModelKind, r: Result<Fitted, FitError>| {
        if let Ok(f) = &r
            && wants(k)
        {
            finished(&f.0);
        }
        r
    };
    let fit_opt = |k: ModelKind| need_ct(k).then(|| report(k, run(k, &[])));
    let low_fit =
        || wants(ModelKind::Low).then(|| report(ModelKind::Low, run(ModelKind::Low, &[])));
    let ((ggx, beckmann, std), low) = if !fast {
        let ((g, b), (std, low)) = rayon::join(
            || rayon::join(|| fit_opt(ModelKind::Ggx), || fit_opt(ModelKind::Beckmann)),
            || {
                rayon::join(
                    || {
                        wants(ModelKind::Std)
                            .then(|| report(ModelKind::Std, run(ModelKind::Std, &[])))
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
                    let deps: Vec<&Candidate> = [&g, &b]
                        .into_iter()
                        .filter_map(|d| d.as_ref().and_then(|r| r.as_ref().ok()))
                        .map(|f| &f.1)
                        .collect();
                    let extra = dependency_evaluations(opts, [&g, &b]);
                    let std = run(ModelKind::Std, &deps).map(|mut f| {
                        f.0.evaluations += extra;
                        f
                    });
                    report(ModelKind::Std, std)
                });
                (g, b, std)
            },
            low_fit,
        )
    };
    let mut done = HashMap::new();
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
    Ok(done)
}

/// The evaluations STD's count includes for its starts: those of the GGX and Beckmann fits
/// that were not asked for (they are not reported on their own).
fn dependency_evaluations(opts: &FitOptions, deps: [&Option<Result<Fitted, FitError>>; 2]) -> u64 {
    [ModelKind::Ggx, ModelKind::Beckmann]
        .into_iter()
        .zip(deps)
        .filter(|(k, _)| !opts.models.contains(k))
        .filter_map(|(_, d)| d.as_ref().and_then(|r| r.as_ref().ok()))
        .map(|f| f.0.evaluations)
        .sum()
}

/// Fit one model in its own context; `deps` are the GGX and Beckmann candidates STD starts from
/// (fast preset). `wall_s` is this model's own time from its start to its end.
fn run_model(
    ctx: &Ctx,
    kind: ModelKind,
    deps: &[&Candidate],
    notes: &[String],
) -> Result<Fitted, FitError> {
    let t0 = Instant::now();
    let cand = match ctx.opts.preset {
        // (the fast engine's; `FitOptions::validate` refuses it with the paper preset)
        _ if ctx.opts.fresnel == Fresnel::Conductor => conductor::fit(ctx, kind, deps)?,
        Preset::Paper => ctx.paper_fit(kind)?,
        Preset::Fast | Preset::Thorough => fast::fit(ctx, kind, deps)?,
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
        warnings: warnings::fit_warnings(ctx, &cand, &params, notes),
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
