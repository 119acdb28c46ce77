//! A minimal 3-vector of `f64` for directions in the local shading frame (n = (0, 0, 1)).
//!
//! Owns: the vector arithmetic the models need. Must not touch: anything model-specific.

use std::ops::{Add, Mul, Neg, Sub};

/// A 3-vector in the local frame where the surface normal is n = (0, 0, 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// Tangent component.
    pub x: f64,
    /// Bitangent component.
    pub y: f64,
    /// Normal component (cos θ for a unit vector).
    pub z: f64,
}

impl Vec3 {
    /// The normal n = (0, 0, 1).
    pub const N: Vec3 = Vec3 {
        x: 0.0,
        y: 0.0,
        z: 1.0,
    };

    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    /// The unit direction at polar angle `theta` and azimuth `phi` (radians).
    pub fn from_spherical(theta: f64, phi: f64) -> Self {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        Vec3::new(st * cp, st * sp, ct)
    }

    /// The unit direction at polar angle and azimuth given in degrees. Multiples of 90° give
    /// exact zeros (sin 180° is 0, not 1.2e-16), so in-plane directions stay in the plane.
    pub fn from_spherical_deg(theta_deg: f64, phi_deg: f64) -> Self {
        let (st, ct) = sin_cos_deg(theta_deg);
        let (sp, cp) = sin_cos_deg(phi_deg);
        Vec3::new(st * cp, st * sp, ct)
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Cross product.
    #[inline]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// Euclidean length.
    #[inline]
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }

    /// The unit vector in the same direction. The caller guarantees a non-zero, finite vector
    /// (every call site in the crate does: e.g. i + o with i_z, o_z > 0); a zero vector would
    /// give NaN components.
    #[inline]
    pub fn normalize(self) -> Vec3 {
        self * (1.0 / self.length())
    }

    /// Squared length of the tangential part, x² + y² (sin²θ for a unit vector).
    #[inline]
    pub fn sin2(self) -> f64 {
        self.x * self.x + self.y * self.y
    }

    /// Polar angle θ in radians (of a unit vector).
    pub fn theta(self) -> f64 {
        self.sin2().sqrt().atan2(self.z)
    }

    /// Azimuth φ in radians, in (−π, π].
    pub fn phi(self) -> f64 {
        self.y.atan2(self.x)
    }

    /// The mirror reflection of `self` about the unit normal `m`: 2(v·m)m − v. Both point away
    /// from the surface, as i and o do.
    #[inline]
    pub fn reflect(self, m: Vec3) -> Vec3 {
        m * (2.0 * self.dot(m)) - self
    }

    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

impl From<[f64; 3]> for Vec3 {
    /// (x, y, z) from an array, as the sample sets store directions.
    fn from([x, y, z]: [f64; 3]) -> Self {
        Vec3::new(x, y, z)
    }
}

/// (sin, cos) of an angle in degrees, exact at multiples of 90°.
fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        deg.to_radians().sin_cos()
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    #[inline]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Neg for Vec3 {
    type Output = Vec3;
    #[inline]
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    #[inline]
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basic_identities() {
        let a = Vec3::new(1.0, 2.0, 3.0);
        let b = Vec3::new(-2.0, 0.5, 4.0);
        assert_eq!(a.dot(b), -2.0 + 1.0 + 12.0);
        let c = a.cross(b);
        assert!(c.dot(a).abs() < 1e-14 && c.dot(b).abs() < 1e-14);
        assert!((a.normalize().length() - 1.0).abs() < 1e-15);
        let v = Vec3::from_spherical_deg(30.0, 45.0);
        assert!((v.theta().to_degrees() - 30.0).abs() < 1e-12);
        assert!((v.phi().to_degrees() - 45.0).abs() < 1e-12);
        // Reflecting about the normal keeps z and flips the tangential part.
        let r = v.reflect(Vec3::N);
        assert!((r.z - v.z).abs() < 1e-15 && (r.x + v.x).abs() < 1e-15);
    }
}
