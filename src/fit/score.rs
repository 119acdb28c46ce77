//! Scoring a parameter set against a MERL table: ε and RMSE over the sample set, through the
//! model core's reference `Model::eval` at every pair (no caches) — the reference that the
//! fitter's fast kernel is tested against, and what `facetfit score` prints.
//!
//! Owns: the reference score. Must not touch: the search.

use super::metrics;
use super::options::{Comparison, FitError, Lookup, SmithForm};
use super::prepare::for_each_measured;
use super::samples::SampleSpec;
use crate::brdf::{ModelParams, Vec3};
use crate::merl::Merl;
use serde::{Deserialize, Serialize};

/// How a score was measured, and the figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreReport {
    /// Normalised distance ε (seed eq. 4).
    pub eps: f64,
    /// RMSE (seed eq. 5).
    pub rmse: f64,
    /// Pairs used (valid cells).
    pub n_pairs: usize,
    /// Pairs in the set before invalid cells were skipped.
    pub n_candidates: usize,
    /// The sample set.
    pub samples: SampleSpec,
    /// Comparison mode.
    pub comparison: Comparison,
    /// Lookup mode.
    pub lookup: Lookup,
    /// Smith form.
    pub smith: SmithForm,
    /// The set in words.
    pub sample_set: String,
}

/// Score `params` on `table` over the sample set `spec`.
pub fn score_params(
    table: &Merl,
    params: &ModelParams,
    spec: &SampleSpec,
    comparison: Comparison,
    lookup: Lookup,
    smith: SmithForm,
) -> Result<ScoreReport, FitError> {
    spec.validate()?;
    if comparison == Comparison::CellCentre && lookup == Lookup::Trilinear {
        return Err(FitError::InvalidOptions(
            "comparison cell-centre needs the nearest-cell lookup".into(),
        ));
    }
    let model = params
        .to_model_with(smith.into())
        .map_err(|e| FitError::InvalidOptions(e.to_string()))?;
    let mut m: [Vec<f64>; 3] = Default::default();
    let mut f: [Vec<f64>; 3] = Default::default();
    let n_candidates = for_each_measured(table, spec, comparison, lookup, |_, i, o, v| {
        let (mi, mo) = (Vec3::from(*i), Vec3::from(*o));
        if !(mi.z > 0.0 && mo.z > 0.0) {
            return;
        }
        let fv = model.eval(mi, mo);
        for c in 0..3 {
            m[c].push(v[c]);
            f[c].push(fv[c]);
        }
    });
    let n = m[0].len();
    if n == 0 {
        return Err(FitError::NotFittable(
            "no pair of the sample set falls on a valid cell".into(),
        ));
    }
    let s = metrics::score(&m, |c, k| f[c][k]);
    if !(s.eps.is_finite() && s.rmse.is_finite()) {
        return Err(FitError::NotFittable(
            "the model is not finite on the sample set".into(),
        ));
    }
    Ok(ScoreReport {
        eps: s.eps,
        rmse: s.rmse,
        n_pairs: n,
        n_candidates,
        samples: *spec,
        comparison,
        lookup,
        smith,
        sample_set: spec.describe(),
    })
}
