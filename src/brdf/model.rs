//! The full reflectance models of docs/conventions.md: Cook–Torrance (seed eq. 1) with any
//! [`Distribution`] and a choice of Smith G, and Löw's ABC model (seed eq. 2–3) with the
//! V-cavity term and the π normalisation; the enum [`Model`] evaluates either at (i, o) for RGB
//! parameters.
//!
//! Owns: how the terms combine. Must not touch: parameter parsing (params.rs), I/O.

use super::fresnel::{fresnel_conductor, fresnel_dielectric, g_ts};
use super::ndf::Distribution;
use super::vec3::Vec3;
use std::f64::consts::FRAC_1_PI;

/// Which Smith geometric attenuation a Cook–Torrance model uses (docs/std-math.md §3.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Smith {
    /// G = G1(i, h)·G1(o, h): the default (docs/conventions.md, Smith form; bbm's `ribardiere`).
    #[default]
    Separable,
    /// G = χ⁺(i·h)χ⁺(o·h)/(1 + Λ(i) + Λ(o)).
    HeightCorrelated,
}

/// The Fresnel term of a model (docs/conventions.md, Fresnel): the seed's dielectric with one
/// real index ni, or a conductor with a complex index η_c + iκ_c per channel. A conductor with
/// κ_c = 0 and η_c = ni in every channel gives the dielectric's values bit for bit
/// ([`fresnel_conductor`] is [`fresnel_dielectric`] at κ = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FresnelTerm {
    /// F(c, ni), the same in every channel.
    Dielectric {
        /// Real relative index.
        ni: f64,
    },
    /// F(c, η_c + iκ_c) per channel.
    Conductor {
        /// Real part η per channel.
        eta: [f64; 3],
        /// Imaginary part κ ≥ 0 per channel.
        kappa: [f64; 3],
    },
}

impl FresnelTerm {
    /// F per channel at c = |i·h|.
    #[inline]
    pub fn eval(&self, c: f64) -> [f64; 3] {
        match *self {
            FresnelTerm::Dielectric { ni } => [fresnel_dielectric(c, ni); 3],
            FresnelTerm::Conductor { eta, kappa } => {
                std::array::from_fn(|k| fresnel_conductor(c, eta[k], kappa[k]))
            }
        }
    }
}

/// Cook–Torrance: f = ρ/π + ρs·F(|i·h|)·D(h)·G(i,o,h)/(4|i·n||o·n|).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CookTorrance {
    /// Diffuse albedo per channel.
    pub rho: [f64; 3],
    /// Specular factor ρs per channel.
    pub ks: [f64; 3],
    /// The Fresnel term.
    pub fresnel: FresnelTerm,
    /// The microfacet distribution of h.
    pub dist: Distribution,
    /// The Smith G form.
    pub smith: Smith,
}

/// Löw et al.'s ABC model: f = ρ/π + F(|i·h|)·A·(1 + B(1−|h·n|))^(−C)·G_TS/(π|i·n||o·n|).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Low {
    /// Diffuse albedo per channel.
    pub rho: [f64; 3],
    /// Lobe height A per channel.
    pub a: [f64; 3],
    /// The Fresnel term.
    pub fresnel: FresnelTerm,
    /// Lobe sharpness B.
    pub b: f64,
    /// Lobe fall-off exponent C.
    pub c: f64,
}

/// An evaluable model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// Cook–Torrance with STD, GGX or Beckmann.
    CookTorrance(CookTorrance),
    /// Löw's ABC model.
    Low(Low),
}

