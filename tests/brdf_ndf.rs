//! The distributions against independent values: ∫ D(m)(m·n) dω = 1 by Gauss–Legendre
//! quadrature; STD at γ = 2 against GGX; STD → Beckmann at the O(1/γ) rate; Smith's Λ against
//! direct numerical integration of its definition; and the models' reciprocity and Fresnel
//! limits. Every quadrature rule is built in tests/brdf_common, none by the code under test.

mod brdf_common;

use brdf_common::{gauss_legendre, gl_integrate};
use facetfit::brdf::{
    Beckmann, CookTorrance, Distribution, FresnelTerm, Ggx, Low, Model, Smith, Std, Vec3,
    fresnel_dielectric,
};
use std::f64::consts::PI;

/// The unit direction with tan θ = e^s at azimuth φ, accurate for any s (cos θ down to 1e-300).
fn dir_from_s(s: f64, phi: f64) -> (Vec3, f64) {
    let (st, ct) = if s > 0.0 {
        let e = (-s).exp();
        let r = 1.0 / (1.0 + e * e).sqrt();
        (r, e * r)
    } else {
        let e = s.exp();
        let r = 1.0 / (1.0 + e * e).sqrt();
        (e * r, r)
    };
    let (sp, cp) = phi.sin_cos();
    // dω = sin θ dθ dφ and dθ/ds = sin θ cos θ.
    (Vec3::new(st * cp, st * sp, ct), st * st * ct)
}

/// The s range that holds all but ~1e-17 of D's mass: tan θ from σ_min·e^(−40) to the point
/// where the power-law tail (tan θ)^(−2(γ−1)) of D·cos has decayed by e^(−40).
fn s_range(d: &Distribution) -> (f64, f64) {
    let (sx, sy) = d.roughness();
    let lo = sx.min(sy).ln() - 20.0;
    let tail = match d.gamma() {
        Some(g) => 40.0 / (2.0 * (g - 1.0)).min(40.0),
        None => 4.0,
    };
    (lo, sx.max(sy).ln() + 4.0 + tail.max(4.0))
}

/// ∫ D(m) m_z dω in (s = ln tan θ, φ): Gauss–Legendre panels of width ½ in s, and the
/// trapezoid rule (spectrally accurate for periodic integrands) in φ.
fn normalisation(d: &Distribution, n_phi: usize) -> f64 {
    let rule = gauss_legendre(16);
    let (lo, hi) = s_range(d);
    let panels = ((hi - lo) / 0.5).ceil() as usize;
    let h = (hi - lo) / panels as f64;
    let mut total = 0.0;
    for k in 0..panels {
        let a = lo + k as f64 * h;
        total += gl_integrate(&rule, a, a + h, |s| {
            let mut acc = 0.0;
            for j in 0..n_phi {
                let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
                let (m, jac) = dir_from_s(s, phi);
                acc += d.d(m) * m.z * jac;
            }
            acc * 2.0 * PI / n_phi as f64
        });
    }
    total
}

#[test]
fn ndf_is_normalised() {
    let mut worst: f64 = 0.0;
    let mut cases = Vec::new();
    for gamma in [1.2, 1.6, 2.0, 5.0, 50.0, 1e4] {
        for sigma in [0.05, 0.3, 0.9] {
            cases.push((Distribution::Std(Std::isotropic(sigma, gamma).unwrap()), 8));
        }
        for (sx, sy) in [(0.1, 0.4), (0.6, 0.15)] {
            cases.push((Distribution::Std(Std::new(sx, sy, gamma).unwrap()), 1024));
        }
    }
    for (sx, sy) in [(0.3, 0.3), (0.1, 0.4), (0.6, 0.15)] {
        cases.push((Distribution::Ggx(Ggx::new(sx, sy).unwrap()), 1024));
        cases.push((Distribution::Beckmann(Beckmann::new(sx, sy).unwrap()), 1024));
    }
    for (d, n_phi) in &cases {
        let err = (normalisation(d, *n_phi) - 1.0).abs();
        assert!(err < 1e-13, "{d:?}: |∫D cos − 1| = {err:e}");
        worst = worst.max(err);
    }
    eprintln!(
        "normalisation: {} cases, max |∫ D(m)(m·n) dω − 1| = {worst:.2e}",
        cases.len()
    );
}

/// Directions for the comparison grids: θ up to 89.9°, several azimuths.
fn grid() -> Vec<Vec3> {
    let mut v = Vec::new();
    for t in [0.0, 1.0, 10.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.9] {
        for p in [0.0, 33.0, 90.0, 145.0, 260.0] {
            v.push(Vec3::from_spherical_deg(t, p));
        }
    }
    v
}

