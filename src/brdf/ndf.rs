//! The three microfacet normal distributions — STD (σx, σy, γ), GGX and Beckmann — with their
//! Smith Λ and G1, exactly as docs/std-math.md §2.2, §3.3 and §4 write them, and the enum
//! [`Distribution`] over them. Sampling lives in `sample.rs`.
//!
//! Owns: D(m), Λ(v), G1(v, m) and the per-parameter constants. Must not touch: Fresnel, the
//! models, I/O.
//!
//! All directions are unit vectors in the local frame (n = (0, 0, 1)). The projected-roughness
//! variable of every shape-invariant distribution is z = v_z / √(σx² v_x² + σy² v_y²).

use super::BrdfError;
use super::special::{SQRT_PI, beta_cf, erfc, gamma_half_ratio};
use super::vec3::Vec3;
use std::f64::consts::PI;

/// Below this m_z the direct D formulas would form m_z⁴ → 0 (underflow) against an exponential
/// → 0, i.e. 0·∞; such normals are evaluated in log space instead.
const MZ_LOG_PATH: f64 = 1e-60;

fn check_roughness(name: &'static str, v: f64) -> Result<(), BrdfError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(BrdfError::OutOfRange {
            name: name.to_string(),
            value: v,
            range: "(0, ∞) (finite)",
        })
    }
}

/// The roughness (αx, αy) every distribution here shares, with the reciprocals their formulas
/// use: one type, so that one place validates it and forms the quadratic form and z.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Roughness {
    ax: f64,
    ay: f64,
    inv_ax2: f64,
    inv_ay2: f64,
    /// 1/(π αx αy), the normalisation of every D here.
    inv_norm: f64,
}

impl Roughness {
    fn new(ax: f64, ay: f64) -> Result<Self, BrdfError> {
        check_roughness("sigma_x", ax)?;
        check_roughness("sigma_y", ay)?;
        Ok(Roughness {
            ax,
            ay,
            inv_ax2: 1.0 / (ax * ax),
            inv_ay2: 1.0 / (ay * ay),
            inv_norm: 1.0 / (PI * ax * ay),
        })
    }

    /// m_x²/αx² + m_y²/αy² (times 1/m_z², this is e(m) of docs/std-math.md §2.1).
    #[inline]
    fn slope2(&self, m: Vec3) -> f64 {
        m.x * m.x * self.inv_ax2 + m.y * m.y * self.inv_ay2
    }

    /// z = v_z / √(αx² v_x² + αy² v_y²).
    #[inline]
    fn z(&self, v: Vec3) -> f64 {
        z_of(self.ax, self.ay, v)
    }
}

/// σx² v_x² + σy² v_y²: the squared projected roughness times sin²θ_v.
#[inline]
fn proj_rough2(sx: f64, sy: f64, v: Vec3) -> f64 {
    let a = sx * v.x;
    let b = sy * v.y;
    a * a + b * b
}

/// z = v_z / √(σx² v_x² + σy² v_y²), +∞ at normal incidence, for v_z > 0.
#[inline]
fn z_of(sx: f64, sy: f64, v: Vec3) -> f64 {
    let a2 = proj_rough2(sx, sy, v);
    if a2 == 0.0 {
        f64::INFINITY
    } else {
        v.z / a2.sqrt()
    }
}

/// Smith's G1 from Λ with the two visibility indicators χ⁺(v·m) χ⁺(v·n) (paper Eq. 7).
#[inline]
fn g1_from(v: Vec3, m: Vec3, lambda: f64) -> f64 {
    if v.z <= 0.0 || v.dot(m) <= 0.0 {
        0.0
    } else {
        1.0 / (1.0 + lambda)
    }
}

/// Above this γ, STD is evaluated by the Beckmann code path ([`Std::beckmann_path`]): D, Λ, G1
/// and the samplers. Its own formulas hold to γ = 1e7 (G1 to 1.4e-10) but lose digits beyond
/// about 1e10 (at γ = 1e18 Λ comes out 0.0053 where the true value is 2.3e-18), while Beckmann
/// is within |ΔG1| ≲ 0.15/γ of STD there, below 1.5e-8. The `fast` preset snaps the same γ to
/// Beckmann (t = 1/γ < 1e-7), so no fit changes (docs/std-math.md §4).
pub const STD_BECKMANN_ABOVE: f64 = 1e7;

