//! Recovery of known parameters from analytic MERL files written by the MERL writer, with the
//! fast preset, in both comparison modes (issue 4's tolerances), and nesting
//! ε(STD) ≤ ε(GGX), ε(Beckmann) on the analytic files.

mod fit_common;

use facetfit::brdf::{ModelKind, ModelParams};
use facetfit::fit::score::score_params;
use facetfit::fit::{Comparison, FitOptions, ModelFit, SampleSpec, fit_material};
use fit_common::{ct, low, synth};
use std::sync::atomic::AtomicBool;

fn materials(kind: ModelKind) -> Vec<ModelParams> {
    use ModelKind::*;
    match kind {
        Std => vec![
            ct(
                Std,
                [0.05, 0.05, 0.05],
                [1.0, 1.0, 1.0],
                1.5,
                0.05,
                Some(1.6),
            ),
            ct(Std, [0.1, 0.2, 0.05], [1.0, 0.8, 0.6], 1.5, 0.1, Some(3.0)),
            ct(Std, [0.3, 0.2, 0.1], [0.6, 0.7, 0.8], 1.8, 0.3, Some(2.2)),
            ct(Std, [0.02, 0.02, 0.3], [1.2, 1.1, 0.9], 1.3, 0.5, Some(1.8)),
            ct(Std, [0.15, 0.1, 0.1], [0.9, 0.9, 0.9], 2.2, 0.06, Some(6.0)),
            ct(
                Std,
                [0.05, 0.1, 0.15],
                [1.0, 0.9, 0.8],
                1.4,
                0.15,
                Some(40.0),
            ),
            ct(Std, [0.2, 0.2, 0.2], [0.5, 0.5, 0.5], 1.6, 0.8, Some(4.0)),
            ct(Std, [0.01, 0.05, 0.2], [2.0, 1.5, 1.0], 1.2, 0.2, Some(5.0)),
        ],
        Ggx => [0.05, 0.08, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9]
            .iter()
            .enumerate()
            .map(|(j, &s)| {
                let f = j as f64 / 7.0;
                ct(
                    Ggx,
                    [0.05 + 0.2 * f, 0.1, 0.2 - 0.15 * f],
                    [1.0, 0.8 + 0.3 * f, 0.6],
                    1.2 + f,
                    s,
                    Some(2.0),
                )
            })
            .collect(),
        Beckmann => [0.05, 0.08, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8]
            .iter()
            .enumerate()
            .map(|(j, &s)| {
                let f = j as f64 / 7.0;
                ct(
                    Beckmann,
                    [0.2 - 0.15 * f, 0.05 + 0.2 * f, 0.1],
                    [0.7, 1.0, 0.8 + 0.4 * f],
                    2.4 - f,
                    s,
                    None,
                )
            })
            .collect(),
        Low => [
            (700.0, 1.9, 18.0),
            (200.0, 1.5, 5.0),
            (3000.0, 0.8, 10.0),
            (50.0, 1.2, 1.0),
            (900.0, 1.97, 30.0),
            (400.0, 1.0, 4.0),
            (1500.0, 1.7, 25.0),
            (100.0, 0.6, 0.8),
        ]
        .iter()
        .enumerate()
        .map(|(j, &(b, c, a))| {
            let f = j as f64 / 7.0;
            low(
                [0.05 + 0.1 * f, 0.1, 0.15 - 0.1 * f],
                [a, a * (0.8 + 0.3 * f), a * 0.9],
                1.2 + 0.8 * f,
                b,
                c,
            )
        })
        .collect(),
    }
}

