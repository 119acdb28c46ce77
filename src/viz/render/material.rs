//! What the integrator shades with: a measured table (nearest-cell lookup, cosine-weighted
//! sampling) or an analytic model (its own sampler mixed with cosine-weighted sampling of the
//! diffuse term). Every sampler comes with the exact pdf of the direction it returns, for
//! multiple importance sampling.
//!
//! Directions are in the local shading frame (n = (0, 0, 1)); `o` is the view (towards the
//! camera), `i` the light direction, both pointing away from the surface.
//!
//! Owns: the BRDF-sampling strategies and their pdfs. Must not touch: the environment, the
//! camera, images.

use crate::brdf::{CookTorrance, Low, Model, Vec3, pdf_reflected};
use crate::merl::Merl;
use rand::{Rng, RngExt};
use std::f64::consts::{FRAC_1_PI, PI};

/// A BRDF with a sampler: f, a direction drawn for a view, and the pdf of any direction. What
/// depends on the view alone (Smith's Λ(o), the strategies' mixture weight) is computed once
/// per sample position in [`Material::view`].
pub(super) trait Material: Sync {
    /// The per-view quantities.
    type View;
    /// Prepare the view `o` (o_z > 0).
    fn view(&self, o: Vec3) -> Self::View;
    /// f(i, o) per channel (1/sr, no cosine); 0 at or below the horizon.
    fn eval(&self, v: &Self::View, i: Vec3) -> [f64; 3];
    /// A light direction for the view. It may lie below the horizon (a wasted sample, whose
    /// contribution is 0); its pdf is [`Material::pdf`].
    fn sample<R: Rng>(&self, v: &Self::View, rng: &mut R) -> Vec3;
    /// The pdf w.r.t. solid angle of `i` under [`Material::sample`], for i above the horizon
    /// (0 below it).
    fn pdf(&self, v: &Self::View, i: Vec3) -> f64;
}

/// A cosine-weighted direction of the upper hemisphere, pdf i_z/π.
#[inline]
fn cosine_hemisphere(u1: f64, u2: f64) -> Vec3 {
    let r = u1.sqrt();
    let (s, c) = (2.0 * PI * u2).sin_cos();
    Vec3::new(r * c, r * s, (1.0 - u1).max(0.0).sqrt())
}

/// The measured table: nearest-cell lookup, invalid cells as 0, cosine sampling.
pub(super) struct Measured<'a>(pub &'a Merl);

impl Material for Measured<'_> {
    type View = Vec3;

    fn view(&self, o: Vec3) -> Vec3 {
        o
    }

    fn eval(&self, o: &Vec3, i: Vec3) -> [f64; 3] {
        self.0.lookup(i, *o).unwrap_or([0.0; 3])
    }

    fn sample<R: Rng>(&self, _o: &Vec3, rng: &mut R) -> Vec3 {
        cosine_hemisphere(rng.random::<f64>(), rng.random::<f64>())
    }

    fn pdf(&self, _o: &Vec3, i: Vec3) -> f64 {
        i.z.max(0.0) * FRAC_1_PI
    }
}

/// The probability of the specular strategy given estimates of the diffuse and specular
/// albedos: their share, kept in [0.1, 0.9] when both lobes are present so neither strategy
/// vanishes, exactly 0 or 1 when a lobe is absent (a Lambertian surface is then sampled
/// exactly by its cosine).
fn specular_share(diffuse: f64, specular: f64) -> f64 {
    match (diffuse > 0.0, specular > 0.0) {
        (false, false) => 0.5,
        (true, false) => 0.0,
        (false, true) => 1.0,
        (true, true) => (specular / (diffuse + specular)).clamp(0.1, 0.9),
    }
}

fn mean(v: [f64; 3]) -> f64 {
    (v[0] + v[1] + v[2]) / 3.0
}

/// An analytic model with its own importance sampling.
pub(super) struct Analytic(pub Model);

/// The view of an analytic model: o, the specular strategy's probability, and Λ(o) for
/// Cook–Torrance (0 for Löw, unused).
pub(super) struct ModelView {
    o: Vec3,
    share: f64,
    lambda_o: f64,
}

impl Material for Analytic {
    type View = ModelView;

    /// The specular strategy's probability: diffuse albedo mean(ρ) against the specular lobe's
    /// rough albedo, mean(ks·F(o_z)) for Cook–Torrance and mean(A·F(o_z))·8I for Löw
    /// (∫ f_s cos dω_i ≈ 4A·F·∫S dω_h/π, with ∫S dω_h = 2πI).
    fn view(&self, o: Vec3) -> ModelView {
        match &self.0 {
            Model::CookTorrance(m) => {
                let f = m.fresnel.eval(o.z);
                let s = mean(std::array::from_fn(|c| m.ks[c] * f[c]));
                ModelView {
                    o,
                    share: specular_share(mean(m.rho), s),
                    lambda_o: m.dist.lambda(o),
                }
            }
            Model::Low(m) => {
                let f = m.fresnel.eval(o.z);
                let s = mean(std::array::from_fn(|c| m.a[c] * f[c])) * 8.0 * m.lobe_integral();
                ModelView {
                    o,
                    share: specular_share(mean(m.rho), s),
                    lambda_o: 0.0,
                }
            }
        }
    }

    /// `Model::eval`, with Λ(o) from the view for Cook–Torrance (the same value it computes).
    fn eval(&self, v: &ModelView, i: Vec3) -> [f64; 3] {
        let o = v.o;
        match &self.0 {
            Model::CookTorrance(m) => {
                if i.z <= 0.0 || o.z <= 0.0 {
                    return [0.0; 3];
                }
                let h = (i + o).normalize();
                let spec = m.specular(i, o, h, m.dist.lambda(i), v.lambda_o);
                std::array::from_fn(|c| m.rho[c] * FRAC_1_PI + m.ks[c] * spec[c])
            }
            Model::Low(m) => m.eval(i, o),
        }
    }