/// The STD distribution (Student's t-distribution of slopes, Ribardière et al. 2017) with
/// roughness (σx, σy) and shape γ > 3/2, with its per-γ constants precomputed so that Λ costs
/// one log1p, one exp, two square roots and one continued fraction. For γ above
/// [`STD_BECKMANN_ABOVE`] it evaluates as Beckmann.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Std {
    r: Roughness,
    gamma: f64,
    /// γ > [`STD_BECKMANN_ABOVE`]: D, Λ and the samplers are Beckmann's.
    beckmann: bool,
    /// c = a = γ − 1.
    c: f64,
    inv_c: f64,
    /// K = Γ(γ−½)/(√π Γ(γ)) = 1/(a·B(a, ½)).
    k: f64,
    /// g(γ) = √c Γ(γ−3/2)/(2√π Γ(γ−1)).
    g: f64,
    /// Continued-fraction switch point (a+1)/(a+½+2).
    hsw: f64,
}

impl Std {
    /// An STD distribution with any finite γ > 1 (the fitter searches γ towards ∞ and the
    /// stress test covers γ = 1e7). D is normalisable for every γ > 1, but Smith's Λ is finite
    /// only for γ > 3/2 (docs/std-math.md §2.1): for 1 < γ ≤ 3/2, Λ = +∞ and G1 = 0 except at
    /// normal incidence, so the models ([`crate::brdf::ModelParams::to_model`]) require
    /// γ > 3/2; the user-facing range γ ≤ 50 is
    /// [`crate::brdf::ModelParams::check_user_range`]. The Beckmann limit γ = ∞ is
    /// [`Beckmann`]; a finite γ above [`STD_BECKMANN_ABOVE`] evaluates as Beckmann too, so
    /// that G1 stays within 0.15/γ of Beckmann's for every finite γ accepted here.
    pub fn new(sigma_x: f64, sigma_y: f64, gamma: f64) -> Result<Self, BrdfError> {
        let r = Roughness::new(sigma_x, sigma_y)?;
        if !(gamma.is_finite() && gamma > 1.0) {
            return Err(BrdfError::OutOfRange {
                name: "gamma".to_string(),
                value: gamma,
                range: "(1, ∞) (finite; use Beckmann for γ = ∞)",
            });
        }
        let c = gamma - 1.0;
        Ok(Std {
            r,
            gamma,
            beckmann: gamma > STD_BECKMANN_ABOVE,
            c,
            inv_c: 1.0 / c,
            k: gamma_half_ratio(gamma) / SQRT_PI,
            // g(γ) has a pole at γ = 3/2 (Γ(γ−3/2)); at and below it Λ is infinite.
            g: if gamma > 1.5 {
                c.sqrt() * gamma_half_ratio(c) / (2.0 * SQRT_PI)
            } else {
                f64::INFINITY
            },
            hsw: (c + 1.0) / (c + 2.5),
        })
    }

    /// The isotropic STD distribution σx = σy = σ.
    pub fn isotropic(sigma: f64, gamma: f64) -> Result<Self, BrdfError> {
        Self::new(sigma, sigma, gamma)
    }

    /// σx.
    pub fn sigma_x(&self) -> f64 {
        self.r.ax
    }
    /// σy.
    pub fn sigma_y(&self) -> f64 {
        self.r.ay
    }
    /// γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    /// The Beckmann distribution of the same roughness when γ > [`STD_BECKMANN_ABOVE`], the
    /// path this distribution is evaluated by; `None` otherwise.
    pub fn beckmann_path(&self) -> Option<Beckmann> {
        self.beckmann.then_some(Beckmann { r: self.r })
    }
    /// g(γ) = √(γ−1) Γ(γ−3/2)/(2√π Γ(γ−1)): the grazing slope of Λ (Λ ≈ g/z − ½ as z → 0)
    /// and the weight of the VNDF sampler's second proposal.
    pub fn g_const(&self) -> f64 {
        self.g
    }

