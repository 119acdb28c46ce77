//! The camera, the sphere and the one-bounce estimator: an orthographic camera looking down
//! −z at the unit sphere, which fills [`SPHERE_FILL`] of the frame; per pixel `spp` jittered
//! sub-pixel positions; per position one estimate of the reflected radiance by BRDF sampling,
//! light sampling, or both combined by the power heuristic (MIS).
//!
//! The sphere is convex and the environment distant, so a light direction below the local
//! tangent plane is occluded (contributes 0) and nothing is traced further.
//!
//! Determinism: each pixel's random streams are functions of (seed, pixel index) only, and rows
//! are independent, so the image is bit-identical for any rayon thread count. A pixel has two
//! streams: one for the sub-pixel positions and the light samples, one for the BRDF samples.
//! The first draws the same numbers whatever the material, so renders of the measured table
//! and of a model with the same seed share their positions and light directions, and their
//! difference image shows the models' differences rather than independent noise.
//!
//! Owns: the camera, the pixel loop, the estimators. Must not touch: how a material samples or
//! what the environment looks like (material.rs, env.rs).

use super::Strategy;
use super::env::{EnvLight, tangents};
use super::material::Material;
use crate::brdf::Vec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// The sphere's diameter as a fraction of the frame's width.
pub const SPHERE_FILL: f64 = 0.9;

/// Half the frame's width in sphere radii: pixel centres span [−FRAME_HALF, FRAME_HALF].
pub const FRAME_HALF: f64 = 1.0 / SPHERE_FILL;

/// The linear radiance of every sample that misses the sphere: a neutral dark grey, the same
/// for every environment, so that the background never distracts from the material and the
/// difference image can tell it apart exactly.
pub const BACKGROUND: f32 = 0.02;

/// The world position (x right, y up) seen through sub-pixel position (px, py) of an image
/// `size` pixels wide, px and py in [0, size).
#[inline]
pub fn image_to_world(px: f64, py: f64, size: u32) -> (f64, f64) {
    let s = f64::from(size);
    (
        (2.0 * px / s - 1.0) * FRAME_HALF,
        (1.0 - 2.0 * py / s) * FRAME_HALF,
    )
}

/// SplitMix64 finaliser: decorrelates the per-pixel seeds.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A random stream of one pixel, a function of (seed, pixel index, stream) only.
fn pixel_rng(seed: u64, pixel: u64, stream: u64) -> Xoshiro256PlusPlus {
    let key = mix(pixel.wrapping_mul(2).wrapping_add(stream) ^ 0x9E37_79B9_7F4A_7C15);
    Xoshiro256PlusPlus::seed_from_u64(mix(seed ^ key))
}

/// The power heuristic's weight of a strategy with pdf `a` against one with pdf `b`, written as
/// 1/(1 + (b/a)²) so that large pdfs cannot overflow; 0 when a = 0.
#[inline]
fn power_weight(a: f64, b: f64) -> f64 {
    if a > 0.0 {
        let r = b / a;
        1.0 / (1.0 + r * r)
    } else {
        0.0
    }
}

/// f·cos·L·weight/pdf for a light direction `i` (local) and `w` (world), or 0 when i is below
/// the tangent plane, the pdf is 0 or the value is not finite.
#[inline]
fn contribution<M: Material>(
    m: &M,
    view: &M::View,
    env: &EnvLight,
    i: Vec3,
    w: Vec3,
    scale: f64,
) -> [f64; 3] {
    if i.z <= 0.0 || !(scale > 0.0 && scale.is_finite()) {
        return [0.0; 3];
    }
    let f = m.eval(view, i);
    let l = env.radiance(w);
    let k = i.z * scale;
    let v: [f64; 3] = std::array::from_fn(|c| f[c] * l[c] * k);
    if v.iter().all(|x| x.is_finite()) {
        v
    } else {
        [0.0; 3]
    }
}

/// One estimate of the radiance reflected towards the camera at a point with world normal
/// `n`, for the view (0, 0, 1): light samples from `light_rng`, BRDF samples from `bsdf_rng`.
fn shade<M: Material>(
    m: &M,
    env: &EnvLight,
    strategy: Strategy,
    n: Vec3,
    light_rng: &mut Xoshiro256PlusPlus,
    bsdf_rng: &mut Xoshiro256PlusPlus,
) -> [f64; 3] {
    // drawn first, so the light stream advances the same way whatever the material does
    let light_u: [f64; 3] = std::array::from_fn(|_| light_rng.random::<f64>());
    let (t, b) = tangents(n);
    let to_world = |v: Vec3| t * v.x + b * v.y + n * v.z;
    // the view (0, 0, 1) in the local frame
    let o = Vec3::new(t.z, b.z, n.z);
    if o.z <= 0.0 {
        return [0.0; 3];
    }
    let view = m.view(o);
    let mut out = [0.0; 3];
    let mut add = |v: [f64; 3]| {
        for (a, x) in out.iter_mut().zip(v) {
            *a += x;
        }
    };
    if matches!(strategy, Strategy::Bsdf | Strategy::Mis) {
        let i = m.sample(&view, bsdf_rng);
        if i.z > 0.0 {
            let w = to_world(i).normalize();
            let pb = m.pdf(&view, i);
            let weight = match strategy {
                Strategy::Mis => power_weight(pb, env.pdf(n, w)),
                _ => 1.0,
            };
            if pb > 0.0 {
                add(contribution(m, &view, env, i, w, weight / pb));
            }
        }
    }
    if matches!(strategy, Strategy::Light | Strategy::Mis) {
        let w = env.sample(n, light_u[0], light_u[1], light_u[2]);
        let i = Vec3::new(w.dot(t), w.dot(b), w.dot(n));
        if i.z > 0.0 {
            let pl = env.pdf(n, w);
            let weight = match strategy {
                Strategy::Mis => power_weight(pl, m.pdf(&view, i)),
                _ => 1.0,
            };
            if pl > 0.0 {
                add(contribution(m, &view, env, i, w, weight / pl));
            }
        }
    }
    out
}

/// Render `size`×`size` pixels with `spp` samples each.
pub(super) fn render<M: Material>(
    m: &M,
    env: &EnvLight,
    size: u32,
    spp: u32,
    seed: u64,
    strategy: Strategy,
) -> Vec<[f32; 3]> {
    let width = size as usize;
    let mut pixels = vec![[0.0f32; 3]; width * width];
    pixels
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let index = (y * width + x) as u64;
                let mut rng = pixel_rng(seed, index, 0);
                let mut bsdf_rng = pixel_rng(seed, index, 1);
                let mut sum = [0.0f64; 3];
                let mut hits = 0u32;
                for _ in 0..spp {
                    let jx = x as f64 + rng.random::<f64>();
                    let jy = y as f64 + rng.random::<f64>();
                    let (wx, wy) = image_to_world(jx, jy, size);
                    let r2 = wx * wx + wy * wy;
                    if r2 >= 1.0 {
                        continue;
                    }
                    hits += 1;
                    let n = Vec3::new(wx, wy, (1.0 - r2).sqrt());
                    let v = shade(m, env, strategy, n, &mut rng, &mut bsdf_rng);
                    for (s, c) in sum.iter_mut().zip(v) {
                        *s += c;
                    }
                }
                *px = if hits == 0 {
                    [BACKGROUND; 3]
                } else {
                    let misses = f64::from(spp - hits) * f64::from(BACKGROUND);
                    sum.map(|s| ((s + misses) / f64::from(spp)) as f32)
                };
            }
        });
    pixels
}
