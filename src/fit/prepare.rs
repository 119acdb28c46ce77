//! A material's sample set, looked up once: the pairs of the set whose cell is valid, their
//! geometry and their measured values. Every fit and every score starts here.
//!
//! Owns: [`Prepared`], the lookup and comparison loop, the seed's ρ rule on prepared data. Must
//! not touch: models, the search.

use super::options::{Comparison, Lookup};
use super::samples::{Dir, Geometry, SampleSpec};
use crate::brdf::Vec3;
use crate::merl::{self, Merl};
use std::collections::HashMap;

/// The sample set of a material with its measured values: pairs whose cell is invalid are gone.
pub(crate) struct Prepared {
    /// Geometry of the pairs at which the model is evaluated.
    pub geom: Geometry,
    /// Measured values per channel (1/sr).
    pub m: [Vec<f64>; 3],
    /// Index of each pair's incidence angle in the spec's list.
    pub inc: Vec<u16>,
    /// Pairs in the set before invalid cells were dropped.
    pub n_candidates: usize,
}

impl Prepared {
    /// Every `step`-th pair: the coarse set of the fast preset's global phase.
    pub(crate) fn subsample(&self, step: usize) -> Prepared {
        let keep: Vec<usize> = (0..self.geom.len()).step_by(step.max(1)).collect();
        Prepared {
            geom: self.geom.select(&keep),
            m: std::array::from_fn(|c| keep.iter().map(|&k| self.m[c][k]).collect()),
            inc: keep.iter().map(|&k| self.inc[k]).collect(),
            n_candidates: self.n_candidates,
        }
    }
}

/// Every pair of the set that falls on a valid cell, in the set's order: `f(j, i, o, value)`
/// with `j` the index of the pair's incidence angle, `i` and `o` the directions the model is
/// evaluated at (the pair itself, or in cell-centre mode the centre of its cell) and the
/// measured value (finite and ≥ 0 in every channel). Returns the number of pairs in the set
/// before invalid cells are skipped. Fits and the reference score both read the table through
/// this one loop.
pub(crate) fn for_each_measured(
    table: &Merl,
    spec: &SampleSpec,
    comparison: Comparison,
    lookup: Lookup,
    mut f: impl FnMut(usize, &Dir, &Dir, [f64; 3]),
) -> usize {
    let ins = spec.incidence_dirs();
    let outs = spec.outgoing_dirs();
    for (j, i) in ins.iter().enumerate() {
        for o in &outs {
            let (iv, ov) = (Vec3::from(*i), Vec3::from(*o));
            let value = match lookup {
                Lookup::Nearest => table.lookup(iv, ov),
                Lookup::Trilinear => table.lookup_trilinear(iv, ov),
            };
            let Some(v) = value else { continue };
            if !v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                continue;
            }
            match comparison {
                Comparison::ExactPair => f(j, i, o, v),
                Comparison::CellCentre => {
                    let Some(cell) = merl::cell_of(iv, ov) else {
                        continue;
                    };
                    let (ci, co) = merl::cell_centre_dirs(cell);
                    f(j, &[ci.x, ci.y, ci.z], &[co.x, co.y, co.z], v)
                }
            }
        }
    }
    ins.len() * outs.len()
}

/// Look the set up in the table once; in cell-centre mode the model directions are the centre of
/// each pair's cell.
pub(crate) fn prepare(
    table: &Merl,
    spec: &SampleSpec,
    comparison: Comparison,
    lookup: Lookup,
) -> Prepared {
    let mut geom = Geometry::default();
    let mut index = HashMap::new();
    let mut m: [Vec<f64>; 3] = Default::default();
    let mut inc = Vec::new();
    let n_candidates = for_each_measured(table, spec, comparison, lookup, |j, i, o, v| {
        if geom.push(i, o, &mut index) {
            for c in 0..3 {
                m[c].push(v[c]);
            }
            inc.push(j as u16);
        }
    });
    Prepared {
        geom,
        m,
        inc,
        n_candidates,
    }
}

/// The seed's ρ rule: a = ρ/π = the mean measured value at the lowest incidence angle with valid
/// pairs (θi = 0 normally), per channel.
pub(super) fn normal_incidence_rho(
    prep: &Prepared,
    notes: &mut Vec<String>,
    spec: &SampleSpec,
) -> [f64; 3] {
    let j0 = prep.inc.iter().copied().min().unwrap_or(0);
    if j0 != 0 {
        notes.push(format!(
            "no valid pair at normal incidence: the diffuse rule used theta_i = {:.2} deg",
            spec.incidence_angles()
                .get(j0 as usize)
                .copied()
                .unwrap_or(0.0)
                .to_degrees()
        ));
    }
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for k in 0..prep.inc.len() {
        if prep.inc[k] == j0 {
            n += 1;
            for (c, acc) in sum.iter_mut().enumerate() {
                *acc += prep.m[c][k];
            }
        }
    }
    std::array::from_fn(|c| sum[c] / n.max(1) as f64)
}
