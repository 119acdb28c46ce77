//! Importance sampling of the three distributions (docs/std-math.md §5):
//! * NDF sampling, pdf p(m) = D(m)·m_z, by inverting the radial slope CDF in the stable
//!   log1p/expm1 form (isotropic and anisotropic alike: the slope-space ellipse is sampled, not
//!   the paper's φ/θ formulas, whose anisotropic version bbm gets wrong);
//! * visible-normal (VNDF) sampling, pdf D_v(m) = G1(v, m)·max(0, v·m)·D(m)/v_z:
//!   GGX by Heitz 2018, Beckmann by exact inversion of the visible-slope CDF (Heitz–d'Eon 2014)
//!   with safeguarded Newton steps, STD by the exact Gamma mixture of Beckmann with rejection
//!   (§5.3);
//! * the pdf of the reflected direction o = 2(i·m)m − i, p(m)/(4|i·m|).
//!
//! Owns: the samplers and their pdfs. Must not touch: the models, I/O. Random numbers come from
//! the caller's `rand::Rng`, so every stream is reproducible from its seed.

use super::ndf::{Beckmann, Distribution, Ggx, Std};
use super::special::{SQRT_PI, erf, erfc};
use super::vec3::Vec3;
use rand::{Rng, RngExt};
use std::f64::consts::PI;

