//! Warnings attached to a fit: degenerate data, parameters at their bounds, and data brighter
//! than the bounds can express (docs/conventions.md, Bounds).
//!
//! **At a bound.** One rule for every parameter: a value v is at a bound b of its search range
//! [lo, hi] when |u(v) − u(b)| ≤ [`AT_BOUND`] · |u(hi) − u(lo)|, with u the scale the `fast`
//! preset searches the parameter on: linear for ni, Löw's C and the linear factors ρ, ρs (`ks`)
//! and A; logarithmic for σ; log1p for Löw's B; t = 1/γ for γ. So the tolerance is 1e-4 of the
//! range, on a scale where equal steps change the model comparably (on a linear scale 1e-4 of
//! B's [0, 1e5] would call B = 10 "at 0"). Checked: ni, σ, B and C at both ends; γ at its lower
//! end, and at its upper end in the `paper` preset, the one that bounds it (`fast` searches
//! t ∈ [0, 1/γmin), so its range in t is 1/γmin wide and γ = ∞ is Beckmann, not a bound); ρ,
//! ρs and A per channel at their upper bounds `rho_max`, `ks_max`, `a_max` (0 is a valid
//! factor, and no lobe at all has its own warning). The warning names the parameter (and
//! channel), the value and the bound.
//!
//! **Data scale.** When in some channel a linear factor is at its upper bound and the measured
//! value exceeds [`SCALE_FACTOR`] × the fitted model at more than half of the pairs, the data
//! are brighter than anything the bounds allow: the fit is pinned at its bounds and still far
//! below most of the data (with a free offset an L1 fit leaves at most half the pairs above the
//! model, so this happens only when the factors cannot rise). A file scaled by 1e6 gets this
//! warning; ρs = 5 data (fitted with ρs = 3) get only the at-a-bound one.
//!
//! Owns: the texts and their conditions. Must not touch: the search.

use super::context::{Candidate, Ctx};
use super::options::{Bounds, Preset};
use super::prepare::Prepared;
use crate::brdf::{ModelKind, ModelParams};
use crate::merl::CHANNELS;
use std::f64::consts::PI;

/// A parameter within this fraction of its search range's width (on its search scale) of a
/// bound is at that bound.
pub(super) const AT_BOUND: f64 = 1e-4;

/// The data-scale warning: measured above this multiple of the fitted model at most pairs.
pub(super) const SCALE_FACTOR: f64 = 10.0;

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

/// A fit's warnings: the data's notes `extra`, then parameters at their bounds, data beyond
/// what the bounds can express, and a missing specular lobe.
pub(super) fn fit_warnings(
    ctx: &Ctx,
    cand: &Candidate,
    p: &ModelParams,
    extra: &[String],
) -> Vec<String> {
    let mut w: Vec<String> = extra.to_vec();
    let bounds = bound_checks(p, &ctx.opts.bounds, ctx.opts.preset);
    w.extend(bounds.iter().map(|b| b.text.clone()));
    let pinned: [Vec<&AtBound>; 3] = std::array::from_fn(|c| {
        bounds
            .iter()
            .filter(|b| b.channel == Some(c) && b.upper)
            .collect()
    });
    if let Some(s) = scale_warning(ctx, cand, p, &pinned) {
        w.push(s);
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

/// The scale a parameter is searched on (see the module doc).
#[derive(Debug, Clone, Copy)]
enum Scale {
    Linear,
    Log,
    Log1p,
    /// t = 1/γ (γ = ∞ is t = 0).
    Reciprocal,
}

impl Scale {
    fn u(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log => v.ln(),
            Scale::Log1p => v.ln_1p(),
            Scale::Reciprocal => 1.0 / v,
        }
    }
}

/// One parameter at one of its bounds.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct AtBound {
    /// The channel of a per-channel factor.
    pub(super) channel: Option<usize>,
    /// At the upper bound (else the lower).
    pub(super) upper: bool,
    /// The parameter's name as the JSON spells it, with its channel.
    pub(super) name: String,
    /// The warning.
    pub(super) text: String,
}