#[test]
fn std_at_gamma_2_is_ggx() {
    let (mut wd, mut wl) = (0.0_f64, 0.0_f64);
    for (sx, sy) in [
        (0.05, 0.05),
        (0.3, 0.3),
        (1.0, 1.0),
        (0.1, 0.4),
        (0.6, 0.15),
    ] {
        let s = Std::new(sx, sy, 2.0).unwrap();
        let g = Ggx::new(sx, sy).unwrap();
        for v in grid() {
            wd = wd.max(((s.d(v) - g.d(v)) / g.d(v)).abs());
            let lg = g.lambda(v);
            let ls = s.lambda(v);
            wl = wl.max(if lg == 0.0 {
                ls.abs()
            } else {
                ((ls - lg) / lg).abs()
            });
        }
    }
    eprintln!("STD(γ=2) vs GGX: max rel ΔD = {wd:.2e}, max rel ΔΛ = {wl:.2e}");
    assert!(wd < 1e-13 && wl < 1e-13, "{wd:e} {wl:e}");
}

#[test]
fn std_approaches_beckmann_at_rate_one_over_gamma() {
    // max |G1_STD − G1_B| over directions and max |D_STD/D_B − 1| where D_B ≥ 1e-2·peak; both
    // must shrink ten-fold per decade of γ (O(1/γ)), and the G1 constant is docs/std-math.md §4's
    // ≈ 0.15 at σ = 0.3.
    let sigma = 0.3;
    let b = Beckmann::isotropic(sigma).unwrap();
    let peak = b.d(Vec3::N);
    let dirs: Vec<Vec3> = (0..=180)
        .map(|k| Vec3::from_spherical_deg(f64::from(k) * 0.4995, 0.0))
        .collect();
    let mut prev: Option<(f64, f64)> = None;
    for gamma in [1e2, 1e3, 1e4, 1e5, 1e6, 1e7] {
        let s = Std::isotropic(sigma, gamma).unwrap();
        let (mut eg, mut ed) = (0.0_f64, 0.0_f64);
        for &v in &dirs {
            eg = eg.max((s.g1(v, Vec3::N) - b.g1(v, Vec3::N)).abs());
            let db = b.d(v);
            if db >= 1e-2 * peak {
                ed = ed.max((s.d(v) / db - 1.0).abs());
            }
        }
        eprintln!(
            "γ = {gamma:e}: max|ΔG1|·γ = {:.4}, max|ΔD/D|·γ = {:.3}",
            eg * gamma,
            ed * gamma
        );
        assert!(
            (0.05..0.3).contains(&(eg * gamma)),
            "G1 distance {eg:e} at γ={gamma}"
        );
        if let Some((pg, pd)) = prev {
            let (rg, rd) = (eg / pg, ed / pd);
            assert!((0.08..0.12).contains(&rg), "G1 rate {rg}");
            assert!((0.08..0.12).contains(&rd), "D rate {rd}");
        }
        prev = Some((eg, ed));
    }
}

/// Smith's Λ by direct integration of its definition: with the projected area
/// σ(v) = ∫ max(0, v·m) D(m) dω, Λ = σ(v)/v_z − 1. Because ∫ D(m) m dω = n exactly (every
/// distribution here is centrally symmetric), this equals the back-facing part
/// Λ = ∫ max(0, −v·m) D(m) dω / v_z, which is integrated here (no cancellation for small Λ).
/// θ_m runs over s = ln tan θ_m (resolving the power-law tail near the horizon down to
/// cos θ_m ≈ 1e-300, where D uses its log path); for each θ_m the back-facing arc of φ is
/// found analytically so the φ integrand is smooth.
fn lambda_numeric(d: &Distribution, v: Vec3) -> f64 {
    let rule_s = gauss_legendre(12);
    let rule_phi = gauss_legendre(24);
    let (tv, pv) = (v.theta(), v.phi());
    let (lo, _) = s_range(d);
    // back-facing microfacets need tan θ_m > cot θ_v
    let lo = lo.max(-(tv.tan()).ln());
    let hi = match d.gamma() {
        // the integrand decays like (cos θ_m)^(2γ−3) = e^(−(2γ−3)s)
        Some(g) => lo.max(0.0) + 40.0 / (2.0 * g - 3.0).min(20.0) + 8.0,
        None => lo.max(0.0) + 8.0,
    };
    // s = lo + x²: at s = lo the back-facing arc opens like √(s − lo), which x² makes smooth.
    let xmax = (hi - lo).sqrt();
    let panels = (xmax / 0.1).ceil() as usize;
    let h = xmax / panels as f64;
    let mut total = 0.0;
    for k in 0..panels {
        let a = k as f64 * h;
        total += gl_integrate(&rule_s, a, a + h, |x| {
            let s = lo + x * x;
            // v·m < 0 ⟺ cos(φ − φv) < −cot θv cot θm = −cot θv · e^(−s)
            let cc = -(-s).exp() / tv.tan();
            if cc <= -1.0 {
                return 0.0;
            }
            let phic = cc.acos(); // back-facing for |φ − φv| ∈ (φc, π]
            let arc = |p0: f64, p1: f64| {
                let sub = 4;
                let w = (p1 - p0) / f64::from(sub);
                (0..sub)
                    .map(|j| {
                        let q0 = p0 + f64::from(j) * w;
                        gl_integrate(&rule_phi, q0, q0 + w, |phi| {
                            let (m, jac) = dir_from_s(s, phi);
                            (-v.dot(m)).max(0.0) * d.d(m) * jac
                        })
                    })
                    .sum::<f64>()
            };
            (arc(pv + phic, pv + PI) + arc(pv - PI, pv - phic)) * 2.0 * x
        });
    }
    total / v.z
}

