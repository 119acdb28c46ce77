//! Shape adapters: a lobe's shape parameters ([`Shape`]) as the distribution and the kernel pass
//! that evaluate it. Both presets and the scoring of a fit go through these two functions.
//!
//! Owns: [`Shape`] and its mapping to a distribution. Must not touch: the search, the factors.

use crate::brdf::{Beckmann, Distribution, Ggx, ModelKind, Smith, Std, fresnel_conductor};
use crate::fit::samples::Geometry;

/// The shape parameters of a lobe (what the red channel fits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shape {
    /// Refractive index; with a conductor's `kappa` > 0, the real part η of its index.
    pub ni: f64,
    /// The imaginary part κ of a conductor's index; 0 is the dielectric with index `ni`, which
    /// is evaluated exactly as a dielectric shape (bit for bit).
    pub kappa: f64,
    /// Roughness σ (Cook–Torrance).
    pub sigma: f64,
    /// STD γ; `None` is γ = ∞ (Beckmann).
    pub gamma: Option<f64>,
    /// Löw's B.
    pub b: f64,
    /// Löw's C.
    pub c: f64,
}

/// The distribution of a Cook–Torrance shape; `None` for Löw or an invalid shape.
pub(crate) fn distribution(kind: ModelKind, sh: &Shape) -> Option<Distribution> {
    match kind {
        ModelKind::Std => match sh.gamma {
            Some(g) => Std::isotropic(sh.sigma, g).ok().map(Into::into),
            None => Beckmann::isotropic(sh.sigma).ok().map(Into::into),
        },
        ModelKind::Ggx => Ggx::isotropic(sh.sigma).ok().map(Into::into),
        ModelKind::Beckmann => Beckmann::isotropic(sh.sigma).ok().map(Into::into),
        ModelKind::Low => None,
    }
}

/// Fill `s` with the shape of `sh` (`lam` holds the Λ table); false when the shape is not
/// evaluable.
pub(crate) fn fill_shape(
    kind: ModelKind,
    sh: &Shape,
    g: &Geometry,
    smith: Smith,
    lam: &mut Vec<f64>,
    s: &mut Vec<f64>,
) -> bool {
    if sh.kappa != 0.0 {
        if !fill_q(kind, sh, g, smith, lam, s) {
            return false;
        }
        apply_conductor(g, sh.ni, sh.kappa, s);
        return true;
    }
    if kind == ModelKind::Low {
        super::low_shape(g, sh.ni, sh.b, sh.c, s);
        return true;
    }
    match distribution(kind, sh) {
        Some(d) => {
            super::ct_shape(g, &d, sh.ni, smith, lam, s);
            true
        }
        None => false,
    }
}

/// Fill `q` with Q_k, the shape of `sh` without its Fresnel factor (`ni` and `kappa` unused);
/// false when the shape is not evaluable.
pub(crate) fn fill_q(
    kind: ModelKind,
    sh: &Shape,
    g: &Geometry,
    smith: Smith,
    lam: &mut Vec<f64>,
    q: &mut Vec<f64>,
) -> bool {
    if kind == ModelKind::Low {
        super::low_q(g, sh.b, sh.c, q);
        return true;
    }
    match distribution(kind, sh) {
        Some(d) => {
            super::ct_q(g, &d, smith, lam, q);
            true
        }
        None => false,
    }
}

/// s_k = F(|i·h|_k, η + iκ) · Q_k in place, from Q_k in `s`: the conductor's shape. Q_k is finite
/// and F ∈ [0, 1], so nothing non-finite can appear; the guard keeps it so regardless.
pub(crate) fn apply_conductor(g: &Geometry, eta: f64, kappa: f64, s: &mut [f64]) {
    for (v, c) in s.iter_mut().zip(&g.i_dot_h) {
        let x = fresnel_conductor(*c, eta, kappa) * *v;
        *v = if x.is_finite() { x } else { 0.0 };
    }
}

/// Σ_k |m_k − a − b·s_k| of the shape of `sh` without storing it (the `paper` objective's
/// case: both factors fixed), bit for bit [`super::l1_sum`] after [`fill_shape`]; `None` when
/// the shape is not evaluable.
pub(crate) fn shape_l1(
    kind: ModelKind,
    sh: &Shape,
    g: &Geometry,
    smith: Smith,
    (lam, s): (&mut Vec<f64>, &mut Vec<f64>),
    mab: (&[f64], f64, f64),
) -> Option<f64> {
    if sh.kappa != 0.0 {
        let (lam, s) = (lam, s);
        return fill_shape(kind, sh, g, smith, lam, s)
            .then(|| super::l1_sum(mab.0, s, mab.1, mab.2));
    }
    if kind == ModelKind::Low {
        return Some(super::low_l1(g, sh.ni, sh.b, sh.c, s, mab));
    }
    let d = distribution(kind, sh)?;
    Some(super::ct_l1(g, &d, sh.ni, smith, lam, s, mab))
}
