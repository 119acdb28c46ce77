//! The fast passes against the reference, the reference against the model core, the two builds
//! against each other, and the vector maths against libm.

use super::*;
use crate::brdf::{ModelKind, ModelParams};
use crate::fit::samples::SampleSpec;
use std::collections::HashMap;
use std::f64::consts::LN_2;

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// A deterministic spread of values: x_j = lo·(hi/lo)^(j/n) and their neighbours.
fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|j| lo * (hi / lo).powf(j as f64 / n as f64))
        .collect()
}

#[test]
fn exp_v_matches_libm_to_4e_16() {
    let mut worst = 0.0f64;
    let mut ys: Vec<f64> = (0..200_001)
        .map(|j| -708.0 + 1417.78 * j as f64 / 200_000.0)
        .collect();
    ys.extend(log_grid(1e-300, 1.0, 2000).iter().flat_map(|&y| [y, -y]));
    ys.extend([0.0, -0.0, LN_2, -LN_2, 0.5 * LN_2, -0.5 * LN_2]);
    for &y in &ys {
        worst = worst.max(rel(exp_v(y), y.exp()));
    }
    assert!(worst <= 4e-16, "max relative error {worst:e}");
    // the subnormal range, absolutely; then the edges: underflow, overflow, NaN
    for j in 0..=1000 {
        let y = -708.0 - 38.0 * j as f64 / 1000.0;
        assert!((exp_v(y) - y.exp()).abs() < 1e-323, "{y}");
    }
    assert_eq!(exp_v(-746.5), 0.0);
    assert_eq!(exp_v(-1e300), 0.0);
    assert_eq!(exp_v(f64::NEG_INFINITY), 0.0);
    assert_eq!(exp_v(710.0), f64::INFINITY);
    assert!(exp_v(f64::NAN).is_nan());
}

#[test]
fn ln1p_v_matches_libm_to_5e_16() {
    let mut worst = 0.0f64;
    for &u in log_grid(1e-300, 1e300, 400_000).iter() {
        worst = worst.max(rel(ln1p_v(u), u.ln_1p()));
    }
    for j in 0..100_000 {
        // dense near the binade and √2 boundaries of the reduction
        let u = 3.0 * j as f64 / 100_000.0;
        worst = worst.max(rel(ln1p_v(u), u.ln_1p()));
    }
    assert!(worst <= 5e-16, "max relative error {worst:e}");
    assert_eq!(ln1p_v(0.0), 0.0);
    assert_eq!(ln1p_v(f64::INFINITY), f64::INFINITY);
    assert_eq!(ln1p_v(f64::MAX), f64::MAX.ln_1p());
}

/// The default sample set's geometry with its (i, o) directions.
fn set() -> (Geometry, Vec<(Vec3, Vec3)>) {
    let spec = SampleSpec::default();
    let mut g = Geometry::empty();
    let mut index = HashMap::new();
    let mut dirs = Vec::new();
    for i in spec.incidence_dirs() {
        for o in spec.outgoing_dirs() {
            if g.push(&i, &o, &mut index) {
                dirs.push((Vec3::new(i[0], i[1], i[2]), Vec3::new(o[0], o[1], o[2])));
            }
        }
    }
    (g, dirs)
}

fn ct(kind: ModelKind, ni: f64, sigma: f64, gamma: Option<f64>) -> ModelParams {
    ModelParams::cook_torrance(kind, [0.0; 3], [1.0; 3], ni, sigma, gamma)
}

