//! Exact unpolarised Fresnel reflectance of a dielectric with a real relative index and of a
//! conductor with a complex one, and the Torrance–Sparrow V-cavity geometric attenuation
//! (docs/std-math.md §6.1–6.2).
//!
//! Owns: these terms. Must not touch: distributions, models, I/O.

use super::vec3::Vec3;

/// Unpolarised Fresnel reflectance F(c, n) for cos θ = c = |i·h| and relative index n, in the
/// Cook–Torrance form g = √(n² + c² − 1),
/// F = ½ ((g−c)/(g+c))² [1 + ((c(g+c) − 1)/(c(g−c) + 1))²].
///
/// Guards (each for a reason): |c| is used, so either side of h works, and capped at 1 because
/// a dot product of unit vectors can exceed 1 by an ulp; n = 1 is a matched
/// interface with F = 0 (the formula is 0/0 at c = 0); g² ≤ 0 is total internal reflection
/// (n < 1 at grazing), F = 1; c = 0 with n > 1 is grazing, F = 1 (the limit; the formula gives
/// (g/g)²·[1 + 1] / 2 = 1 as well, but only through −1/1, kept explicit for clarity).
pub fn fresnel_dielectric(cos: f64, n: f64) -> f64 {
    let c = cos.abs().min(1.0);
    if n == 1.0 {
        return 0.0;
    }
    // n² − 1 as (n−1)(n+1): n·n − 1 would cancel for n near 1 and, at grazing c where g² ≈
    // n² − 1, cost up to 1.5e-12 relative in F (n = 1.0001, c = 1.7e-4; tests/brdf_golden.rs).
    let g2 = (n - 1.0) * (n + 1.0) + c * c;
    if g2 <= 0.0 {
        return 1.0;
    }
    if c == 0.0 {
        return 1.0;
    }
    let g = g2.sqrt();
    // g − c = (n² − 1)/(g + c), with n² − 1 = (n−1)(n+1): no cancellation for n near 1.
    let gmc = (n - 1.0) * (n + 1.0) / (g + c);
    let a = gmc / (g + c);
    let b = (c * (g + c) - 1.0) / (c * gmc + 1.0);
    0.5 * a * a * (1.0 + b * b)
}

/// Unpolarised Fresnel reflectance of a conductor with complex relative index η + iκ
/// (η > 0, κ ≥ 0), for cos θ = c = |i·h| (docs/std-math.md §6.1.1). With a² − b² = η² − κ² − s²
/// and a² + b² = √((η² − κ² − s²)² + 4η²κ²), s² = 1 − c²,
/// R_s = ((a − c)² + b²)/((a + c)² + b²),
/// R_p = R_s ((ac − s²)² + b²c²)/((ac + s²)² + b²c²), F = (R_s + R_p)/2.
/// κ = 0 is the dielectric formula [`fresnel_dielectric`] (then a = g, b = 0).
///
/// Guards: |c| capped at 1, as for the dielectric. Both factors are written as sums of squares
/// over sums of squares, so neither numerator cancels (the textbook t₁ − t₂ form loses every
/// digit of R_s near normal incidence for a dielectric-like index, η ≈ 1, κ ≈ 0). Of a² and b²,
/// the one that would be a difference of nearly equal terms comes from a² b² = η²κ² instead.
/// a² + b² = 0 (κ = 0 at the critical angle) leaves a = b = 0, and F = 1: total reflection.
pub fn fresnel_conductor(cos: f64, eta: f64, kappa: f64) -> f64 {
    if kappa == 0.0 {
        return fresnel_dielectric(cos, eta);
    }
    let c = cos.abs().min(1.0);
    let s2 = (1.0 - c) * (1.0 + c);
    // a² − b² = η² − κ² − s² as (η − 1)(η + 1) − κ² + c², the dielectric's g² (which would
    // cancel for η near 1 at grazing if formed as η² − s²)
    let t0 = (eta - 1.0) * (eta + 1.0) - kappa * kappa + c * c;
    let ab = t0.hypot(2.0 * eta * kappa);
    let eta_kappa2 = 2.0 * (eta * kappa) * (eta * kappa);
    let (a2, b2) = if t0 >= 0.0 {
        let sum = ab + t0;
        (0.5 * sum, if sum > 0.0 { eta_kappa2 / sum } else { 0.0 })
    } else {
        let diff = ab - t0;
        (eta_kappa2 / diff, 0.5 * diff)
    };
    let a = a2.sqrt();
    let rs = ((a - c) * (a - c) + b2) / ((a + c) * (a + c) + b2);
    let (ac, bc2) = (a * c, b2 * c * c);
    let rp_over_rs = ((ac - s2) * (ac - s2) + bc2) / ((ac + s2) * (ac + s2) + bc2);
    let f = 0.5 * rs * (1.0 + rp_over_rs);
    // 0/0 only where every term vanished: c = 0 (grazing), where F = 1
    if f.is_finite() { f } else { 1.0 }
}

