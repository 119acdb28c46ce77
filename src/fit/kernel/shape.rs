//! Shape adapters: a lobe's shape parameters ([`Shape`]) as the distribution and the kernel pass
//! that evaluate it. Both presets and the scoring of a fit go through these two functions.
//!
//! Owns: [`Shape`] and its mapping to a distribution. Must not touch: the search, the factors.

use crate::brdf::{Beckmann, Distribution, Ggx, ModelKind, Smith, Std};
use crate::fit::samples::Geometry;

/// The shape parameters of a lobe (what the red channel fits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Shape {
    /// Refractive index.
    pub ni: f64,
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
    if kind == ModelKind::Low {
        return Some(super::low_l1(g, sh.ni, sh.b, sh.c, s, mab));
    }
    let d = distribution(kind, sh)?;
    Some(super::ct_l1(g, &d, sh.ni, smith, lam, s, mab))
}
