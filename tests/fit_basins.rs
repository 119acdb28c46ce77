//! Two basins: the measured-like chrome and brass of `data/nbrdf/` have more than one place in
//! Beckmann's shape space where a local search settles: chrome a narrow peak's basin at
//! σ ≈ 0.0114, ni ≈ 2.35, beside σ = 0.005 at ni = 3 and a shallow stretch at ni ≈ 2.96; brass
//! ni ≈ 2.05 at σ ≈ 0.024, beside ni ≈ 2.4 at σ ≈ 0.0145 and a stop on the way at ni ≈ 2.93.
//! The fast preset must end in the better basin for every seed 0–9: within 1 % of the least ε
//! found for the material by any search.
//!
//! The reference ε is the least over every fit made while tuning the search: the fast preset at
//! seeds 0–9 before and after its stratified screen, 240-point screens with 8 polishes at seeds
//! 0–2, and the paper GA with population 200 at seeds 1–3 (which stays above 1.47e-2 on chrome
//! and 1.89e-2 on brass). Where the old search ended lies 3–52 % above it.

mod fit_common;

use facetfit::brdf::ModelKind;
use facetfit::fit::{FitOptions, fit_material};
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use std::sync::atomic::AtomicBool;

fn beckmann_on_every_seed(material: &str, best_known: f64) {
    let path = fit_common::nbrdf_dir().join(format!("{material}.json"));
    let net = Nbrdf::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (merl, _) = Merl::from_nbrdf(&net, &SynthOptions::default()).expect("table builds");
    let mut misses = Vec::new();
    for seed in 0..10 {
        let opts = FitOptions {
            models: vec![ModelKind::Beckmann],
            seed,
            ..FitOptions::default()
        };
        let fit = fit_material(&merl, &opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs");
        let ratio = fit[0].eps / best_known;
        eprintln!(
            "{material} beckmann seed {seed}: eps {:.6e} ({ratio:.4} x the best known), ni {:?}, \
             sigma {:?}",
            fit[0].eps, fit[0].params.ni, fit[0].params.sigma
        );
        if ratio > 1.01 {
            misses.push(format!("seed {seed}: {ratio:.4}"));
        }
    }
    assert!(
        misses.is_empty(),
        "{material}: the fast Beckmann fit missed the better basin: {misses:?}"
    );
}

#[test]
fn chrome_beckmann_ends_in_the_better_basin_for_every_seed() {
    beckmann_on_every_seed("chrome", 8.978522676577708e-3);
}

#[test]
fn brass_beckmann_ends_in_the_better_basin_for_every_seed() {
    beckmann_on_every_seed("brass", 1.2160416999788395e-2);
}
