//! The distant, analytic environments that light the sphere, and their light sampler.
//!
//! An environment is a smooth ambient part (the sky's zenith-to-horizon gradient over a dim
//! ground, the studio's dim grey gradient, or a uniform radiance for the white furnace) plus
//! disk lights at infinity, i.e. cones of constant radiance (the sun, the softboxes). World
//! frame: x to the right, y up, z towards the camera.
//!
//! Light sampling at a shading normal n picks the ambient part (uniform over the hemisphere
//! about n: no sample is wasted below the tangent plane, and grazing directions, which carry
//! the specular reflections near the silhouette, keep their density) or one cone (uniform in
//! its solid angle), the cones in proportion to their power among those that rise above the
//! tangent plane, so that a light wholly behind the point is never picked. The pdf of any direction
//! at n is the sum over the strategies, so multiple importance sampling with it is exact.
//!
//! Owns: the radiance L(ω), the light sampler and its pdf. Must not touch: materials, the
//! camera, images.

use crate::brdf::Vec3;
use std::f64::consts::PI;

/// The smooth part of an environment.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Ambient {
    /// The same radiance in every direction.
    Uniform([f64; 3]),
    /// Above the horizon (y > 0): horizon colour blended to the zenith colour by √y; below it,
    /// a constant ground.
    Sky {
        zenith: [f64; 3],
        horizon: [f64; 3],
        ground: [f64; 3],
    },
    /// A grey gradient from `bottom` (y = −1) to `top` (y = 1), linear in y.
    Gradient { bottom: [f64; 3], top: [f64; 3] },
}

impl Ambient {
    fn radiance(&self, w: Vec3) -> [f64; 3] {
        match *self {
            Ambient::Uniform(l) => l,
            Ambient::Sky {
                zenith,
                horizon,
                ground,
            } => {
                if w.y > 0.0 {
                    let t = w.y.min(1.0).sqrt();
                    std::array::from_fn(|c| horizon[c] + t * (zenith[c] - horizon[c]))
                } else {
                    ground
                }
            }
            Ambient::Gradient { bottom, top } => {
                let t = 0.5 * (w.y.clamp(-1.0, 1.0) + 1.0);
                std::array::from_fn(|c| bottom[c] + t * (top[c] - bottom[c]))
            }
        }
    }

    /// The mean radiance over the sphere, averaged over channels (for the selection weights).
    fn mean(&self) -> f64 {
        let avg = |v: [f64; 3]| (v[0] + v[1] + v[2]) / 3.0;
        match *self {
            Ambient::Uniform(l) => avg(l),
            // ∫ over the upper hemisphere of h + √y (z − h) with dω = dy dφ: 2π(h + 2/3 (z − h)).
            Ambient::Sky {
                zenith,
                horizon,
                ground,
            } => {
                0.5 * (avg(horizon) + 2.0 / 3.0 * (avg(zenith) - avg(horizon))) + 0.5 * avg(ground)
            }
            Ambient::Gradient { bottom, top } => 0.5 * (avg(bottom) + avg(top)),
        }
    }
}

/// A disk light at infinity: constant radiance inside the cone of half-angle θmax about `dir`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cone {
    dir: Vec3,
    /// An orthonormal tangent pair of `dir`, for sampling.
    t: Vec3,
    b: Vec3,
    cos_max: f64,
    sin_max: f64,
    /// 1 − cos θmax = 2 sin²(θmax/2), without cancellation.
    one_minus_cos: f64,
    radiance: [f64; 3],
}

impl Cone {
    fn new(dir: Vec3, half_angle_deg: f64, radiance: [f64; 3]) -> Self {
        let dir = dir.normalize();
        let (t, b) = tangents(dir);
        let half = half_angle_deg.to_radians();
        let s = (0.5 * half).sin();
        Cone {
            dir,
            t,
            b,
            cos_max: half.cos(),
            sin_max: half.sin(),
            one_minus_cos: 2.0 * s * s,
            radiance,
        }
    }

    fn solid_angle(&self) -> f64 {
        2.0 * PI * self.one_minus_cos
    }

    fn contains(&self, w: Vec3) -> bool {
        w.dot(self.dir) >= self.cos_max
    }

    /// 1 when part of the cone lies above the tangent plane of n (dir·n > −sin θmax), else 0:
    /// a cone wholly behind the point is never picked, and one barely above the plane keeps its
    /// full weight, since its grazing light makes the specular rim highlights.
    fn rise(&self, n: Vec3) -> f64 {
        if self.dir.dot(n) + self.sin_max > 0.0 {
            1.0
        } else {
            0.0
        }
    }
}