    fn sample<R: Rng>(&self, v: &ModelView, rng: &mut R) -> Vec3 {
        if rng.random::<f64>() < v.share {
            let h = match &self.0 {
                Model::CookTorrance(CookTorrance { dist, .. }) => dist.sample_visible(v.o, rng),
                Model::Low(l) => l.sample_lobe(rng.random::<f64>(), rng.random::<f64>()),
            };
            v.o.reflect(h)
        } else {
            cosine_hemisphere(rng.random::<f64>(), rng.random::<f64>())
        }
    }

    fn pdf(&self, v: &ModelView, i: Vec3) -> f64 {
        let (o, p) = (v.o, v.share);
        if i.z <= 0.0 || o.z <= 0.0 {
            return 0.0;
        }
        let diffuse = (1.0 - p) * i.z * FRAC_1_PI;
        if p == 0.0 {
            return diffuse;
        }
        // i = reflect(o, h) exactly when h = normalize(i + o) (i + o ≠ 0 above the horizon).
        let h = (i + o).normalize();
        let oh = o.dot(h);
        if oh <= 0.0 {
            return diffuse;
        }
        let pdf_h = match &self.0 {
            // the visible-normal pdf G1(o, h)·(o·h)·D(h)/o_z with G1 = 1/(1 + Λ(o))
            Model::CookTorrance(CookTorrance { dist, .. }) => {
                oh * dist.d(h) / ((1.0 + v.lambda_o) * o.z)
            }
            Model::Low(l @ Low { .. }) => l.pdf_lobe(h),
        };
        diffuse + p * pdf_reflected(pdf_h, o, h)
    }
}

#[cfg(test)]
mod tests {
    /// The cached-Λ(o) evaluation is `Model::eval` bit for bit, and the cached visible-normal
    /// pdf is `pdf_visible`'s to rounding.
    #[test]
    fn the_view_cache_changes_no_value() {
        let m = ModelParams::cook_torrance(ModelKind::Std, [0.1; 3], [1.0; 3], 1.5, 0.3, Some(2.5));
        let a = Analytic(m.to_model().expect("valid"));
        let Model::CookTorrance(ct) = a.0 else {
            panic!("Cook–Torrance")
        };
        for (to, ti, pi) in [(10.0, 20.0, 180.0), (60.0, 55.0, 10.0), (85.0, 30.0, 90.0)] {
            let o = Vec3::from_spherical_deg(to, 0.0);
            let i = Vec3::from_spherical_deg(ti, pi);
            let v = a.view(o);
            assert_eq!(a.eval(&v, i), a.0.eval(i, o));
            let h = (i + o).normalize();
            let want = (1.0 - v.share) * i.z * FRAC_1_PI
                + v.share * pdf_reflected(ct.dist.pdf_visible(o, h), o, h);
            assert!((a.pdf(&v, i) - want).abs() <= 1e-14 * want);
        }
    }

    use super::*;
    use crate::brdf::ModelKind;
    use crate::brdf::ModelParams;
    use rand::SeedableRng;

    /// E[g(i)/pdf(i)] over the sampler equals ∫ g dω by quadrature: with g = pdf itself over
    /// the hemisphere this checks the sampler's mass above the horizon and the pdf together;
    /// with g = f·cos it checks the estimator of the albedo.
    #[test]
    fn each_sampler_estimates_its_albedo() {
        let models = [
            ModelParams::cook_torrance(ModelKind::Ggx, [0.3; 3], [1.0; 3], 1.5, 0.3, None),
            ModelParams::cook_torrance(ModelKind::Std, [0.1; 3], [2.0; 3], 1.5, 0.2, Some(1.8)),
            ModelParams::cook_torrance(ModelKind::Beckmann, [0.0; 3], [1.0; 3], 1.5, 0.4, None),
            ModelParams::low([0.2; 3], [20.0; 3], 1.5, 300.0, 0.7),
        ];
        let o = Vec3::from_spherical_deg(50.0, 0.0);
        for p in models {
            let m = Analytic(p.to_model().expect("valid"));
            // quadrature of f·cos over the hemisphere in (u = 1 − cos θ, φ), fine near the
            // mirror direction
            let (nt, np) = (1200, 600);
            let mut want = 0.0;
            for a in 0..nt {
                let ct = 1.0 - (a as f64 + 0.5) / nt as f64;
                let st = (1.0 - ct * ct).sqrt();
                for b in 0..np {
                    let ph = (b as f64 + 0.5) * 2.0 * PI / np as f64;
                    let i = Vec3::new(st * ph.cos(), st * ph.sin(), ct);
                    want += m.0.eval(i, o)[0] * ct;
                }
            }
            want *= (1.0 / nt as f64) * (2.0 * PI / np as f64);
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
            let n = 400_000;
            let (mut s, mut s2) = (0.0, 0.0);
            let view = m.view(o);
            for _ in 0..n {
                let i = m.sample(&view, &mut rng);
                let pdf = m.pdf(&view, i);
                let v = if i.z > 0.0 && pdf > 0.0 {
                    m.eval(&view, i)[0] * i.z / pdf
                } else {
                    0.0
                };
                s += v;
                s2 += v * v;
            }
            let mean = s / n as f64;
            let se = ((s2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - want).abs() < 5.0 * se + 2e-3 * want,
                "{:?}: {mean} ± {se} vs {want}",
                p.model
            );
        }
    }
}
