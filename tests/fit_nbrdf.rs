//! The fast preset on the 20 measured-like NBRDF materials of `data/nbrdf/`, all four models,
//! each material fitted once for both tests:
//! - nesting: ε(STD) ≤ ε(GGX) and ε(STD) ≤ ε(Beckmann) up to the last-digit rounding of the
//!   metric (the paper's own tables violate it on 10 of 98 materials);
//! - the global optimum: every fit within 1 % of the best known ε of its material and model,
//!   the least of the `thorough` preset and of `fast --population 200` at seeds 1, 2 and 3
//!   (`tests/data/nbrdf_best_known.csv`, written by `tools/bench/best_known.py` from those four
//!   `facetfit bench` runs; the file's own values are checked to be its runs' least).

mod fit_common;

use facetfit::brdf::ModelKind;
use facetfit::fit::{FitOptions, ModelFit, fit_material};
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use std::collections::BTreeMap;
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

/// Every material's default fast fit of the four models, in `ModelKind::ALL` order.
fn fits() -> &'static BTreeMap<String, Vec<ModelFit>> {
    static FITS: OnceLock<BTreeMap<String, Vec<ModelFit>>> = OnceLock::new();
    FITS.get_or_init(|| {
        let dir = fit_common::nbrdf_dir();
        let rd = std::fs::read_dir(&dir).unwrap_or_else(|e| {
            panic!("{}: {e} (the networks ship in data/nbrdf/)", dir.display())
        });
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
        let opts = FitOptions::default();
        assert_eq!(opts.models, ModelKind::ALL);
        files
            .iter()
            .map(|f| {
                let net = Nbrdf::from_file(f).expect("network parses");
                let (merl, _) =
                    Merl::from_nbrdf(&net, &SynthOptions::default()).expect("table builds");
                let fits =
                    fit_material(&merl, &opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs");
                (net.material().to_string(), fits)
            })
            .collect()
    })
}

#[test]
fn std_nests_ggx_and_beckmann_on_every_nbrdf_material() {
    let mut failures = Vec::new();
    for (name, fits) in fits() {
        let (s, g, b) = (fits[0].eps, fits[1].eps, fits[2].eps);
        eprintln!("{name}: eps std {s:.6e} ggx {g:.6e} beckmann {b:.6e}");
        let tol = 1.0 + 1e-12;
        if s > g * tol || s > b * tol {
            failures.push(format!("{name}: std {s} ggx {g} beckmann {b}"));
        }
    }
    assert!(failures.is_empty(), "nesting violated: {failures:#?}");
}

/// (material, model) → the best known ε, from the CSV (each row's least checked).
fn best_known() -> BTreeMap<(String, ModelKind), f64> {
    let csv = include_str!("data/nbrdf_best_known.csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("material,model,thorough,pop200_seed1,pop200_seed2,pop200_seed3,best_known")
    );
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 7, "{line}");
            let v: Vec<f64> = f[2..]
                .iter()
                .map(|x| x.parse().expect("a number"))
                .collect();
            let least = v[..4].iter().copied().fold(f64::INFINITY, f64::min);
            assert_eq!(
                v[4], least,
                "{line}: best_known is not the least of its runs"
            );
            let model = f[1].parse().expect("a model name");
            ((f[0].to_string(), model), v[4])
        })
        .collect()
}

#[test]
fn fast_is_within_one_percent_of_the_best_known_on_every_material_and_model() {
    let best = best_known();
    assert_eq!(best.len(), 80, "20 materials x 4 models");
    let mut misses = Vec::new();
    for (name, fits) in fits() {
        for f in fits {
            let key = (name.clone(), f.params.model);
            let known = *best
                .get(&key)
                .unwrap_or_else(|| panic!("{name} {}: no best known eps", f.params.model));
            let ratio = f.eps / known;
            eprintln!("{name} {}: {ratio:.5} x the best known", f.params.model);
            if ratio > 1.01 {
                misses.push(format!("{name} {}: {ratio:.4}", f.params.model));
            }
        }
    }
    assert!(
        misses.is_empty(),
        "fast missed the best known eps by > 1 %: {misses:#?}"
    );
}
