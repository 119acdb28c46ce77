//! The fitter's fast evaluation of a lobe's shape over a precomputed sample set.
//!
//! With the shape parameters fixed, every model of the crate is f_k = ρ/π + factor · s_k, where
//! the shape s_k is
//! - Cook–Torrance: F(|i·h|, ni) · D(h) · G(i, o) / (4 cos θi cos θo), G separable Smith
//!   1/((1+Λi)(1+Λo)) or height-correlated 1/(1+Λi+Λo);
//! - Löw: F(|i·h|, ni) · (1 + B(1 − cos θh))^(−C) · G_TS / (π cos θi cos θo).
//!
//! The `paper` preset evaluates s_k at 49,160 pairs for each of ~300,000 individuals per model,
//! so this loop is the whole cost of a `paper` fit. It is made cheap in three ways:
//! - Λ is evaluated once per distinct direction cosine of the set (the distributions are
//!   isotropic), not twice per pair: 1,269 calls instead of 98,320 on the default set.
//! - The per-pair geometry is precomputed once per material ([`Geometry`], including 1/cos²θh),
//!   and the distribution is matched once per call, not per pair.
//! - The per-pair loops are branch-free straight-line arithmetic that the compiler vectorises: the
//!   exponential and logarithm they need are [`exp_v`] and [`ln1p_v`] below (classic Cody–Waite
//!   reduction with a Taylor / fdlibm polynomial, no table, no call), and every guard of the
//!   reference formulas is a select. A pass runs block by block ([`BLOCK`] pairs), one short loop
//!   per stage of the formula (logarithm, exponential, Fresnel, the rest), so that the CPU
//!   overlaps the long dependency chains of several vectors: the same operations in the same
//!   order as one loop over the whole formula, 22–25 % less time (measured on the `paper`
//!   preset). The passes are compiled twice, for baseline x86-64 (SSE2,
//!   two lanes) and for AVX2 (four), and the AVX2 build runs where the CPU has it (detected at
//!   run time; the crate's only `unsafe`, with its proof). No fused multiply-add is used
//!   anywhere, so both builds give the same bits and a fit does not depend on the CPU.
//!
//! The reference is the straightforward per-pair evaluation through the model core's own
//! `d`, `lambda` and [`fresnel_dielectric`] ([`ct_reference`], [`low_reference`]); the fast path
//! is used when the set and the shape are in its domain (cos θh ≥ 1e-30, ni ≥ 1, B, C ≥ 0) and
//! the reference otherwise. The tests below check the fast path against the reference (relative
//! 1e-13, plus the conditioning of e^y), the reference against `Model::eval` (relative 1e-12)
//! over the parameter domain, and the two builds against each other (bit for bit).
//!
//! Owns: this evaluation. Must not touch: the formulas' definitions (they live in `brdf`).

pub(crate) mod shape;

use super::samples::Geometry;
use crate::brdf::{Beckmann, Distribution, Ggx, Smith, Std, Vec3, fresnel_dielectric};
use std::f64::consts::{FRAC_1_PI, LOG2_E, PI};

// ------------------------------------------------------------------ vectorisable exp and ln

/// High part of ln 2 with 32 trailing zero bits, so k·LN2_HI is exact for |k| < 2^20.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 6.93147180369123816490e-1
/// ln 2 − LN2_HI.
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.90821492927058770002e-10
/// 1.5·2^52: y + SHIFTER rounds y to an integer held in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// e^y, branch-free (the compiler vectorises loops that call it). Relative error ≤ 4e-16 for
/// y ∈ [−708, 709.78] (tested against `f64::exp`), the same as libm's rounding of the subnormal
/// results below (absolute error < 1e-323), 0 below −746, +∞ above, NaN for NaN.
///
/// y = k ln2 + r with k = round(y/ln2) and |r| ≤ ln2/2 (Cody–Waite, two-part ln 2), then e^r by
/// its Taylor series to r¹³ (the next term is below 4.3e-18 relative) and 2^k from the bits.
#[inline(always)]
pub(crate) fn exp_v(y: f64) -> f64 {
    // Below −746 the result is 0 (selected at the end); the arithmetic then runs on y = 0, since
    // on the real y it would form a subnormal product (2^k1 · 2^k2 at k ≈ −2000), and x86 cores
    // take a slow microcode path for each. Values above −746 are computed as before.
    let under = y < -746.0;
    let y = if under { 0.0 } else { y };
    let t = y * LOG2_E + SHIFTER;
    let kf = t - SHIFTER;
    let r = (y - kf * LN2_HI) - kf * LN2_LO;
    // Horner, highest power first: 1/13!, …, 1/2!, 1, 1.
    const C: [f64; 12] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
    ];
    let mut p = C[0];
    for c in &C[1..] {
        p = p * r + c;
    }
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^k is applied as 2^k1 · 2^k2 with k1 ≈ k/2, both normal for |k| ≤ 2000, so results near
    // overflow and in the subnormal range come out right. Everything stays in floating point
    // until the exponent bits are formed: x + SHIFTER rounds x to an integer held in the low
    // mantissa bits (64-bit integer compares and arithmetic shifts would not vectorise on the
    // baseline x86-64 instruction set).
    let kc = kf.clamp(-2000.0, 2000.0);
    let k1 = (kc * 0.5 + SHIFTER) - SHIFTER;
    let k2 = kc - k1;
    let v = p * pow2i(k1) * pow2i(k2);
    let v = if under { 0.0 } else { v };
    if y > 709.8 { f64::INFINITY } else { v }
}

/// 2^k for an integer-valued k ∈ [−1022, 1023], from the bits.
#[inline(always)]
fn pow2i(k: f64) -> f64 {
    let biased = (k + (1023.0 + SHIFTER)).to_bits() - SHIFTER.to_bits();
    f64::from_bits(biased << 52)
}

