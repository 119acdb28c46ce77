//! Special functions for the microfacet math, each accurate in double precision over the whole
//! parameter domain (std-math.md §3.3, §7.2):
//! the gamma ratio R(t) = Γ(t−½)/Γ(t), the incomplete-beta continued fraction (DLMF 8.17.22,
//! modified Lentz), erf/erfc (pure-Rust `libm`), and the regularised incomplete gamma functions
//! P and Q (for χ² p-values in the sampling tests).
//!
//! Owns: these scalar functions. Must not touch: anything about directions or models.

/// √π.
pub const SQRT_PI: f64 = 1.772_453_850_905_516;

/// Smallest magnitude the Lentz recursions may hold before they would divide by zero.
const LENTZ_TINY: f64 = 1e-300;

/// R(t) = Γ(t−½)/Γ(t) for t > ½, accurate to a few ulp for every t up to 1e300.
///
/// Why not `exp(lgamma(t−½) − lgamma(t))`: that difference loses log10(t) digits (2e-8 relative
/// at t = 1e7, std-math.md §7.2). Instead, for t ≥ 20 this uses the Stirling difference
/// `exp(−½ln t + (t−1)·log1p(−1/(2t)) + ½ + corr(t−½) − corr(t))` whose truncation error is
/// below 1e-17 there, and for t < 20 the exact upward recurrence R(t) = R(t+1)·t/(t−½) (at
/// most 20 multiplications). Near t = ½ the factor t/(t−½) carries the pole exactly.
pub fn gamma_half_ratio(t: f64) -> f64 {
    let mut t = t;
    let mut factor = 1.0;
    while t < 20.0 {
        factor *= t / (t - 0.5);
        t += 1.0;
    }
    let corr = |x: f64| {
        let x2 = 1.0 / (x * x);
        (1.0 / x)
            * (1.0 / 12.0
                - x2 * (1.0 / 360.0 - x2 * (1.0 / 1260.0 - x2 * (1.0 / 1680.0 - x2 / 1188.0))))
    };
    // t^(−½) is taken out of the exponential: exp of a large argument would amplify its
    // absolute rounding error (≈ ½ ln t · ε relative); the remaining exponent is O(1/t).
    let rest = (t - 1.0) * (-0.5 / t).ln_1p() + 0.5 + corr(t - 0.5) - corr(t);
    factor * rest.exp() / t.sqrt()
}

/// The continued fraction CF(p, q, x) of the regularised incomplete beta function,
/// I_x(p, q) = x^p (1−x)^q / (p·B(p, q)) · CF(p, q, x) (DLMF 8.17.22), by modified Lentz with a
/// relative tolerance of 1e-16.
///
/// It converges fast for x < (p+1)/(p+q+2); callers switch to the complement above that point
/// (std-math.md §3.3). The iteration count grows like √max(p, q); the cap (100 000) is only
/// reached for shapes far beyond the tested γ ≤ 1e7, and then the last iterate is returned.
pub fn beta_cf(p: f64, q: f64, x: f64) -> f64 {
    let qab = p + q;
    let qap = p + 1.0;
    let qam = p - 1.0;
    let guard = |v: f64| if v.abs() < LENTZ_TINY { LENTZ_TINY } else { v };
    let mut c = 1.0;
    let mut d = 1.0 / guard(1.0 - qab * x / qap);
    let mut h = d;
    for m in 1..100_000u32 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        // even step d_{2m}
        let aa = m * (q - m) * x / ((qam + m2) * (p + m2));
        d = 1.0 / guard(1.0 + aa * d);
        c = guard(1.0 + aa / c);
        h *= d * c;
        // odd step d_{2m+1}
        let aa = -(p + m) * (qab + m) * x / ((p + m2) * (qap + m2));
        d = 1.0 / guard(1.0 + aa * d);
        c = guard(1.0 + aa / c);
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// The complementary error function (pure-Rust port of musl's, < 1 ulp-ish). `std` has no
/// stable erfc, and 1 − erf loses everything in the tail where Beckmann's Λ lives.
#[inline]
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// The error function.
#[inline]
pub fn erf(x: f64) -> f64 {
    libm::erf(x)
}

/// ln Γ(x) for x > 0.
#[inline]
pub fn ln_gamma(x: f64) -> f64 {
    libm::lgamma(x)
}

/// The regularised lower incomplete gamma function P(a, x) = γ(a, x)/Γ(a), a > 0, x ≥ 0.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x < a + 1.0 {
        gamma_series(a, x)
    } else {
        1.0 - gamma_cf(a, x)
    }
}