fn cases() -> Vec<ModelParams> {
    let mut v = Vec::new();
    for &sigma in &[0.005, 0.05, 0.3, 1.0] {
        for &ni in &[1.0, 1.0001, 1.5, 3.0] {
            // (1e8 and 1e300 are above the STD limit: Beckmann's path, docs/std-math.md §4)
            for g in [1.5001, 1.6, 2.0, 3.0, 10.0, 50.0, 1e3, 1e7, 1e8, 1e300] {
                v.push(ct(ModelKind::Std, ni, sigma, Some(g)));
            }
            v.push(ct(ModelKind::Ggx, ni, sigma, Some(2.0)));
            v.push(ct(ModelKind::Beckmann, ni, sigma, None));
        }
    }
    for &ni in &[1.0, 1.2, 3.0] {
        for &b in &[0.0, 1.0, 700.0, 1e5] {
            for &c in &[0.0, 0.5, 1.9, 2.0] {
                v.push(ModelParams::low([0.0; 3], [1.0; 3], ni, b, c));
            }
        }
    }
    v
}

/// The distribution of a Cook–Torrance case.
fn dist_of(p: &ModelParams) -> Distribution {
    let sigma = p.sigma.unwrap_or(0.1);
    match p.model {
        ModelKind::Std => Std::isotropic(sigma, p.gamma.unwrap_or(2.0))
            .map(Into::into)
            .unwrap_or_else(|e| panic!("{e}")),
        ModelKind::Ggx => Ggx::isotropic(sigma)
            .map(Into::into)
            .unwrap_or_else(|e| panic!("{e}")),
        _ => Beckmann::isotropic(sigma)
            .map(Into::into)
            .unwrap_or_else(|e| panic!("{e}")),
    }
}

fn shapes(p: &ModelParams, g: &Geometry, smith: Smith, fast: bool) -> Vec<f64> {
    let (mut lam, mut out) = (Vec::new(), Vec::new());
    let ni = p.ni.unwrap_or_else(|| panic!("a dielectric case"));
    match p.model {
        ModelKind::Low => {
            let (b, c) = (p.b.unwrap_or(0.0), p.c.unwrap_or(0.0));
            if fast {
                low_shape(g, ni, b, c, &mut out)
            } else {
                low_reference(g, Some(ni), b, c, &mut out)
            }
        }
        _ => {
            let dist = dist_of(p);
            if fast {
                ct_shape(g, &dist, ni, smith, &mut lam, &mut out)
            } else {
                ct_reference(g, &dist, Some(ni), smith, &mut lam, &mut out)
            }
        }
    }
    out
}

/// Relative error, with values below 1e-280 (near the subnormal range, where relative
/// precision is gone in any evaluation) counted as equal.
fn err(a: f64, b: f64) -> f64 {
    if a.abs().max(b.abs()) < 1e-280 {
        0.0
    } else {
        rel(a, b)
    }
}

/// e^y turns an absolute error δ in y into a relative error δ, and y = ln s is itself
/// rounded to ~2e-16 relative: so two correct evaluations of s agree to
/// `base` + 4e-16·|ln s| at best.
fn bound(base: f64, s: f64) -> f64 {
    base + 4e-16 * s.ln().abs().min(800.0)
}

#[test]
fn fast_path_matches_the_reference_kernel_to_1e_13() {
    let (g, _) = set();
    assert!(
        g.min_cos_h >= MIN_COS_H,
        "the default set is in the fast domain"
    );
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for p in cases() {
            let fast = shapes(&p, &g, smith, true);
            let refr = shapes(&p, &g, smith, false);
            let worst = fast
                .iter()
                .zip(&refr)
                .map(|(a, b)| err(*a, *b) / bound(1e-13, *b))
                .fold(0.0, f64::max);
            assert!(worst <= 1.0, "{p:?} {smith:?}: {worst:e} of the bound");
            assert!(fast.iter().all(|v| v.is_finite() && *v >= 0.0));
        }
    }
}