/// fdlibm's coefficients of ln((1+s)/(1−s)) = 2s + s·R(s²) (|error| < 2^−58.45 on its range).
const LG: [f64; 7] = [
    f64::from_bits(0x3fe5_5555_5555_5593), // 6.666666666666735130e-1
    f64::from_bits(0x3fd9_9999_9997_fa04), // 3.999999999940941908e-1
    f64::from_bits(0x3fd2_4924_9422_9359), // 2.857142874366239149e-1
    f64::from_bits(0x3fcc_71c5_1d8e_78af), // 2.222219843214978396e-1
    f64::from_bits(0x3fc7_4664_96cb_03de), // 1.818357216161805012e-1
    f64::from_bits(0x3fc3_9a09_d078_c69f), // 1.531383769920937332e-1
    f64::from_bits(0x3fc2_f112_df3e_5244), // 1.479819860511658591e-1
];

/// ln x for finite x ≥ 1 (what [`ln1p_v`] needs), branch-free: x = 2^k·m with m ∈ [√½, √2),
/// then fdlibm's polynomial in s = (m−1)/(m+1). Relative error ≤ 2.5e-16 (tested).
#[inline(always)]
fn ln_ge1(x: f64) -> f64 {
    // Shift the exponent field so that m lands in [√½, √2) (fdlibm: hx += 0x3ff00000 − 0x3fe6a09e
    // on the high word); the low 32 bits of x are untouched by the additions.
    let ix = x
        .to_bits()
        .wrapping_add(0x3ff0_0000_0000_0000 - 0x3fe6_a09e_0000_0000);
    // k + 1023 is the 11-bit field; convert it exactly through the 2^52 trick (no int→float
    // instruction, which would not vectorise).
    let kb = ix >> 52;
    let dk = f64::from_bits(0x4330_0000_0000_0000 | kb) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((ix & 0x000f_ffff_ffff_ffff) + 0x3fe6_a09e_0000_0000);
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG[1] + w * (LG[3] + w * LG[5]));
    let t2 = z * (LG[0] + w * (LG[2] + w * (LG[4] + w * LG[6])));
    let r = t2 + t1;
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// ln(1 + u) for u ≥ 0, branch-free; +∞ for u = +∞. Relative error ≤ 5e-16 (tested against
/// `f64::ln_1p`). x = 1 + u is rounded by δ = u − (x − 1) (x − 1 is exact for x < 2^53), and
/// ln(1+u) = ln x + δ/x + O(δ²). For u < 1 the correction is applied as δ·(2 − x), whose error
/// δ(x−1)²/x is below 1.1e-16·u, i.e. below 1.1e-16 relative; for u ≥ 1, |δ/x| ≤ 1.1e-16 while
/// ln x ≥ ln 2, so it is dropped. No division is spent on it.
#[inline(always)]
pub(crate) fn ln1p_v(u: f64) -> f64 {
    let x = 1.0 + u;
    let corr = if u < 1.0 {
        (u - (x - 1.0)) * (2.0 - x)
    } else {
        0.0
    };
    let l = ln_ge1(x) + corr;
    if x < f64::INFINITY { l } else { f64::INFINITY }
}

// ------------------------------------------------------------------ the lobes

/// An isotropic microfacet distribution as the reference kernel needs it.
trait Lobe {
    fn d(&self, h: Vec3) -> f64;
    fn lambda(&self, v: Vec3) -> f64;
}

macro_rules! lobe {
    ($t:ty) => {
        impl Lobe for $t {
            #[inline(always)]
            fn d(&self, h: Vec3) -> f64 {
                <$t>::d(self, h)
            }
            #[inline(always)]
            fn lambda(&self, v: Vec3) -> f64 {
                <$t>::lambda(self, v)
            }
        }
    };
}
lobe!(Std);
lobe!(Ggx);
lobe!(Beckmann);

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// Λ of every distinct direction of the set into `lam`.
fn lambdas<L: Lobe>(g: &Geometry, lobe: &L, lam: &mut Vec<f64>) {
    lam.clear();
    lam.extend(
        g.lam_cos
            .iter()
            .zip(&g.lam_sin)
            .map(|(&c, &s)| lobe.lambda(Vec3::new(s, 0.0, c))),
    );
}

/// The reference Cook–Torrance shape: the model core's D, Λ and F at every pair.
fn ct_reference_lobe<L: Lobe>(
    g: &Geometry,
    lobe: &L,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    lambdas(g, lobe, lam);
    out.clear();
    out.reserve(g.len());
    for k in 0..g.len() {
        let (li, lo) = (lam[g.lam_i[k] as usize], lam[g.lam_o[k] as usize]);
        let gg = match smith {
            Smith::Separable => 1.0 / ((1.0 + li) * (1.0 + lo)),
            Smith::HeightCorrelated => 1.0 / (1.0 + li + lo),
        };
        let h = Vec3::new(g.sin_h[k], 0.0, g.cos_h[k]);
        let v = fresnel_dielectric(g.i_dot_h[k], ni) * lobe.d(h) * gg * g.inv_4cc[k];
        out.push(finite_or_zero(v));
    }
}

/// The reference Cook–Torrance shape s_k (see the module doc).
pub(crate) fn ct_reference(
    g: &Geometry,
    dist: &Distribution,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    match dist {
        Distribution::Std(d) => ct_reference_lobe(g, d, ni, smith, lam, out),
        Distribution::Ggx(d) => ct_reference_lobe(g, d, ni, smith, lam, out),
        Distribution::Beckmann(d) => ct_reference_lobe(g, d, ni, smith, lam, out),
    }
}

/// The reference Löw shape s_k.
pub(crate) fn low_reference(g: &Geometry, ni: f64, b: f64, c: f64, out: &mut Vec<f64>) {
    out.clear();
    out.reserve(g.len());
    for k in 0..g.len() {
        let s = (-c * (b * (1.0 - g.cos_h[k])).ln_1p()).exp();
        let v =
            fresnel_dielectric(g.i_dot_h[k], ni) * s * g.g_ts[k] * 4.0 * g.inv_4cc[k] * FRAC_1_PI;
        out.push(finite_or_zero(v));
    }
}