    /// The NDF D(m) = (1 + e/c)^(−γ) / (π σx σy m_z⁴), e = (m_x²/σx² + m_y²/σy²)/m_z².
    pub fn d(&self, m: Vec3) -> f64 {
        if let Some(b) = self.beckmann_path() {
            return b.d(m);
        }
        // Lower hemisphere: no microfacet points there.
        if m.z <= 0.0 {
            return 0.0;
        }
        let s2 = self.r.slope2(m);
        let mz2 = m.z * m.z;
        if m.z >= MZ_LOG_PATH {
            // log1p form: accurate at very large γ where pow(1+e/c) − … would lose digits.
            let e = s2 / mz2;
            (-self.gamma * (e * self.inv_c).ln_1p()).exp() * self.r.inv_norm / (mz2 * mz2)
        } else {
            // Grazing normal: m_z⁴ underflows, so use ln D = ln(1/πσxσy) − 4 ln m_z − γ ln(1+E)
            // with E = s2/(c m_z²) ≫ 1 and ln(1+E) = ln E + log1p(1/E). For γ < 2 the true D
            // diverges like m_z^(2γ−4) (integrably); it saturates at f64::MAX only when it
            // exceeds the double range (γ within ~1e-3 of 3/2 and m_z < 1e-300).
            let lmz = m.z.ln();
            let ln_e = (s2 * self.inv_c).ln() - 2.0 * lmz;
            let ln_1pe = ln_e + (-ln_e).exp().ln_1p();
            let ln_d = self.r.inv_norm.ln() - 4.0 * lmz - self.gamma * ln_1pe;
            ln_d.exp().min(f64::MAX)
        }
    }

    /// z = v_z / √(σx² v_x² + σy² v_y²), +∞ at normal incidence. For v_z > 0.
    #[inline]
    pub fn z(&self, v: Vec3) -> f64 {
        self.r.z(v)
    }

    /// Smith's Λ(v); +∞ for v at or below the horizon (complete masking).
    #[inline]
    pub fn lambda(&self, v: Vec3) -> f64 {
        if v.z <= 0.0 {
            return f64::INFINITY;
        }
        self.lambda_from_z(self.z(v))
    }

    /// Smith's Λ as a function of z alone (docs/std-math.md §3.3):
    /// Λ = g·x^(γ−3/2)/z − ½·I_x(γ−1, ½), x = c/(c+z²), with I_x from the continued fraction on
    /// whichever side of the switch point converges. Valid for z ∈ (0, ∞]; a fitter that caches
    /// z per direction calls this directly. Beckmann's Λ above [`STD_BECKMANN_ABOVE`].
    pub fn lambda_from_z(&self, z: f64) -> f64 {
        if let Some(b) = self.beckmann_path() {
            return b.lambda_from_z(z);
        }
        // z ≤ 0 (or NaN) is at/below the horizon: complete masking.
        if z.is_nan() || z <= 0.0 {
            return f64::INFINITY;
        }
        let z2 = z * z;
        // Normal incidence (z = ∞), or z so large that z² overflows: Λ ≈ K c^γ z^(2−2γ)/… has
        // underflowed below 1e-150 and the formula below would form ∞/∞.
        if !z2.is_finite() {
            return 0.0;
        }
        // γ ≤ 3/2: the mean slope is infinite, so is Λ for every non-normal view.
        if self.g == f64::INFINITY {
            return f64::INFINITY;
        }
        let a = self.c;
        let den = self.c + z2;
        let x = self.c / den; // x = c/(c+z²)
        let omx = z2 / den; // 1 − x without cancellation
        let l = (z2 * self.inv_c).ln_1p(); // −ln x
        let xa = (-a * l).exp(); // x^(γ−1), never (γ−1)^γ-type overflow
        let t1 = self.g * xa / (z * x.sqrt()); // g·x^(γ−3/2)/z
        let q = if x < self.hsw {
            0.5 * self.k * xa * omx.sqrt() * beta_cf(a, 0.5, x)
        } else {
            // 1/(½B(½,a)) = 2aK; the complement is formed here, where Q is near ½, never in
            // the upper tail (docs/std-math.md §7.5).
            0.5 - a * self.k * xa * omx.sqrt() * beta_cf(0.5, a, omx)
        };
        // The true Λ is > 0; at large z the two terms cancel (amplification ~min(2z², 2γ−2)) and
        // the rounded difference can fall a few ulp of t1 below zero. Λ = 0 is then the correctly
        // rounded value and keeps G1 ≤ 1.
        (t1 - q).max(0.0)
    }

