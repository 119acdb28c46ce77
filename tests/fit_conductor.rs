//! The conductor Fresnel term in fits (docs/conventions.md, Fresnel): a fit nests the dielectric
//! one (ε(conductor) ≤ ε(dielectric) for every model, on the metal chrome), and on a file
//! written from known conductor parameters it reaches ε ≈ 0 in the cell-centre comparison with
//! each channel's ρs·F(c) close to the truth (η and κ themselves are weakly determined: F of a
//! metal is nearly flat, and ρs scales it).

mod fit_common;

use facetfit::brdf::{FresnelTerm, ModelKind, ModelParams, fresnel_conductor};
use facetfit::fit::{Comparison, FitOptions, Fresnel, ModelFit, SampleSpec, fit_material};
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use std::sync::atomic::AtomicBool;

fn fit(merl: &Merl, opts: &FitOptions) -> Vec<ModelFit> {
    fit_material(merl, opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs")
}

/// A smaller set than the default, as the recovery tests use (still above the coarse-set size).
fn small_set() -> SampleSpec {
    SampleSpec {
        n_incidence: 20,
        n_outgoing: 600,
        ..SampleSpec::default()
    }
}

#[test]
fn a_conductor_fit_is_never_worse_than_the_dielectric_on_chrome() {
    let path = fit_common::nbrdf_dir().join("chrome.json");
    let net = Nbrdf::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (merl, _) = Merl::from_nbrdf(&net, &SynthOptions::default()).expect("table builds");
    let dielectric = FitOptions {
        samples: small_set(),
        ..FitOptions::default()
    };
    let conductor = FitOptions {
        fresnel: Fresnel::Conductor,
        ..dielectric.clone()
    };
    let d = fit(&merl, &dielectric);
    let c = fit(&merl, &conductor);
    for (d, c) in d.iter().zip(&c) {
        let kind = d.params.model;
        assert_eq!(kind, c.params.model);
        eprintln!(
            "chrome {kind}: eps dielectric {:.6e} conductor {:.6e} ({:.4}); {}",
            d.eps,
            c.eps,
            c.eps / d.eps,
            c.params.fresnel_text()
        );
        assert!(c.eps <= d.eps, "{kind}: {} > {}", c.eps, d.eps);
        assert!(c.params.ni.is_none() && c.params.eta.is_some() && c.params.kappa.is_some());
        assert!(c.params.to_model().is_ok(), "{:?}", c.params);
        assert_eq!(c.options.fresnel, Fresnel::Conductor);
    }
}

#[test]
fn a_file_of_known_conductor_parameters_is_recovered() {
    // gold-like in red, copper-like in green, aluminium-like in blue
    let eta = [0.18, 0.27, 1.2];
    let kappa = [3.42, 3.41, 7.26];
    let truth = [
        ModelParams::cook_torrance(
            ModelKind::Ggx,
            [0.02, 0.03, 0.04],
            [0.9, 0.7, 0.5],
            1.5,
            0.12,
            Some(2.0),
        ),
        ModelParams::low([0.02, 0.03, 0.04], [20.0, 15.0, 10.0], 1.5, 200.0, 0.8),
    ]
    .map(|p| p.with_fresnel(FresnelTerm::Conductor { eta, kappa }));
    for p in truth {
        let kind = p.model;
        let merl = fit_common::synth_with(&p, &SynthOptions::default());
        let opts = FitOptions {
            models: vec![kind],
            fresnel: Fresnel::Conductor,
            comparison: Comparison::CellCentre,
            samples: small_set(),
            ..FitOptions::default()
        };
        let f = &fit(&merl, &opts)[0];
        if kind == ModelKind::Ggx {
            // deterministic per seed: the same fit again gives the same bits
            let again = &fit(&merl, &opts)[0];
            assert_eq!(
                (&again.params, again.eps.to_bits()),
                (&f.params, f.eps.to_bits())
            );
        }
        let q = &f.params;
        let tag = format!("{kind}: fitted {q:?}, eps {:e}", f.eps);
        eprintln!("{tag}");
        // as the dielectric recovery tests (tests/fit_recovery.rs): the true parameters score 0
        assert!(f.eps < 1e-6, "{tag}");
        let (qe, qk) = (q.eta.expect("eta"), q.kappa.expect("kappa"));
        let (pf, qf) = (p.ks.or(p.a).expect("factor"), q.ks.or(q.a).expect("factor"));
        for c in 0..3 {
            for cos in [1.0, 0.7, 0.3] {
                let want = pf[c] * fresnel_conductor(cos, eta[c], kappa[c]);
                let got = qf[c] * fresnel_conductor(cos, qe[c], qk[c]);
                assert!(
                    (got - want).abs() <= 0.01 * want,
                    "channel {c} at cos {cos}: {got} vs {want}; {tag}"
                );
            }
        }
    }
}