/// The fast path's domain: cos⁴θh far from underflow (the reference switches to log space below
/// cos θh = 1e-60).
const MIN_COS_H: f64 = 1e-30;

/// The unpolarised dielectric Fresnel factor of [`fresnel_dielectric`] for c ∈ (0, 1] and
/// nn = (ni − 1)(ni + 1) ≥ 0, as straight-line code with one division. With P = g + c,
/// g = √(nn + c²), the reference's g − c = nn/P, a = (g−c)/P and b = (cP − 1)/(c(g−c) + 1) give
/// F = ½a²(1 + b²) = ½ nn² [(c·nn + P)² + P²(cP − 1)²] / [P⁴ (c·nn + P)²]:
/// every term is positive but (cP − 1), which only enters squared, so nothing cancels; P ∈ [1, 4]
/// and nn ≤ 8 on the model domain, so nothing overflows. (The reference's guards are for c = 0 or
/// ni < 1, outside this domain.)
#[inline(always)]
fn fresnel_v(c: f64, nn: f64) -> f64 {
    let c = c.min(1.0);
    let p = (nn + c * c).sqrt() + c;
    let q = c * nn + p;
    let r = c * p - 1.0;
    let p2 = p * p;
    0.5 * (nn * nn) * (q * q + p2 * (r * r)) / (p2 * p2 * (q * q))
}

/// D(θh) of an isotropic distribution from sin²θh, 1/cos²θh and cos θh, in two steps so that a
/// pass can run the exponential of a whole block in a loop of its own (see [`ct_pass`]):
/// D = `d(exp_v(exponent(..)), ..)` when `EXP`, `d(1, ..)` otherwise.
trait IsoD: Sync {
    /// Whether D has an exponential factor.
    const EXP: bool;
    /// Whether the exponent is `exponent_of_ln(ln1p_v(exponent(..)))` rather than `exponent(..)`.
    const LN: bool;
    /// The argument of D's exponential (of its logarithm when `LN`).
    fn exponent(&self, sin2: f64, inv_cos2: f64) -> f64;
    /// The exponent from the logarithm (when `LN`).
    fn exponent_of_ln(&self, l: f64) -> f64;
    /// D from e = e^exponent (1 when not `EXP`).
    fn d(&self, e: f64, sin2: f64, inv_cos2: f64, cos: f64) -> f64;
}

/// STD: D = (1 + tan²θh/(σ²(γ−1)))^(−γ) / (π σ² cos⁴θh).
struct StdD {
    gamma: f64,
    /// 1/(σ²(γ−1)).
    k: f64,
    inv_norm: f64,
}

impl IsoD for StdD {
    const EXP: bool = true;
    const LN: bool = true;
    #[inline(always)]
    fn exponent(&self, sin2: f64, inv_cos2: f64) -> f64 {
        sin2 * inv_cos2 * self.k
    }
    #[inline(always)]
    fn exponent_of_ln(&self, l: f64) -> f64 {
        -self.gamma * l
    }
    #[inline(always)]
    fn d(&self, e: f64, _sin2: f64, inv_cos2: f64, _cos: f64) -> f64 {
        e * self.inv_norm * (inv_cos2 * inv_cos2)
    }
}

/// Beckmann: D = exp(−tan²θh/σ²) / (π σ² cos⁴θh).
struct BeckmannD {
    inv_s2: f64,
    inv_norm: f64,
}

impl IsoD for BeckmannD {
    const EXP: bool = true;
    const LN: bool = false;
    #[inline(always)]
    fn exponent(&self, sin2: f64, inv_cos2: f64) -> f64 {
        -(sin2 * self.inv_s2 * inv_cos2)
    }
    #[inline(always)]
    fn exponent_of_ln(&self, l: f64) -> f64 {
        l
    }
    #[inline(always)]
    fn d(&self, e: f64, _sin2: f64, inv_cos2: f64, _cos: f64) -> f64 {
        e * self.inv_norm * (inv_cos2 * inv_cos2)
    }
}

/// GGX: D = 1/(π σ² (cos²θh + sin²θh/σ²)²).
struct GgxD {
    inv_s2: f64,
    inv_norm: f64,
}

impl IsoD for GgxD {
    const EXP: bool = false;
    const LN: bool = false;
    #[inline(always)]
    fn exponent(&self, _sin2: f64, _inv_cos2: f64) -> f64 {
        0.0
    }
    #[inline(always)]
    fn exponent_of_ln(&self, l: f64) -> f64 {
        l
    }
    #[inline(always)]
    fn d(&self, _e: f64, sin2: f64, _inv_cos2: f64, cos: f64) -> f64 {
        let t = cos * cos + sin2 * self.inv_s2;
        self.inv_norm / (t * t)
    }
}

/// Pairs per block of a pass. A pass runs each stage of its formula (the exponent, its
/// logarithm, the exponential, Fresnel, the rest) over a whole block in a loop of its own: each
/// loop is short enough for the CPU to have several iterations in flight, which hides the
/// latency of the exponential's chain of 26 dependent multiplies and adds (one loop over the
/// whole formula is ~120 instructions an iteration, and the reorder window then holds about
/// two). Every pair goes through the same operations in the same order as in the one-loop form,
/// so the bits are the same. 128 and 256 measured alike; a block of 128 is 1 KiB of stack.
const BLOCK: usize = 128;

/// e[k] = exp_v(e[k]) for every k.
#[inline(always)]
fn exp_block(e: &mut [f64]) {
    for v in e.iter_mut() {
        *v = exp_v(*v);
    }
}