    /// Smith's G1(v, m) = χ⁺(v·m) χ⁺(v·n) / (1 + Λ(v)).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f64 {
        g1_from(v, m, self.lambda(v))
    }
}

/// The GGX (Trowbridge–Reitz) distribution with roughness (αx, αy); STD at γ = 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ggx {
    r: Roughness,
}

impl Ggx {
    /// A GGX distribution; any finite α > 0.
    pub fn new(alpha_x: f64, alpha_y: f64) -> Result<Self, BrdfError> {
        Ok(Ggx {
            r: Roughness::new(alpha_x, alpha_y)?,
        })
    }

    /// The isotropic GGX distribution.
    pub fn isotropic(alpha: f64) -> Result<Self, BrdfError> {
        Self::new(alpha, alpha)
    }

    /// αx.
    pub fn alpha_x(&self) -> f64 {
        self.r.ax
    }
    /// αy.
    pub fn alpha_y(&self) -> f64 {
        self.r.ay
    }

    /// D(m) = 1/(π αx αy m_z⁴ (1+e)²), evaluated as 1/(π αx αy (m_z² + m_x²/αx² + m_y²/αy²)²):
    /// the same value with no m_z⁴ that could underflow at grazing normals.
    #[inline]
    pub fn d(&self, m: Vec3) -> f64 {
        // Lower hemisphere: no microfacet points there.
        if m.z <= 0.0 {
            return 0.0;
        }
        let t = m.z * m.z + self.r.slope2(m);
        self.r.inv_norm / (t * t)
    }

    /// z = v_z / √(αx² v_x² + αy² v_y²).
    #[inline]
    pub fn z(&self, v: Vec3) -> f64 {
        self.r.z(v)
    }

    /// Smith's Λ(v) = (√(1 + 1/z²) − 1)/2, evaluated as ½·w/(√(1+w)+1) with w = 1/z² formed
    /// directly from the components (no cancellation near normal incidence, docs/std-math.md
    /// §4); +∞ at or below the horizon.
    #[inline]
    pub fn lambda(&self, v: Vec3) -> f64 {
        if v.z <= 0.0 {
            return f64::INFINITY;
        }
        let w = proj_rough2(self.r.ax, self.r.ay, v) / (v.z * v.z);
        0.5 * w / ((1.0 + w).sqrt() + 1.0)
    }

    /// Λ as a function of z ∈ (0, ∞].
    #[inline]
    pub fn lambda_from_z(&self, z: f64) -> f64 {
        if z.is_nan() || z <= 0.0 {
            return f64::INFINITY;
        }
        let w = 1.0 / (z * z);
        0.5 * w / ((1.0 + w).sqrt() + 1.0)
    }

    /// Smith's G1(v, m).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f64 {
        g1_from(v, m, self.lambda(v))
    }
}

/// The Beckmann distribution with roughness (αx, αy); STD as γ → ∞, with its own erfc-based
/// code path (never approximated by a large γ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beckmann {
    r: Roughness,
}

impl Beckmann {
    /// A Beckmann distribution; any finite α > 0.
    pub fn new(alpha_x: f64, alpha_y: f64) -> Result<Self, BrdfError> {
        Ok(Beckmann {
            r: Roughness::new(alpha_x, alpha_y)?,
        })
    }

    /// The isotropic Beckmann distribution.
    pub fn isotropic(alpha: f64) -> Result<Self, BrdfError> {
        Self::new(alpha, alpha)
    }

    /// αx.
    pub fn alpha_x(&self) -> f64 {
        self.r.ax
    }
    /// αy.
    pub fn alpha_y(&self) -> f64 {
        self.r.ay
    }

