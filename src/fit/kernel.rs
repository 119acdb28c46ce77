//! The fitter's fast evaluation of a lobe's shape over a precomputed sample set.
//!
//! With the shape parameters fixed, every model of the crate is f_k = ρ/π + factor · s_k, where
//! the shape s_k is
//! - Cook–Torrance: F(|i·h|, ni) · D(h) · G(i, o) / (4 cos θi cos θo), G separable Smith
//!   1/((1+Λi)(1+Λo)) or height-correlated 1/(1+Λi+Λo);
//! - Löw: F(|i·h|, ni) · (1 + B(1 − cos θh))^(−C) · G_TS / (π cos θi cos θo).
//!
//! Λ is evaluated once per distinct direction cosine of the set (the distributions are isotropic),
//! not twice per pair: 1,269 calls instead of 98,320 on the default set. Everything else uses
//! the geometry precomputed once per material, and the distribution is matched once per call, not
//! per pair. The formulas are the model core's (`brdf`); the values equal `Model::eval` to
//! round-off (tested in `tests/fit_kernel.rs`).
//!
//! Owns: this evaluation. Must not touch: the formulas' definitions (they live in `brdf`).

use super::samples::Geometry;
use crate::brdf::{Beckmann, Distribution, Ggx, Smith, Std, Vec3, fresnel_dielectric};

/// An isotropic microfacet distribution as the kernel needs it.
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

fn ct_generic<L: Lobe>(
    g: &Geometry,
    lobe: &L,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    lam.clear();
    lam.extend(
        g.lam_cos
            .iter()
            .zip(&g.lam_sin)
            .map(|(&c, &s)| lobe.lambda(Vec3::new(s, 0.0, c))),
    );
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

/// Cook–Torrance shape s_k for every pair into `out`; `lam` is scratch for Λ per direction.
pub(crate) fn ct_shape(
    g: &Geometry,
    dist: &Distribution,
    ni: f64,
    smith: Smith,
    lam: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    match dist {
        Distribution::Std(d) => ct_generic(g, d, ni, smith, lam, out),
        Distribution::Ggx(d) => ct_generic(g, d, ni, smith, lam, out),
        Distribution::Beckmann(d) => ct_generic(g, d, ni, smith, lam, out),
    }
}

/// Löw shape s_k for every pair into `out`.
pub(crate) fn low_shape(g: &Geometry, ni: f64, b: f64, c: f64, out: &mut Vec<f64>) {
    out.clear();
    out.reserve(g.len());
    let inv_pi = std::f64::consts::FRAC_1_PI;
    for k in 0..g.len() {
        let s = (-c * (b * (1.0 - g.cos_h[k])).ln_1p()).exp();
        let v = fresnel_dielectric(g.i_dot_h[k], ni) * s * g.g_ts[k] * 4.0 * g.inv_4cc[k] * inv_pi;
        out.push(finite_or_zero(v));
    }
}