/// The vectorised per-pair pass: s_k into `out` (of the set's length). `gdir` holds per distinct
/// direction 1/(1 + Λ) when `SEPARABLE` (G = G1(i)·G1(o): one reciprocal per direction instead of
/// one per pair), Λ itself otherwise (G = 1/(1 + Λi + Λo)).
#[inline(always)]
fn ct_pass<D: IsoD, const SEPARABLE: bool>(
    g: &Geometry,
    d: &D,
    nn: f64,
    gdir: &[f64],
    off: usize,
    out: &mut [f64],
) {
    let Some(last) = gdir.len().checked_sub(1) else {
        return out.fill(0.0);
    };
    let mut e = [1.0f64; BLOCK];
    for (bi, out) in out.chunks_mut(BLOCK).enumerate() {
        let r = off + bi * BLOCK..off + bi * BLOCK + out.len();
        let n = out.len();
        let (cos_h, sin_h, ic2, idh, i4, li, lo) = (
            &g.cos_h[r.clone()],
            &g.sin_h[r.clone()],
            &g.inv_cos2_h[r.clone()],
            &g.i_dot_h[r.clone()],
            &g.inv_4cc[r.clone()],
            &g.lam_i[r.clone()],
            &g.lam_o[r],
        );
        let e = &mut e[..n];
        if D::EXP {
            for k in 0..n {
                e[k] = d.exponent(sin_h[k] * sin_h[k], ic2[k]);
            }
            if D::LN {
                for v in e.iter_mut() {
                    *v = d.exponent_of_ln(ln1p_v(*v));
                }
            }
            exp_block(e);
        }
        for k in 0..n {
            out[k] = fresnel_v(idh[k], nn);
        }
        for k in 0..n {
            // The indices are < gdir.len() by construction; `min` lets the compiler see it,
            // drop the bounds checks and gather.
            let (gi, go) = (
                gdir[(li[k] as usize).min(last)],
                gdir[(lo[k] as usize).min(last)],
            );
            let gg = if SEPARABLE {
                gi * go * i4[k]
            } else {
                i4[k] / (1.0 + gi + go)
            };
            let dd = d.d(e[k], sin_h[k] * sin_h[k], ic2[k], cos_h[k]);
            let v = out[k] * dd * gg;
            out[k] = if v.is_finite() { v } else { 0.0 };
        }
    }
}

/// The Löw per-pair pass into `out`, for the pairs from `off` on, in blocks as [`ct_pass`].
#[inline(always)]
fn low_pass(g: &Geometry, nn: f64, b: f64, c: f64, off: usize, out: &mut [f64]) {
    let mut e = [0.0f64; BLOCK];
    for (bi, out) in out.chunks_mut(BLOCK).enumerate() {
        let r = off + bi * BLOCK..off + bi * BLOCK + out.len();
        let n = out.len();
        let (cos_h, idh, gts, i4) = (
            &g.cos_h[r.clone()],
            &g.i_dot_h[r.clone()],
            &g.g_ts[r.clone()],
            &g.inv_4cc[r],
        );
        let e = &mut e[..n];
        for k in 0..n {
            e[k] = b * (1.0 - cos_h[k]);
        }
        for v in e.iter_mut() {
            *v = -c * ln1p_v(*v);
        }
        exp_block(e);
        for k in 0..n {
            out[k] = fresnel_v(idh[k], nn);
        }
        for k in 0..n {
            let v = out[k] * e[k] * gts[k] * 4.0 * i4[k] * FRAC_1_PI;
            out[k] = if v.is_finite() { v } else { 0.0 };
        }
    }
}

/// The same passes compiled for AVX2 (four lanes instead of SSE2's two). They use no fused
/// multiply-add (only `avx2` is enabled, and Rust never contracts a·b + c on its own), so both
/// builds of a pass give the same bits (tested), and a fit does not depend on the CPU it ran on.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Geometry, IsoD};

    #[target_feature(enable = "avx2")]
    pub(super) fn ct_pass<D: IsoD, const SEPARABLE: bool>(
        g: &Geometry,
        d: &D,
        nn: f64,
        gdir: &[f64],
        off: usize,
        out: &mut [f64],
    ) {
        super::ct_pass::<D, SEPARABLE>(g, d, nn, gdir, off, out)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn low_pass(g: &Geometry, nn: f64, b: f64, c: f64, off: usize, out: &mut [f64]) {
        super::low_pass(g, nn, b, c, off, out)
    }
}

/// Whether the AVX2 build of the passes may run here (checked once, then cached by std).
#[inline]
fn use_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

fn ct_pass_dispatch<D: IsoD, const SEPARABLE: bool>(
    g: &Geometry,
    d: &D,
    nn: f64,
    gdir: &[f64],
    sink: Sink,
    simd: bool,
) {
    sink.run(g.len(), &|off, out| {
        #[cfg(target_arch = "x86_64")]
        if simd && use_avx2() {
            // SAFETY: the function only requires the AVX2 instruction set, and
            // `is_x86_feature_detected!("avx2")` has just confirmed that this CPU supports it.
            return unsafe { avx2::ct_pass::<D, SEPARABLE>(g, d, nn, gdir, off, out) };
        }
        let _ = simd;
        ct_pass::<D, SEPARABLE>(g, d, nn, gdir, off, out)
    })
}

fn low_pass_dispatch(g: &Geometry, nn: f64, b: f64, c: f64, sink: Sink, simd: bool) {
    sink.run(g.len(), &|off, out| {
        #[cfg(target_arch = "x86_64")]
        if simd && use_avx2() {
            // SAFETY: as in `ct_pass_dispatch`: AVX2 support was detected at run time just now.
            return unsafe { avx2::low_pass(g, nn, b, c, off, out) };
        }
        let _ = simd;
        low_pass(g, nn, b, c, off, out)
    })
}

/// Sets of at least this many pairs have their per-pair pass run in two halves side by side:
/// a lone search would otherwise fill its shape on one core while the other waits for the
/// factor solves that follow. Below it the pass is too short to be worth a task.
const HALVES_MIN: usize = 8192;

/// Run `pass(offset, part)` over `out` in one piece, or in two halves side by side when it is
/// long ([`HALVES_MIN`]). Each pair's value depends on that pair alone, so the bits are the
/// same either way and whatever the threads.
fn halves(out: &mut [f64], pass: &(dyn Fn(usize, &mut [f64]) + Sync)) {
    if out.len() < HALVES_MIN {
        return pass(0, out);
    }
    let h = out.len() / 2;
    let (lo, hi) = out.split_at_mut(h);
    rayon::join(|| pass(0, lo), || pass(h, hi));
}