fn fit(p: &ModelParams, opts: &FitOptions) -> ModelFit {
    let merl = synth(p);
    let mut fits = fit_material(&merl, opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs");
    fits.remove(0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A sample set big enough to see the narrowest lobes, smaller than the default to keep the
/// cell-centre suite affordable (cell centres are all distinct directions: no Λ sharing).
fn centre_set() -> SampleSpec {
    SampleSpec {
        n_incidence: 20,
        n_outgoing: 600,
        ..SampleSpec::default()
    }
}

fn check_centre(kind: ModelKind) {
    for (j, p) in materials(kind).iter().enumerate() {
        let opts = FitOptions {
            models: vec![kind],
            comparison: Comparison::CellCentre,
            samples: centre_set(),
            ..FitOptions::default()
        };
        let f = fit(p, &opts);
        let q = &f.params;
        let tag = format!(
            "{kind} material {j}: fitted {q:?}, true {p:?}, eps {}",
            f.eps
        );
        assert!(f.eps < 1e-6, "{tag}");
        assert!(
            rel(q.ni.unwrap_or(0.0), p.ni.unwrap_or(1.0)) < 5e-3,
            "ni: {tag}"
        );
        let (pf, qf) = (p.ks.or(p.a), q.ks.or(q.a));
        let (Some(pf), Some(qf)) = (pf, qf) else {
            panic!("factors missing: {tag}")
        };
        for c in 0..3 {
            assert!(rel(qf[c], pf[c]) < 5e-3, "factor {c}: {tag}");
        }
        match kind {
            ModelKind::Low => {
                let (Some(pb), Some(qb), Some(pc), Some(qc)) = (p.b, q.b, p.c, q.c) else {
                    panic!("{tag}")
                };
                assert!(rel(qb, pb) < 5e-3 && rel(qc, pc) < 5e-3, "B, C: {tag}");
            }
            _ => {
                let (Some(ps), Some(qs)) = (p.sigma, q.sigma) else {
                    panic!("{tag}")
                };
                assert!(rel(qs, ps) < 5e-3, "sigma: {tag}");
                if let (Some(pg), Some(qg)) = (p.gamma, q.gamma)
                    && pg <= 10.0
                {
                    assert!(rel(qg, pg) < 0.02, "gamma: {tag}");
                }
            }
        }
    }
}

/// The default lookup's set for recovery: the default counts with θi, θo ≤ 80°, where the
/// binning floor is 3× lower (docs/conventions.md, Binning floor); at 87.75° the ni–ρs trade-off absorbs binning error.
fn default_set() -> SampleSpec {
    SampleSpec {
        theta_i_max_deg: 80.0,
        theta_o_max_deg: 80.0,
        ..SampleSpec::default()
    }
}

fn check_default(kind: ModelKind) {
    for (j, p) in materials(kind).iter().enumerate() {
        let opts = FitOptions {
            models: vec![kind],
            samples: default_set(),
            ..FitOptions::default()
        };
        let f = fit(p, &opts);
        let q = &f.params;
        let merl = synth(p);
        let floor = score_params(
            &merl,
            p,
            &default_set(),
            Comparison::ExactPair,
            Default::default(),
            Default::default(),
        )
        .expect("truth scores");
        let tag = format!(
            "{kind} material {j}: fitted {q:?}, true {p:?}, eps {} floor {}",
            f.eps, floor.eps
        );
        assert!(
            f.eps <= 1.05 * floor.eps,
            "eps above the binning floor: {tag}"
        );
        assert!(
            rel(q.ni.unwrap_or(0.0), p.ni.unwrap_or(1.0)) < 0.03,
            "ni: {tag}"
        );
        if kind != ModelKind::Low {
            let (Some(ps), Some(qs)) = (p.sigma, q.sigma) else {
                panic!("{tag}")
            };
            assert!(rel(qs, ps) < 0.02, "sigma: {tag}");
            if let (Some(pg), Some(qg)) = (p.gamma, q.gamma)
                && pg <= 10.0
            {
                assert!(rel(qg, pg) < 0.05, "gamma: {tag}");
            }
        }
    }
}

#[test]
fn std_recovered_at_cell_centres() {
    check_centre(ModelKind::Std);
}
#[test]
fn ggx_recovered_at_cell_centres() {
    check_centre(ModelKind::Ggx);
}
#[test]
fn beckmann_recovered_at_cell_centres() {
    check_centre(ModelKind::Beckmann);
}
#[test]
fn low_recovered_at_cell_centres() {
    check_centre(ModelKind::Low);
}
#[test]
fn std_recovered_with_the_default_lookup() {
    check_default(ModelKind::Std);
}
#[test]
fn ggx_recovered_with_the_default_lookup() {
    check_default(ModelKind::Ggx);
}
#[test]
fn beckmann_recovered_with_the_default_lookup() {
    check_default(ModelKind::Beckmann);
}
#[test]
fn low_recovered_with_the_default_lookup() {
    check_default(ModelKind::Low);
}

#[test]
fn std_nests_ggx_and_beckmann_on_analytic_materials() {
    let mut all = materials(ModelKind::Ggx);
    all.extend(materials(ModelKind::Low).into_iter().step_by(2));
    all.extend(materials(ModelKind::Std).into_iter().step_by(2));
    for p in &all {
        let opts = FitOptions {
            models: vec![ModelKind::Std, ModelKind::Ggx, ModelKind::Beckmann],
            ..FitOptions::default()
        };
        let merl = synth(p);
        let f = fit_material(&merl, &opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs");
        let tol = 1.0 + 1e-12;
        assert!(
            f[0].eps <= f[1].eps * tol,
            "STD {} > GGX {} on {p:?}",
            f[0].eps,
            f[1].eps
        );
        assert!(
            f[0].eps <= f[2].eps * tol,
            "STD {} > Beckmann {} on {p:?}",
            f[0].eps,
            f[2].eps
        );
    }
}