    /// D(m) = exp(−e) / (π αx αy m_z⁴), e = (m_x²/αx² + m_y²/αy²)/m_z².
    #[inline]
    pub fn d(&self, m: Vec3) -> f64 {
        // Lower hemisphere: no microfacet points there.
        if m.z <= 0.0 {
            return 0.0;
        }
        let s2 = self.r.slope2(m);
        let mz2 = m.z * m.z;
        if m.z >= MZ_LOG_PATH {
            (-s2 / mz2).exp() * self.r.inv_norm / (mz2 * mz2)
        } else {
            // m_z⁴ would underflow against exp(−e) → 0 (0·∞): log space, where e = ∞ gives 0.
            (self.r.inv_norm.ln() - s2 / mz2 - 4.0 * m.z.ln()).exp()
        }
    }

    /// z = v_z / √(αx² v_x² + αy² v_y²).
    #[inline]
    pub fn z(&self, v: Vec3) -> f64 {
        self.r.z(v)
    }

    /// Smith's Λ(v); +∞ at or below the horizon.
    #[inline]
    pub fn lambda(&self, v: Vec3) -> f64 {
        if v.z <= 0.0 {
            return f64::INFINITY;
        }
        self.lambda_from_z(self.z(v))
    }

    /// Λ(z) = e^(−z²)/(2√π z) − ½ erfc(z) (erfc, not 1 − erf), z ∈ (0, ∞].
    #[inline]
    pub fn lambda_from_z(&self, z: f64) -> f64 {
        if z.is_nan() || z <= 0.0 {
            return f64::INFINITY;
        }
        // Normal incidence: both terms vanish (and ∞·0 would give NaN).
        if z == f64::INFINITY {
            return 0.0;
        }
        let l = (-z * z).exp() / (2.0 * SQRT_PI * z) - 0.5 * erfc(z);
        // True Λ > 0; the large-z cancellation (~2z²) may round a few ulp below zero.
        l.max(0.0)
    }

    /// Smith's G1(v, m).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f64 {
        g1_from(v, m, self.lambda(v))
    }
}

/// Any of the three distributions, for code that picks one at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// STD (σx, σy, γ).
    Std(Std),
    /// GGX (αx, αy).
    Ggx(Ggx),
    /// Beckmann (αx, αy).
    Beckmann(Beckmann),
}

impl From<Std> for Distribution {
    fn from(d: Std) -> Self {
        Distribution::Std(d)
    }
}
impl From<Ggx> for Distribution {
    fn from(d: Ggx) -> Self {
        Distribution::Ggx(d)
    }
}
impl From<Beckmann> for Distribution {
    fn from(d: Beckmann) -> Self {
        Distribution::Beckmann(d)
    }
}

impl Distribution {
    /// D(m).
    #[inline]
    pub fn d(&self, m: Vec3) -> f64 {
        match self {
            Distribution::Std(d) => d.d(m),
            Distribution::Ggx(d) => d.d(m),
            Distribution::Beckmann(d) => d.d(m),
        }
    }

    /// Smith's Λ(v).
    #[inline]
    pub fn lambda(&self, v: Vec3) -> f64 {
        match self {
            Distribution::Std(d) => d.lambda(v),
            Distribution::Ggx(d) => d.lambda(v),
            Distribution::Beckmann(d) => d.lambda(v),
        }
    }

    /// z = v_z / √(σx² v_x² + σy² v_y²).
    #[inline]
    pub fn z(&self, v: Vec3) -> f64 {
        let (sx, sy) = self.roughness();
        z_of(sx, sy, v)
    }

    /// Λ as a function of z (see [`Distribution::z`]).
    #[inline]
    pub fn lambda_from_z(&self, z: f64) -> f64 {
        match self {
            Distribution::Std(d) => d.lambda_from_z(z),
            Distribution::Ggx(d) => d.lambda_from_z(z),
            Distribution::Beckmann(d) => d.lambda_from_z(z),
        }
    }

    /// Smith's G1(v, m).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f64 {
        g1_from(v, m, self.lambda(v))
    }

    /// The roughness (σx, σy) (α for GGX and Beckmann).
    pub fn roughness(&self) -> (f64, f64) {
        match self {
            Distribution::Std(d) => (d.r.ax, d.r.ay),
            Distribution::Ggx(d) => (d.r.ax, d.r.ay),
            Distribution::Beckmann(d) => (d.r.ax, d.r.ay),
        }
    }

    /// The STD shape γ: Some(γ) for STD, Some(2) for GGX, None (= ∞) for Beckmann.
    pub fn gamma(&self) -> Option<f64> {
        match self {
            Distribution::Std(d) => Some(d.gamma),
            Distribution::Ggx(_) => Some(2.0),
            Distribution::Beckmann(_) => None,
        }
    }
}

