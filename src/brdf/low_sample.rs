//! Importance sampling of Löw's ABC lobe: half vectors h with a pdf proportional to the lobe
//! shape S(h_z) = (1 + B(1 − h_z))^(−C) w.r.t. solid angle, by the analytic inverse CDF in
//! u = 1 − h_z, and the pdf of that sampler (docs/rendering.md, Löw sampler).
//!
//! With dω_h = du dφ, the density of u on [0, 1] is (1 + Bu)^(−C)/I, where
//! I = ∫₀¹ (1 + Bu)^(−C) du = (L/B)·E((1 − C)L), L = ln(1 + B), E(x) = expm1(x)/x;
//! the CDF inverts to t = ln(1 + Bu) = ln1p(ξ·expm1((1 − C)L))/(1 − C) (t = ξL at C = 1) and
//! u = expm1(t)/B (u = ξ at B = 0). Every step uses `ln_1p`/`exp_m1`, so B → 0 and C → 1 lose
//! no digits.
//!
//! Owns: this sampler and its pdf. Must not touch: the model's evaluation (model.rs), I/O.

use super::model::Low;
use super::vec3::Vec3;
use std::f64::consts::PI;

/// expm1(x)/x, 1 at x = 0.
#[inline]
fn expm1_over(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.exp_m1() / x }
}

/// ln(1 + B)/B, 1 at B = 0.
#[inline]
fn ln1p_over(b: f64) -> f64 {
    if b == 0.0 { 1.0 } else { b.ln_1p() / b }
}

impl Low {
    /// I = ∫₀¹ (1 + Bu)^(−C) du, so that ∫ S(h_z) dω_h over the hemisphere is 2π·I. In (0, 1].
    pub fn lobe_integral(&self) -> f64 {
        let l = self.b.ln_1p();
        ln1p_over(self.b) * expm1_over((1.0 - self.c) * l)
    }

    /// A half vector with pdf [`Self::pdf_lobe`] from two uniforms in [0, 1): u = 1 − h_z from
    /// the inverse CDF of (1 + Bu)^(−C), the azimuth 2π·u1.
    pub fn sample_lobe(&self, u1: f64, u2: f64) -> Vec3 {
        let (b, k) = (self.b, 1.0 - self.c);
        let u = if b == 0.0 {
            u2
        } else {
            let l = b.ln_1p();
            let t = if k == 0.0 {
                u2 * l
            } else {
                (u2 * (k * l).exp_m1()).ln_1p() / k
            };
            t.exp_m1() / b
        };
        let u = u.clamp(0.0, 1.0);
        let hz = 1.0 - u;
        // sin θ = √(1 − h_z²) = √(u(2 − u)), without the cancellation of 1 − h_z² near h_z = 1.
        let st = (u * (2.0 - u)).max(0.0).sqrt();
        let (sp, cp) = (2.0 * PI * u1).sin_cos();
        Vec3::new(st * cp, st * sp, hz)
    }

    /// The pdf of [`Self::sample_lobe`] w.r.t. solid angle: S(h_z)/(2π·I) for h_z ≥ 0, else 0.
    pub fn pdf_lobe(&self, h: Vec3) -> f64 {
        // NaN and h_z < 0 alike have no density
        if h.z.is_nan() || h.z < 0.0 {
            return 0.0;
        }
        self.lobe(h.z.min(1.0)) / (2.0 * PI * self.lobe_integral())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::FresnelTerm;

    fn low(b: f64, c: f64) -> Low {
        Low {
            rho: [0.0; 3],
            a: [1.0; 3],
            fresnel: FresnelTerm::Dielectric { ni: 1.5 },
            b,
            c,
        }
    }

    /// ∫₀¹ S du by composite Simpson in v = ln(1 + Bu) (which spreads a sharp lobe evenly).
    fn simpson_integral(l: &Low) -> f64 {
        let n = 20_000;
        if l.b == 0.0 {
            return 1.0;
        }
        let vmax = l.b.ln_1p();
        let h = vmax / n as f64;
        let f = |v: f64| {
            let u = v.exp_m1() / l.b;
            l.lobe(1.0 - u) * v.exp() / l.b // du = e^v dv / B
        };
        let mut s = f(0.0) + f(vmax);
        for k in 1..n {
            s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    #[test]
    fn the_lobe_integral_matches_quadrature_and_its_limits() {
        for (b, c) in [
            (0.0, 0.7),
            (1e-12, 0.7),
            (3.0, 1.0),
            (3.0, 1.0 + 1e-13),
            (300.0, 0.6),
            (1e5, 2.0),
            (50.0, 0.0),
        ] {
            let l = low(b, c);
            let (got, want) = (l.lobe_integral(), simpson_integral(&l));
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "B {b} C {c}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn samples_invert_the_cdf_and_are_unit() {
        // The fraction of samples with u = 1 − h_z below the median of the quadrature CDF.
        for (b, c) in [
            (0.0, 0.5),
            (1e-9, 1.0),
            (30.0, 1.0),
            (300.0, 0.6),
            (1e5, 2.0),
        ] {
            let l = low(b, c);
            let n = 4000;
            let mut below_half = 0;
            let total = simpson_integral(&l);
            for k in 0..n {
                let u2 = (k as f64 + 0.5) / n as f64;
                let h = l.sample_lobe(0.3, u2);
                assert!(h.is_finite() && (h.length() - 1.0).abs() < 1e-12 && h.z >= 0.0);
                assert!(l.pdf_lobe(h).is_finite() && l.pdf_lobe(h) > 0.0);
                // stratified u2 is the CDF value: the partial integral must equal u2·I
                let u = 1.0 - h.z;
                let part = low_partial(&l, u);
                assert!(
                    (part - u2 * total).abs() <= 1e-6 * total + 1e-9,
                    "B {b} C {c} ξ {u2}: {part} vs {}",
                    u2 * total
                );
                if u2 < 0.5 {
                    below_half += 1;
                }
            }
            assert_eq!(below_half, n / 2);
        }
    }

    /// ∫₀^u S du' by Simpson in v = ln(1 + Bu').
    fn low_partial(l: &Low, u: f64) -> f64 {
        if l.b == 0.0 {
            return u;
        }
        let n = 2000;
        let vmax = (l.b * u).ln_1p();
        let h = vmax / n as f64;
        let f = |v: f64| l.lobe(1.0 - v.exp_m1() / l.b) * v.exp() / l.b;
        let mut s = f(0.0) + f(vmax);
        for k in 1..n {
            s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }
}