/// Where a per-pair pass goes.
enum Sink<'a> {
    /// s_k of every pair, into the vector.
    Shape(&'a mut Vec<f64>),
    /// Σ_k |m_k − a − b·s_k| into `sum`, as [`l1_sum`] adds it, pass by pass over chunks of
    /// [`L1_CHUNK`] pairs in `buf`: the `paper` objective needs only the sum, and the shape then
    /// never leaves the cache.
    L1 {
        m: &'a [f64],
        a: f64,
        b: f64,
        buf: &'a mut Vec<f64>,
        sum: &'a mut f64,
    },
}

/// Pairs per chunk of a [`Sink::L1`] pass (a multiple of 8, so the chunks' partial sums are
/// [`l1_sum`]'s; 32 KiB of shape).
const L1_CHUNK: usize = 4096;

impl Sink<'_> {
    /// The reference path into this sink: `fill` stores the whole shape, which is then summed.
    fn reference(self, fill: impl FnOnce(&mut Vec<f64>)) {
        match self {
            Sink::Shape(out) => fill(out),
            Sink::L1 { m, a, b, buf, sum } => {
                fill(buf);
                *sum = l1_sum(m, buf, a, b);
            }
        }
    }

    /// Run `pass(offset, part)` over the `n` pairs into this sink.
    fn run(self, n: usize, pass: &(dyn Fn(usize, &mut [f64]) + Sync)) {
        match self {
            Sink::Shape(out) => {
                // every value is written by the pass: no need to clear the old ones first
                out.resize(n, 0.0);
                halves(out, pass)
            }
            Sink::L1 { m, a, b, buf, sum } => {
                let n = n.min(m.len());
                let mut acc = [0.0f64; 8];
                buf.resize(L1_CHUNK.min(n), 0.0);
                for off in (0..n).step_by(L1_CHUNK) {
                    let part = &mut buf[..L1_CHUNK.min(n - off)];
                    pass(off, part);
                    l1_add(&mut acc, &m[off..off + part.len()], part, a, b);
                }
                *sum = l1_total(&acc);
            }
        }
    }
}

fn ct_fast<L: Lobe, D: IsoD>(
    g: &Geometry,
    lobe: &L,
    d: &D,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: Sink,
) {
    lambdas(g, lobe, lam);
    let nn = (ni - 1.0) * (ni + 1.0);
    let simd = SIMD.with(|s| s.get());
    match smith {
        Smith::Separable => {
            for l in lam.iter_mut() {
                *l = 1.0 / (1.0 + *l);
            }
            ct_pass_dispatch::<D, true>(g, d, nn, lam, out, simd)
        }
        Smith::HeightCorrelated => ct_pass_dispatch::<D, false>(g, d, nn, lam, out, simd),
    }
}

/// Cook–Torrance shape s_k for every pair into `out`; `lam` is scratch for Λ per direction.
pub(crate) fn ct_shape(
    g: &Geometry,
    dist: &Distribution,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    ct_into(g, dist, ni, smith, lam, Sink::Shape(out))
}

/// Σ_k |m_k − a − b·s_k| of the Cook–Torrance shape, bit for bit [`l1_sum`] of [`ct_shape`]'s,
/// without storing the shape; `buf` is scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn ct_l1(
    g: &Geometry,
    dist: &Distribution,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    buf: &mut Vec<f64>,
    (m, a, b): (&[f64], f64, f64),
) -> f64 {
    let mut sum = 0.0;
    ct_into(
        g,
        dist,
        ni,
        smith,
        lam,
        Sink::L1 {
            m,
            a,
            b,
            buf,
            sum: &mut sum,
        },
    );
    sum
}

fn ct_into(
    g: &Geometry,
    dist: &Distribution,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: Sink,
) {
    if !(g.min_cos_h >= MIN_COS_H && ni >= 1.0) {
        return out.reference(|s| ct_reference(g, dist, ni, smith, lam, s));
    }
    match dist {
        Distribution::Std(dd) => {
            let (inv_s2, inv_norm) = iso_consts(dd.sigma_x());
            let gamma = dd.gamma();
            let d = StdD {
                gamma,
                k: inv_s2 * (1.0 / (gamma - 1.0)),
                inv_norm,
            };
            ct_fast(g, dd, &d, ni, smith, lam, out)
        }
        Distribution::Ggx(dd) => {
            let (inv_s2, inv_norm) = iso_consts(dd.alpha_x());
            ct_fast(g, dd, &GgxD { inv_s2, inv_norm }, ni, smith, lam, out)
        }
        Distribution::Beckmann(dd) => {
            let (inv_s2, inv_norm) = iso_consts(dd.alpha_x());
            ct_fast(g, dd, &BeckmannD { inv_s2, inv_norm }, ni, smith, lam, out)
        }
    }
}

/// 1/σ² and the normalisation 1/(πσ²) of an isotropic distribution, as the model core forms them.
fn iso_consts(s: f64) -> (f64, f64) {
    (1.0 / (s * s), 1.0 / (PI * s * s))
}

/// Löw shape s_k for every pair into `out`.
pub(crate) fn low_shape(g: &Geometry, ni: f64, b: f64, c: f64, out: &mut Vec<f64>) {
    low_into(g, ni, b, c, Sink::Shape(out))
}

/// Σ_k |m_k − fa − fb·s_k| of the Löw shape, bit for bit [`l1_sum`] of [`low_shape`]'s, without
/// storing the shape; `buf` is scratch.
pub(crate) fn low_l1(
    g: &Geometry,
    ni: f64,
    b: f64,
    c: f64,
    buf: &mut Vec<f64>,
    (m, fa, fb): (&[f64], f64, f64),
) -> f64 {
    let mut sum = 0.0;
    let sink = Sink::L1 {
        m,
        a: fa,
        b: fb,
        buf,
        sum: &mut sum,
    };
    low_into(g, ni, b, c, sink);
    sum
}

