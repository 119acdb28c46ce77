//! Pure microfacet math: the STD, GGX and Beckmann normal distributions (D, Smith Λ and G1,
//! importance sampling and pdfs), exact dielectric Fresnel, the Torrance–Sparrow V-cavity term,
//! and the Cook–Torrance and Löw (ABC) models built from them.
//!
//! Owns: every formula of `std-math.md`. Must not touch: I/O, files, or any other module of the
//! crate — everything here is a pure function of its arguments.

mod params;

pub use params::{ModelKind, ModelParams};