#[test]
fn lambda_matches_smiths_definition() {
    let thetas = [5.0, 20.0, 40.0, 60.0, 75.0, 85.0, 89.0, 89.9];
    let mut dists: Vec<(String, Distribution)> = Vec::new();
    for gamma in [1.55, 1.6, 2.0, 2.5, 5.0, 20.0, 50.0] {
        for (sx, sy) in [(0.3, 0.3), (0.08, 0.08), (0.1, 0.5)] {
            dists.push((
                format!("STD({sx},{sy},γ={gamma})"),
                Distribution::Std(Std::new(sx, sy, gamma).unwrap()),
            ));
        }
    }
    for (sx, sy) in [(0.3, 0.3), (0.1, 0.5)] {
        dists.push((format!("GGX({sx},{sy})"), Ggx::new(sx, sy).unwrap().into()));
        dists.push((
            format!("Beckmann({sx},{sy})"),
            Beckmann::new(sx, sy).unwrap().into(),
        ));
    }
    let (mut wl, mut wg) = (0.0_f64, 0.0_f64);
    let mut n = 0;
    for (name, d) in &dists {
        let phi_v = if d.roughness().0 == d.roughness().1 {
            0.0
        } else {
            0.6_f64.to_degrees()
        };
        for t in thetas {
            let v = Vec3::from_spherical_deg(t, phi_v);
            let exact = lambda_numeric(d, v);
            let got = d.lambda(v);
            let dg = (1.0 / (1.0 + got) - 1.0 / (1.0 + exact)).abs();
            wg = wg.max(dg);
            if exact > 1e-6 {
                let r = ((got - exact) / exact).abs();
                wl = wl.max(r);
                assert!(
                    r < 1e-8,
                    "{name} θv={t}: Λ {got} vs integral {exact} (rel {r:e})"
                );
            }
            assert!(dg < 1e-13, "{name} θv={t}: ΔG1 {dg:e}");
            n += 1;
        }
    }
    eprintln!(
        "Λ vs Smith integral: {n} cases, max rel ΔΛ (Λ > 1e-6) = {wl:.2e}, max |ΔG1| = {wg:.2e}"
    );
}

fn models() -> Vec<Model> {
    let mut out = Vec::new();
    let dists: [Distribution; 4] = [
        Std::isotropic(0.3, 1.6).unwrap().into(),
        Std::new(0.1, 0.5, 7.0).unwrap().into(),
        Ggx::isotropic(0.2).unwrap().into(),
        Beckmann::new(0.4, 0.15).unwrap().into(),
    ];
    for dist in dists {
        for smith in [Smith::Separable, Smith::HeightCorrelated] {
            out.push(Model::CookTorrance(CookTorrance {
                rho: [0.1, 0.5, 0.9],
                ks: [1.0, 0.3, 2.5],
                fresnel: FresnelTerm::Dielectric { ni: 1.7 },
                dist,
                smith,
            }));
        }
    }
    out.push(Model::Low(Low {
        rho: [0.2, 0.1, 0.0],
        a: [30.0, 10.0, 80.0],
        fresnel: FresnelTerm::Dielectric { ni: 1.4 },
        b: 500.0,
        c: 0.7,
    }));
    out
}

#[test]
fn models_are_reciprocal() {
    let mut worst: f64 = 0.0;
    let dirs = grid();
    for m in models() {
        for &i in &dirs {
            for &o in &dirs {
                let a = m.eval(i, o);
                let b = m.eval(o, i);
                for c in 0..3 {
                    let r = (a[c] - b[c]).abs() / a[c].abs().max(1e-300);
                    worst = worst.max(r);
                }
            }
        }
    }
    eprintln!("reciprocity: max rel |f(i,o) − f(o,i)| = {worst:.2e}");
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn fresnel_limits() {
    assert_eq!(fresnel_dielectric(1.0, 1.0), 0.0);
    assert_eq!(fresnel_dielectric(0.0, 1.0), 0.0);
    for k in 1..=200 {
        let n = 1.0 + 2.0 * f64::from(k) / 200.0;
        let f0 = ((n - 1.0) / (n + 1.0)).powi(2);
        let f1 = fresnel_dielectric(1.0, n);
        assert!(
            (f1 - f0).abs() <= 1e-15 * f0.max(1e-300) + 1e-300,
            "n={n}: F(1) = {f1}"
        );
        if n > 1.0 {
            assert_eq!(fresnel_dielectric(0.0, n), 1.0, "n={n}");
        }
        // Monotone in the cosine between the limits.
        let mut prev = 1.0;
        for j in 1..=50 {
            let f = fresnel_dielectric(f64::from(j) / 50.0, n);
            assert!(f <= prev + 1e-15 && f >= 0.0);
            prev = f;
        }
    }
}
