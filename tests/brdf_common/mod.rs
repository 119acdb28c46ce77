//! Test-only numerics shared by the brdf integration tests: Gauss–Legendre rules computed here
//! (Newton on the Legendre recurrence, independent of the crate), and the Mitsuba-style χ²
//! goodness-of-fit harness for the samplers.
#![allow(dead_code)]

use facetfit::brdf::Vec3;
use facetfit::brdf::special::chi2_sf;

/// Gauss–Legendre nodes and weights on [−1, 1].
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    let nf = n as f64;
    for i in 0..n {
        // Initial guess (Tricomi), then Newton on P_n.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            dp = nf * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// ∫_a^b f by n-point Gauss–Legendre.
pub fn gl_integrate(rule: &[(f64, f64)], a: f64, b: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    let h = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    rule.iter().map(|&(x, w)| w * f(mid + h * x)).sum::<f64>() * h
}

/// The bin layout of the χ² tests: n_w bins in w = (2/π)·atan(tan θ / s0) ∈ [0, 1) (which
/// spreads a lobe of width s0 over the bins, and maps θ → 90° to w → 1), times n_phi bins in φ.
pub struct Bins {
    pub n_w: usize,
    pub n_phi: usize,
    pub s0: f64,
}

impl Bins {
    fn theta(&self, w: f64) -> f64 {
        (self.s0 * (0.5 * std::f64::consts::PI * w).tan()).atan()
    }

    /// dθ/dw.
    fn dtheta_dw(&self, w: f64) -> f64 {
        let t = (0.5 * std::f64::consts::PI * w).tan();
        0.5 * std::f64::consts::PI * self.s0 * (1.0 + t * t) / (1.0 + self.s0 * self.s0 * t * t)
    }

    /// The bin of a direction in the upper hemisphere, or None below it.
    pub fn index(&self, d: Vec3) -> Option<usize> {
        if d.z <= 0.0 {
            return None;
        }
        let theta = d.theta();
        let w = (theta.tan() / self.s0).atan() * std::f64::consts::FRAC_2_PI;
        let iw = ((w * self.n_w as f64) as usize).min(self.n_w - 1);
        let mut phi = d.phi();
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        let ip =
            ((phi / (2.0 * std::f64::consts::PI) * self.n_phi as f64) as usize).min(self.n_phi - 1);
        Some(iw * self.n_phi + ip)
    }

    /// Expected probability of every bin: ∫∫ pdf(θ, φ) sin θ dθ dφ by Gauss–Legendre in (w, φ).
    /// The last w bins touch θ = 90°, where a visible-normal pdf for γ < 2 has the integrable
    /// singularity (cos θ)^(2γ−4) (docs/std-math.md §7.4): there w = 1 − δ with δ = δ0·y^k
    /// maps it to a smooth integrand in y (k = 2/(2γ−3) makes the power y^1).
    pub fn expected(&self, pdf: &dyn Fn(Vec3) -> f64, singular_gamma: Option<f64>) -> Vec<f64> {
        let rule = gauss_legendre(24);
        let rule_edge = gauss_legendre(96);
        let mut out = vec![0.0; self.n_w * self.n_phi];
        let dw = 1.0 / self.n_w as f64;
        let dphi = 2.0 * std::f64::consts::PI / self.n_phi as f64;
        for iw in 0..self.n_w {
            let (w0, w1) = (iw as f64 * dw, (iw + 1) as f64 * dw);
            let edge = iw == self.n_w - 1;
            for ip in 0..self.n_phi {
                let (p0, p1) = (ip as f64 * dphi, (ip + 1) as f64 * dphi);
                let inner = |w: f64| {
                    let theta = self.theta(w);
                    let jac = theta.sin() * self.dtheta_dw(w);
                    gl_integrate(&rule, p0, p1, |phi| pdf(Vec3::from_spherical(theta, phi))) * jac
                };
                // In the last bin, parametrise by δ = 1 − w itself: the direction is built
                // from the elevation β = atan(tan(πδ/2)/s0) above the horizon, because for
                // γ → 3/2 a sizeable mass lies within δ < 1e-16, where 1 − δ rounds to 1.
                let inner_delta = |delta: f64| {
                    let t = (0.5 * std::f64::consts::PI * delta).tan();
                    let beta = (t / self.s0).atan();
                    let dbeta = 0.5 * std::f64::consts::PI * (1.0 + t * t)
                        / (self.s0 * (1.0 + t * t / (self.s0 * self.s0)));
                    let (sb, cb) = beta.sin_cos();
                    let jac = cb * dbeta; // sin θ dθ/dδ
                    gl_integrate(&rule, p0, p1, |phi| {
                        let (sp, cp) = phi.sin_cos();
                        pdf(Vec3::new(cb * cp, cb * sp, sb))
                    }) * jac
                };
                out[iw * self.n_phi + ip] = match (edge, singular_gamma) {
                    (true, g) => {
                        let k = match g {
                            Some(g) if g < 2.0 => 2.0 / (2.0 * g - 3.0),
                            _ => 1.0,
                        };
                        let d0 = w1 - w0;
                        gl_integrate(&rule_edge, 0.0, 1.0, |y| {
                            let delta = d0 * y.powf(k);
                            inner_delta(delta) * d0 * k * y.powf(k - 1.0)
                        })
                    }
                    _ => gl_integrate(&rule, w0, w1, inner),
                };
            }
        }
        out
    }
}

/// Result of one χ² test.
pub struct Chi2 {
    pub chi2: f64,
    pub dof: usize,
    pub p: f64,
    pub total_expected: f64,
}

/// Pearson's χ² of observed counts against expected probabilities (times n), Mitsuba style:
/// bins are sorted by expected count and those below 5 are pooled until the pool reaches 5.
/// `extra` is one more (observed, expected) cell, e.g. "below the horizon".
pub fn chi2_test(observed: &[u64], expected_p: &[f64], n: u64, extra: Option<(u64, f64)>) -> Chi2 {
    let nf = n as f64;
    let mut cells: Vec<(f64, f64)> = observed
        .iter()
        .zip(expected_p)
        .map(|(&o, &e)| (o as f64, e * nf))
        .collect();
    if let Some((o, e)) = extra {
        cells.push((o as f64, e * nf));
    }
    let total_expected = cells.iter().map(|c| c.1).sum::<f64>() / nf;
    cells.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (mut chi2, mut k) = (0.0, 0usize);
    let (mut po, mut pe) = (0.0, 0.0);
    for &(o, e) in &cells {
        if e < 5.0 || pe > 0.0 && pe < 5.0 {
            po += o;
            pe += e;
            if pe >= 5.0 {
                chi2 += (po - pe) * (po - pe) / pe;
                k += 1;
                po = 0.0;
                pe = 0.0;
            }
            continue;
        }
        chi2 += (o - e) * (o - e) / e;
        k += 1;
    }
    if pe > 0.0 {
        // A last pool below 5: fold it into the statistic as one more cell (tiny mass).
        chi2 += (po - pe) * (po - pe) / pe.max(1e-300);
        k += 1;
    }
    let dof = k.saturating_sub(1);
    Chi2 {
        chi2,
        dof,
        p: chi2_sf(chi2, dof as f64),
        total_expected,
    }
}
