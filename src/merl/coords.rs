//! Rusinkiewicz half/difference coordinates, both ways (docs/merl-format.md §1.3).
//!
//! Owns: the conversion between standard spherical coordinates (θi, φi, θo, φo), direction
//! vectors (i, o) and (θh, φh, θd, φd). Must not touch: the index mapping or the table (see
//! `lookup.rs`). All angles are radians; vectors live in the local frame with n = (0, 0, 1) and
//! point away from the surface.

use super::Vec3;

/// A direction pair in Rusinkiewicz half/difference coordinates (radians).
///
/// θh ∈ [0, π], φh ∈ (−π, π], θd ∈ [0, π], φd ∈ (−π, π] (not folded: folding by reciprocity
/// is part of the MERL index mapping, not of the coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfDiff {
    /// Polar angle of the half vector h = (i + o)/‖i + o‖.
    pub theta_h: f64,
    /// Azimuth of the half vector (ignored by the isotropic MERL table).
    pub phi_h: f64,
    /// Polar angle of the incident direction in the frame where h is the pole.
    pub theta_d: f64,
    /// Azimuth of the incident direction in that frame.
    pub phi_d: f64,
}

/// The unit vector of spherical angles (θ, φ): (sinθ cosφ, sinθ sinφ, cosθ).
pub fn dir_from_spherical(theta: f64, phi: f64) -> Vec3 {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Vec3::new(st * cp, st * sp, ct)
}

/// Rodrigues rotation of `v` about the unit `axis` by `angle`.
fn rotate(v: Vec3, axis: Vec3, angle: f64) -> Vec3 {
    let (s, c) = angle.sin_cos();
    let kxv = Vec3::new(
        axis.y * v.z - axis.z * v.y,
        axis.z * v.x - axis.x * v.z,
        axis.x * v.y - axis.y * v.x,
    );
    let kdv = axis.dot(v) * (1.0 - c);
    Vec3::new(
        v.x * c + kxv.x * s + axis.x * kdv,
        v.y * c + kxv.y * s + axis.y * kdv,
        v.z * c + kxv.z * s + axis.z * kdv,
    )
}

fn normalize(v: Vec3) -> Vec3 {
    let l = v.length();
    Vec3::new(v.x / l, v.y / l, v.z / l)
}

/// (θi, φi, θo, φo) → (θh, φh, θd, φd), exactly the steps of the reference description: build
/// both unit vectors, h = normalize((i + o)/2), θh = acos(h.z), φh = atan2(h.y, h.x), and the
/// difference vector is i rotated about n by −φh and then about b = (0,1,0) by −θh (Rodrigues).
///
/// This is the reference path (trigonometry as described); [`dirs_to_half_diff`] is the fast
/// path used by lookups, checked against this one in the tests. The pair must not be exactly
/// opposite (i + o = 0), where h is undefined; the result then holds NaN.
pub fn std_to_half_diff(theta_i: f64, phi_i: f64, theta_o: f64, phi_o: f64) -> HalfDiff {
    let i = normalize(dir_from_spherical(theta_i, phi_i));
    let o = normalize(dir_from_spherical(theta_o, phi_o));
    let h = normalize(Vec3::new(
        (i.x + o.x) / 2.0,
        (i.y + o.y) / 2.0,
        (i.z + o.z) / 2.0,
    ));
    let theta_h = h.z.clamp(-1.0, 1.0).acos();
    let phi_h = h.y.atan2(h.x);
    let t = rotate(i, Vec3::new(0.0, 0.0, 1.0), -phi_h);
    let d = normalize(rotate(t, Vec3::new(0.0, 1.0, 0.0), -theta_h));
    HalfDiff {
        theta_h,
        phi_h,
        theta_d: d.z.clamp(-1.0, 1.0).acos(),
        phi_d: d.y.atan2(d.x),
    }
}

/// Direction vectors (i, o) → (θh, φh, θd, φd) without trigonometric rotations: the rotation
/// by −φh and −θh uses the components of h directly, and the angles come from `atan2`
/// (accurate near 0 and π, unlike `acos`).
///
/// The vectors need not be unit length. Returns `None` when either is zero or not finite, or
/// when i + o = 0 (h undefined). Directions below the horizon are converted all the same; the
/// caller decides whether they are meaningful.
pub fn dirs_to_half_diff(i: Vec3, o: Vec3) -> Option<HalfDiff> {
    let li = i.length();
    let lo = o.length();
    if !(li.is_finite() && lo.is_finite() && li > 0.0 && lo > 0.0) {
        return None;
    }
    let (ix, iy, iz) = (i.x / li, i.y / li, i.z / li);
    let (hx, hy, hz) = (ix + o.x / lo, iy + o.y / lo, iz + o.z / lo);
    let lh = (hx * hx + hy * hy + hz * hz).sqrt();
    if lh.is_nan() || lh <= 1e-300 {
        return None;
    }
    let (hx, hy, hz) = (hx / lh, hy / lh, hz / lh);
    let sin_h = (hx * hx + hy * hy).sqrt();
    let (cos_phi, sin_phi) = if sin_h > 0.0 {
        (hx / sin_h, hy / sin_h)
    } else {
        (1.0, 0.0)
    };
    // Rz(−φh) i
    let x1 = cos_phi * ix + sin_phi * iy;
    let y1 = -sin_phi * ix + cos_phi * iy;
    let z1 = iz;
    // Ry(−θh) of that, with cos θh = hz, sin θh = sin_h
    let dx = hz * x1 - sin_h * z1;
    let dy = y1;
    let dz = sin_h * x1 + hz * z1;
    Some(HalfDiff {
        theta_h: sin_h.atan2(hz),
        phi_h: if sin_h > 0.0 { hy.atan2(hx) } else { 0.0 },
        theta_d: (dx * dx + dy * dy).sqrt().atan2(dz),
        phi_d: dy.atan2(dx),
    })
}

/// (θh, φh, θd, φd) → unit direction vectors (i, o): i = Rz(φh)·Ry(θh)·d with
/// d = (sinθd cosφd, sinθd sinφd, cosθd), and o = 2(i·h)h − i (the mirror of i about h).
pub fn half_diff_to_dirs(hd: &HalfDiff) -> (Vec3, Vec3) {
    let (sh, ch) = hd.theta_h.sin_cos();
    let (sph, cph) = hd.phi_h.sin_cos();
    let d = dir_from_spherical(hd.theta_d, hd.phi_d);
    // Ry(θh) d
    let x = ch * d.x + sh * d.z;
    let y = d.y;
    let z = -sh * d.x + ch * d.z;
    // Rz(φh)
    let i = Vec3::new(cph * x - sph * y, sph * x + cph * y, z);
    let h = Vec3::new(sh * cph, sh * sph, ch);
    let k = 2.0 * i.dot(h);
    let o = Vec3::new(k * h.x - i.x, k * h.y - i.y, k * h.z - i.z);
    (i, o)
}

/// (θh, φh, θd, φd) → standard coordinates (θi, φi, θo, φo), via [`half_diff_to_dirs`].
pub fn half_diff_to_std(hd: &HalfDiff) -> (f64, f64, f64, f64) {
    let (i, o) = half_diff_to_dirs(hd);
    let sph = |v: Vec3| {
        let r = (v.x * v.x + v.y * v.y).sqrt();
        (r.atan2(v.z), v.y.atan2(v.x))
    };
    let (ti, pi) = sph(i);
    let (to, po) = sph(o);
    (ti, pi, to, po)
}