fn low_into(g: &Geometry, ni: f64, b: f64, c: f64, out: Sink) {
    if !(ni >= 1.0 && b >= 0.0 && c >= 0.0 && b.is_finite() && c.is_finite()) {
        return out.reference(|s| low_reference(g, ni, b, c, s));
    }
    let nn = (ni - 1.0) * (ni + 1.0);
    low_pass_dispatch(g, nn, b, c, out, SIMD.with(|s| s.get()));
}

thread_local! {
    /// Whether this thread may use the AVX2 passes (tests switch it off to compare the builds).
    static SIMD: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

/// Σ_k |m_k − a − b·s_k| in a fixed order (eight interleaved partial sums, combined pairwise):
/// the compiler may vectorise it at any width and the bits stay the same.
pub(crate) fn l1_sum(m: &[f64], s: &[f64], a: f64, b: f64) -> f64 {
    let mut acc = [0.0f64; 8];
    l1_add(&mut acc, m, s, a, b);
    l1_total(&acc)
}

/// Add |m_k − a − b·s_k| into eight interleaved partial sums, pair k into acc[k mod 8] counting
/// from the slices' start: over slices that start at multiples of 8 the partial sums are those
/// of the whole.
fn l1_add(acc: &mut [f64; 8], m: &[f64], s: &[f64], a: f64, b: f64) {
    let n = m.len().min(s.len());
    let (m, s) = (&m[..n], &s[..n]);
    let mc = m.chunks_exact(8);
    let sc = s.chunks_exact(8);
    let (mr, sr) = (mc.remainder(), sc.remainder());
    for (mm, ss) in mc.zip(sc) {
        for l in 0..8 {
            acc[l] += (mm[l] - a - b * ss[l]).abs();
        }
    }
    for (l, (mm, ss)) in mr.iter().zip(sr).enumerate() {
        acc[l] += (mm - a - b * ss).abs();
    }
}

/// The eight partial sums of [`l1_add`], combined pairwise.
fn l1_total(acc: &[f64; 8]) -> f64 {
    let q = [
        acc[0] + acc[4],
        acc[1] + acc[5],
        acc[2] + acc[6],
        acc[3] + acc[7],
    ];
    (q[0] + q[2]) + (q[1] + q[3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::{ModelKind, ModelParams};
    use crate::fit::samples::SampleSpec;
    use std::collections::HashMap;
    use std::f64::consts::LN_2;

    fn rel(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            (a - b).abs() / a.abs().max(b.abs())
        }
    }

    /// A deterministic spread of values: x_j = lo·(hi/lo)^(j/n) and their neighbours.
    fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..=n)
            .map(|j| lo * (hi / lo).powf(j as f64 / n as f64))
            .collect()
    }

    #[test]
    fn exp_v_matches_libm_to_4e_16() {
        let mut worst = 0.0f64;
        let mut ys: Vec<f64> = (0..200_001)
            .map(|j| -708.0 + 1417.78 * j as f64 / 200_000.0)
            .collect();
        ys.extend(log_grid(1e-300, 1.0, 2000).iter().flat_map(|&y| [y, -y]));
        ys.extend([0.0, -0.0, LN_2, -LN_2, 0.5 * LN_2, -0.5 * LN_2]);
        for &y in &ys {
            worst = worst.max(rel(exp_v(y), y.exp()));
        }
        assert!(worst <= 4e-16, "max relative error {worst:e}");
        // the subnormal range, absolutely; then the edges: underflow, overflow, NaN
        for j in 0..=1000 {
            let y = -708.0 - 38.0 * j as f64 / 1000.0;
            assert!((exp_v(y) - y.exp()).abs() < 1e-323, "{y}");
        }
        assert_eq!(exp_v(-746.5), 0.0);
        assert_eq!(exp_v(-1e300), 0.0);
        assert_eq!(exp_v(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp_v(710.0), f64::INFINITY);
        assert!(exp_v(f64::NAN).is_nan());
    }

    #[test]
    fn ln1p_v_matches_libm_to_5e_16() {
        let mut worst = 0.0f64;
        for &u in log_grid(1e-300, 1e300, 400_000).iter() {
            worst = worst.max(rel(ln1p_v(u), u.ln_1p()));
        }
        for j in 0..100_000 {
            // dense near the binade and √2 boundaries of the reduction
            let u = 3.0 * j as f64 / 100_000.0;
            worst = worst.max(rel(ln1p_v(u), u.ln_1p()));
        }
        assert!(worst <= 5e-16, "max relative error {worst:e}");
        assert_eq!(ln1p_v(0.0), 0.0);
        assert_eq!(ln1p_v(f64::INFINITY), f64::INFINITY);
        assert_eq!(ln1p_v(f64::MAX), f64::MAX.ln_1p());
    }

    /// The default sample set's geometry with its (i, o) directions.
    fn set() -> (Geometry, Vec<(Vec3, Vec3)>) {
        let spec = SampleSpec::default();
        let mut g = Geometry::empty();
        let mut index = HashMap::new();
        let mut dirs = Vec::new();
        for i in spec.incidence_dirs() {
            for o in spec.outgoing_dirs() {
                if g.push(&i, &o, &mut index) {
                    dirs.push((Vec3::new(i[0], i[1], i[2]), Vec3::new(o[0], o[1], o[2])));
                }
            }
        }
        (g, dirs)
    }

    fn ct(kind: ModelKind, ni: f64, sigma: f64, gamma: Option<f64>) -> ModelParams {
        ModelParams {
            model: kind,
            rho: [0.0; 3],
            ks: Some([1.0; 3]),
            a: None,
            ni,
            sigma: Some(sigma),
            gamma,
            b: None,
            c: None,
        }
    }

    fn cases() -> Vec<ModelParams> {
        let mut v = Vec::new();
        for &sigma in &[0.005, 0.05, 0.3, 1.0] {
            for &ni in &[1.0, 1.0001, 1.5, 3.0] {
                for g in [1.5001, 1.6, 2.0, 3.0, 10.0, 50.0, 1e3, 1e7] {
                    v.push(ct(ModelKind::Std, ni, sigma, Some(g)));
                }
                v.push(ct(ModelKind::Ggx, ni, sigma, Some(2.0)));
                v.push(ct(ModelKind::Beckmann, ni, sigma, None));
            }
        }
        for &ni in &[1.0, 1.2, 3.0] {
            for &b in &[0.0, 1.0, 700.0, 1e5] {
                for &c in &[0.0, 0.5, 1.9, 2.0] {
                    v.push(ModelParams {
                        model: ModelKind::Low,
                        rho: [0.0; 3],
                        ks: None,
                        a: Some([1.0; 3]),
                        ni,
                        sigma: None,
                        gamma: None,
                        b: Some(b),
                        c: Some(c),
                    });
                }
            }
        }
        v
    }

    /// The distribution of a Cook–Torrance case.
    fn dist_of(p: &ModelParams) -> Distribution {
        let sigma = p.sigma.unwrap_or(0.1);
        match p.model {
            ModelKind::Std => Std::isotropic(sigma, p.gamma.unwrap_or(2.0))
                .map(Into::into)
                .unwrap_or_else(|e| panic!("{e}")),
            ModelKind::Ggx => Ggx::isotropic(sigma)
                .map(Into::into)
                .unwrap_or_else(|e| panic!("{e}")),
            _ => Beckmann::isotropic(sigma)
                .map(Into::into)
                .unwrap_or_else(|e| panic!("{e}")),
        }
    }

    fn shapes(p: &ModelParams, g: &Geometry, smith: Smith, fast: bool) -> Vec<f64> {
        let (mut lam, mut out) = (Vec::new(), Vec::new());
        match p.model {
            ModelKind::Low => {
                let (b, c) = (p.b.unwrap_or(0.0), p.c.unwrap_or(0.0));
                if fast {
                    low_shape(g, p.ni, b, c, &mut out)
                } else {
                    low_reference(g, p.ni, b, c, &mut out)
                }
            }
            _ => {
                let dist = dist_of(p);
                if fast {
                    ct_shape(g, &dist, p.ni, smith, &mut lam, &mut out)
                } else {
                    ct_reference(g, &dist, p.ni, smith, &mut lam, &mut out)
                }
            }
        }
        out
    }

    /// Relative error, with values below 1e-280 (near the subnormal range, where relative
    /// precision is gone in any evaluation) counted as equal.
    fn err(a: f64, b: f64) -> f64 {
        if a.abs().max(b.abs()) < 1e-280 {
            0.0
        } else {
            rel(a, b)
        }
    }

    /// e^y turns an absolute error δ in y into a relative error δ, and y = ln s is itself
    /// rounded to ~2e-16 relative: so two correct evaluations of s agree to
    /// `base` + 4e-16·|ln s| at best.
    fn bound(base: f64, s: f64) -> f64 {
        base + 4e-16 * s.ln().abs().min(800.0)
    }

    #[test]
    fn fast_path_matches_the_reference_kernel_to_1e_13() {
        let (g, _) = set();
        assert!(
            g.min_cos_h >= MIN_COS_H,
            "the default set is in the fast domain"
        );
        for smith in [Smith::Separable, Smith::HeightCorrelated] {
            for p in cases() {
                let fast = shapes(&p, &g, smith, true);
                let refr = shapes(&p, &g, smith, false);
                let worst = fast
                    .iter()
                    .zip(&refr)
                    .map(|(a, b)| err(*a, *b) / bound(1e-13, *b))
                    .fold(0.0, f64::max);
                assert!(worst <= 1.0, "{p:?} {smith:?}: {worst:e} of the bound");
                assert!(fast.iter().all(|v| v.is_finite() && *v >= 0.0));
            }
        }
    }

    #[test]
    fn reference_kernel_matches_the_model_core_to_1e_12() {
        let (g, dirs) = set();
        for smith in [Smith::Separable, Smith::HeightCorrelated] {
            for p in cases() {
                let model = p
                    .to_model_with(smith)
                    .unwrap_or_else(|e| panic!("{p:?}: {e}"));
                let s = shapes(&p, &g, smith, false);
                // Löw's lobe (1 + B(1 − cos θh))^(−C) multiplies the last-bit difference of
                // cos θh (the model core normalises i + o its own way) by up to C·B.
                let base = 1e-12 * (1.0 + p.b.unwrap_or(0.0) * p.c.unwrap_or(0.0) * 1e-5);
                let mut worst = 0.0f64;
                for (k, (i, o)) in dirs.iter().enumerate().step_by(31) {
                    let f = model.eval(*i, *o)[0];
                    let f = if f.is_finite() { f } else { 0.0 };
                    worst = worst.max(err(s[k], f) / bound(base, f));
                }
                assert!(worst <= 1.0, "{p:?} {smith:?}: {worst:e} of the bound");
            }
        }
    }

    #[test]
    fn avx2_and_baseline_builds_give_the_same_bits() {
        if !use_avx2() {
            eprintln!("skipped: this CPU has no AVX2, only the baseline build runs here");
            return;
        }
        let (g, _) = set();
        for smith in [Smith::Separable, Smith::HeightCorrelated] {
            for p in cases() {
                let wide = shapes(&p, &g, smith, true);
                SIMD.with(|s| s.set(false));
                let base = shapes(&p, &g, smith, true);
                SIMD.with(|s| s.set(true));
                let same = wide
                    .iter()
                    .zip(&base)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same && wide.len() == base.len(), "{p:?} {smith:?}");
            }
        }
    }

    #[test]
    fn sums_without_the_shape_have_the_bits_of_the_sum_of_the_shape() {
        // the paper objective's fused pass against l1_sum of the stored shape, on the fast
        // passes (every case) and on the reference ones (ni < 1 leaves the fast domain)
        let (g, _) = set();
        let m: Vec<f64> = (0..g.len())
            .map(|k| ((k * 37 % 101) as f64) * 0.013)
            .collect();
        let mut all = cases();
        all.push(ct(ModelKind::Ggx, 0.9, 0.1, Some(2.0)));
        let (mut lam, mut buf) = (Vec::new(), Vec::new());
        for smith in [Smith::Separable, Smith::HeightCorrelated] {
            for p in &all {
                let s = shapes(p, &g, smith, true);
                let want = l1_sum(&m, &s, 0.01, 0.7);
                let got = match p.model {
                    ModelKind::Low => low_l1(
                        &g,
                        p.ni,
                        p.b.unwrap_or(0.0),
                        p.c.unwrap_or(0.0),
                        &mut buf,
                        (&m, 0.01, 0.7),
                    ),
                    _ => ct_l1(
                        &g,
                        &dist_of(p),
                        p.ni,
                        smith,
                        &mut lam,
                        &mut buf,
                        (&m, 0.01, 0.7),
                    ),
                };
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{p:?} {smith:?}: {got} vs {want}"
                );
            }
        }
        // and the Löw reference pass (ni < 1)
        let s = {
            let mut out = Vec::new();
            low_shape(&g, 0.9, 700.0, 1.9, &mut out);
            out
        };
        let got = low_l1(&g, 0.9, 700.0, 1.9, &mut buf, (&m, 0.01, 0.7));
        assert_eq!(got.to_bits(), l1_sum(&m, &s, 0.01, 0.7).to_bits());
    }

    #[test]
    fn halves_cover_every_pair_once_at_its_offset() {
        // (the default set, which the tests above compare with the reference, is split)
        for n in [0, 5, HALVES_MIN - 1, HALVES_MIN, HALVES_MIN + 3] {
            let mut out = vec![-1.0; n];
            halves(&mut out, &|off, part| {
                for (i, x) in part.iter_mut().enumerate() {
                    *x += 1.0 + (off + i) as f64;
                }
            });
            assert!(out.iter().enumerate().all(|(k, x)| *x == k as f64), "n {n}");
        }
    }

    #[test]
    fn l1_sum_equals_the_plain_sum() {
        let m: Vec<f64> = (0..1003).map(|k| ((k * 37 % 101) as f64) * 0.013).collect();
        let s: Vec<f64> = (0..1003).map(|k| ((k * 53 % 97) as f64) * 0.021).collect();
        let plain: f64 = m
            .iter()
            .zip(&s)
            .map(|(m, s)| (m - 0.1 - 0.7 * s).abs())
            .sum();
        let fast = l1_sum(&m, &s, 0.1, 0.7);
        assert!(rel(fast, plain) < 1e-14, "{fast} {plain}");
        assert_eq!(l1_sum(&[], &[], 0.0, 1.0), 0.0);
    }
}

