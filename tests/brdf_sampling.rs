//! χ² goodness-of-fit tests (Mitsuba style) for every sampler: NDF sampling of STD, GGX and
//! Beckmann (isotropic and anisotropic), visible-normal sampling of all three (STD at γ = 1.55
//! anisotropic and at grazing incidence), and the reflected-direction pdf. Expected counts come
//! from Gauss–Legendre quadrature of the pdfs over each (θ, φ) bin (tests/brdf_common), never from
//! the samplers; each test has a fixed seed and prints its χ², dof and p-value.
//!
//! Significance: 0.01 for the whole file, Šidák-corrected over its CASES tests.

mod brdf_common;

use brdf_common::{Bins, chi2_test};
use facetfit::brdf::{Beckmann, Distribution, Ggx, Std, Vec3, pdf_reflected};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const CASES: f64 = 25.0;

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01_f64).powf(1.0 / CASES)
}

fn bins_for(d: &Distribution) -> Bins {
    let (sx, sy) = d.roughness();
    Bins {
        n_w: 24,
        n_phi: 48,
        s0: sx.max(sy),
    }
}

fn report(name: &str, c: &brdf_common::Chi2) {
    eprintln!(
        "χ² {name:<48} chi2 = {:8.1}  dof = {:4}  p = {:.3}  Σexpected = {:.8}",
        c.chi2, c.dof, c.p, c.total_expected
    );
}

fn check(name: &str, c: &brdf_common::Chi2) {
    report(name, c);
    assert!(
        (c.total_expected - 1.0).abs() < 1e-5,
        "{name}: the pdf integrates to {}",
        c.total_expected
    );
    assert!(c.p > alpha(), "{name}: p = {} below {}", c.p, alpha());
}

fn ndf_case(name: &str, d: Distribution, n: u64, seed: u64) {
    let bins = bins_for(&d);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut obs = vec![0u64; bins.n_w * bins.n_phi];
    let mut below = 0u64;
    for _ in 0..n {
        let m = d.sample_ndf(rng.random::<f64>(), rng.random::<f64>());
        match bins.index(m) {
            Some(k) => obs[k] += 1,
            None => below += 1,
        }
    }
    let exp = bins.expected(&|m| d.pdf_ndf(m), d.gamma());
    let c = chi2_test(&obs, &exp, n, Some((below, 0.0)));
    check(name, &c);
}

fn vndf_case(name: &str, d: Distribution, theta_v: f64, phi_v: f64, n: u64, seed: u64) {
    let v = Vec3::from_spherical_deg(theta_v, phi_v.to_degrees());
    let bins = bins_for(&d);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut obs = vec![0u64; bins.n_w * bins.n_phi];
    let mut below = 0u64;
    for _ in 0..n {
        let m = d.sample_visible(v, &mut rng);
        match bins.index(m) {
            Some(k) => obs[k] += 1,
            None => below += 1,
        }
    }
    let exp = bins.expected(&|m| d.pdf_visible(v, m), d.gamma());
    let c = chi2_test(&obs, &exp, n, Some((below, 0.0)));
    check(name, &c);
}

#[test]
fn chi2_ndf_sampling() {
    let n = 1_000_000;
    let std = |sx, sy, g| Distribution::Std(Std::new(sx, sy, g).unwrap());
    ndf_case("NDF STD (0.3, 0.3, γ=1.6)", std(0.3, 0.3, 1.6), n, 1);
    ndf_case("NDF STD (0.1, 0.1, γ=2)", std(0.1, 0.1, 2.0), n, 2);
    ndf_case("NDF STD (0.5, 0.5, γ=5)", std(0.5, 0.5, 5.0), n, 3);
    ndf_case(
        "NDF STD aniso (0.2, 0.6, γ=1.55)",
        std(0.2, 0.6, 1.55),
        n,
        4,
    );
    ndf_case("NDF STD aniso (0.6, 0.15, γ=3)", std(0.6, 0.15, 3.0), n, 5);
    ndf_case("NDF STD aniso (0.3, 0.1, γ=1e4)", std(0.3, 0.1, 1e4), n, 6);
    let ggx = |a, b| Distribution::Ggx(Ggx::new(a, b).unwrap());
    ndf_case("NDF GGX 0.3", ggx(0.3, 0.3), n, 7);
    ndf_case("NDF GGX aniso (0.1, 0.4)", ggx(0.1, 0.4), n, 8);
    let bk = |a, b| Distribution::Beckmann(Beckmann::new(a, b).unwrap());
    ndf_case("NDF Beckmann 0.3", bk(0.3, 0.3), n, 9);
    ndf_case("NDF Beckmann aniso (0.6, 0.15)", bk(0.6, 0.15), n, 10);
}

