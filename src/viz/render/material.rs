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

/// A BRDF with a sampler: f, a direction drawn for a view, and the pdf of any direction.
pub(super) trait Material: Sync {
    /// f(i, o) per channel (1/sr, no cosine); 0 at or below the horizon.
    fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3];
    /// A light direction for the view `o` (o_z > 0). It may lie below the horizon (a wasted
    /// sample, whose contribution is 0); its pdf is [`Material::pdf`].
    fn sample<R: Rng>(&self, o: Vec3, rng: &mut R) -> Vec3;
    /// The pdf w.r.t. solid angle of `i` under [`Material::sample`] for the view `o`, for i
    /// above the horizon (0 below it).
    fn pdf(&self, o: Vec3, i: Vec3) -> f64;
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
    fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3] {
        self.0.lookup(i, o).unwrap_or([0.0; 3])
    }

    fn sample<R: Rng>(&self, _o: Vec3, rng: &mut R) -> Vec3 {
        cosine_hemisphere(rng.random::<f64>(), rng.random::<f64>())
    }

    fn pdf(&self, _o: Vec3, i: Vec3) -> f64 {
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

impl Analytic {
    /// The specular strategy's probability for the view `o`: diffuse albedo mean(ρ) against
    /// the specular lobe's rough albedo, mean(ks·F(o_z)) for Cook–Torrance and
    /// mean(A·F(o_z))·8I for Löw (∫ f_s cos dω_i ≈ 4A·F·∫S dω_h/π, with ∫S dω_h = 2πI).
    fn share(&self, o: Vec3) -> f64 {
        match &self.0 {
            Model::CookTorrance(m) => {
                let f = m.fresnel.eval(o.z);
                let s = mean(std::array::from_fn(|c| m.ks[c] * f[c]));
                specular_share(mean(m.rho), s)
            }
            Model::Low(m) => {
                let f = m.fresnel.eval(o.z);
                let s = mean(std::array::from_fn(|c| m.a[c] * f[c])) * 8.0 * m.lobe_integral();
                specular_share(mean(m.rho), s)
            }
        }
    }
}

/// The half vector of the specular strategy of each model.
fn sample_half<R: Rng>(model: &Model, o: Vec3, rng: &mut R) -> Vec3 {
    match model {
        Model::CookTorrance(CookTorrance { dist, .. }) => dist.sample_visible(o, rng),
        Model::Low(l) => l.sample_lobe(rng.random::<f64>(), rng.random::<f64>()),
    }
}

/// The pdf of that half vector.
fn pdf_half(model: &Model, o: Vec3, h: Vec3) -> f64 {
    match model {
        Model::CookTorrance(CookTorrance { dist, .. }) => dist.pdf_visible(o, h),
        Model::Low(l @ Low { .. }) => l.pdf_lobe(h),
    }
}

impl Material for Analytic {
    fn eval(&self, i: Vec3, o: Vec3) -> [f64; 3] {
        self.0.eval(i, o)
    }

    fn sample<R: Rng>(&self, o: Vec3, rng: &mut R) -> Vec3 {
        let p = self.share(o);
        if rng.random::<f64>() < p {
            let h = sample_half(&self.0, o, rng);
            o.reflect(h)
        } else {
            cosine_hemisphere(rng.random::<f64>(), rng.random::<f64>())
        }
    }

    fn pdf(&self, o: Vec3, i: Vec3) -> f64 {
        if i.z <= 0.0 || o.z <= 0.0 {
            return 0.0;
        }
        let p = self.share(o);
        let diffuse = (1.0 - p) * i.z * FRAC_1_PI;
        if p == 0.0 {
            return diffuse;
        }
        // i = reflect(o, h) exactly when h = normalize(i + o) (i + o ≠ 0 above the horizon).
        let h = (i + o).normalize();
        if o.dot(h) <= 0.0 {
            return diffuse;
        }
        diffuse + p * pdf_reflected(pdf_half(&self.0, o, h), o, h)
    }
}

#[cfg(test)]
mod tests {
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
                    want += m.eval(i, o)[0] * ct;
                }
            }
            want *= (1.0 / nt as f64) * (2.0 * PI / np as f64);
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
            let n = 400_000;
            let (mut s, mut s2) = (0.0, 0.0);
            for _ in 0..n {
                let i = m.sample(o, &mut rng);
                let pdf = m.pdf(o, i);
                let v = if i.z > 0.0 && pdf > 0.0 {
                    m.eval(i, o)[0] * i.z / pdf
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
