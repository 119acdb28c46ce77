//! χ² goodness-of-fit tests of the Löw (ABC) lobe sampler: half vectors against
//! `Low::pdf_lobe`, and the reflected directions against `pdf_reflected` of that pdf, with the
//! expected counts from Gauss–Legendre quadrature of the pdfs (tests/brdf_common), never from the
//! sampler; and the pdf's integral over the hemisphere, which must be 1.
//!
//! Significance: 0.01 for the whole file, Šidák-corrected over its CASES checks.

mod brdf_common;

use brdf_common::{Bins, chi2_test};
use facetfit::brdf::{FresnelTerm, Low, Vec3, pdf_reflected};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const CASES: f64 = 10.0;

fn alpha() -> f64 {
    1.0 - (1.0 - 0.01_f64).powf(1.0 / CASES)
}

fn low(b: f64, c: f64) -> Low {
    Low {
        rho: [0.0; 3],
        a: [1.0; 3],
        fresnel: FresnelTerm::Dielectric { ni: 1.5 },
        b,
        c,
    }
}

/// Bins that spread a lobe of half-width ≈ √(2/B) in θ over the w axis.
fn bins(b: f64) -> Bins {
    Bins {
        n_w: 24,
        n_phi: 24,
        s0: if b > 2.0 { (2.0 / b).sqrt() } else { 1.0 },
    }
}

fn check(name: &str, c: &brdf_common::Chi2) {
    eprintln!(
        "χ² {name:<36} chi2 = {:8.1}  dof = {:4}  p = {:.3}  Σexpected = {:.8}",
        c.chi2, c.dof, c.p, c.total_expected
    );
    assert!(
        (c.total_expected - 1.0).abs() < 1e-5,
        "{name}: the pdf integrates to {}",
        c.total_expected
    );
    assert!(c.p > alpha(), "{name}: p = {} below {}", c.p, alpha());
}

#[test]
fn chi2_low_lobe_half_vectors() {
    let n = 500_000;
    for (k, (b, c)) in [
        (0.0, 1.0),
        (5.0, 1.0),
        (300.0, 0.6),
        (4000.0, 1.7),
        (50.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let l = low(b, c);
        let bins = bins(b);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(100 + k as u64);
        let mut obs = vec![0u64; bins.n_w * bins.n_phi];
        let mut below = 0;
        for _ in 0..n {
            let h = l.sample_lobe(rng.random::<f64>(), rng.random::<f64>());
            match bins.index(h) {
                Some(i) => obs[i] += 1,
                None => below += 1,
            }
        }
        let exp = bins.expected(&|h| l.pdf_lobe(h), None);
        let chi = chi2_test(&obs, &exp, n, Some((below, 0.0)));
        check(&format!("Löw lobe B={b} C={c}"), &chi);
    }
}

#[test]
fn chi2_low_reflected_directions() {
    let n = 500_000;
    for (k, (b, c, theta_o)) in [(300.0, 0.6, 30.0), (20.0, 1.2, 70.0)]
        .into_iter()
        .enumerate()
    {
        let l = low(b, c);
        let o = Vec3::from_spherical_deg(theta_o, 0.0);
        let bins = Bins {
            n_w: 24,
            n_phi: 24,
            s0: 1.0,
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(200 + k as u64);
        let mut obs = vec![0u64; bins.n_w * bins.n_phi];
        let mut below = 0u64;
        for _ in 0..n {
            let h = l.sample_lobe(rng.random::<f64>(), rng.random::<f64>());
            let i = o.reflect(h);
            match bins.index(i) {
                Some(j) => obs[j] += 1,
                None => below += 1,
            }
        }
        // the reflected pdf in the upper hemisphere, from h = normalize(i + o)
        let pdf = |i: Vec3| {
            let h = (i + o).normalize();
            if o.dot(h) <= 0.0 {
                0.0
            } else {
                pdf_reflected(l.pdf_lobe(h), o, h)
            }
        };
        let exp = bins.expected(&pdf, None);
        let above: f64 = exp.iter().sum();
        let chi = chi2_test(&obs, &exp, n, Some((below, 1.0 - above)));
        check(&format!("Löw reflected B={b} C={c} θo={theta_o}"), &chi);
    }
}
