//! Branch-free e^y and ln(1 + u) that the compiler vectorises: classic Cody–Waite reduction
//! with a Taylor / fdlibm polynomial, no table and no call, so a loop calling them stays
//! straight-line arithmetic. Accuracy is tested against libm (`kernel::tests`).
//!
//! Owns: these two functions and their constants. Must not touch: the passes.

use std::f64::consts::LOG2_E;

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
    // take a slow microcode path for each. Values above −746 are computed unchanged.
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
