//! The fitting engine end to end on analytic files: the fast kernel against the reference
//! scorer, reproducibility across thread counts, each model handed over as it finishes, the
//! paper preset on a reduced budget, hard inputs, cancellation and progress, the binning floor,
//! and the options contract.

mod fit_common;

use facetfit::brdf::{ModelKind, Vec3};
use facetfit::fit::score::score_params;
use facetfit::fit::{
    Comparison, FitError, FitOptions, ModelFit, Preset, Progress, SampleSpec, SmithForm,
    fit_material, fit_material_reporting,
};
use facetfit::merl::{self, Merl, SynthOptions};
use fit_common::{black, ct, glossy, lambertian, low, synth, synth_with};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

fn small_set() -> SampleSpec {
    SampleSpec {
        n_incidence: 12,
        n_outgoing: 400,
        ..SampleSpec::default()
    }
}

fn run(merl: &Merl, opts: &FitOptions) -> Vec<ModelFit> {
    fit_material(merl, opts, &|_| {}, &AtomicBool::new(false)).expect("fit runs")
}

#[test]
fn fast_kernel_scores_equal_the_reference_scorer() {
    let merl = synth(&glossy());
    for comparison in [Comparison::ExactPair, Comparison::CellCentre] {
        for smith in [SmithForm::Separable, SmithForm::HeightCorrelated] {
            let opts = FitOptions {
                samples: small_set(),
                comparison,
                smith,
                ..FitOptions::default()
            };
            for f in run(&merl, &opts) {
                let r = score_params(
                    &merl,
                    &f.params,
                    &opts.samples,
                    comparison,
                    opts.lookup,
                    smith,
                )
                .expect("reference scores");
                assert_eq!(r.n_pairs, f.n_pairs);
                // the kernel caches Λ per direction and sums in the same fixed order; the two
                // differ only by floating-point reassociation inside one pair's product
                // (plus 1e-13 absolute: a perfect cell-centre fit has ε at round-off, ~1e-14)
                assert!(
                    (r.eps - f.eps).abs() <= 1e-10 * r.eps + 1e-13,
                    "{comparison:?} {smith:?} {}: kernel {} reference {}",
                    f.params.model,
                    f.eps,
                    r.eps
                );
                assert!((r.rmse - f.rmse).abs() <= 1e-10 * r.rmse + 1e-12);
            }
        }
    }
}

fn strip_wall(fits: &[ModelFit]) -> String {
    let v: Vec<ModelFit> = fits
        .iter()
        .map(|f| ModelFit {
            wall_s: 0.0,
            ..f.clone()
        })
        .collect();
    serde_json::to_string(&v).expect("serialises")
}

#[test]
fn one_and_two_threads_give_bit_identical_fits() {
    let merl = synth(&glossy());
    for preset in [Preset::Fast, Preset::Thorough, Preset::Paper] {
        let opts = FitOptions {
            preset,
            seed: 11,
            samples: small_set(),
            population: (preset == Preset::Paper).then_some(80),
            generations: (preset == Preset::Paper).then_some(4),
            ..FitOptions::default()
        };
        let go = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| strip_wall(&run(&merl, &opts)))
        };
        let (one, two) = (go(1), go(2));
        assert_eq!(one, two, "{preset:?}");
        // and a different seed changes the stochastic part
        if preset == Preset::Paper {
            let other = FitOptions {
                seed: 12,
                ..opts.clone()
            };
            assert_ne!(strip_wall(&run(&merl, &other)), one);
        }
    }
}