/// A uniform variate in the open interval (0, 1): 53 random bits, offset by half a step, so
/// that logarithms and inverse CDFs never meet 0 or 1.
#[inline]
fn uniform_open<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    ((rng.random::<u64>() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal variate (Box–Muller, one of the pair).
#[inline]
fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = uniform_open(rng);
    let u2 = uniform_open(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// ln τ for τ ~ Gamma(shape, 1), shape > 0. Marsaglia–Tsang for shape ≥ 1; below 1 the boost
/// Gamma(a) = Gamma(a+1)·U^(1/a), kept in log space because U^(1/a) underflows for tiny a (the
/// STD VNDF sampler meets shape γ − 3/2 → 0⁺).
pub(crate) fn ln_gamma_variate<R: Rng + ?Sized>(shape: f64, rng: &mut R) -> f64 {
    if shape < 1.0 {
        return ln_gamma_variate(shape + 1.0, rng) + uniform_open(rng).ln() / shape;
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = normal(rng);
        let v = 1.0 + c * x;
        if v <= 0.0 {
            continue;
        }
        let v3 = v * v * v;
        let u = uniform_open(rng);
        if u.ln() < 0.5 * x * x + d - d * v3 + d * v3.ln() {
            return d.ln() + v3.ln();
        }
    }
}

/// The microfacet normal with unit-roughness slopes scaled by (σx, σy):
/// m = normalize(−σx p, −σy q, 1/s) — the extra 1/s is the STD mixture's roughness factor,
/// kept on the z side so that a huge s cannot overflow.
#[inline]
fn normal_from_slopes(sx: f64, sy: f64, p: f64, q: f64, inv_s: f64) -> Vec3 {
    Vec3::new(-sx * p, -sy * q, inv_s).normalize()
}

/// NDF sampling from the squared unit-roughness slope radius r² and the angle ψ = 2πu1.
#[inline]
fn ndf_from_r2(sx: f64, sy: f64, r2: f64, u1: f64) -> Vec3 {
    let r = r2.sqrt();
    let (s, c) = (2.0 * PI * u1).sin_cos();
    normal_from_slopes(sx, sy, r * c, r * s, 1.0)
}

/// The unit-roughness Beckmann visible-slope sample in the view's own frame: x̃ from the
/// density ∝ (μ − x̃)⁺ e^(−x̃²)/√π by inverting its CDF
/// F(x) = μ·erfc(−x)/2 + e^(−x²)/(2√π) (monotone on (−∞, μ)) with safeguarded Newton steps,
/// and ỹ ~ N(0, ½). μ = z ∈ (0, ∞].
fn beckmann_visible_slopes<R: Rng + ?Sized>(mu: f64, rng: &mut R) -> (f64, f64) {
    let y = normal(rng) * std::f64::consts::FRAC_1_SQRT_2;
    if mu == f64::INFINITY {
        // Normal incidence: the visible distribution is the NDF itself.
        return (normal(rng) * std::f64::consts::FRAC_1_SQRT_2, y);
    }
    let cdf = |x: f64| 0.5 * mu * erfc(-x) + (-x * x).exp() / (2.0 * SQRT_PI);
    let target = uniform_open(rng) * cdf(mu);
    // Bracket: hi = μ (F(μ) is the total), capped at 8 where 1 − F/F(μ) < e^(−64); lo doubles
    // downwards until F(lo) ≤ target (a handful of steps, since target ≥ 2⁻⁵⁴·F(μ)).
    let mut hi = mu.min(8.0);
    if cdf(hi) <= target {
        return (hi, y);
    }
    let mut lo = -1.0;
    for _ in 0..64 {
        if cdf(lo) <= target {
            break;
        }
        hi = lo;
        lo *= 2.0;
    }
    let mut x = if lo < 0.0 && hi > 0.0 {
        0.0
    } else {
        0.5 * (lo + hi)
    };
    for _ in 0..100 {
        let fx = cdf(x) - target;
        if fx > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let dfx = (mu - x) * (-x * x).exp() / SQRT_PI;
        let mut next = x - fx / dfx;
        // Newton leaves the bracket (or F' = 0): bisect instead.
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        let done = (next - x).abs() <= 1e-14 * (1.0 + x.abs());
        x = next;
        if done {
            break;
        }
    }
    (x, y)
}

/// The view's stretched frame: μ = z and the unit azimuth of (σx v_x, σy v_y), and that
/// vector's length A_v.
#[inline]
fn stretched_view(sx: f64, sy: f64, v: Vec3) -> (f64, f64, f64) {
    let a = sx * v.x;
    let b = sy * v.y;
    let len = (a * a + b * b).sqrt();
    if len == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / len, b / len, len)
    }
}

/// Beckmann VNDF sample for roughness (σx·s, σy·s), with inv_s = 1/s (s = 1 for plain
/// Beckmann). Requires v_z > 0.
fn beckmann_vndf<R: Rng + ?Sized>(sx: f64, sy: f64, inv_s: f64, v: Vec3, rng: &mut R) -> Vec3 {
    let (cp, sp, a_v) = stretched_view(sx, sy, v);
    let mu = if a_v == 0.0 {
        f64::INFINITY
    } else {
        v.z * inv_s / a_v
    };
    let (xt, yt) = beckmann_visible_slopes(mu, rng);
    let p = cp * xt - sp * yt;
    let q = sp * xt + cp * yt;
    normal_from_slopes(sx, sy, p, q, inv_s)
}

/// The pdf of the mirror direction o = 2(i·m)m − i, given the pdf `pdf_m` of m:
/// pdf_m / (4|i·m|) (the Jacobian of the reflection map).
#[inline]
pub fn pdf_reflected(pdf_m: f64, i: Vec3, m: Vec3) -> f64 {
    let im = i.dot(m).abs();
    if im == 0.0 { 0.0 } else { pdf_m / (4.0 * im) }
}

macro_rules! common_pdfs {
    () => {
        /// The pdf of [`Self::sample_ndf`] w.r.t. solid angle: D(m)·m_z.
        #[inline]
        pub fn pdf_ndf(&self, m: Vec3) -> f64 {
            self.d(m) * m.z.max(0.0)
        }

        /// The visible-normal pdf G1(v, m)·max(0, v·m)·D(m)/v_z of [`Self::sample_visible`]
        /// (0 for v at or below the horizon).
        #[inline]
        pub fn pdf_visible(&self, v: Vec3, m: Vec3) -> f64 {
            let vm = v.dot(m);
            if v.z <= 0.0 || vm <= 0.0 {
                return 0.0;
            }
            self.g1(v, m) * vm * self.d(m) / v.z
        }
    };
}

impl Std {
    common_pdfs!();

    /// A normal with pdf D(m)·m_z from two uniforms in [0, 1):
    /// r² = c·expm1(−log1p(−u2)/c) (the naive (1−u)^(1/(1−γ)) − 1 loses log10 γ digits),
    /// (p, q) = (σx r cos 2πu1, σy r sin 2πu1), m = normalize(−p, −q, 1). Beckmann's sampler
    /// above [`super::STD_BECKMANN_ABOVE`], as D is.
    pub fn sample_ndf(&self, u1: f64, u2: f64) -> Vec3 {
        if let Some(b) = self.beckmann_path() {
            return b.sample_ndf(u1, u2);
        }
        let c = self.gamma() - 1.0;
        let r2 = c * (-(-u2).ln_1p() / c).exp_m1();
        ndf_from_r2(self.sigma_x(), self.sigma_y(), r2, u1)
    }

    /// A visible normal for the view v (v_z > 0), exactly distributed as
    /// G1·max(0, v·m)·D/v_z: Gamma(γ−1) or Gamma(γ−3/2) mixing variable τ chosen with weights
    /// (v_z, A_v·g(γ)), accepted with probability σ_B(τ)/bound(τ) (≥ 0.767), then a Beckmann
    /// VNDF sample with roughness σ·√(c/τ) (docs/std-math.md §5.3). Uses an unbounded but
    /// small (≈ 1.3 trials on average) number of random variates.
    ///
    /// For 1 < γ ≤ 3/2 (G1 = 0 off normal incidence) the visible distribution does not exist;
    /// the sampler then returns its limit as γ → 3/2⁺ (all mass on the horizon, τ → 0), and
    /// the NDF sample at normal incidence, where Λ = 0. Above [`super::STD_BECKMANN_ABOVE`],
    /// Beckmann's exact VNDF sampler, as D and Λ are Beckmann's there.
    pub fn sample_visible<R: Rng + ?Sized>(&self, v: Vec3, rng: &mut R) -> Vec3 {
        if let Some(b) = self.beckmann_path() {
            return b.sample_visible(v, rng);
        }
        let (sx, sy) = (self.sigma_x(), self.sigma_y());
        let c = self.gamma() - 1.0;
        let ln_c = c.ln();
        let (_, _, a_v) = stretched_view(sx, sy, v);
        if self.gamma() <= 1.5 {
            if a_v == 0.0 {
                return self.sample_ndf(uniform_open(rng), uniform_open(rng));
            }
            return beckmann_vndf(sx, sy, 0.0, v, rng);
        }
        let w1 = v.z;
        let w2 = a_v * self.g_const();
        let p2 = w2 / (w1 + w2);
        loop {
            let shape = if uniform_open(rng) < p2 {
                self.gamma() - 1.5
            } else {
                c
            };
            let ln_tau = ln_gamma_variate(shape, rng);
            // 1/s = √(τ/c); τ may underflow in linear space for shape → 0⁺, so via logs.
            let inv_s = (0.5 * (ln_tau - ln_c)).exp();
            // Acceptance σ_B/bound with both divided by s (no overflow when s is huge):
            // σ_B/s = v_z/s·(1+erf a)/2 + A_v e^(−a²)/(2√π), bound/s = v_z/s + A_v/(2√π),
            // a = v_z/(A_v s) is the Beckmann z of this roughness.
            let accept = if a_v == 0.0 {
                true // normal incidence: σ_B = bound = v_z
            } else {
                let a = v.z * inv_s / a_v;
                let sb =
                    v.z * inv_s * 0.5 * (1.0 + erf(a)) + a_v * (-a * a).exp() / (2.0 * SQRT_PI);
                let bound = v.z * inv_s + a_v / (2.0 * SQRT_PI);
                uniform_open(rng) * bound < sb
            };
            if accept {
                return beckmann_vndf(sx, sy, inv_s, v, rng);
            }
        }
    }
}

impl Ggx {
    common_pdfs!();

    /// A normal with pdf D(m)·m_z: r² = u2/(1−u2) (STD at c = 1).
    pub fn sample_ndf(&self, u1: f64, u2: f64) -> Vec3 {
        ndf_from_r2(self.alpha_x(), self.alpha_y(), u2 / (1.0 - u2), u1)
    }

    /// Heitz 2018, "Sampling the GGX distribution of visible normals", from two uniforms in
    /// [0, 1): a point on the projected hemisphere of the stretched view, warped to the
    /// visible half-disk. v_z > 0.
    pub fn sample_visible_uv(&self, v: Vec3, u1: f64, u2: f64) -> Vec3 {
        let (ax, ay) = (self.alpha_x(), self.alpha_y());
        let vh = Vec3::new(ax * v.x, ay * v.y, v.z).normalize();
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) * (1.0 / lensq.sqrt())
        } else {
            Vec3::new(1.0, 0.0, 0.0)
        };
        let t2 = vh.cross(t1);
        let r = u1.sqrt();
        let (sphi, cphi) = (2.0 * PI * u2).sin_cos();
        let p1 = r * cphi;
        let mut p2 = r * sphi;
        let s = 0.5 * (1.0 + vh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(ax * nh.x, ay * nh.y, nh.z.max(0.0)).normalize()
    }

    /// [`Self::sample_visible_uv`] with uniforms from `rng`.
    pub fn sample_visible<R: Rng + ?Sized>(&self, v: Vec3, rng: &mut R) -> Vec3 {
        let u1 = rng.random::<f64>();
        let u2 = rng.random::<f64>();
        self.sample_visible_uv(v, u1, u2)
    }
}