/// The Torrance–Sparrow V-cavity term
/// G_TS(i, o, h) = min(1, 2(n·h)(n·o)/(o·h), 2(n·h)(n·i)/(i·h)) with χ⁺(i·h) χ⁺(o·h).
/// Reciprocal (the two ratios swap under i ↔ o) and in [0, 1].
pub fn g_ts(i: Vec3, o: Vec3, h: Vec3) -> f64 {
    let ih = i.dot(h);
    let oh = o.dot(h);
    // Back-facing half vector for either direction: the facet is invisible from it.
    if ih <= 0.0 || oh <= 0.0 || i.z <= 0.0 || o.z <= 0.0 || h.z <= 0.0 {
        return 0.0;
    }
    let to = 2.0 * h.z * o.z / oh;
    let ti = 2.0 * h.z * i.z / ih;
    1.0_f64.min(to).min(ti)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_golden_and_limits() {
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        let cases = [
            (1.5, 1.0, 0.04),
            (1.5, 0.7, 0.050916935590777447),
            (1.5, 0.2, 0.33889439095657923),
            (2.2645, 1.0, 0.15003905546142953),
            (2.2645, 0.2, 0.39233476023717056),
        ];
        for (n, c, f) in cases {
            assert!(rel(fresnel_dielectric(c, n), f) < 1e-13, "n={n} c={c}");
        }
        for n in [1.0001, 1.06, 1.5, 2.0, 2.72, 3.0] {
            let f0 = ((n - 1.0) / (n + 1.0)) * ((n - 1.0) / (n + 1.0));
            assert!(rel(fresnel_dielectric(1.0, n), f0) < 1e-13);
            assert_eq!(fresnel_dielectric(0.0, n), 1.0);
            // the grazing limit is continuous
            assert!((fresnel_dielectric(1e-9, n) - 1.0).abs() < 1e-6);
        }
        assert_eq!(fresnel_dielectric(0.0, 1.0), 0.0);
        assert_eq!(fresnel_dielectric(0.3, 1.0), 0.0);
    }

    #[test]
    fn fresnel_matches_snell() {
        // ½(r_s² + r_p²) from Snell's law, an independent formula.
        for n in [1.0001, 1.3, 1.5, 2.2645, 3.0] {
            for k in 1..=100 {
                let ci = f64::from(k) / 100.0;
                let si = (1.0 - ci * ci).sqrt();
                let st = si / n;
                let ct = (1.0 - st * st).sqrt();
                let rs = (ci - n * ct) / (ci + n * ct);
                let rp = (n * ci - ct) / (n * ci + ct);
                let f = 0.5 * (rs * rs + rp * rp);
                let got = fresnel_dielectric(ci, n);
                assert!(((got - f) / f).abs() < 1e-10, "n={n} c={ci}: {got} vs {f}");
            }
        }
    }

    #[test]
    fn g_ts_is_reciprocal_and_bounded() {
        for ti in [0.0, 20.0, 60.0, 89.0] {
            for to in [5.0, 45.0, 80.0, 89.9] {
                for po in [0.0, 90.0, 180.0] {
                    let i = Vec3::from_spherical_deg(ti, 0.0);
                    let o = Vec3::from_spherical_deg(to, po);
                    let h = (i + o).normalize();
                    let g = g_ts(i, o, h);
                    assert!((0.0..=1.0).contains(&g) && g > 0.0);
                    assert_eq!(g, g_ts(o, i, h));
                }
            }
        }
        // At normal incidence and exit, no cavity shadows: G = 1.
        assert_eq!(g_ts(Vec3::N, Vec3::N, Vec3::N), 1.0);
    }
}