/// What the job queue relies on to keep finished models across a crash: every model asked for
/// is handed over once, before the call returns, exactly as returned; and a `fast` STD fitted
/// alone (a resumed job whose GGX and Beckmann are stored) has the parameters of one fitted with
/// them, its evaluations counting theirs.
#[test]
fn each_model_is_handed_over_once_as_returned_and_a_lone_std_matches() {
    let merl = synth(&glossy());
    for preset in [Preset::Fast, Preset::Thorough, Preset::Paper] {
        let opts = FitOptions {
            preset,
            seed: 5,
            samples: small_set(),
            population: (preset == Preset::Paper).then_some(60),
            generations: (preset == Preset::Paper).then_some(3),
            ..FitOptions::default()
        };
        let handed = Mutex::new(Vec::new());
        let fits = fit_material_reporting(
            &merl,
            &opts,
            &|_| {},
            &|f| handed.lock().unwrap().push(f.clone()),
            &AtomicBool::new(false),
        )
        .expect("fit runs");
        let mut handed = handed.into_inner().unwrap();
        handed.sort_by_key(|f| opts.models.iter().position(|m| *m == f.params.model));
        assert_eq!(strip_wall(&handed), strip_wall(&fits), "{preset:?}");

        let std_alone = FitOptions {
            models: vec![ModelKind::Std],
            ..opts.clone()
        };
        let alone = run(&merl, &std_alone);
        let with = fits
            .iter()
            .find(|f| f.params.model == ModelKind::Std)
            .expect("STD was asked for");
        assert_eq!(alone.len(), 1);
        assert_eq!(alone[0].params, with.params, "{preset:?}");
        assert_eq!(alone[0].eps.to_bits(), with.eps.to_bits(), "{preset:?}");
        if preset.is_search() {
            let starts: u64 = fits
                .iter()
                .filter(|f| matches!(f.params.model, ModelKind::Ggx | ModelKind::Beckmann))
                .map(|f| f.evaluations)
                .sum();
            assert_eq!(alone[0].evaluations, with.evaluations + starts);
        } else {
            assert_eq!(alone[0].evaluations, with.evaluations);
        }
    }
}

#[test]
fn paper_preset_follows_the_seeds_rules_on_a_reduced_budget() {
    let p = glossy();
    let merl = synth(&p);
    let spec = small_set();
    let (pop, gens) = (100usize, 6u32);
    let opts = FitOptions {
        preset: Preset::Paper,
        seed: 3,
        samples: spec,
        population: Some(pop),
        generations: Some(gens),
        ..FitOptions::default()
    };
    let log: Mutex<Vec<Progress>> = Mutex::new(Vec::new());
    let fits = fit_material(
        &merl,
        &opts,
        &|p| log.lock().expect("lock").push(p.clone()),
        &AtomicBool::new(false),
    )
    .expect("fit runs");
    // the seed's ρ rule, computed here independently: π × mean of the measured values over the
    // outgoing set at normal incidence
    let i = merl::Vec3::new(0.0, 0.0, 1.0);
    let n_o = spec.n_outgoing as f64;
    let span = 1.0 - spec.theta_o_max_deg.to_radians().cos();
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let (mut sum, mut n) = ([0.0; 3], 0.0);
    for k in 0..spec.n_outgoing {
        let cz = 1.0 - (k as f64 + 0.5) / n_o * span;
        let sz = (1.0 - cz * cz).sqrt();
        let phi = 2.0 * std::f64::consts::PI * (k as f64 * golden).fract();
        let o = merl::Vec3::new(sz * phi.cos(), sz * phi.sin(), cz);
        if let Some(v) = merl.lookup(i, o) {
            for c in 0..3 {
                sum[c] += v[c];
            }
            n += 1.0;
        }
    }
    let rho_rule: Vec<f64> = sum.iter().map(|s| std::f64::consts::PI * s / n).collect();
    // the rule includes the specular peak, so it overestimates the true ρ of a glossy file
    assert!(rho_rule[0] > p.rho[0] * 1.05, "{rho_rule:?}");
    for f in &fits {
        for (got, want) in f.params.rho.iter().zip(&rho_rule) {
            assert!((got - want).abs() < 1e-12, "{:?}", f.params);
        }
        match f.params.model {
            ModelKind::Low => assert!(f.params.a.is_some_and(|a| a[0] > 0.0)),
            _ => assert_eq!(f.params.ks.map(|k| k[0]), Some(1.0), "red ρs fixed to 1"),
        }
        if f.params.model == ModelKind::Std {
            let g = f
                .params
                .gamma
                .expect("STD has a finite γ in the paper preset");
            assert!(g > 1.5 && g <= 50.0);
        }
        assert!(f.eps.is_finite() && f.eps > 0.0);
        // each channel: the initial population plus at most P new individuals per loop
        assert!(f.evaluations <= 3 * pop as u64 * (gens as u64 + 1));
        assert!(f.evaluations >= 3 * pop as u64);
        assert!(f.params.to_model().is_ok());
        assert_eq!(f.options.population, Some(pop));
        assert_eq!(
            f.options.rho_rule,
            Some(facetfit::fit::RhoRule::NormalIncidenceMean)
        );
    }
    // progress: every generation of every channel of every model, best ε never increasing
    let log = log.into_inner().expect("lock");
    for model in ModelKind::ALL {
        for ch in 0..3u8 {
            let seq: Vec<&Progress> = log
                .iter()
                .filter(|p| p.model == model && p.channel == ch)
                .collect();
            let gens_seen: Vec<u32> = seq.iter().map(|p| p.generation).collect();
            assert_eq!(
                gens_seen,
                (0..=gens).collect::<Vec<_>>(),
                "{model} channel {ch}"
            );
            for w in seq.windows(2) {
                assert!(w[1].best_eps <= w[0].best_eps);
                assert!(w[1].evaluations >= w[0].evaluations);
            }
        }
    }
}