/// An orthonormal pair (t, b) with (t, b, n) right-handed, continuous except at n_z = −1
/// (Duff et al. 2017, "Building an orthonormal basis, revisited").
pub(super) fn tangents(n: Vec3) -> (Vec3, Vec3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A lighting environment: its radiance in every direction and a sampler for it.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvLight {
    ambient: Ambient,
    cones: Vec<Cone>,
    /// Each cone's power (mean radiance × solid angle), its selection weight before the rise.
    power: Vec<f64>,
    /// Selection probability of the ambient part whenever a cone rises above the plane.
    p_ambient: f64,
}

/// The least probability of sampling the ambient part when there are cones: bright cones would
/// otherwise starve the sky or the studio's fill of light samples.
const AMBIENT_FLOOR: f64 = 0.25;

impl EnvLight {
    fn build(ambient: Ambient, cones: Vec<Cone>) -> Self {
        let power: Vec<f64> = cones
            .iter()
            .map(|c| (c.radiance[0] + c.radiance[1] + c.radiance[2]) / 3.0 * c.solid_angle())
            .collect();
        let cone_power: f64 = power.iter().sum();
        let amb_power = ambient.mean() * 4.0 * PI;
        let p_ambient = if cones.is_empty() || cone_power <= 0.0 {
            1.0
        } else {
            (amb_power / (amb_power + cone_power)).max(AMBIENT_FLOOR)
        };
        EnvLight {
            ambient,
            cones,
            power,
            p_ambient,
        }
    }

    /// The selection at normal n: the ambient's probability and the cones' total weight
    /// Σ power·rise (cone k's probability is (1 − p_a)·power_k·rise_k/total).
    fn selection(&self, n: Vec3) -> (f64, f64) {
        let total: f64 = self
            .cones
            .iter()
            .zip(&self.power)
            .map(|(c, p)| p * c.rise(n))
            .sum();
        if total > 0.0 {
            (self.p_ambient, total)
        } else {
            (1.0, 0.0)
        }
    }

    /// Uniform radiance `l` in every direction: the white furnace of the tests, kept out of the
    /// request's [`super::Environment`].
    pub fn uniform(l: f64) -> Self {
        Self::build(Ambient::Uniform([l; 3]), Vec::new())
    }

    /// A clear sky: blue zenith, pale horizon, a dim ground, and a warm sun 2.5° in radius
    /// (half-angle) up and to the left of the camera.
    pub fn sky() -> Self {
        Self::build(
            Ambient::Sky {
                zenith: [0.18, 0.32, 0.70],
                horizon: [0.75, 0.80, 0.85],
                ground: [0.12, 0.10, 0.08],
            },
            vec![Cone::new(
                Vec3::new(-0.45, 0.70, 0.55),
                2.5,
                [520.0, 450.0, 340.0],
            )],
        )
    }

    /// A photo studio: a dim grey gradient, a key softbox up left (12°), a weaker fill right
    /// (15°) and a rim light behind and above (9°).
    pub fn studio() -> Self {
        Self::build(
            Ambient::Gradient {
                bottom: [0.015; 3],
                top: [0.06; 3],
            },
            vec![
                Cone::new(Vec3::new(-0.60, 0.50, 0.62), 12.0, [18.0, 17.5, 16.5]),
                Cone::new(Vec3::new(0.85, 0.05, 0.52), 15.0, [4.0, 4.3, 4.8]),
                Cone::new(Vec3::new(0.30, 0.62, -0.72), 9.0, [28.0; 3]),
            ],
        )
    }

    /// L(ω) for a unit world direction.
    pub fn radiance(&self, w: Vec3) -> [f64; 3] {
        let mut l = self.ambient.radiance(w);
        for c in &self.cones {
            if c.contains(w) {
                for (lk, ck) in l.iter_mut().zip(c.radiance) {
                    *lk += ck;
                }
            }
        }
        l
    }

    /// The pdf w.r.t. solid angle of [`Self::sample`] at the shading normal `n`, for any unit
    /// direction.
    pub fn pdf(&self, n: Vec3, w: Vec3) -> f64 {
        let (p_a, total) = self.selection(n);
        let mut p = if w.dot(n) > 0.0 {
            p_a / (2.0 * PI)
        } else {
            0.0
        };
        if total > 0.0 {
            for (c, pw) in self.cones.iter().zip(&self.power) {
                if c.contains(w) {
                    p += (1.0 - p_a) * pw * c.rise(n) / total / c.solid_angle();
                }
            }
        }
        p
    }

    /// A direction for the shading normal `n` from three uniforms in [0, 1): u0 picks the
    /// strategy, (u1, u2) place the direction in it. Its pdf is [`Self::pdf`].
    pub fn sample(&self, n: Vec3, u0: f64, u1: f64, u2: f64) -> Vec3 {
        let (p_a, total) = self.selection(n);
        if u0 < p_a || total <= 0.0 {
            // uniform over the hemisphere about n: z = cos θ uniform in (0, 1]
            let (t, b) = tangents(n);
            let z = 1.0 - u1;
            let r = (u1 * (2.0 - u1)).max(0.0).sqrt();
            let (s, c) = (2.0 * PI * u2).sin_cos();
            return (t * (r * c) + b * (r * s) + n * z).normalize();
        }
        // the cone whose share of (1 − p_a) contains u0 − p_a
        let target = (u0 - p_a) / (1.0 - p_a) * total;
        let mut acc = 0.0;
        let mut pick = None;
        for (k, (c, pw)) in self.cones.iter().zip(&self.power).enumerate() {
            let wk = pw * c.rise(n);
            if wk > 0.0 {
                pick = Some(k);
                acc += wk;
                if target < acc {
                    break;
                }
            }
        }
        let Some(k) = pick else {
            return n; // unreachable: total > 0 means some cone has weight
        };
        let c = &self.cones[k];
        let omc = u1 * c.one_minus_cos; // 1 − cos θ, uniform in [0, 1 − cos θmax)
        let ct = 1.0 - omc;
        let st = (omc * (2.0 - omc)).max(0.0).sqrt();
        let (sp, cp) = (2.0 * PI * u2).sin_cos();
        (c.t * (st * cp) + c.b * (st * sp) + c.dir * ct).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ g(ω) over the cone by a fine midpoint rule in its own polar frame (to 2θmax, with the
    /// indicator deciding the edge).
    fn over_cone(c: &Cone, g: &dyn Fn(Vec3) -> f64) -> f64 {
        let th_max = 2.0 * c.cos_max.acos();
        let (nt, np) = (4000, 64);
        let mut s = 0.0;
        for a in 0..nt {
            let th = (a as f64 + 0.5) * th_max / nt as f64;
            for b in 0..np {
                let ph = (b as f64 + 0.5) * 2.0 * PI / np as f64;
                let w =
                    c.t * (th.sin() * ph.cos()) + c.b * (th.sin() * ph.sin()) + c.dir * th.cos();
                if c.contains(w) {
                    s += g(w) * th.sin();
                }
            }
        }
        s * (th_max / nt as f64) * (2.0 * PI / np as f64)
    }

    /// ∫ g(ω) over the hemisphere about n by a midpoint rule in (cos θ, φ) about n.
    fn over_hemisphere(n: Vec3, g: &dyn Fn(Vec3) -> f64) -> f64 {
        let (t, b) = tangents(n);
        let (nt, np) = (800, 400);
        let mut s = 0.0;
        for a in 0..nt {
            let ct = (a as f64 + 0.5) / nt as f64;
            let st = (1.0 - ct * ct).sqrt();
            for k in 0..np {
                let ph = (k as f64 + 0.5) * 2.0 * PI / np as f64;
                s += g(t * (st * ph.cos()) + b * (st * ph.sin()) + n * ct);
            }
        }
        s * (1.0 / nt as f64) * (2.0 * PI / np as f64)
    }

    /// Each cone's indicator integrates to its solid angle, and at several normals the
    /// sampler's estimate E[L·cos⁺/pdf] of the irradiance matches quadrature: the ambient part
    /// over the hemisphere plus each cone's L·cos⁺ over the cone. This checks the pdf against
    /// the sampler (a wrong pdf or a wrong selection biases the estimate).
    #[test]
    fn the_sampler_follows_its_pdf() {
        let normals = [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(-0.5, 0.6, 0.62).normalize(),
            Vec3::new(0.7, -0.6, 0.38).normalize(),
            Vec3::new(0.2, 0.3, -0.93).normalize(),
        ];
        for env in [EnvLight::sky(), EnvLight::studio(), EnvLight::uniform(0.7)] {
            for c in &env.cones {
                let q = over_cone(c, &|_| 1.0);
                assert!(
                    (q / c.solid_angle() - 1.0).abs() < 1e-3,
                    "{q} vs {}",
                    c.solid_angle()
                );
            }
            for n in normals {
                let cos = |w: Vec3| w.dot(n).max(0.0);
                let mut want = over_hemisphere(n, &|w| env.ambient.radiance(w)[1] * cos(w));
                for c in &env.cones {
                    want += c.radiance[1] * over_cone(c, &cos);
                }
                let count = 300_000;
                let (mut est, mut est2) = (0.0, 0.0);
                let mut s = 0x1234_5678_u64;
                let mut next = || {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    (s >> 11) as f64 / (1u64 << 53) as f64
                };
                for _ in 0..count {
                    let w = env.sample(n, next(), next(), next());
                    assert!((w.length() - 1.0).abs() < 1e-12);
                    let pdf = env.pdf(n, w);
                    assert!(pdf > 0.0);
                    let v = env.radiance(w)[1] * cos(w) / pdf;
                    est += v;
                    est2 += v * v;
                }
                est /= count as f64;
                let se = ((est2 / count as f64 - est * est) / count as f64).sqrt();
                assert!(
                    (est - want).abs() < 4.5 * se + 2e-3 * want,
                    "n {n:?}: {est} ± {se} vs {want}"
                );
            }
        }
    }

    #[test]
    fn tangents_are_orthonormal() {
        for n in [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(-0.9, 0.1, -0.2).normalize(),
        ] {
            let (t, b) = tangents(n);
            for (x, y) in [(t, b), (t, n), (b, n)] {
                assert!(x.dot(y).abs() < 1e-12);
            }
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
            assert!((t.cross(b) - n).length() < 1e-12);
        }
    }
}
