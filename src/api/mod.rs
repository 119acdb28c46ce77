//! The HTTP API: axum routes, `application/problem+json` errors, the OpenAPI document.
//!
//! Owns: request parsing and response shapes. Must not touch: SQL or fitting internals (it calls
//! [`crate::store`] and [`crate::jobs`]).