#[test]
fn fast_beats_the_paper_preset_on_a_reduced_budget() {
    let merl = synth(&glossy());
    let base = FitOptions {
        samples: small_set(),
        ..FitOptions::default()
    };
    let fast = run(&merl, &base);
    let paper = run(
        &merl,
        &FitOptions {
            preset: Preset::Paper,
            population: Some(300),
            generations: Some(10),
            ..base.clone()
        },
    );
    for (f, p) in fast.iter().zip(&paper) {
        assert!(
            f.eps <= p.eps,
            "{}: fast {} paper {}",
            f.params.model,
            f.eps,
            p.eps
        );
    }
}

#[test]
fn cancellation_stops_within_a_generation_and_progress_flows() {
    let merl = synth(&glossy());
    let cancel = AtomicBool::new(false);
    // models run concurrently: each stops within a generation of the flag, so each reports at
    // most generations 0, 1, 2 and the one in flight
    let seen = Mutex::new(std::collections::HashMap::<ModelKind, u32>::new());
    let opts = FitOptions {
        preset: Preset::Paper,
        population: Some(50),
        generations: Some(50),
        samples: small_set(),
        ..FitOptions::default()
    };
    let r = fit_material(
        &merl,
        &opts,
        &|p| {
            let mut s = seen.lock().expect("lock");
            *s.entry(p.model).or_default() += 1;
            assert!(p.best_eps.is_finite());
            if p.generation == 2 {
                cancel.store(true, Ordering::Relaxed);
            }
        },
        &cancel,
    );
    assert!(matches!(r, Err(FitError::Cancelled)), "{r:?}");
    let seen = seen.lock().expect("lock");
    assert!(seen.values().all(|n| *n <= 4), "{seen:?}");
    // a flag set before the start cancels the fast preset too
    let r = fit_material(
        &merl,
        &FitOptions::default(),
        &|_| {},
        &AtomicBool::new(true),
    );
    assert!(matches!(r, Err(FitError::Cancelled)), "{r:?}");
}