#[cfg(test)]
mod timing {
    //! `cargo test --release --lib fit::kernel::timing -- --ignored --nocapture`: ns per pair of
    //! the fast and reference kernels (a measurement, not a test).
    use super::*;
    use crate::fit::samples::SampleSpec;
    use std::collections::HashMap;
    use std::time::Instant;

    #[test]
    #[ignore]
    fn kernel_ns_per_pair() {
        let spec = SampleSpec::default();
        let mut g = Geometry::empty();
        let mut index = HashMap::new();
        for i in spec.incidence_dirs() {
            for o in spec.outgoing_dirs() {
                g.push(&i, &o, &mut index);
            }
        }
        let n = g.len() as f64;
        let dists: Vec<(&str, Distribution)> = vec![
            (
                "std",
                Std::isotropic(0.1, 3.0)
                    .map(Into::into)
                    .unwrap_or_else(|e| panic!("{e}")),
            ),
            (
                "ggx",
                Ggx::isotropic(0.1)
                    .map(Into::into)
                    .unwrap_or_else(|e| panic!("{e}")),
            ),
            (
                "beckmann",
                Beckmann::isotropic(0.1)
                    .map(Into::into)
                    .unwrap_or_else(|e| panic!("{e}")),
            ),
        ];
        // the median of 51 calls, on one thread (a set this size would otherwise run its pass
        // in two halves on both cores, and the figure would depend on what the other core does)
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap_or_else(|e| panic!("{e}"));
        one.install(|| measure(&g, &dists, n));
    }