impl Beckmann {
    common_pdfs!();

    /// A normal with pdf D(m)·m_z: r² = −log1p(−u2).
    pub fn sample_ndf(&self, u1: f64, u2: f64) -> Vec3 {
        ndf_from_r2(self.alpha_x(), self.alpha_y(), -(-u2).ln_1p(), u1)
    }

    /// An exact visible-normal sample (Heitz–d'Eon 2014: stretch, invert the visible-slope CDF
    /// by Newton, unstretch). v_z > 0.
    pub fn sample_visible<R: Rng + ?Sized>(&self, v: Vec3, rng: &mut R) -> Vec3 {
        beckmann_vndf(self.alpha_x(), self.alpha_y(), 1.0, v, rng)
    }
}

impl Distribution {
    /// A normal with pdf D(m)·m_z from two uniforms in [0, 1).
    pub fn sample_ndf(&self, u1: f64, u2: f64) -> Vec3 {
        match self {
            Distribution::Std(d) => d.sample_ndf(u1, u2),
            Distribution::Ggx(d) => d.sample_ndf(u1, u2),
            Distribution::Beckmann(d) => d.sample_ndf(u1, u2),
        }
    }

    /// D(m)·m_z.
    pub fn pdf_ndf(&self, m: Vec3) -> f64 {
        match self {
            Distribution::Std(d) => d.pdf_ndf(m),
            Distribution::Ggx(d) => d.pdf_ndf(m),
            Distribution::Beckmann(d) => d.pdf_ndf(m),
        }
    }