fn assert_sane(fits: &[ModelFit], what: &str) {
    for f in fits {
        assert!(f.eps.is_finite() && f.rmse.is_finite(), "{what}: {f:?}");
        let p = &f.params;
        let nums = [
            p.ni.unwrap_or(1.0),
            p.sigma.unwrap_or(0.5),
            p.gamma.unwrap_or(2.0),
            p.b.unwrap_or(0.0),
            p.c.unwrap_or(0.0),
        ];
        assert!(nums.iter().all(|x| x.is_finite()), "{what}: {p:?}");
        assert!(
            p.rho
                .iter()
                .chain(p.ks.or(p.a).iter().flatten())
                .all(|x| x.is_finite())
        );
        assert!(p.to_model().is_ok(), "{what}: invalid params {p:?}");
    }
}

#[test]
fn hard_inputs_give_finite_parameters_with_warnings_or_clear_errors() {
    let opts = FitOptions::default();
    // black
    let black = synth_with(&black(), &SynthOptions::default());
    let f = run(&black, &opts);
    assert_sane(&f, "black");
    assert!(
        f.iter()
            .all(|f| f.warnings.iter().any(|w| w.contains("black"))),
        "{f:?}"
    );
    drop(black);
    // purely Lambertian
    let lamb = synth_with(&lambertian(), &SynthOptions::default());
    let f = run(&lamb, &opts);
    assert_sane(&f, "lambertian");
    for fit in &f {
        assert!((fit.params.rho[0] - 0.5).abs() < 1e-9, "{:?}", fit.params);
        assert!(fit.eps < 1e-9 || fit.warnings.iter().any(|w| w.contains("specular")));
    }
    drop(lamb);
    // near-mirror
    let mirror = synth_with(
        &ct(ModelKind::Beckmann, [0.05; 3], [1.0; 3], 1.5, 0.005, None),
        &SynthOptions::default(),
    );
    assert_sane(&run(&mirror, &opts), "mirror");
    drop(mirror);
    // 95 % invalid cells
    let holes = synth_with(
        &glossy(),
        &SynthOptions {
            drop: 0.95,
            seed: 5,
            ..SynthOptions::default()
        },
    );
    match fit_material(&holes, &opts, &|_| {}, &AtomicBool::new(false)) {
        Ok(f) => {
            assert_sane(&f, "95% invalid");
            assert!(
                f.iter()
                    .all(|f| f.warnings.iter().any(|w| w.contains("invalid cells")))
            );
        }
        Err(e) => assert!(matches!(e, FitError::NotFittable(_)), "{e}"),
    }
    drop(holes);
    // 10 % multiplicative noise
    let noisy = synth_with(
        &glossy(),
        &SynthOptions {
            noise: 0.1,
            seed: 6,
            ..SynthOptions::default()
        },
    );
    let f = run(&noisy, &opts);
    assert_sane(&f, "noise");
    // the noise is mean-one, so the fitted shape stays near the truth
    let s = f[0].params.sigma.unwrap_or(0.0);
    assert!((s - 0.1).abs() < 0.02, "{:?}", f[0].params);
    drop(noisy);
    // a single valid incidence angle: every cell not reached from θi = 0 made invalid
    let base = synth(&glossy());
    let mut bytes = base.to_bytes();
    let spec = SampleSpec::default();
    let mut keep = vec![false; merl::CELLS];
    let i = merl::Vec3::new(0.0, 0.0, 1.0);
    let n_o = spec.n_outgoing as f64;
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    for k in 0..spec.n_outgoing {
        let cz = 1.0 - (k as f64 + 0.5) / n_o;
        let sz = (1.0 - cz * cz).sqrt();
        let phi = 2.0 * std::f64::consts::PI * (k as f64 * golden).fract();
        if let Some(cell) = merl::cell_of(i, merl::Vec3::new(sz * phi.cos(), sz * phi.sin(), cz)) {
            keep[cell] = true;
        }
    }
    for c in 0..3 {
        for (cell, kept) in keep.iter().enumerate() {
            if !kept {
                let off = merl::HEADER_BYTES + 8 * (c * merl::CELLS + cell);
                bytes[off..off + 8].copy_from_slice(&(-1.0f64).to_le_bytes());
            }
        }
    }
    let single = Merl::from_bytes(&bytes).expect("still a valid file");
    match fit_material(&single, &opts, &|_| {}, &AtomicBool::new(false)) {
        Ok(f) => {
            assert_sane(&f, "single incidence");
            assert!(
                f.iter()
                    .all(|f| f.warnings.iter().any(|w| w.contains("incidence angle"))),
                "{f:?}"
            );
        }
        Err(e) => assert!(matches!(e, FitError::NotFittable(_)), "{e}"),
    }
}