/// Every term of one evaluation, for `facetfit eval` and for checking a value by hand.
/// Cook–Torrance terms that Löw's model does not have are `None` there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// The half vector h = (i+o)/‖i+o‖.
    pub h: Vec3,
    /// D(h) (Cook–Torrance only).
    pub d: Option<f64>,
    /// Λ(i) (Cook–Torrance only).
    pub lambda_i: Option<f64>,
    /// Λ(o) (Cook–Torrance only).
    pub lambda_o: Option<f64>,
    /// G1(i, h) (Cook–Torrance only).
    pub g1_i: Option<f64>,
    /// G1(o, h) (Cook–Torrance only).
    pub g1_o: Option<f64>,
    /// Löw's lobe shape (1 + B(1−h_z))^(−C) without A (Löw only).
    pub s: Option<f64>,
    /// The geometric term G (Smith for Cook–Torrance, V-cavity for Löw).
    pub g: f64,
    /// Fresnel F(|i·h|) per channel (three equal values for a dielectric).
    pub f_fresnel: [f64; 3],
    /// The RGB BRDF value f(i, o) in sr⁻¹.
    pub f: [f64; 3],
}

/// The Fresnel cosine |i·h|, averaged over both sides so that f(i,o) = f(o,i) holds exactly
/// under round-off (h itself is symmetric: i + o = o + i in floating point).
#[inline]
fn fresnel_cos(i: Vec3, o: Vec3, h: Vec3) -> f64 {
    0.5 * (i.dot(h).abs() + o.dot(h).abs())
}

impl CookTorrance {
    /// f(i, o) per channel; 0 when either direction is at or below the horizon.
    pub fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3] {
        if i.z <= 0.0 || o.z <= 0.0 {
            return [0.0; 3];
        }
        let h = (i + o).normalize();
        let spec = self.specular(i, o, h, self.dist.lambda(i), self.dist.lambda(o));
        std::array::from_fn(|c| self.rho[c] * FRAC_1_PI + self.ks[c] * spec[c])
    }

    /// F·D·G/(4 i_z o_z) per channel for precomputed Λ(i), Λ(o): the hot path of a fitter that
    /// caches Λ per direction. Requires i_z, o_z > 0 and h = normalize(i + o).
    #[inline]
    pub fn specular(&self, i: Vec3, o: Vec3, h: Vec3, lambda_i: f64, lambda_o: f64) -> [f64; 3] {
        let g = self.g_from_lambdas(i, o, h, lambda_i, lambda_o);
        let d = self.dist.d(h);
        let ff = self.fresnel.eval(fresnel_cos(i, o, h));
        ff.map(|f| f * d * g / (4.0 * i.z * o.z))
    }

    fn g_from_lambdas(&self, i: Vec3, o: Vec3, h: Vec3, li: f64, lo: f64) -> f64 {
        if i.dot(h) <= 0.0 || o.dot(h) <= 0.0 {
            return 0.0;
        }
        match self.smith {
            Smith::Separable => 1.0 / ((1.0 + li) * (1.0 + lo)),
            Smith::HeightCorrelated => 1.0 / (1.0 + li + lo),
        }
    }

    /// Every term at (i, o); `None` when either direction is at or below the horizon.
    pub fn eval_terms(&self, i: Vec3, o: Vec3) -> Option<Terms> {
        if i.z <= 0.0 || o.z <= 0.0 {
            return None;
        }
        let h = (i + o).normalize();
        let li = self.dist.lambda(i);
        let lo = self.dist.lambda(o);
        let g = self.g_from_lambdas(i, o, h, li, lo);
        let ff = self.fresnel.eval(fresnel_cos(i, o, h));
        let d = self.dist.d(h);
        let spec = ff.map(|f| f * d * g / (4.0 * i.z * o.z));
        Some(Terms {
            h,
            d: Some(d),
            lambda_i: Some(li),
            lambda_o: Some(lo),
            g1_i: Some(self.dist.g1(i, h)),
            g1_o: Some(self.dist.g1(o, h)),
            s: None,
            g,
            f_fresnel: ff,
            f: std::array::from_fn(|c| self.rho[c] * FRAC_1_PI + self.ks[c] * spec[c]),
        })
    }
}

impl Low {
    /// The lobe shape (1 + B(1 − h_z))^(−C) = exp(−C·log1p(B(1 − h_z))), without A.
    #[inline]
    pub fn lobe(&self, hz: f64) -> f64 {
        (-self.c * (self.b * (1.0 - hz)).ln_1p()).exp()
    }

