//! The MERL `.binary` format: parse and validate, write (from a model or an NBRDF network),
//! Rusinkiewicz half/difference coordinates, nearest-cell and trilinear lookup.
//!
//! Owns: the byte layout and the index mapping of `merl-format.md`. Must not touch: fitting,
//! storage, HTTP.

/// A parsed, validated MERL BRDF table (channel-major, raw doubles; scale factors applied on
/// lookup).
#[derive(Debug, Clone)]
pub struct Merl {
    /// The 3 × 1,458,000 raw doubles, channel-major (R, then G, then B).
    pub data: Vec<f64>,
}