#[test]
fn binning_floor_of_an_analytic_file_in_both_modes() {
    let p = glossy();
    let merl = synth(&p);
    let full = SampleSpec::default();
    let cut = SampleSpec {
        theta_i_max_deg: 80.0,
        theta_o_max_deg: 80.0,
        ..full
    };
    let score = |spec: &SampleSpec, mode| {
        score_params(
            &merl,
            &p,
            spec,
            mode,
            Default::default(),
            Default::default(),
        )
        .expect("scores")
    };
    let centre = score(&full, Comparison::CellCentre);
    let exact = score(&full, Comparison::ExactPair);
    let exact80 = score(&cut, Comparison::ExactPair);
    eprintln!(
        "binning floor of STD sigma 0.1 gamma 3 (rho {:?}, ks {:?}, ni 1.5): cell-centre eps {:e} (N {}); exact-pair eps {:e} rmse {:e} (N {}); exact-pair with theta <= 80 deg eps {:e} (N {})",
        p.rho,
        p.ks,
        centre.eps,
        centre.n_pairs,
        exact.eps,
        exact.rmse,
        exact.n_pairs,
        exact80.eps,
        exact80.n_pairs
    );
    // cell centres: zero to round-off (values ~0.1–10 sr⁻¹ stored after a scale division)
    assert!(centre.eps < 1e-15, "{}", centre.eps);
    // exact pairs: a floor of the size docs/conventions.md reports (0.0046 for this σ, γ), lower with cut-offs
    assert!(exact.eps > 1e-3 && exact.eps < 1e-2, "{}", exact.eps);
    assert!(exact80.eps < 0.6 * exact.eps);
}

#[test]
fn options_omitted_by_a_request_take_their_defaults_and_are_recorded() {
    let o: FitOptions =
        serde_json::from_str(r#"{"models":["std","low"],"preset":"fast","seed":4}"#)
            .expect("parses");
    assert_eq!(o.samples, SampleSpec::default());
    assert_eq!(o.comparison, Comparison::ExactPair);
    let r = o.resolved();
    assert_eq!(r.rho_rule, Some(facetfit::fit::RhoRule::Fitted));
    assert_eq!(r.fit_red_ks, Some(true));
    let bad = FitOptions {
        comparison: Comparison::CellCentre,
        lookup: facetfit::fit::Lookup::Trilinear,
        ..FitOptions::default()
    };
    let merl = synth(&low([0.05; 3], [10.0; 3], 1.3, 500.0, 1.5));
    assert!(matches!(
        fit_material(&merl, &bad, &|_| {}, &AtomicBool::new(false)),
        Err(FitError::InvalidOptions(_))
    ));
    let none = FitOptions {
        models: vec![],
        ..FitOptions::default()
    };
    assert!(matches!(
        fit_material(&merl, &none, &|_| {}, &AtomicBool::new(false)),
        Err(FitError::InvalidOptions(_))
    ));
    let f = run(
        &merl,
        &FitOptions {
            models: vec![ModelKind::Low],
            samples: small_set(),
            ..FitOptions::default()
        },
    );
    assert_eq!(
        f[0].options,
        FitOptions {
            models: vec![ModelKind::Low],
            samples: small_set(),
            ..FitOptions::default()
        }
        .resolved()
    );
    let _ = Vec3::new(0.0, 0.0, 1.0);
}
