//! A minimal 3-vector for directions in the local shading frame (n = (0,0,1)).
//!
//! Owns: only what the MERL coordinate code needs. Must not touch: anything else. This is a
//! stand-in until the model core's `brdf::Vec3` is merged; the public API of `merl` is written
//! against the name `Vec3` so that the swap does not change any signature.

/// A direction or vector in the local frame, n = (0, 0, 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component (along the normal).
    pub z: f64,
}

impl Vec3 {
    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Euclidean length.
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
}
