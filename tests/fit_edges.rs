//! Numerical edges of the inputs, end to end. Factors beyond their bounds are fitted at the
//! bounds with a warning that names them, and data far brighter than the bounds allow get the
//! data-scale warning (docs/conventions.md, Bounds). A file with spikes of 1e160 is fitted and scored
//! with finite figures (they scale with the spikes, checked against a file whose plain sums are
//! finite); data near 1e-300 get a true RMSE, not 0; data too large to sum are scored, their
//! file statistics are finite, and the fit refuses them with an error that says why.

mod fit_common;

use facetfit::brdf::{CookTorrance, FresnelTerm, Ggx, Low, Model, ModelKind, ModelParams, Smith};
use facetfit::fit::score::score_params;
use facetfit::fit::{
    Comparison, FitError, FitOptions, Lookup, ModelFit, Preset, SampleSpec, SmithForm, fit_material,
};
use facetfit::merl::{self, Merl, SynthOptions, Vec3};
use fit_common::{black, ct, glossy, lambertian, synth};
use std::sync::atomic::AtomicBool;

fn fit(merl: &Merl, opts: &FitOptions) -> Result<Vec<ModelFit>, FitError> {
    fit_material(merl, opts, &|_| {}, &AtomicBool::new(false))
}

fn score(merl: &Merl, p: &ModelParams) -> (f64, f64) {
    let r = score_params(
        merl,
        p,
        &SampleSpec::default(),
        Comparison::ExactPair,
        Lookup::Nearest,
        SmithForm::Separable,
    )
    .expect("scores");
    (r.eps, r.rmse)
}

/// The cells of every `every`-th pair of the default sample set (40 incidence angles to 87.75°
/// at φi = 0 × 1,229 Fibonacci directions, docs/conventions.md, Sample set).
fn set_cells(every: usize) -> Vec<usize> {
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let mut cells = Vec::new();
    let mut k_pair = 0;
    for j in 0..40 {
        let t = (j as f64 * 87.75 / 39.0).to_radians();
        let i = Vec3::new(t.sin(), 0.0, t.cos());
        for k in 0..1229 {
            let cz = 1.0 - (k as f64 + 0.5) / 1229.0;
            let sz = (1.0 - cz * cz).sqrt();
            let phi = 2.0 * std::f64::consts::PI * (k as f64 * golden).fract();
            if k_pair % every == 0
                && let Some(c) = merl::cell_of(i, Vec3::new(sz * phi.cos(), sz * phi.sin(), cz))
            {
                cells.push(c);
            }
            k_pair += 1;
        }
    }
    cells
}

/// `base` with the raw value of every valid cell in `cells` set to `v` in all three channels.
fn with_raw(base: &Merl, cells: &[usize], v: f64) -> Merl {
    let mut bytes = base.to_bytes();
    for c in 0..3 {
        for &cell in cells {
            let off = merl::HEADER_BYTES + 8 * (c * merl::CELLS + cell);
            let old = f64::from_le_bytes(bytes[off..off + 8].try_into().expect("8 bytes"));
            if old >= 0.0 {
                bytes[off..off + 8].copy_from_slice(&v.to_le_bytes());
            }
        }
    }
    Merl::from_bytes(&bytes).expect("still a valid file")
}