#[cfg(test)]
// The golden values are kept with the digits docs/std-math.md §9 prints.
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;

    type Golden = (f64, f64, f64, f64, f64, f64, f64, f64);

    fn rel(a: f64, b: f64) -> f64 {
        if b == 0.0 {
            a.abs()
        } else {
            ((a - b) / b).abs()
        }
    }

    /// docs/std-math.md §9: (σx, σy, γ, φ, θ°, D, Λ, G1), mpmath 40 digits.
    const GOLDEN: [Golden; 14] = [
        (0.3, 0.3, 1.6, 0.0, 0.0, 3.5367765131532299, 0.0, 1.0),
        (
            0.3,
            0.3,
            1.6,
            0.0,
            30.0,
            0.26876908293774161,
            0.13473355073034469,
            0.88126415170889536,
        ),
        (
            0.3,
            0.3,
            1.6,
            0.0,
            60.0,
            0.08887245227094395,
            0.5009576511517336,
            0.66624131549125819,
        ),
        (
            0.3,
            0.3,
            1.6,
            0.0,
            85.0,
            0.23616316018835622,
            4.3528150517670918,
            0.1868175885639606,
        ),
        (
            0.1,
            0.1,
            2.0,
            0.0,
            30.0,
            0.048006015448587532,
            0.00083264004389064321,
            0.99916805266877175,
        ),
        (
            0.1,
            0.1,
            2.0,
            0.0,
            85.0,
            0.0032315192078193701,
            0.25935185461658664,
            0.79405925860525526,
        ),
        (
            0.5,
            0.5,
            5.0,
            0.0,
            60.0,
            0.019894367886486917,
            0.0283203125,
            0.97245963912630579,
        ),
        (
            0.5,
            0.5,
            5.0,
            0.0,
            85.0,
            5.5806677684407561e-7,
            1.3335186615506289,
            0.42853739139823187,
        ),
        (
            0.0904,
            0.0904,
            1.6027,
            0.0,
            30.0,
            0.078801391276605287,
            0.030621989920825922,
            0.97028785508139764,
        ),
        (
            0.0904,
            0.0904,
            1.6027,
            0.0,
            85.0,
            0.054891576283994937,
            1.0962417833000565,
            0.4770442073841917,
        ),
        (
            0.057,
            0.057,
            49.9948,
            0.0,
            0.0,
            97.971648563801369,
            0.0,
            1.0,
        ),
        (
            0.057,
            0.057,
            49.9948,
            0.0,
            85.0,
            3.2269652195994686e-140,
            0.0028049946157375031,
            0.99720285137110596,
        ),
        (
            0.2,
            0.6,
            2.5,
            0.7,
            30.0,
            0.109407296906544,
            0.0025631353027609466,
            0.99744341756393535,
        ),
        (
            0.2,
            0.6,
            2.5,
            0.7,
            85.0,
            0.00065553008444271278,
            1.4065171763632956,
            0.41553827656912463,
        ),
    ];

    #[test]
    fn std_golden_values() {
        let (mut wd, mut wl, mut wg) = (0.0_f64, 0.0_f64, 0.0_f64);
        for &(sx, sy, gamma, phi, theta, d, l, g1) in &GOLDEN {
            let dist = Std::new(sx, sy, gamma).unwrap();
            let v = Vec3::from_spherical(theta.to_radians(), phi);
            wd = wd.max(rel(dist.d(v), d));
            wl = wl.max(rel(dist.lambda(v), l));
            wg = wg.max(rel(dist.g1(v, Vec3::N), g1));
        }
        eprintln!("STD golden: max rel error D {wd:.2e}, Λ {wl:.2e}, G1 {wg:.2e}");
        assert!(
            wd < 1e-12 && wl < 1e-12 && wg < 1e-12,
            "{wd:e} {wl:e} {wg:e}"
        );
    }

    #[test]
    fn beckmann_and_ggx_golden_lambda() {
        let b = Beckmann::isotropic(0.5).unwrap();
        let g = Ggx::isotropic(0.5).unwrap();
        let cases = [
            (30.0, 1.8667760595305078e-8, 0.020416499866533184),
            (60.0, 0.013161894477007794, 0.16143782776614765),
            (85.0, 1.1612889613815325, 2.4009276064288889),
        ];
        let (mut wb, mut wg) = (0.0_f64, 0.0_f64);
        for (theta, lb, lg) in cases {
            let v = Vec3::from_spherical_deg(theta, 0.0);
            wb = wb.max(rel(b.lambda(v), lb));
            wg = wg.max(rel(g.lambda(v), lg));
        }
        eprintln!("Beckmann Λ max rel {wb:.2e}, GGX Λ max rel {wg:.2e}");
        assert!(wb < 1e-12 && wg < 1e-12, "{wb:e} {wg:e}");
    }

    #[test]
    fn constructor_domain() {
        assert!(Std::new(0.3, 0.3, 1.0).is_err());
        // 1 < γ ≤ 3/2: D exists, Λ = ∞ (G1 = 0) except at normal incidence.
        let heavy = Std::new(0.3, 0.3, 1.2).unwrap();
        assert_eq!(
            heavy.lambda(Vec3::from_spherical_deg(10.0, 0.0)),
            f64::INFINITY
        );
        assert_eq!(heavy.lambda(Vec3::N), 0.0);
        assert!(heavy.d(Vec3::from_spherical_deg(10.0, 0.0)) > 0.0);
        assert!(Std::new(0.3, 0.3, f64::INFINITY).is_err());
        assert!(Std::new(0.3, 0.3, f64::NAN).is_err());
        assert!(Std::new(0.0, 0.3, 2.0).is_err());
        assert!(Std::new(0.3, 0.3, 1.5 + 1e-9).is_ok());
        assert!(Std::new(0.3, 0.3, 1e7).is_ok());
        assert!(Ggx::new(-0.1, 0.3).is_err());
        assert!(Beckmann::new(0.3, f64::NAN).is_err());
    }

    /// (θ in degrees, the directions of the γ-limit checks): 0 to 89.9°, denser near grazing.
    fn limit_thetas() -> Vec<f64> {
        let mut t: Vec<f64> = (0..=85).map(f64::from).collect();
        t.extend([85.5, 86.0, 87.0, 88.0, 89.0, 89.5, 89.9]);
        t
    }

    #[test]
    fn std_above_the_limit_evaluates_as_beckmann() {
        // D against the closed form exp(−tan²θ/σ²)/(πσ² cos⁴θ), Λ and G1 against Beckmann's
        // Λ = e^(−z²)/(2√π z) − ½ erfc(z); |ΔG1| must stay within 0.15/γ, and is 0 here.
        for sigma in [0.005, 0.1, 0.3, 1.0] {
            let b = Beckmann::isotropic(sigma).unwrap();
            for gamma in [1e8, 1e10, 1e15, 1e18, 1e100, 1e300, f64::MAX] {
                let s = Std::isotropic(sigma, gamma).unwrap();
                assert!(s.beckmann_path().is_some(), "γ = {gamma:e}");
                for th in limit_thetas() {
                    let v = Vec3::from_spherical_deg(th, 0.0);
                    // tan²θ and cos θ from the components, as D takes them
                    let (t2, cz) = (v.x * v.x / (v.z * v.z), v.z);
                    let d = (-t2 / (sigma * sigma)).exp() / (PI * sigma * sigma * cz.powi(4));
                    // (below 1e-290 the exponential is subnormal: absolute agreement)
                    let ok = rel(s.d(v), d) < 1e-12 || (d < 1e-290 && s.d(v) < 1e-290);
                    assert!(
                        ok,
                        "σ {sigma} γ {gamma:e} θ {th}: D {:e} against {d:e}",
                        s.d(v)
                    );
                    assert_eq!(s.d(v).to_bits(), b.d(v).to_bits());
                    let z = cz / (sigma * v.x);
                    let l = if th == 0.0 {
                        0.0
                    } else {
                        (-z * z).exp() / (2.0 * SQRT_PI * z) - 0.5 * erfc(z)
                    };
                    assert!(
                        (s.lambda(v) - l).abs() <= 1e-12 * l.max(1e-300) || (l < 1e-300),
                        "σ {sigma} γ {gamma:e} θ {th}: Λ {} against {l}",
                        s.lambda(v)
                    );
                    assert_eq!(s.lambda(v).to_bits(), b.lambda(v).to_bits());
                    let dg = (s.g1(v, Vec3::N) - b.g1(v, Vec3::N)).abs();
                    assert!(dg <= 0.15 / gamma, "γ {gamma:e} θ {th}: |ΔG1| {dg:e}");
                }
            }
        }
        // the limit itself is the last γ on the STD formulas
        assert!(
            Std::isotropic(0.3, STD_BECKMANN_ABOVE)
                .unwrap()
                .beckmann_path()
                .is_none()
        );
    }

    #[test]
    fn std_below_the_limit_stays_within_0_15_over_gamma_of_beckmann() {
        // docs/std-math.md §4: max |G1_STD − G1_B| ≈ 0.15/γ for large γ; the STD formulas (not
        // Beckmann's) give it up to the limit, and at the switch the two paths meet within
        // 1.5e-8.
        let mut worst: f64 = 0.0;
        for gamma in [1e2, 1e3, 1e4, 1e5, 1e6, 3e6, STD_BECKMANN_ABOVE] {
            for sigma in [0.005, 0.3, 1.0] {
                let s = Std::isotropic(sigma, gamma).unwrap();
                let b = Beckmann::isotropic(sigma).unwrap();
                assert!(s.beckmann_path().is_none());
                for th in limit_thetas() {
                    let v = Vec3::from_spherical_deg(th, 0.0);
                    let dg = (s.g1(v, Vec3::N) - b.g1(v, Vec3::N)).abs();
                    worst = worst.max(dg * gamma);
                    assert!(
                        dg <= 0.15 / gamma,
                        "γ {gamma:e} σ {sigma} θ {th}: |ΔG1| {dg:e}"
                    );
                }
            }
        }
        eprintln!("max γ·|G1_STD − G1_Beckmann| = {worst:.4}");
        let above = Std::isotropic(0.3, STD_BECKMANN_ABOVE * (1.0 + f64::EPSILON)).unwrap();
        let at = Std::isotropic(0.3, STD_BECKMANN_ABOVE).unwrap();
        for th in limit_thetas() {
            let v = Vec3::from_spherical_deg(th, 0.0);
            assert!((at.g1(v, Vec3::N) - above.g1(v, Vec3::N)).abs() < 1.5e-8);
        }
    }

    #[test]
    fn edge_directions() {
        let s = Std::isotropic(0.3, 1.6).unwrap();
        // Below the horizon: G1 = 0, D = 0.
        let below = Vec3::new(0.6, 0.0, -0.8);
        assert_eq!(s.g1(below, Vec3::N), 0.0);
        assert_eq!(s.d(below), 0.0);
        // Normal incidence: Λ = 0 exactly (z = ∞ guard).
        assert_eq!(s.lambda(Vec3::N), 0.0);
        // A normal within 1e-100 of the horizon stays finite (log path), and D ≥ 0.
        let m = Vec3::new(1.0, 0.0, 1e-100);
        assert!(s.d(m).is_finite() && s.d(m) > 0.0);
        let b = Beckmann::isotropic(0.3).unwrap();
        assert_eq!(b.d(m), 0.0);
        // The log path agrees with the direct path where both apply.
        let m = Vec3::new(1.0, 0.0, 2e-60).normalize();
        let direct = {
            let e = (m.x * m.x / 0.09) / (m.z * m.z);
            (-1.6 * (e / 0.6).ln_1p()).exp() / (PI * 0.09 * m.z.powi(4))
        };
        assert!(
            rel(
                s.d(Vec3::new(m.x, m.y, 0.99e-60)),
                direct * (2.0_f64 / 0.99).powf(4.0 - 3.2)
            ) < 1e-9
        );
    }
}
