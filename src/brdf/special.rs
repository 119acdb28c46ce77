//! Special functions for the microfacet math, each accurate in double precision over the whole
//! parameter domain (docs/std-math.md §3.3, §7.2):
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
/// at t = 1e7, docs/std-math.md §7.2). Instead, for t ≥ 20 this uses the Stirling difference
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
/// I_x(p, q) = x^p (1−x)^q / (p·B(p, q)) · CF(p, q, x) (DLMF 8.17.22), with
/// CF = 1/(1 + d1/(1 + d2/(1 + …))), d_{2m} = m(q−m)x/((p+2m−1)(p+2m)),
/// d_{2m+1} = −(p+m)(p+q+m)x/((p+2m)(p+2m+1)).
///
/// Evaluated by the forward (Wallis) recurrence after the equivalence transformation that
/// multiplies each partial denominator by its d's denominator, so the terms need no division;
/// the convergents are renormalised once per pair of terms (one division, which also gives
/// the convergent for the stopping test, relative 1e-16). This costs a third of the divisions
/// of modified Lentz; the unit tests check it against a Lentz evaluation and closed forms.
///
/// It converges fast for x < (p+1)/(p+q+2); callers switch to the complement above that point
/// (docs/std-math.md §3.3). The iteration count grows like √max(p, q); the cap (100 000) is only
/// reached for shapes far beyond the tested γ ≤ 1e7, and then the last convergent is returned.
pub fn beta_cf(p: f64, q: f64, x: f64) -> f64 {
    let qab = p + q;
    // Convergents A/B of 1/(1 + d1/(1 + d2/…)) written as b0' = 1, then terms a_n'/b_n' with
    // a_n' = num_n·den_{n−1}, b_n' = den_n (den_0 = 1).
    // n = 1 (the odd term m = 0): num = −qab·x, den = p+1.
    // Wallis convergents of a1/(b1 + a2/(b2 + …)) with a1 = b1 = 1, a_{k+1} = d_k:
    // A_1 = B_1 = 1 (f_1 = 1), then A_2 = den1, B_2 = den1 + num1 (f_2 = 1/(1 + d1)).
    let den1 = p + 1.0;
    let mut w = Wallis {
        a_prev: 1.0,
        b_prev: 1.0,
        a_cur: den1,
        b_cur: den1 - qab * x,
        den_prev: den1,
    };
    let mut f_old = w.a_cur / w.b_cur;
    for m in 1..100_000u32 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        // even term d_{2m}
        w.push(m * (q - m) * x, (p + m2 - 1.0) * (p + m2));
        // odd term d_{2m+1}
        w.push(-(p + m) * (qab + m) * x, (p + m2) * (p + m2 + 1.0));
        // Renormalise (the convergents grow like ∏ den) and test convergence.
        let inv = 1.0 / w.b_cur;
        w.a_cur *= inv;
        w.a_prev *= inv;
        w.b_prev *= inv;
        w.b_cur = 1.0;
        // den_prev also scales the next a_n'; keep it O(1) by folding it into the state.
        w.a_prev *= w.den_prev;
        w.b_prev *= w.den_prev;
        w.den_prev = 1.0;
        let f = w.a_cur;
        if (f - f_old).abs() <= 1e-16 * f.abs() {
            return f;
        }
        f_old = f;
    }
    f_old
}

/// The state of the forward (Wallis) recurrence of [`beta_cf`]: the last two convergents'
/// numerators and denominators, and the previous term's denominator.
struct Wallis {
    a_prev: f64,
    b_prev: f64,
    a_cur: f64,
    b_cur: f64,
    den_prev: f64,
}

impl Wallis {
    /// Append the term num/den: a_n' = num·den_{n−1}, b_n' = den.
    #[inline(always)]
    fn push(&mut self, num: f64, den: f64) {
        let an = num * self.den_prev;
        let a_next = den * self.a_cur + an * self.a_prev;
        let b_next = den * self.b_cur + an * self.b_prev;
        self.a_prev = self.a_cur;
        self.b_prev = self.b_cur;
        self.a_cur = a_next;
        self.b_cur = b_next;
        self.den_prev = den;
    }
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

    /// The same continued fraction by modified Lentz (Numerical Recipes' betacf): an
    /// independent evaluation to check the division-free recurrence against.
    fn beta_cf_lentz(p: f64, q: f64, x: f64) -> f64 {
        let tiny = 1e-300;
        let guard = |v: f64| if v.abs() < tiny { tiny } else { v };
        let (qab, qap, qam) = (p + q, p + 1.0, p - 1.0);
        let mut c = 1.0;
        let mut d = 1.0 / guard(1.0 - qab * x / qap);
        let mut h = d;
        for m in 1..100_000u32 {
            let m = f64::from(m);
            let m2 = 2.0 * m;
            let aa = m * (q - m) * x / ((qam + m2) * (p + m2));
            d = 1.0 / guard(1.0 + aa * d);
            c = guard(1.0 + aa / c);
            h *= d * c;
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

    #[test]
    fn beta_cf_matches_lentz() {
        // Up to the switch point x = (a+1)/(a+b+2). For large a both evaluations lose digits
        // there (√a iterations of rounding; a 40-digit backward recurrence put the truth between
        // them, 2e-13 off at a = 1e3 and 1e-11 at 1e5), hence the a-dependent tolerance.
        let mut worst = [0.0_f64; 3];
        for &a in &[0.5, 0.5001, 0.55, 1.0, 3.7, 49.0, 1e3, 1e5, 1e7] {
            let slot = if a <= 1e3 {
                0
            } else if a <= 1e5 {
                1
            } else {
                2
            };
            for &b in &[0.5, 0.6, 4.0, 1e3] {
                let sw = (a + 1.0) / (a + b + 2.0);
                for k in 1..=40 {
                    let x = sw * f64::from(k) / 40.0;
                    let r = rel(beta_cf(a, b, x), beta_cf_lentz(a, b, x));
                    worst[slot] = worst[slot].max(r);
                }
            }
        }
        eprintln!(
            "beta_cf vs Lentz: max rel {:.2e} (a ≤ 1e3), {:.2e} (a = 1e5), {:.2e} (a = 1e7)",
            worst[0], worst[1], worst[2]
        );
        assert!(
            worst[0] < 1e-12 && worst[1] < 1e-10 && worst[2] < 1e-8,
            "{worst:?}"
        );
    }

    /// I_x(a, ½) from the continued fraction with the switch of docs/std-math.md §3.3.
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
        // (docs/std-math.md §3.2), both independent of the continued fraction.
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
