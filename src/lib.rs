//! # facetfit
//!
//! Fit measured BRDFs (MERL `.binary` files) with microfacet models and serve the fits.
//!
//! The science is the STD distribution (Student's t-distribution of slopes; Ribardière,
//! Bringier, Meneveaux, Simonot, Eurographics 2017), which contains GGX (γ = 2) and Beckmann
//! (γ → ∞), inside a Cook–Torrance model, plus Löw et al.'s ABC model.
//!
//! Data flows one way: bytes → [`merl`] → [`fit`] → [`store`]; [`api`] and [`jobs`] only
//! orchestrate. [`brdf`] is pure math and depends on nothing else in the crate.
//!
//! | module | owns | must not touch |
//! |---|---|---|
//! | [`brdf`] | distributions (D, Λ, G1, sampling, pdf), Fresnel, V-cavity, Cook–Torrance, Löw, special functions | I/O, anything else in the crate |
//! | [`merl`] | the MERL file format: parse and validate, write, half/difference coordinates, lookup | fitting, storage |
//! | [`fit`] | sample sets, metrics, the GA, the fast path, presets (CPU-parallel, rayon) | async runtimes, storage, HTTP |
//! | [`store`] | the database (sqlx, SQLite) and the content-addressed material bytes | fitting, HTTP |
//! | [`jobs`] | job submission (normalisation, dedupe, pending models), the queue (lease, heartbeat, retry, cancel, recovery), the worker pool, the demo material | HTTP |
//! | [`viz`] | in-plane curves, summary plots, sphere renders, relative differences, the material's HTML report; PNG, SVG and EXR encoding | storage, HTTP, the async runtime |
//! | [`export`] | the renderer formats (Mitsuba 3, pbrt-v4, Blender, glTF), which models each expresses, the choice among fits, each file's text | I/O, storage, HTTP, fitting |
//! | [`api`] | axum routes, problem+json errors, OpenAPI | fitting internals, SQL |
//! | [`cli`] | the `facetfit` subcommands (thin: parse arguments, call the library, print) | library logic |

pub mod api;
pub mod brdf;
pub mod cli;
pub mod export;
pub mod fit;
pub mod jobs;
pub mod merl;
pub mod store;
pub mod viz;