/// A parameter's value, search range and which of its ends are bounds worth a warning.
struct Check {
    name: String,
    channel: Option<usize>,
    v: f64,
    range: [f64; 2],
    scale: Scale,
    /// (lower, upper) ends checked.
    ends: (bool, bool),
    /// The option that sets the range.
    option: &'static str,
    /// Appended to the warning.
    note: &'static str,
}

/// Every parameter of `p` at a bound of `bd` by the rule of the module doc, in the order ni, σ,
/// γ, B, C, then ρ and the specular factor per channel.
pub(super) fn bound_checks(p: &ModelParams, bd: &Bounds, preset: Preset) -> Vec<AtBound> {
    let one = |name: &str, v, range, scale, ends, option| Check {
        name: name.into(),
        channel: None,
        v,
        range,
        scale,
        ends,
        option,
        note: "",
    };
    let mut checks: Vec<Check> =
        p.ni.map(|ni| one("ni", ni, bd.ni, Scale::Linear, (true, true), "bounds.ni"))
            .into_iter()
            .collect();
    // a conductor's η at either end, κ at its upper end (κ = 0 is the dielectric, not a limit)
    let conductor = [
        ("eta", p.eta, bd.eta, (true, true), "bounds.eta"),
        ("kappa", p.kappa, bd.kappa, (false, true), "bounds.kappa"),
    ];
    for (name, v, range, ends, option) in conductor {
        for (c, x) in v.iter().flat_map(|v| v.iter().enumerate()) {
            let label = format!("{name} ({})", CHANNELS[c]);
            checks.push(one(&label, *x, range, Scale::Linear, ends, option));
        }
    }
    if let Some(s) = p.sigma {
        let mut c = one(
            "sigma",
            s,
            bd.sigma,
            Scale::Log,
            (true, true),
            "bounds.sigma",
        );
        c.note = ": the lobe may be beyond what the model can express";
        checks.push(c);
    }
    if p.model == ModelKind::Std
        && let Some(g) = p.gamma
    {
        // fast searches (γmin, ∞]; paper (γmin, γmax]
        let paper = preset == Preset::Paper;
        let hi = if paper { bd.gamma[1] } else { f64::INFINITY };
        checks.push(one(
            "gamma",
            g,
            [bd.gamma[0], hi],
            Scale::Reciprocal,
            (true, paper),
            "bounds.gamma",
        ));
    }
    let lobe = [
        ("B", p.b, bd.b_max, Scale::Log1p, "bounds.b_max"),
        ("C", p.c, bd.c_max, Scale::Linear, "bounds.c_max"),
    ];
    for (name, v, max, scale, option) in lobe {
        if let Some(v) = v {
            checks.push(one(name, v, [0.0, max], scale, (true, true), option));
        }
    }
    let factor = match (p.ks, p.a) {
        (Some(ks), _) => Some(("ks", ks, bd.ks_max, "bounds.ks_max")),
        (None, Some(a)) => Some(("A", a, bd.a_max, "bounds.a_max")),
        _ => None,
    };
    for c in 0..3 {
        let per = [("rho", p.rho, bd.rho_max, "bounds.rho_max")]
            .into_iter()
            .chain(factor);
        for (name, v, max, option) in per {
            checks.push(Check {
                channel: Some(c),
                ..one(
                    &format!("{name} ({})", CHANNELS[c]),
                    v[c],
                    [0.0, max],
                    Scale::Linear,
                    (false, true),
                    option,
                )
            });
        }
    }
    checks.iter().flat_map(at_bounds).collect()
}