    /// A visible normal for the view v (v_z > 0).
    pub fn sample_visible<R: Rng + ?Sized>(&self, v: Vec3, rng: &mut R) -> Vec3 {
        match self {
            Distribution::Std(d) => d.sample_visible(v, rng),
            Distribution::Ggx(d) => d.sample_visible(v, rng),
            Distribution::Beckmann(d) => d.sample_visible(v, rng),
        }
    }

    /// G1(v, m)·max(0, v·m)·D(m)/v_z.
    pub fn pdf_visible(&self, v: Vec3, m: Vec3) -> f64 {
        match self {
            Distribution::Std(d) => d.pdf_visible(v, m),
            Distribution::Ggx(d) => d.pdf_visible(v, m),
            Distribution::Beckmann(d) => d.pdf_visible(v, m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn gamma_variates_have_the_right_mean_and_variance() {
        // Gamma(k, 1): mean k, variance k. 2e5 samples: standard error of the mean √(k/n).
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        for k in [0.05, 0.55, 1.0, 3.5, 1e4] {
            let n = 200_000;
            let (mut s, mut s2) = (0.0, 0.0);
            for _ in 0..n {
                let t = ln_gamma_variate(k, &mut rng).exp();
                s += t;
                s2 += t * t;
            }
            let mean = s / f64::from(n);
            let var = s2 / f64::from(n) - mean * mean;
            let se = (k / f64::from(n)).sqrt();
            assert!((mean - k).abs() < 5.0 * se, "k={k}: mean {mean}");
            assert!((var / k - 1.0).abs() < 0.05, "k={k}: var {var}");
        }
    }

    #[test]
    fn std_above_the_limit_samples_as_beckmann() {
        // the same random stream gives Beckmann's samples and pdfs, bit for bit
        for gamma in [1e8, 1e15, 1e300] {
            let s = Std::isotropic(0.2, gamma).unwrap();
            let b = Beckmann::isotropic(0.2).unwrap();
            let mut rs = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
            let mut rb = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
            for theta in [0.0, 30.0, 80.0, 89.9] {
                let v = Vec3::from_spherical_deg(theta, 10.0);
                for _ in 0..50 {
                    let (ms, mb) = (s.sample_visible(v, &mut rs), b.sample_visible(v, &mut rb));
                    assert_eq!((ms.x, ms.y, ms.z), (mb.x, mb.y, mb.z), "γ {gamma:e}");
                    assert_eq!(s.pdf_visible(v, ms), b.pdf_visible(v, mb));
                    let m = s.sample_ndf(0.3, 0.7);
                    assert_eq!(m, b.sample_ndf(0.3, 0.7));
                    assert_eq!(s.pdf_ndf(m), b.pdf_ndf(m));
                }
            }
        }
    }

    #[test]
    fn samples_are_unit_and_finite_at_the_domain_edges() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        for gamma in [1.5 + 1e-9, 1.55, 2.0, 50.0, 1e7] {
            let d = Std::new(0.005, 1.0, gamma).unwrap();
            for theta in [0.0, 45.0, 89.99] {
                let v = Vec3::from_spherical_deg(theta, 30.0);
                for _ in 0..200 {
                    let m = d.sample_visible(v, &mut rng);
                    assert!(m.is_finite() && (m.length() - 1.0).abs() < 1e-12 && m.z >= 0.0);
                    assert!(d.pdf_visible(v, m).is_finite());
                    let u1 = rng.random::<f64>();
                    let u2 = rng.random::<f64>();
                    let m = d.sample_ndf(u1, u2);
                    assert!(m.is_finite() && m.z >= 0.0, "{m:?}");
                    assert!(d.pdf_ndf(m).is_finite());
                }
            }
        }
    }
}