/// The worst error of the shape `s` (ρ = 0, factor 1) against `model.eval` at every 31st pair,
/// as a fraction of the bound 1e-12 (see [`bound`]).
fn worst_against(
    model: &crate::brdf::Model,
    p: &ModelParams,
    s: &[f64],
    dirs: &[(Vec3, Vec3)],
) -> f64 {
    // Löw's lobe (1 + B(1 − cos θh))^(−C) multiplies the last-bit difference of
    // cos θh (the model core normalises i + o its own way) by up to C·B.
    let base = 1e-12 * (1.0 + p.b.unwrap_or(0.0) * p.c.unwrap_or(0.0) * 1e-5);
    let mut worst = 0.0f64;
    for (k, (i, o)) in dirs.iter().enumerate().step_by(31) {
        let f = model.eval(*i, *o)[0];
        let f = if f.is_finite() { f } else { 0.0 };
        worst = worst.max(err(s[k], f) / bound(base, f));
    }
    worst
}

#[test]
fn reference_kernel_matches_the_model_core_to_1e_12() {
    let (g, dirs) = set();
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for p in cases() {
            let model = p
                .to_model_with(smith)
                .unwrap_or_else(|e| panic!("{p:?}: {e}"));
            let s = shapes(&p, &g, smith, false);
            let worst = worst_against(&model, &p, &s, &dirs);
            assert!(worst <= 1.0, "{p:?} {smith:?}: {worst:e} of the bound");
        }
    }
}

#[test]
fn std_above_its_limit_has_the_bits_of_beckmann() {
    let (g, _) = set();
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for sigma in [0.005, 0.3] {
            for fast in [true, false] {
                let b = shapes(&ct(ModelKind::Beckmann, 1.5, sigma, None), &g, smith, fast);
                for gamma in [1e8, 1e15, 1e300] {
                    let s = shapes(
                        &ct(ModelKind::Std, 1.5, sigma, Some(gamma)),
                        &g,
                        smith,
                        fast,
                    );
                    let same = s.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                    assert!(same, "γ {gamma:e} σ {sigma} {smith:?} fast {fast}");
                }
            }
        }
    }
}

#[test]
fn avx2_and_baseline_builds_give_the_same_bits() {
    if !use_avx2() {
        eprintln!("skipped: this CPU has no AVX2, only the baseline build runs here");
        return;
    }
    let (g, _) = set();
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for p in cases() {
            let wide = shapes(&p, &g, smith, true);
            SIMD.with(|s| s.set(false));
            let base = shapes(&p, &g, smith, true);
            SIMD.with(|s| s.set(true));
            let same = wide
                .iter()
                .zip(&base)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same && wide.len() == base.len(), "{p:?} {smith:?}");
        }
    }
}

#[test]
fn sums_without_the_shape_have_the_bits_of_the_sum_of_the_shape() {
    // the paper objective's fused pass against l1_sum of the stored shape, on the fast
    // passes (every case) and on the reference ones (ni < 1 leaves the fast domain)
    let (g, _) = set();
    let m: Vec<f64> = (0..g.len())
        .map(|k| ((k * 37 % 101) as f64) * 0.013)
        .collect();
    let mut all = cases();
    all.push(ct(ModelKind::Ggx, 0.9, 0.1, Some(2.0)));
    let (mut lam, mut buf) = (Vec::new(), Vec::new());
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for p in &all {
            let s = shapes(p, &g, smith, true);
            let want = l1_sum(&m, &s, 0.01, 0.7);
            let ni = p.ni.unwrap_or(1.0);
            let got = match p.model {
                ModelKind::Low => low_l1(
                    &g,
                    ni,
                    p.b.unwrap_or(0.0),
                    p.c.unwrap_or(0.0),
                    &mut buf,
                    (&m, 0.01, 0.7),
                ),
                _ => ct_l1(
                    &g,
                    &dist_of(p),
                    ni,
                    smith,
                    &mut lam,
                    &mut buf,
                    (&m, 0.01, 0.7),
                ),
            };
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{p:?} {smith:?}: {got} vs {want}"
            );
        }
    }
    // and the Löw reference pass (ni < 1)
    let s = {
        let mut out = Vec::new();
        low_shape(&g, 0.9, 700.0, 1.9, &mut out);
        out
    };
    let got = low_l1(&g, 0.9, 700.0, 1.9, &mut buf, (&m, 0.01, 0.7));
    assert_eq!(got.to_bits(), l1_sum(&m, &s, 0.01, 0.7).to_bits());
}

