//! A handle on the shape kernel for `benches/kernel.rs`: the default sample set's geometry and
//! one call per build of each pass. It is public only so that a bench outside the crate can
//! time the kernel; it is not part of the fitting API.
//!
//! Owns: nothing but the calls it forwards. Must not touch: the passes' behaviour.

use super::{SIMD, ct_reference, ct_shape, l1_sum, lambdas, low_reference, low_shape};
use crate::brdf::{Distribution, Smith};
use crate::fit::samples::{Geometry, SampleSpec};
use std::collections::HashMap;

/// Which evaluation of the shape to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// The fast pass, AVX2 where the CPU has it (what fits run).
    Fast,
    /// The fast pass in its baseline x86-64 build.
    Baseline,
    /// The per-pair reference evaluation through the model core.
    Reference,
}

/// The default sample set's geometry with the buffers a pass writes into.
#[doc(hidden)]
pub struct KernelProbe {
    g: Geometry,
    lam: Vec<f64>,
    out: Vec<f64>,
}

impl Default for KernelProbe {
    fn default() -> Self {
        let spec = SampleSpec::default();
        let mut g = Geometry::empty();
        let mut index = HashMap::new();
        for i in spec.incidence_dirs() {
            for o in spec.outgoing_dirs() {
                g.push(&i, &o, &mut index);
            }
        }
        KernelProbe {
            g,
            lam: Vec::new(),
            out: Vec::new(),
        }
    }
}

impl KernelProbe {
    /// Pairs of the set.
    pub fn pairs(&self) -> usize {
        self.g.len()
    }

    /// The Cook–Torrance shape of `d` (separable Smith, ni = `ni`) by `pass`.
    pub fn cook_torrance(&mut self, d: &Distribution, ni: f64, pass: Pass) {
        let (g, lam, out) = (&self.g, &mut self.lam, &mut self.out);
        match pass {
            Pass::Reference => ct_reference(g, d, Some(ni), Smith::Separable, lam, out),
            fast => {
                SIMD.with(|s| s.set(fast == Pass::Fast));
                ct_shape(g, d, ni, Smith::Separable, lam, out);
                SIMD.with(|s| s.set(true));
            }
        }
    }

    /// Λ of `d` at every distinct direction of the set (part of each Cook–Torrance pass).
    pub fn lambdas(&mut self, d: &Distribution) {
        match d {
            Distribution::Std(x) => lambdas(&self.g, x, &mut self.lam),
            Distribution::Ggx(x) => lambdas(&self.g, x, &mut self.lam),
            Distribution::Beckmann(x) => lambdas(&self.g, x, &mut self.lam),
        }
    }

    /// Löw's shape (ni, B, C) by `pass`.
    pub fn low(&mut self, ni: f64, b: f64, c: f64, pass: Pass) {
        let (g, out) = (&self.g, &mut self.out);
        match pass {
            Pass::Reference => low_reference(g, Some(ni), b, c, out),
            fast => {
                SIMD.with(|s| s.set(fast == Pass::Fast));
                low_shape(g, ni, b, c, out);
                SIMD.with(|s| s.set(true));
            }
        }
    }

    /// Σ|m − a − b·s| of the last shape against itself as the data (the `paper` objective's sum).
    pub fn l1_sum(&self, a: f64, b: f64) -> f64 {
        l1_sum(&self.out, &self.out, a, b)
    }
}