/// The ends of `c`'s range that `c.v` is at.
fn at_bounds(c: &Check) -> Vec<AtBound> {
    let [lo, hi] = c.range;
    let u = |x: f64| c.scale.u(x);
    let width = (u(hi) - u(lo)).abs();
    let mut out = Vec::new();
    for (upper, bound, checked) in [(false, lo, c.ends.0), (true, hi, c.ends.1)] {
        if checked && bound.is_finite() && (u(c.v) - u(bound)).abs() <= AT_BOUND * width {
            // γ's lower end is open, and fast's upper end is ∞ (Beckmann)
            let open = matches!(c.scale, Scale::Reciprocal);
            let range = match (open, hi.is_finite()) {
                (false, _) => format!("[{lo}, {hi}]"),
                (true, true) => format!("({lo}, {hi}]"),
                (true, false) => format!("({lo}, ∞]"),
            };
            out.push(AtBound {
                channel: c.channel,
                upper,
                name: c.name.clone(),
                text: format!(
                    "{} = {} is at its {} bound {bound} (search range {range}, {}){}",
                    c.name,
                    c.v,
                    if upper { "upper" } else { "lower" },
                    c.option,
                    c.note
                ),
            });
        }
    }
    out
}

/// The data-scale warning of the module doc, given each channel's factors at their upper
/// bounds; `None` when no channel qualifies.
fn scale_warning(
    ctx: &Ctx,
    cand: &Candidate,
    p: &ModelParams,
    pinned: &[Vec<&AtBound>; 3],
) -> Option<String> {
    if pinned.iter().all(Vec::is_empty) {
        return None;
    }
    let shapes = ctx.channel_shapes(cand)?;
    let s = shapes.all();
    let factor = p.ks.or(p.a).unwrap_or([0.0; 3]);
    let n = ctx.prep.geom.len();
    let mut parts = Vec::new();
    for (c, at) in pinned.iter().enumerate() {
        if at.is_empty() {
            continue;
        }
        let (a, b) = (p.rho[c] / PI, factor[c]);
        let m = &ctx.prep.m[c];
        let above = (0..n)
            .filter(|&k| m[k] > SCALE_FACTOR * (a + b * s[c][k]))
            .count();
        if 2 * above > n {
            let names: Vec<&str> = at.iter().map(|b| b.name.as_str()).collect();
            parts.push(format!(
                "{}: {above} of {n} pairs, with {} at the upper bound",
                CHANNELS[c],
                names.join(" and ")
            ));
        }
    }
    (!parts.is_empty()).then(|| {
        format!(
            "the data's scale is outside what the bounds can express: the measured value exceeds \
             {SCALE_FACTOR} × the fitted model at most pairs of a channel whose factors are at \
             their upper bounds ({}); the file may be in other units or scaled",
            parts.join("; ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(p: &ModelParams, preset: Preset) -> Vec<String> {
        bound_checks(p, &Bounds::default(), preset)
            .into_iter()
            .map(|b| format!("{} {}", b.name, if b.upper { "upper" } else { "lower" }))
            .collect()
    }

    fn ct(kind: ModelKind, ni: f64, sigma: f64, gamma: Option<f64>) -> ModelParams {
        ModelParams::cook_torrance(kind, [0.1; 3], [1.0; 3], ni, sigma, gamma)
    }

    #[test]
    fn one_tolerance_for_every_parameter_on_its_search_scale() {
        // ni ∈ [1, 3] linear: the tolerance is 1e-4 × 2 = 2e-4, on every model
        for kind in [ModelKind::Std, ModelKind::Ggx, ModelKind::Beckmann] {
            let g = (kind == ModelKind::Std).then_some(3.0);
            assert_eq!(
                names(&ct(kind, 2.99999, 0.1, g), Preset::Fast),
                ["ni upper"]
            );
            assert_eq!(names(&ct(kind, 2.9998, 0.1, g), Preset::Fast), ["ni upper"]);
            assert!(names(&ct(kind, 2.9997, 0.1, g), Preset::Fast).is_empty());
            assert_eq!(names(&ct(kind, 1.0001, 0.1, g), Preset::Fast), ["ni lower"]);
        }
        // σ ∈ [0.005, 1] logarithmic: within a factor 200^1e-4 = 1.00053 of a bound
        let s = |sigma| names(&ct(ModelKind::Ggx, 1.5, sigma, None), Preset::Fast);
        assert_eq!(s(0.005 * 1.0005), ["sigma lower"]);
        assert!(s(0.005 * 1.0006).is_empty());
        assert_eq!(s(0.9995), ["sigma upper"]);
        // γ via t = 1/γ: fast's t-range [0, 1/1.5] gives 1/γ ≥ (1 − 1e-4)/1.5, γ ≤ 1.50015
        let g = |gamma, preset| names(&ct(ModelKind::Std, 1.5, 0.1, Some(gamma)), preset);
        assert_eq!(g(1.50015, Preset::Fast), ["gamma lower"]);
        assert!(g(1.5002, Preset::Fast).is_empty());
        // paper's t-range [1/50, 1/1.5]: 1/γ − 1/50 ≤ 1e-4 (1/1.5 − 1/50) ⇔ γ ≥ 49.8389
        assert_eq!(g(49.84, Preset::Paper), ["gamma upper"]);
        assert!(g(49.83, Preset::Paper).is_empty());
        assert!(
            g(49.99, Preset::Fast).is_empty(),
            "fast does not bound γ above"
        );
        assert!(g(1e6, Preset::Fast).is_empty());
        // Löw: B on log1p (B ≤ e^(1e-4 ln(1 + 1e5)) − 1 = 1.15e-3 is at 0), C linear
        let low = |b, c| {
            names(
                &ModelParams::low([0.1; 3], [1.0; 3], 1.5, b, c),
                Preset::Fast,
            )
        };
        assert_eq!(low(1e-3, 1.0), ["B lower"]);
        assert!(low(10.0, 1.0).is_empty(), "B = 10 is not at 0");
        assert_eq!(low(99_900.0, 1.0), ["B upper"]);
        assert_eq!(low(500.0, 1.99994), ["C upper"]);
        assert!(low(500.0, 1.9997).is_empty());
        assert_eq!(low(500.0, 0.0), ["C lower"]);
    }

    #[test]
    fn linear_factors_at_their_upper_bounds_name_the_channel() {
        let p = ModelParams::cook_torrance(
            ModelKind::Ggx,
            [1.0, 0.5, 0.99995],
            [0.0, 3.0, 2.9996],
            1.5,
            0.1,
            Some(2.0),
        );
        let w = bound_checks(&p, &Bounds::default(), Preset::Fast);
        let t: Vec<&str> = w.iter().map(|b| b.text.as_str()).collect();
        assert_eq!(
            t,
            [
                "rho (red) = 1 is at its upper bound 1 (search range [0, 1], bounds.rho_max)",
                "ks (green) = 3 is at its upper bound 3 (search range [0, 3], bounds.ks_max)",
                "rho (blue) = 0.99995 is at its upper bound 1 (search range [0, 1], bounds.rho_max)",
            ]
        );
        let low = ModelParams::low([0.1; 3], [100.0, 99.995, 99.98], 1.5, 500.0, 1.0);
        let names: Vec<String> = bound_checks(&low, &Bounds::default(), Preset::Paper)
            .into_iter()
            .map(|b| b.name)
            .collect();
        assert_eq!(names, ["A (red)", "A (green)"]);
        // the bounds of the request, not the defaults
        let bd = Bounds {
            ks_max: 1.0,
            ..Bounds::default()
        };
        let p = ModelParams::cook_torrance(ModelKind::Ggx, [0.1; 3], [1.0; 3], 1.5, 0.1, None);
        assert_eq!(bound_checks(&p, &bd, Preset::Fast).len(), 3);
    }
}