#[test]
fn halves_cover_every_pair_once_at_its_offset() {
    // (the default set, which the tests above compare with the reference, is split)
    for n in [0, 5, HALVES_MIN - 1, HALVES_MIN, HALVES_MIN + 3] {
        let mut out = vec![-1.0; n];
        halves(&mut out, &|off, part| {
            for (i, x) in part.iter_mut().enumerate() {
                *x += 1.0 + (off + i) as f64;
            }
        });
        assert!(out.iter().enumerate().all(|(k, x)| *x == k as f64), "n {n}");
    }
}

#[test]
fn l1_sum_equals_the_plain_sum() {
    let m: Vec<f64> = (0..1003).map(|k| ((k * 37 % 101) as f64) * 0.013).collect();
    let s: Vec<f64> = (0..1003).map(|k| ((k * 53 % 97) as f64) * 0.021).collect();
    let plain: f64 = m
        .iter()
        .zip(&s)
        .map(|(m, s)| (m - 0.1 - 0.7 * s).abs())
        .sum();
    let fast = l1_sum(&m, &s, 0.1, 0.7);
    assert!(rel(fast, plain) < 1e-14, "{fast} {plain}");
    assert_eq!(l1_sum(&[], &[], 0.0, 1.0), 0.0);
}

#[test]
fn conductor_shape_matches_the_model_core_to_1e_12() {
    use crate::brdf::FresnelTerm;
    use shape::{Shape, fill_shape};
    let (g, dirs) = set();
    // gold, aluminium and chromium (red, visible) and a barely absorbing dielectric
    let metals = [(0.18, 3.42), (1.2, 7.26), (3.18, 3.33), (1.5, 0.01)];
    let (mut lam, mut s) = (Vec::new(), Vec::new());
    for smith in [Smith::Separable, Smith::HeightCorrelated] {
        for p in cases().iter().step_by(3) {
            for (eta, kappa) in metals {
                let q = p.clone().with_fresnel(FresnelTerm::Conductor {
                    eta: [eta; 3],
                    kappa: [kappa; 3],
                });
                let model = q
                    .to_model_with(smith)
                    .unwrap_or_else(|e| panic!("{q:?}: {e}"));
                let sh = Shape {
                    ni: eta,
                    kappa,
                    sigma: p.sigma.unwrap_or(0.1),
                    gamma: p.gamma,
                    b: p.b.unwrap_or(0.0),
                    c: p.c.unwrap_or(0.0),
                };
                assert!(fill_shape(p.model, &sh, &g, smith, &mut lam, &mut s));
                assert!(s.iter().all(|v| v.is_finite() && *v >= 0.0), "{q:?}");
                let worst = worst_against(&model, p, &s, &dirs);
                assert!(worst <= 1.0, "{q:?} {smith:?}: {worst:e} of the bound");
            }
        }
    }
}

#[test]
fn a_conductor_shape_at_kappa_0_is_the_dielectric_bit_for_bit() {
    use shape::{Shape, fill_shape};
    let (g, _) = set();
    let (mut lam, mut s) = (Vec::new(), Vec::new());
    for p in cases().iter().step_by(7) {
        let ni = p.ni.unwrap_or(1.5);
        let sh = Shape {
            ni,
            kappa: 0.0,
            sigma: p.sigma.unwrap_or(0.1),
            gamma: p.gamma,
            b: p.b.unwrap_or(0.0),
            c: p.c.unwrap_or(0.0),
        };
        assert!(fill_shape(
            p.model,
            &sh,
            &g,
            Smith::Separable,
            &mut lam,
            &mut s
        ));
        let want = shapes(p, &g, Smith::Separable, true);
        assert!(
            s.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{p:?}"
        );
    }
}
