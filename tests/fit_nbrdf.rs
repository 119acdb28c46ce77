//! Nesting on the 20 measured-like NBRDF materials of `data/nbrdf/` with the fast preset:
//! ε(STD) ≤ ε(GGX) and ε(STD) ≤ ε(Beckmann) up to the last-digit rounding of the metric (the
//! paper's own tables violate it on 10 of 98 materials).

mod fit_common;

use facetfit::brdf::ModelKind;
use facetfit::fit::{FitOptions, fit_material};
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use std::sync::atomic::AtomicBool;

#[test]
fn std_nests_ggx_and_beckmann_on_every_nbrdf_material() {
    let dir = fit_common::nbrdf_dir();
    let rd = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (the networks ship in data/nbrdf/)", dir.display()));
    let mut files: Vec<_> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    assert_eq!(
        files.len(),
        20,
        "expected the 20 NBRDF materials in {}",
        dir.display()
    );
    let opts = FitOptions {
        models: vec![ModelKind::Std, ModelKind::Ggx, ModelKind::Beckmann],
        ..FitOptions::default()
    };
    let mut failures = Vec::new();
    for f in &files {
        let net = Nbrdf::from_file(f).expect("network parses");
        let (merl, _) = Merl::from_nbrdf(&net, &SynthOptions::default()).expect("table builds");
        let fits = fit_material(&merl, &opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs");
        let (s, g, b) = (fits[0].eps, fits[1].eps, fits[2].eps);
        eprintln!(
            "{}: eps std {s:.6e} ggx {g:.6e} beckmann {b:.6e}",
            net.material()
        );
        let tol = 1.0 + 1e-12;
        if s > g * tol || s > b * tol {
            failures.push(format!("{}: std {s} ggx {g} beckmann {b}", net.material()));
        }
        drop::<Merl>(merl);
    }
    assert!(failures.is_empty(), "nesting violated: {failures:#?}");
}