/// The regularised upper incomplete gamma function Q(a, x) = Γ(a, x)/Γ(a), a > 0, x ≥ 0.
/// Each branch is computed directly (series for P below x = a+1, Lentz continued fraction for Q
/// above), so a tiny Q keeps its relative accuracy.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        1.0
    } else if x < a + 1.0 {
        1.0 - gamma_series(a, x)
    } else {
        gamma_cf(a, x)
    }
}

/// The survival function of the χ² distribution with `dof` degrees of freedom: the p-value of a
/// goodness-of-fit statistic.
pub fn chi2_sf(chi2: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * chi2)
}

/// e^(−x) x^a / Γ(a), the common prefactor, in log space.
fn gamma_prefactor(a: f64, x: f64) -> f64 {
    (-x + a * x.ln() - ln_gamma(a)).exp()
}

fn gamma_series(a: f64, x: f64) -> f64 {
    let mut ap = a;
    let mut del = 1.0 / a;
    let mut sum = del;
    for _ in 0..10_000 {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * 1e-17 {
            break;
        }
    }
    sum * gamma_prefactor(a, x)
}

fn gamma_cf(a: f64, x: f64) -> f64 {
    let guard = |v: f64| if v.abs() < LENTZ_TINY { LENTZ_TINY } else { v };
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / LENTZ_TINY;
    let mut d = 1.0 / guard(b);
    let mut h = d;
    for i in 1..10_000u32 {
        let i = f64::from(i);
        let an = -i * (i - a);
        b += 2.0;
        d = 1.0 / guard(an * d + b);
        c = guard(b + an / c);
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h * gamma_prefactor(a, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn gamma_half_ratio_exact_values() {
        // R(1) = Γ(½)/Γ(1) = √π; R(3/2) = Γ(1)/Γ(3/2) = 2/√π; R(2) = Γ(3/2)/Γ(2) = √π/2.
        assert!(rel(gamma_half_ratio(1.0), SQRT_PI) < 4e-15);
        assert!(rel(gamma_half_ratio(1.5), 2.0 / SQRT_PI) < 4e-15);
        assert!(rel(gamma_half_ratio(2.0), SQRT_PI / 2.0) < 4e-15);
        // Near the pole at ½: Γ(t−½) ≈ 1/(t−½) − γ_E, Γ(t) ≈ Γ(½) = √π.
        // (ε = 2⁻³⁰ so that t − ½ is exact; the neglected terms are O(ε) ≈ 1e-9 relative.)
        let eps = 2f64.powi(-30);
        let expect = (1.0 / eps - 0.577_215_664_901_532_9) / SQRT_PI;
        assert!(rel(gamma_half_ratio(0.5 + eps), expect) < 1e-8);
    }

    #[test]
    fn gamma_half_ratio_large_t_against_exact_products() {
        // R(n) for integer n by the exact product R(n) = √π ∏_{k=1}^{n-1} (k−½)/k, computed
        // independently of the Stirling branch used for t ≥ 20.
        let mut r = SQRT_PI;
        let mut worst: f64 = 0.0;
        for n in 2..=400u32 {
            let k = f64::from(n - 1);
            r *= (k - 0.5) / k;
            worst = worst.max(rel(gamma_half_ratio(f64::from(n)), r));
        }
        assert!(worst < 2e-14, "worst relative error {worst:e}");
        // Very large t: R(t) = t^(-1/2) (1 + 3/(8t) + 25/(128t²) + O(t⁻³)).
        for t in [1e7_f64, 1e12, 1e100] {
            let expect = t.powf(-0.5) * (1.0 + 3.0 / (8.0 * t) + 25.0 / (128.0 * t * t));
            assert!(rel(gamma_half_ratio(t), expect) < 1e-15);
        }
    }

    /// I_x(a, ½) from the continued fraction with the switch of std-math §3.3.
    fn ibeta_half(a: f64, x: f64) -> f64 {
        let k = gamma_half_ratio(a + 1.0) / SQRT_PI; // 1/(a·B(a,½))
        let omx = 1.0 - x;
        let front = x.powf(a) * omx.sqrt() * k;
        if x < (a + 1.0) / (a + 2.5) {
            front * beta_cf(a, 0.5, x)
        } else {
            1.0 - 2.0 * a * front * beta_cf(0.5, a, omx)
        }
    }

    #[test]
    fn incomplete_beta_against_closed_forms() {
        // Integer a: I_x(a,½) = 1 − √(1−x) Σ_{k<a} (½)_k/k! x^k;
        // half-integer a = n+½: I_x = (2/π)[asin√x − √(x(1−x)) Σ_{k<n} k!/(3/2)_k x^k]
        // (std-math.md §3.2), both independent of the continued fraction.
        let mut worst: f64 = 0.0;
        for &x in &[1e-6, 0.01, 0.2, 0.5, 0.7, 0.9, 0.97, 0.999] {
            for a in 1..=40u32 {
                let mut term = 1.0;
                let mut sum = 0.0;
                for k in 0..a {
                    sum += term;
                    let k = f64::from(k);
                    term *= (0.5 + k) / (k + 1.0) * x;
                }
                let expect = 1.0 - (1.0 - x).sqrt() * sum;
                // The closed form cancels when I_x is small; compare where it keeps 13 digits.
                if expect > 1e-3 {
                    worst = worst.max(rel(ibeta_half(f64::from(a), x), expect));
                }
            }
            for n in 1..=40u32 {
                let mut term = 1.0;
                let mut sum = 0.0;
                for k in 0..n {
                    sum += term;
                    let k = f64::from(k);
                    term *= (k + 1.0) / (1.5 + k) * x;
                }
                let expect =
                    std::f64::consts::FRAC_2_PI * (x.sqrt().asin() - (x * (1.0 - x)).sqrt() * sum);
                if expect > 1e-3 {
                    worst = worst.max(rel(ibeta_half(f64::from(n) + 0.5, x), expect));
                }
            }
        }
        assert!(worst < 1e-12, "worst relative error {worst:e}");
    }

    #[test]
    fn incomplete_gamma_against_closed_forms() {
        let mut worst: f64 = 0.0;
        for &x in &[1e-3, 0.1, 0.7, 1.0, 3.0, 10.0, 40.0, 120.0] {
            // Q(1, x) = e^(−x)
            worst = worst.max(rel(gamma_q(1.0, x), (-x).exp()));
            // Q(½, x) = erfc(√x)
            worst = worst.max(rel(gamma_q(0.5, x), erfc(x.sqrt())));
            // Q(n, x) = e^(−x) Σ_{k<n} x^k/k!
            for n in [2u32, 5, 17, 60] {
                let mut term = (-x).exp();
                let mut sum = 0.0;
                for k in 0..n {
                    sum += term;
                    term *= x / f64::from(k + 1);
                }
                if sum > 1e-280 {
                    worst = worst.max(rel(gamma_q(f64::from(n), x), sum));
                }
                let p = gamma_p(f64::from(n), x);
                assert!((p + gamma_q(f64::from(n), x) - 1.0).abs() < 1e-14);
            }
        }
        assert!(worst < 1e-12, "worst relative error {worst:e}");
        // χ² with 2 dof: sf = e^(−x/2).
        assert!(rel(chi2_sf(5.0, 2.0), (-2.5_f64).exp()) < 1e-14);
    }

    #[test]
    fn erfc_reference_values() {
        // erfc(1) and erfc(5) to 17 digits (Abramowitz–Stegun tables / DLMF).
        assert!(rel(erfc(1.0), 0.157_299_207_050_285_13) < 1e-15);
        assert!(rel(erfc(5.0), 1.537_459_794_428_034_8e-12) < 1e-14);
        assert!((erf(0.5) - 0.520_499_877_813_046_5).abs() < 1e-16);
    }
}