/// `base` with every valid raw value multiplied by `s`.
fn scaled(base: &Merl, s: f64) -> Merl {
    let mut bytes = base.to_bytes();
    for off in (merl::HEADER_BYTES..bytes.len()).step_by(8) {
        let v = f64::from_le_bytes(bytes[off..off + 8].try_into().expect("8 bytes"));
        if v >= 0.0 {
            bytes[off..off + 8].copy_from_slice(&(v * s).to_le_bytes());
        }
    }
    Merl::from_bytes(&bytes).expect("still a valid file")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn spikes_of_1e160_are_fitted_and_scored_with_finite_figures() {
    // ~100 pairs of the set on cells of raw value 1e160 (ΣΔ² ≈ 1e322 overflows a double), and
    // the same cells at 1e20 (plain sums finite): the spikes dominate both, so every figure of
    // the 1e160 file is 1e140 × that of the 1e20 file for the same parameters. (The shape a fit
    // finds is not checked: next to 1e160 the rest of the residuals are below the sum's last
    // bit, so every shape scores the same ε and the search cannot choose among them.)
    let base = synth(&glossy());
    let cells = set_cells(500);
    assert!(cells.len() > 90, "{}", cells.len());
    let spiky = with_raw(&base, &cells, 1e160);
    let mild = with_raw(&base, &cells, 1e20);
    let (e160, r160) = score(&spiky, &glossy());
    let (e20, r20) = score(&mild, &glossy());
    assert!(e160.is_finite() && r160.is_finite(), "{e160} {r160}");
    assert!(rel(r160, r20 * 1e140) < 1e-12, "{r160} vs {r20}");
    assert!(rel(e160, e20 * 1e140) < 1e-12, "{e160} vs {e20}");
    let small = SampleSpec {
        n_incidence: 12,
        n_outgoing: 400,
        ..SampleSpec::default()
    };
    let presets = [
        FitOptions::default(),
        FitOptions {
            models: vec![ModelKind::Std, ModelKind::Low],
            preset: Preset::Paper,
            population: Some(60),
            generations: Some(4),
            samples: small,
            ..FitOptions::default()
        },
    ];
    for opts in presets {
        let fits = fit(&spiky, &opts).expect("the spiky file is fitted");
        for f in &fits {
            let what = format!("{:?} {}", opts.preset, f.params.model);
            assert!(f.eps.is_finite() && f.rmse.is_finite(), "{what}: {f:?}");
            assert!(f.params.to_model().is_ok(), "{what}: {:?}", f.params);
            if opts.preset == Preset::Fast {
                // the fit's own figures, against the reference scorer and the 1e20 file
                let (e, r) = score(&spiky, &f.params);
                assert!(rel(f.eps, e) < 1e-9 && rel(f.rmse, r) < 1e-9, "{what}");
                let (e20, r20) = score(&mild, &f.params);
                assert!(
                    rel(f.rmse, r20 * 1e140) < 1e-9,
                    "{what}: {} vs {r20}",
                    f.rmse
                );
                assert!(rel(f.eps, e20 * 1e140) < 1e-9, "{what}");
            }
        }
    }
}

#[test]
fn data_near_1e_300_get_a_true_rmse() {
    // ΔR² ≈ 1e-600 underflows to 0 term by term; the figures of the file scaled by 1e-300 are
    // 1e-300 × those of the file itself, for the parameters scaled alike.
    let base = synth(&glossy());
    let tiny = scaled(&base, 1e-300);
    let p = ct(
        ModelKind::Std,
        [0.12, 0.18, 0.06],
        [0.9, 0.8, 0.7],
        1.5,
        0.12,
        Some(3.0),
    );
    let mut pt = p.clone();
    pt.rho = p.rho.map(|x| x * 1e-300);
    pt.ks = p.ks.map(|k| k.map(|x| x * 1e-300));
    let (e1, r1) = score(&base, &p);
    let (et, rt) = score(&tiny, &pt);
    assert!(rt > 0.0 && rel(rt, r1 * 1e-300) < 1e-9, "{rt:e} vs {r1:e}");
    assert!(rel(et, e1 * 1e-300) < 1e-9, "{et:e} vs {e1:e}");
    let fits = fit(&tiny, &FitOptions::default()).expect("fitted");
    for f in &fits {
        assert!(f.rmse > 0.0 && f.rmse.is_finite(), "{f:?}");
        let (e, r) = score(&tiny, &f.params);
        assert!(
            rel(f.rmse, r) < 1e-9 && rel(f.eps, e) < 1e-9,
            "{f:?}: {e:e} {r:e}"
        );
    }
}

#[test]
fn data_too_large_to_sum_are_scored_and_refused_by_the_fit_by_name() {
    // every valid raw value 1e307: BRDF values 1e307 × the channel's scale, ~6.7e303 1/sr, whose
    // sum over 48,991 pairs exceeds the largest double. The model (≤ ~1e6) is negligible, so
    // ε = RMSE = the mean of the three values, by hand.
    let base = synth(&glossy());
    let mut bytes = base.to_bytes();
    for off in (merl::HEADER_BYTES..bytes.len()).step_by(8) {
        let v = f64::from_le_bytes(bytes[off..off + 8].try_into().expect("8 bytes"));
        if v >= 0.0 {
            bytes[off..off + 8].copy_from_slice(&1e307f64.to_le_bytes());
        }
    }
    let huge = Merl::from_bytes(&bytes).expect("a valid file");
    // the file's own statistics (`facetfit info`) are finite too: the mean is the value, to
    // the round-off of a sequential sum of 1.1 million terms, as for any file
    let st = huge.stats();
    assert!(rel(st.raw[0].mean, 1e307) < 1e-9, "{:?}", st.raw[0]);
    assert!(rel(st.scaled[2].mean, 1e307 * merl::SCALE[2]) < 1e-9);
    let want = merl::SCALE.iter().map(|s| 1e307 * s).sum::<f64>() / 3.0;
    let (e, r) = score(&huge, &glossy());
    assert!(
        rel(e, want) < 1e-12 && rel(r, want) < 1e-12,
        "{e:e} {r:e} vs {want:e}"
    );
    match fit(&huge, &FitOptions::default()) {
        Err(FitError::NotFittable(m)) => {
            assert!(m.contains("too large to fit") && m.contains("red"), "{m}")
        }
        other => panic!("expected a named error, got {other:?}"),
    }
}

#[test]
fn black_and_lambertian_fits_print_no_negative_zero() {
    // their specular factors solve to zero, which the solver can give as −0.0
    for p in [black(), lambertian()] {
        let fits = fit(&synth(&p), &FitOptions::default()).expect("fitted");
        for f in &fits {
            let json = facetfit::cli::fit::fit_json(f).expect("JSON").to_string();
            assert!(!json.contains("-0.0"), "{json}");
            let q = &f.params;
            let mut all: Vec<f64> = q.rho.to_vec();
            all.extend(q.ks.or(q.a).into_iter().flatten());
            all.extend(q.ni.into_iter().chain([f.eps, f.rmse]));
            all.extend([q.sigma, q.gamma, q.b, q.c].into_iter().flatten());
            assert!(all.iter().all(|x| x.is_sign_positive()), "{q:?}");
        }
    }
}

/// A table written from a model built directly (its factors may lie outside the domain).
fn synth_model(m: Model) -> Merl {
    Merl::from_fn(|i, o| m.eval(i, o), &SynthOptions::default()).expect("synthesis succeeds")
}

const SCALE_WARNING: &str = "the data's scale is outside what the bounds can express";

#[test]
fn factors_beyond_their_bounds_are_fitted_at_them_with_a_warning() {
    let ct = |rho: f64, ks: f64| {
        Model::CookTorrance(CookTorrance {
            rho: [rho; 3],
            ks: [ks; 3],
            fresnel: FresnelTerm::Dielectric { ni: 1.5 },
            dist: Ggx::isotropic(0.1).expect("valid").into(),
            smith: Smith::Separable,
        })
    };
    let low = Model::Low(Low {
        rho: [0.1; 3],
        a: [300.0; 3],
        fresnel: FresnelTerm::Dielectric { ni: 1.5 },
        b: 500.0,
        c: 1.0,
    });
    // (data, model fitted, parameter at its bound, the bound): ρs = 5 > ks_max = 3,
    // ρ = 1.2 > rho_max = 1, A = 300 > a_max = 100
    let cases = [
        (ct(0.1, 5.0), ModelKind::Ggx, "ks", 3.0),
        (ct(1.2, 0.5), ModelKind::Ggx, "rho", 1.0),
        (low, ModelKind::Low, "A", 100.0),
    ];
    for (model, kind, name, bound) in cases {
        let opts = FitOptions {
            models: vec![kind],
            ..FitOptions::default()
        };
        let f = &fit(&synth_model(model), &opts).expect("fitted")[0];
        let p = &f.params;
        let v = match name {
            "ks" => p.ks,
            "A" => p.a,
            _ => Some(p.rho),
        }
        .expect("the factor");
        for (c, ch) in ["red", "green", "blue"].iter().enumerate() {
            assert!((v[c] - bound).abs() <= 1e-4 * bound, "{name} {ch}: {p:?}");
            let head = format!("{name} ({ch}) = {} is at its upper bound {bound} ", v[c]);
            assert!(
                f.warnings.iter().any(|w| w.starts_with(&head)),
                "{head}: {:?}",
                f.warnings
            );
        }
        // a factor a little beyond its bound is not a matter of scale
        assert!(
            !f.warnings.iter().any(|w| w.contains(SCALE_WARNING)),
            "{:?}",
            f.warnings
        );
    }
}

#[test]
fn a_file_scaled_by_1e6_gets_the_data_scale_warning() {
    let base = synth(&glossy());
    let bright = scaled(&base, 1e6);
    let fits = fit(&bright, &FitOptions::default()).expect("fitted");
    for f in &fits {
        let p = &f.params;
        assert_eq!(p.rho, [1.0; 3], "{p:?}");
        let w = &f.warnings;
        assert!(
            w.iter()
                .any(|w| w.starts_with("rho (red) = 1 is at its upper bound")),
            "{w:?}"
        );
        let scale: Vec<&String> = w.iter().filter(|w| w.contains(SCALE_WARNING)).collect();
        assert_eq!(scale.len(), 1, "{w:?}");
        for ch in ["red", "green", "blue"] {
            assert!(scale[0].contains(&format!("{ch}: ")), "{}", scale[0]);
        }
    }
    // the same file unscaled: no factor at a bound, no scale warning (Löw's C may be at 2)
    let fits = fit(&base, &FitOptions::default()).expect("fitted");
    for f in &fits {
        let factor = |w: &String| ["rho (", "ks (", "A ("].iter().any(|p| w.starts_with(p));
        assert!(
            !f.warnings
                .iter()
                .any(|w| factor(w) || w.contains(SCALE_WARNING)),
            "{:?}",
            f.warnings
        );
    }
}
