//! Pictures of materials and fits: in-plane curves (SVG and PNG, and the numbers behind them
//! as JSON), the summary plots of ε and RMSE over stored fits, `bench`'s wall-time-against-ε
//! plot, sphere renders of a measured table and of fitted models with their relative
//! differences, and the per-material HTML report that gathers them.
//!
//! Owns: drawing, rendering and encoding (PNG, SVG, OpenEXR, HTML). Must not touch: storage,
//! HTTP or the async runtime — every function here is a pure, CPU-bound function of its
//! arguments, which the service runs on its fit pool and the CLI runs in place.

pub mod curves;
pub mod difference;
pub mod font;
pub mod html;
pub mod image;
pub mod plot;
pub mod render;
pub mod summary;

/// Why a picture could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VizError {
    /// The embedded font did not load (a build defect, ruled out by a unit test).
    #[error("the embedded font did not load")]
    Font,
    /// A size outside what the encoder takes.
    #[error("{what} of {width}x{height} pixels cannot be encoded")]
    Size {
        /// What was being encoded.
        what: &'static str,
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// The encoder or the drawing library failed.
    #[error("encoding failed: {0}")]
    Encode(String),
    /// A request parameter outside its bounds.
    #[error("{name} = {value} is outside [{min}, {max}]")]
    OutOfBounds {
        /// The parameter.
        name: &'static str,
        /// The rejected value.
        value: u64,
        /// Lower bound.
        min: u64,
        /// Upper bound.
        max: u64,
    },
    /// A model's parameters do not make a model.
    #[error("{0}")]
    Model(#[from] crate::brdf::BrdfError),
}