#[test]
fn chi2_vndf_ggx_beckmann() {
    let n = 1_000_000;
    let ggx = |a, b| Distribution::Ggx(Ggx::new(a, b).unwrap());
    vndf_case("VNDF GGX 0.3, θv=60°", ggx(0.3, 0.3), 60.0, 0.0, n, 11);
    vndf_case(
        "VNDF GGX aniso (0.1, 0.4), θv=70° φ=0.9",
        ggx(0.1, 0.4),
        70.0,
        0.9,
        n,
        12,
    );
    let bk = |a, b| Distribution::Beckmann(Beckmann::new(a, b).unwrap());
    vndf_case("VNDF Beckmann 0.3, θv=60°", bk(0.3, 0.3), 60.0, 0.0, n, 13);
    vndf_case(
        "VNDF Beckmann aniso (0.6, 0.15), θv=80° φ=2",
        bk(0.6, 0.15),
        80.0,
        2.0,
        n,
        14,
    );
    vndf_case(
        "VNDF Beckmann 0.5, normal incidence",
        bk(0.5, 0.5),
        0.0,
        0.0,
        n,
        15,
    );
}

#[test]
fn chi2_vndf_std() {
    let n = 1_000_000;
    let std = |sx, sy, g| Distribution::Std(Std::new(sx, sy, g).unwrap());
    vndf_case(
        "VNDF STD (0.3, 0.3, γ=1.6), θv=60°",
        std(0.3, 0.3, 1.6),
        60.0,
        0.0,
        n,
        21,
    );
    vndf_case(
        "VNDF STD (0.3, 0.3, γ=2), θv=80°",
        std(0.3, 0.3, 2.0),
        80.0,
        0.0,
        n,
        22,
    );
    vndf_case(
        "VNDF STD (0.5, 0.5, γ=5), θv=30°",
        std(0.5, 0.5, 5.0),
        30.0,
        0.0,
        n,
        23,
    );
    vndf_case(
        "VNDF STD aniso (0.2, 0.6, γ=1.55), θv=70° φ=0.9",
        std(0.2, 0.6, 1.55),
        70.0,
        0.9,
        n,
        24,
    );
    vndf_case(
        "VNDF STD (0.1, 0.1, γ=3), θv=87°",
        std(0.1, 0.1, 3.0),
        87.0,
        0.0,
        n,
        25,
    );
    vndf_case(
        "VNDF STD aniso (0.6, 0.15, γ=20), θv=45° φ=2",
        std(0.6, 0.15, 20.0),
        45.0,
        2.0,
        n,
        26,
    );
    vndf_case(
        "VNDF STD (0.3, 0.3, γ=1.6), grazing θv=89.5°",
        std(0.3, 0.3, 1.6),
        89.5,
        0.0,
        n,
        27,
    );
    vndf_case(
        "VNDF STD (0.3, 0.3, γ=1.6), normal incidence",
        std(0.3, 0.3, 1.6),
        0.0,
        0.0,
        n,
        28,
    );
}

#[test]
fn chi2_reflected_direction_pdf() {
    // o = reflect(i, m) with m from the NDF and from the VNDF sampler; expected counts from
    // pdf_reflected(pdf_m(h), o, h), h = normalize(i + o). Directions below the horizon form
    // one extra cell with probability 1 − Σ(upper bins).
    let n = 1_000_000;
    let i = Vec3::from_spherical_deg(40.0, 0.0);
    let bins = Bins {
        n_w: 24,
        n_phi: 48,
        s0: 1.0,
    };
    let d = Distribution::Std(Std::isotropic(0.3, 1.6).unwrap());
    for (name, visible, seed) in [
        ("reflected, NDF STD (0.3, γ=1.6), θi=40°", false, 31),
        ("reflected, VNDF STD (0.3, γ=1.6), θi=40°", true, 32),
    ] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut obs = vec![0u64; bins.n_w * bins.n_phi];
        let mut below = 0u64;
        for _ in 0..n {
            let m = if visible {
                d.sample_visible(i, &mut rng)
            } else {
                d.sample_ndf(rng.random::<f64>(), rng.random::<f64>())
            };
            match bins.index(i.reflect(m)) {
                Some(k) => obs[k] += 1,
                None => below += 1,
            }
        }
        let pdf = |o: Vec3| {
            let h = (i + o).normalize();
            let pm = if visible {
                d.pdf_visible(i, h)
            } else {
                d.pdf_ndf(h)
            };
            pdf_reflected(pm, o, h)
        };
        let exp = bins.expected(&pdf, None);
        let upper: f64 = exp.iter().sum();
        let c = chi2_test(&obs, &exp, n, Some((below, 1.0 - upper)));
        report(name, &c);
        assert!(c.p > alpha(), "{name}: p = {}", c.p);
    }
}