    /// F·S/A·G_TS/(π i_z o_z) per channel (multiply by A per channel).
    #[inline]
    pub fn specular(&self, i: Vec3, o: Vec3, h: Vec3) -> [f64; 3] {
        let (s, g) = (self.lobe(h.z), g_ts(i, o, h));
        let ff = self.fresnel.eval(fresnel_cos(i, o, h));
        ff.map(|f| f * s * g * FRAC_1_PI / (i.z * o.z))
    }

    /// f(i, o) per channel; 0 when either direction is at or below the horizon.
    pub fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3] {
        if i.z <= 0.0 || o.z <= 0.0 {
            return [0.0; 3];
        }
        let h = (i + o).normalize();
        let spec = self.specular(i, o, h);
        std::array::from_fn(|c| self.rho[c] * FRAC_1_PI + self.a[c] * spec[c])
    }

    /// Every term at (i, o); `None` when either direction is at or below the horizon.
    pub fn eval_terms(&self, i: Vec3, o: Vec3) -> Option<Terms> {
        if i.z <= 0.0 || o.z <= 0.0 {
            return None;
        }
        let h = (i + o).normalize();
        let ff = self.fresnel.eval(fresnel_cos(i, o, h));
        let s = self.lobe(h.z);
        let g = g_ts(i, o, h);
        let spec = ff.map(|f| f * s * g * FRAC_1_PI / (i.z * o.z));
        Some(Terms {
            h,
            d: None,
            lambda_i: None,
            lambda_o: None,
            g1_i: None,
            g1_o: None,
            s: Some(s),
            g,
            f_fresnel: ff,
            f: std::array::from_fn(|c| self.rho[c] * FRAC_1_PI + self.a[c] * spec[c]),
        })
    }
}