    fn measure(g: &Geometry, dists: &[(&str, Distribution)], n: f64) {
        let (mut lam, mut out) = (Vec::new(), Vec::new());
        let time = |f: &mut dyn FnMut()| {
            let mut t: Vec<f64> = (0..51)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64()
                })
                .collect();
            t.sort_by(f64::total_cmp);
            t[25] / n * 1e9
        };
        let simd = |on: bool| SIMD.with(|s| s.set(on));
        for (name, d) in dists {
            let fast = time(&mut || ct_shape(g, d, 1.5, Smith::Separable, &mut lam, &mut out));
            simd(false);
            let base = time(&mut || ct_shape(g, d, 1.5, Smith::Separable, &mut lam, &mut out));
            simd(true);
            let refr = time(&mut || ct_reference(g, d, 1.5, Smith::Separable, &mut lam, &mut out));
            let lam_only = time(&mut || match d {
                Distribution::Std(x) => lambdas(g, x, &mut lam),
                Distribution::Ggx(x) => lambdas(g, x, &mut lam),
                Distribution::Beckmann(x) => lambdas(g, x, &mut lam),
            });
            println!(
                "{name:9} avx2 {fast:6.2}  baseline {base:6.2}  reference {refr:6.2} ns/pair  (of which Λ {lam_only:5.2})"
            );
        }
        let fast = time(&mut || low_shape(g, 1.5, 700.0, 1.9, &mut out));
        simd(false);
        let base = time(&mut || low_shape(g, 1.5, 700.0, 1.9, &mut out));
        simd(true);
        let refr = time(&mut || low_reference(g, 1.5, 700.0, 1.9, &mut out));
        println!("low       avx2 {fast:6.2}  baseline {base:6.2}  reference {refr:6.2} ns/pair");
        let m = out.clone();
        let l1 = time(&mut || {
            std::hint::black_box(l1_sum(&m, &out, 0.1, 0.5));
        });
        println!("l1_sum         {l1:6.2} ns/pair");
    }
}
