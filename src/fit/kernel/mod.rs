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
//!   overlaps the long dependency chains of several vectors, with the same operations in the
//!   same order as one loop over the whole formula. The passes are compiled twice, for baseline x86-64 (SSE2,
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

pub mod probe;
pub(crate) mod shape;
#[cfg(test)]
mod tests;
mod vmath;

pub(crate) use vmath::{exp_v, ln1p_v};

use super::samples::Geometry;
use crate::brdf::{Beckmann, Distribution, Ggx, Smith, Std, Vec3, fresnel_dielectric};
use std::f64::consts::{FRAC_1_PI, PI};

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
    ni: Option<f64>,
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
        let f = ni.map_or(1.0, |ni| fresnel_dielectric(g.i_dot_h[k], ni));
        let v = f * lobe.d(h) * gg * g.inv_4cc[k];
        out.push(finite_or_zero(v));
    }
}

/// The reference Cook–Torrance shape s_k (see the module doc); `ni` `None` leaves the Fresnel
/// factor out (Q_k).
pub(crate) fn ct_reference(
    g: &Geometry,
    dist: &Distribution,
    ni: Option<f64>,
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

/// The reference Löw shape s_k; `ni` `None` leaves the Fresnel factor out (Q_k).
pub(crate) fn low_reference(g: &Geometry, ni: Option<f64>, b: f64, c: f64, out: &mut Vec<f64>) {
    out.clear();
    out.reserve(g.len());
    for k in 0..g.len() {
        let s = (-c * (b * (1.0 - g.cos_h[k])).ln_1p()).exp();
        let f = ni.map_or(1.0, |ni| fresnel_dielectric(g.i_dot_h[k], ni));
        let v = f * s * g.g_ts[k] * 4.0 * g.inv_4cc[k] * FRAC_1_PI;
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

/// F of every pair of a block into `out`: [`fresnel_v`] with nn = (ni − 1)(ni + 1), or 1 for
/// `None` (the shape without its Fresnel factor, Q_k, which a conductor multiplies by its own F).
#[inline(always)]
fn fresnel_block(idh: &[f64], nn: Option<f64>, out: &mut [f64]) {
    match nn {
        Some(nn) => {
            for (o, c) in out.iter_mut().zip(idh) {
                *o = fresnel_v(*c, nn);
            }
        }
        None => out.fill(1.0),
    }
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
/// so the bits are the same. A block of 128 is 1 KiB of stack per stage buffer.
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
    nn: Option<f64>,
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
        fresnel_block(idh, nn, out);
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
fn low_pass(g: &Geometry, nn: Option<f64>, b: f64, c: f64, off: usize, out: &mut [f64]) {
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
        fresnel_block(idh, nn, out);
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
        nn: Option<f64>,
        gdir: &[f64],
        off: usize,
        out: &mut [f64],
    ) {
        super::ct_pass::<D, SEPARABLE>(g, d, nn, gdir, off, out)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn low_pass(
        g: &Geometry,
        nn: Option<f64>,
        b: f64,
        c: f64,
        off: usize,
        out: &mut [f64],
    ) {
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
    nn: Option<f64>,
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

fn low_pass_dispatch(g: &Geometry, nn: Option<f64>, b: f64, c: f64, sink: Sink, simd: bool) {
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
    ni: Option<f64>,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: Sink,
) {
    lambdas(g, lobe, lam);
    let nn = ni.map(|ni| (ni - 1.0) * (ni + 1.0));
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
    ct_into(g, dist, Some(ni), smith, lam, Sink::Shape(out))
}

/// Q_k, the Cook–Torrance shape without its Fresnel factor, for every pair into `out` (a
/// conductor's shape is F_c(|i·h|)·Q_k).
pub(crate) fn ct_q(
    g: &Geometry,
    dist: &Distribution,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    ct_into(g, dist, None, smith, lam, Sink::Shape(out))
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
        Some(ni),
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
    ni: Option<f64>,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: Sink,
) {
    if !(g.min_cos_h >= MIN_COS_H && ni.is_none_or(|ni| ni >= 1.0)) {
        return out.reference(|s| ct_reference(g, dist, ni, smith, lam, s));
    }
    match dist {
        // above the limit STD evaluates as Beckmann (docs/std-math.md §4), here as in the core
        Distribution::Std(dd) => match dd.beckmann_path() {
            Some(b) => {
                let (inv_s2, inv_norm) = iso_consts(b.alpha_x());
                ct_fast(g, &b, &BeckmannD { inv_s2, inv_norm }, ni, smith, lam, out)
            }
            None => {
                let (inv_s2, inv_norm) = iso_consts(dd.sigma_x());
                let gamma = dd.gamma();
                let d = StdD {
                    gamma,
                    k: inv_s2 * (1.0 / (gamma - 1.0)),
                    inv_norm,
                };
                ct_fast(g, dd, &d, ni, smith, lam, out)
            }
        },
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
    low_into(g, Some(ni), b, c, Sink::Shape(out))
}

/// Q_k, the Löw shape without its Fresnel factor, for every pair into `out`.
pub(crate) fn low_q(g: &Geometry, b: f64, c: f64, out: &mut Vec<f64>) {
    low_into(g, None, b, c, Sink::Shape(out))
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
    low_into(g, Some(ni), b, c, sink);
    sum
}

fn low_into(g: &Geometry, ni: Option<f64>, b: f64, c: f64, out: Sink) {
    if !(ni.is_none_or(|ni| ni >= 1.0) && b >= 0.0 && c >= 0.0 && b.is_finite() && c.is_finite()) {
        return out.reference(|s| low_reference(g, ni, b, c, s));
    }
    let nn = ni.map(|ni| (ni - 1.0) * (ni + 1.0));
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