impl Model {
    /// f(i, o) per channel (sr⁻¹); 0 when either direction is at or below the horizon.
    #[inline]
    pub fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3] {
        match self {
            Model::CookTorrance(m) => m.eval(i, o),
            Model::Low(m) => m.eval(i, o),
        }
    }

    /// Every term at (i, o); `None` when either direction is at or below the horizon.
    pub fn eval_terms(&self, i: Vec3, o: Vec3) -> Option<Terms> {
        match self {
            Model::CookTorrance(m) => m.eval_terms(i, o),
            Model::Low(m) => m.eval_terms(i, o),
        }
    }

    /// The diffuse albedo ρ per channel.
    pub fn rho(&self) -> [f64; 3] {
        match self {
            Model::CookTorrance(m) => m.rho,
            Model::Low(m) => m.rho,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brdf::{Beckmann, Ggx, Std};

    /// The fitter's hot path (Λ cached per direction via z, then `specular`) must give exactly
    /// what `eval` gives.
    #[test]
    fn cached_lambda_path_matches_eval() {
        let dists: [Distribution; 4] = [
            Std::isotropic(0.3, 1.6).unwrap().into(),
            Std::new(0.1, 0.4, 30.0).unwrap().into(),
            Ggx::isotropic(0.2).unwrap().into(),
            Beckmann::isotropic(0.5).unwrap().into(),
        ];
        for dist in dists {
            for smith in [Smith::Separable, Smith::HeightCorrelated] {
                let m = CookTorrance {
                    rho: [0.1, 0.2, 0.3],
                    ks: [1.0, 2.0, 0.5],
                    fresnel: FresnelTerm::Dielectric { ni: 1.5 },
                    dist,
                    smith,
                };
                for (ti, to, po) in [(10.0, 20.0, 180.0), (45.0, 80.0, 30.0), (89.0, 0.0, 0.0)] {
                    let i = Vec3::from_spherical_deg(ti, 0.0);
                    let o = Vec3::from_spherical_deg(to, po);
                    let (li, lo) = (dist.lambda_from_z(dist.z(i)), dist.lambda_from_z(dist.z(o)));
                    // GGX forms w = 1/z² from the components in `lambda`: equal to an ulp.
                    assert!((li - dist.lambda(i)).abs() <= 1e-15 * li);
                    let h = (i + o).normalize();
                    let spec = m.specular(i, o, h, li, lo);
                    let f = m.eval(i, o);
                    for (c, fc) in f.iter().enumerate() {
                        let expect = m.rho[c] * FRAC_1_PI + m.ks[c] * spec[c];
                        assert!((fc - expect).abs() <= 1e-14 * expect.abs());
                    }
                    let t = m.eval_terms(i, o).unwrap();
                    assert_eq!(t.f, f);
                }
            }
        }
    }

    /// A conductor's f against a hand-built ρ/π + ρs·F_c·D·G1(i)G1(o)/(4 i_z o_z) per channel
    /// (F_c from `fresnel_conductor`, D and G1 from the distribution), and κ = 0 with η = ni
    /// against the dielectric model, bit for bit.
    #[test]
    fn conductor_models_match_a_hand_built_evaluation() {
        let eta = [0.18, 1.2, 3.18];
        let kappa = [3.42, 7.26, 3.33];
        let dists: [Distribution; 3] = [
            Std::isotropic(0.3, 1.6).unwrap().into(),
            Ggx::isotropic(0.2).unwrap().into(),
            Beckmann::isotropic(0.5).unwrap().into(),
        ];
        for (ti, to, po) in [(10.0, 20.0, 180.0), (45.0, 80.0, 30.0), (85.0, 60.0, 0.0)] {
            let i = Vec3::from_spherical_deg(ti, 0.0);
            let o = Vec3::from_spherical_deg(to, po);
            let h = (i + o).normalize();
            let c = 0.5 * (i.dot(h).abs() + o.dot(h).abs());
            for dist in dists {
                let m = CookTorrance {
                    rho: [0.1, 0.2, 0.3],
                    ks: [1.0, 2.0, 0.5],
                    fresnel: FresnelTerm::Conductor { eta, kappa },
                    dist,
                    smith: Smith::Separable,
                };
                let f = m.eval(i, o);
                let dg = dist.d(h) * dist.g1(i, h) * dist.g1(o, h) / (4.0 * i.z * o.z);
                for k in 0..3 {
                    let want = m.rho[k] * FRAC_1_PI
                        + m.ks[k] * fresnel_conductor(c, eta[k], kappa[k]) * dg;
                    assert!(
                        (f[k] - want).abs() <= 1e-13 * want,
                        "{k}: {} vs {want}",
                        f[k]
                    );
                }
                let diel = CookTorrance {
                    fresnel: FresnelTerm::Dielectric { ni: 1.7 },
                    ..m
                };
                let zero = CookTorrance {
                    fresnel: FresnelTerm::Conductor {
                        eta: [1.7; 3],
                        kappa: [0.0; 3],
                    },
                    ..m
                };
                assert_eq!(
                    diel.eval(i, o).map(f64::to_bits),
                    zero.eval(i, o).map(f64::to_bits)
                );
            }
            let low = Low {
                rho: [0.1, 0.2, 0.3],
                a: [5.0, 1.0, 2.0],
                fresnel: FresnelTerm::Conductor { eta, kappa },
                b: 50.0,
                c: 0.7,
            };
            let f = low.eval(i, o);
            let q = low.lobe(h.z) * g_ts(i, o, h) * FRAC_1_PI / (i.z * o.z);
            for k in 0..3 {
                let want =
                    low.rho[k] * FRAC_1_PI + low.a[k] * fresnel_conductor(c, eta[k], kappa[k]) * q;
                assert!(
                    (f[k] - want).abs() <= 1e-13 * want,
                    "low {k}: {} vs {want}",
                    f[k]
                );
            }
            let diel = Low {
                fresnel: FresnelTerm::Dielectric { ni: 1.3 },
                ..low
            };
            let zero = Low {
                fresnel: FresnelTerm::Conductor {
                    eta: [1.3; 3],
                    kappa: [0.0; 3],
                },
                ..low
            };
            assert_eq!(
                diel.eval(i, o).map(f64::to_bits),
                zero.eval(i, o).map(f64::to_bits)
            );
        }
    }
}
