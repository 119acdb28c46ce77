//! The sample set (docs/conventions.md, Sample set): incidence directions at φi = 0 ×
//! equal-solid-angle outgoing directions (a spherical Fibonacci set), with the per-pair geometry
//! every model evaluation needs precomputed once, in structure-of-arrays form.
//!
//! The default set is the seed's N = 49,160 = 40 × 1,229:
//! - incidence: θi,j = j · θi,max / (n_i − 1), j = 0 … n_i − 1, φi = 0. With the default
//!   θi,max = 87.75° the spacing is exactly 2.25° (0°, 2.25°, …, 87.75°), the set of
//!   docs/conventions.md, Binning floor;
//! - outgoing: the spherical Fibonacci set cos θo,k = 1 − (k + ½)/n_o · (1 − cos θo,max),
//!   φo,k = 2π · frac(k / Φ) (Φ the golden ratio), k = 0 … n_o − 1: equal solid angle per
//!   point over the cap θo ≤ θo,max (default 90°, the whole hemisphere).
//!
//! Owns: the set's definition and its geometry. Must not touch: MERL lookups (the caller passes
//! the measured values in), model formulas.

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A unit direction in the local frame, n = (0, 0, 1).
pub(crate) type Dir = [f64; 3];

/// The definition of a sample set: counts and angle cut-offs. Recorded with every error figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleSpec {
    /// Number of incidence angles (φi = 0), evenly spaced from 0 to `theta_i_max_deg`.
    #[serde(default = "default_n_incidence")]
    pub n_incidence: usize,
    /// Number of outgoing directions (spherical Fibonacci, equal solid angle).
    #[serde(default = "default_n_outgoing")]
    pub n_outgoing: usize,
    /// Largest incidence angle, degrees, in [0, 90).
    #[serde(default = "default_theta_i_max")]
    pub theta_i_max_deg: f64,
    /// Largest outgoing angle, degrees, in (0, 90].
    #[serde(default = "default_theta_o_max")]
    pub theta_o_max_deg: f64,
}

fn default_n_incidence() -> usize {
    40
}
fn default_n_outgoing() -> usize {
    1229
}
fn default_theta_i_max() -> f64 {
    87.75
}
fn default_theta_o_max() -> f64 {
    90.0
}

impl Default for SampleSpec {
    fn default() -> Self {
        SampleSpec {
            n_incidence: default_n_incidence(),
            n_outgoing: default_n_outgoing(),
            theta_i_max_deg: default_theta_i_max(),
            theta_o_max_deg: default_theta_o_max(),
        }
    }
}

/// The most pairs a set may have (keeps a request from asking for gigabytes).
pub const MAX_PAIRS: usize = 4_000_000;

/// A sample set that cannot be used; the message says which field is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SampleSpecError {
    /// A count of 0.
    #[error("sample counts must be at least 1")]
    Empty,
    /// More pairs than [`MAX_PAIRS`].
    #[error("sample set of {0} × {1} pairs exceeds the limit of {MAX_PAIRS}")]
    TooLarge(usize, usize),
    /// θi,max outside [0, 90).
    #[error("theta_i_max_deg must be in [0, 90), got {0}")]
    ThetaI(f64),
    /// θo,max outside (0, 90].
    #[error("theta_o_max_deg must be in (0, 90], got {0}")]
    ThetaO(f64),
}

impl SampleSpec {
    /// Check the counts and cut-offs.
    pub fn validate(&self) -> Result<(), SampleSpecError> {
        if self.n_incidence == 0 || self.n_outgoing == 0 {
            return Err(SampleSpecError::Empty);
        }
        if self.n_incidence.saturating_mul(self.n_outgoing) > MAX_PAIRS {
            return Err(SampleSpecError::TooLarge(self.n_incidence, self.n_outgoing));
        }
        if !(self.theta_i_max_deg.is_finite() && (0.0..90.0).contains(&self.theta_i_max_deg)) {
            return Err(SampleSpecError::ThetaI(self.theta_i_max_deg));
        }
        if !(self.theta_o_max_deg.is_finite()
            && self.theta_o_max_deg > 0.0
            && self.theta_o_max_deg <= 90.0)
        {
            return Err(SampleSpecError::ThetaO(self.theta_o_max_deg));
        }
        Ok(())
    }

    /// The incidence angles θi, radians.
    pub(crate) fn incidence_angles(&self) -> Vec<f64> {
        let n = self.n_incidence;
        let max = self.theta_i_max_deg.to_radians();
        (0..n)
            .map(|j| {
                if n == 1 {
                    0.0
                } else {
                    max * j as f64 / (n - 1) as f64
                }
            })
            .collect()
    }

    /// The incidence directions (φi = 0).
    pub(crate) fn incidence_dirs(&self) -> Vec<Dir> {
        self.incidence_angles()
            .into_iter()
            .map(|t| [t.sin(), 0.0, t.cos()])
            .collect()
    }

    /// The outgoing directions: the spherical Fibonacci set on the cap θo ≤ θo,max.
    pub(crate) fn outgoing_dirs(&self) -> Vec<Dir> {
        let n = self.n_outgoing as f64;
        let span = 1.0 - self.theta_o_max_deg.to_radians().cos();
        let inv_phi = (5f64.sqrt() - 1.0) / 2.0; // 1/Φ
        (0..self.n_outgoing)
            .map(|k| {
                let kf = k as f64;
                let cz = 1.0 - (kf + 0.5) / n * span;
                let sz = (1.0 - cz * cz).max(0.0).sqrt();
                let phi = 2.0 * std::f64::consts::PI * (kf * inv_phi).fract();
                [sz * phi.cos(), sz * phi.sin(), cz]
            })
            .collect()
    }

    /// A one-line description for reports.
    pub fn describe(&self) -> String {
        format!(
            "{} incidence angles at phi_i=0 from 0 to {} deg x {} spherical-Fibonacci outgoing directions up to {} deg",
            self.n_incidence, self.theta_i_max_deg, self.n_outgoing, self.theta_o_max_deg
        )
    }
}

/// Per-pair geometry, structure of arrays, for the pairs a model is evaluated at. The Smith Λ of
/// an isotropic distribution depends on a direction only through its cosine, so Λ is computed once
/// per distinct cosine (`lam_cos`) and each pair refers to its two entries.
#[derive(Debug, Clone)]
pub(crate) struct Geometry {
    /// cos θi.
    pub cos_i: Vec<f64>,
    /// cos θo.
    pub cos_o: Vec<f64>,
    /// cos θh = h·n.
    pub cos_h: Vec<f64>,
    /// sin θh = √(hx² + hy²) (isotropic distributions need only θh).
    pub sin_h: Vec<f64>,
    /// 1 / cos²θh, so that the kernel's tan²θh costs a product, not a division.
    pub inv_cos2_h: Vec<f64>,
    /// The smallest cos θh of the set (+∞ when empty): the kernel's fast path needs cos⁴θh
    /// far from underflow.
    pub min_cos_h: f64,
    /// The Fresnel argument ½(|i·h| + |o·h|), as the model core computes it.
    pub i_dot_h: Vec<f64>,
    /// 1 / (4 cos θi cos θo).
    pub inv_4cc: Vec<f64>,
    /// The Torrance–Sparrow V-cavity term (shape-independent).
    pub g_ts: Vec<f64>,
    /// Index of the pair's incidence cosine in `lam_cos`.
    pub lam_i: Vec<u32>,
    /// Index of the pair's outgoing cosine in `lam_cos`.
    pub lam_o: Vec<u32>,
    /// The distinct direction cosines at which Λ is needed.
    pub lam_cos: Vec<f64>,
    /// Their sines.
    pub lam_sin: Vec<f64>,
}

fn dot(a: &Dir, b: &Dir) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Default for Geometry {
    fn default() -> Self {
        Geometry::empty()
    }
}

impl Geometry {
    /// A set with no pair.
    pub(crate) fn empty() -> Self {
        Geometry {
            cos_i: Vec::new(),
            cos_o: Vec::new(),
            cos_h: Vec::new(),
            sin_h: Vec::new(),
            inv_cos2_h: Vec::new(),
            min_cos_h: f64::INFINITY,
            i_dot_h: Vec::new(),
            inv_4cc: Vec::new(),
            g_ts: Vec::new(),
            lam_i: Vec::new(),
            lam_o: Vec::new(),
            lam_cos: Vec::new(),
            lam_sin: Vec::new(),
        }
    }

    /// Number of pairs.
    pub(crate) fn len(&self) -> usize {
        self.cos_i.len()
    }

    /// The sub-geometry of the pairs `keep` (in that order), with its own compact Λ table.
    pub(crate) fn select(&self, keep: &[usize]) -> Geometry {
        let mut g = Geometry::empty();
        let mut remap: HashMap<u32, u32> = HashMap::new();
        let mut slot = |g: &mut Geometry, old: u32| -> u32 {
            let n = g.lam_cos.len() as u32;
            *remap.entry(old).or_insert_with(|| {
                g.lam_cos.push(self.lam_cos[old as usize]);
                g.lam_sin.push(self.lam_sin[old as usize]);
                n
            })
        };
        for &k in keep {
            g.cos_i.push(self.cos_i[k]);
            g.cos_o.push(self.cos_o[k]);
            g.cos_h.push(self.cos_h[k]);
            g.sin_h.push(self.sin_h[k]);
            g.inv_cos2_h.push(self.inv_cos2_h[k]);
            g.min_cos_h = g.min_cos_h.min(self.cos_h[k]);
            g.i_dot_h.push(self.i_dot_h[k]);
            g.inv_4cc.push(self.inv_4cc[k]);
            g.g_ts.push(self.g_ts[k]);
            let li = slot(&mut g, self.lam_i[k]);
            let lo = slot(&mut g, self.lam_o[k]);
            g.lam_i.push(li);
            g.lam_o.push(lo);
        }
        g
    }

    /// Append one pair; returns false (and appends nothing) when a direction is not strictly
    /// above the horizon or i + o vanishes.
    pub(crate) fn push(&mut self, i: &Dir, o: &Dir, index: &mut HashMap<u64, u32>) -> bool {
        let (ci, co) = (i[2], o[2]);
        if !(ci > 0.0 && co > 0.0) {
            return false;
        }
        let s = [i[0] + o[0], i[1] + o[1], i[2] + o[2]];
        let len = dot(&s, &s).sqrt();
        if len.is_nan() || len <= 0.0 {
            return false;
        }
        let h = [s[0] / len, s[1] / len, s[2] / len];
        let ch = h[2];
        let sh = (h[0] * h[0] + h[1] * h[1]).sqrt();
        let idh = 0.5 * (dot(i, &h).abs() + dot(o, &h).abs());
        let mut slot = |v: &Dir| -> u32 {
            let n = self.lam_cos.len() as u32;
            *index.entry(v[2].to_bits()).or_insert_with(|| {
                self.lam_cos.push(v[2]);
                self.lam_sin.push((v[0] * v[0] + v[1] * v[1]).sqrt());
                n
            })
        };
        let li = slot(i);
        let lo = slot(o);
        let g_ts = if idh > 0.0 {
            (2.0 * ch * co / idh).min(2.0 * ch * ci / idh).min(1.0)
        } else {
            0.0
        };
        self.cos_i.push(ci);
        self.cos_o.push(co);
        self.cos_h.push(ch);
        self.sin_h.push(sh);
        self.inv_cos2_h.push(1.0 / (ch * ch));
        self.min_cos_h = self.min_cos_h.min(ch);
        self.i_dot_h.push(idh);
        self.inv_4cc.push(0.25 / (ci * co));
        self.g_ts.push(g_ts.max(0.0));
        self.lam_i.push(li);
        self.lam_o.push(lo);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_set_is_the_seeds_size_and_spacing() {
        let s = SampleSpec::default();
        assert_eq!(s.n_incidence * s.n_outgoing, 49_160);
        let a = s.incidence_angles();
        assert_eq!(a.len(), 40);
        assert_eq!(a[0], 0.0);
        assert!((a[1].to_degrees() - 2.25).abs() < 1e-12);
        assert!((a[39].to_degrees() - 87.75).abs() < 1e-12);
    }

    #[test]
    fn outgoing_set_is_unit_above_horizon_and_equal_solid_angle() {
        let s = SampleSpec::default();
        let d = s.outgoing_dirs();
        assert_eq!(d.len(), 1229);
        for v in &d {
            assert!((dot(v, v) - 1.0).abs() < 1e-12);
            assert!(v[2] > 0.0);
        }
        // equal solid angle: the fraction of points in the cap θ < 60° (solid angle π) is half
        // of the hemisphere's (2π) to within one point.
        let in_cap = d.iter().filter(|v| v[2] > 0.5).count() as f64;
        assert!((in_cap - 1229.0 / 2.0).abs() <= 1.0, "{in_cap}");
        // and azimuthally balanced: mean of x and y near 0 (independent check of the φ spiral)
        let mx: f64 = d.iter().map(|v| v[0]).sum::<f64>() / 1229.0;
        let my: f64 = d.iter().map(|v| v[1]).sum::<f64>() / 1229.0;
        assert!(mx.abs() < 0.01 && my.abs() < 0.01, "{mx} {my}");
    }

    #[test]
    fn cut_offs_are_honoured() {
        let s = SampleSpec {
            n_incidence: 5,
            n_outgoing: 100,
            theta_i_max_deg: 80.0,
            theta_o_max_deg: 80.0,
        };
        assert!((s.incidence_angles()[4].to_degrees() - 80.0).abs() < 1e-12);
        let c80 = 80f64.to_radians().cos();
        assert!(s.outgoing_dirs().iter().all(|v| v[2] >= c80 - 1e-15));
        assert!(
            SampleSpec {
                n_incidence: 0,
                ..s
            }
            .validate()
            .is_err()
        );
        assert!(
            SampleSpec {
                theta_i_max_deg: 90.0,
                ..s
            }
            .validate()
            .is_err()
        );
        assert!(
            SampleSpec {
                theta_o_max_deg: f64::NAN,
                ..s
            }
            .validate()
            .is_err()
        );
        assert!(s.validate().is_ok());
    }

    #[test]
    fn geometry_caches_lambda_per_distinct_direction() {
        let s = SampleSpec::default();
        let (ins, outs) = (s.incidence_dirs(), s.outgoing_dirs());
        let mut g = Geometry::default();
        let mut idx = HashMap::new();
        for i in &ins {
            for o in &outs {
                assert!(g.push(i, o, &mut idx));
            }
        }
        assert_eq!(g.len(), 49_160);
        // 40 incidence + 1229 outgoing cosines; θi = 0 has cos 1, which no outgoing point hits.
        assert_eq!(g.lam_cos.len(), 40 + 1229);
        // spot-check a pair against a direct computation
        let k = 7 * 1229 + 100;
        let (i, o) = (ins[7], outs[100]);
        let h = {
            let s = [i[0] + o[0], i[1] + o[1], i[2] + o[2]];
            let l = dot(&s, &s).sqrt();
            [s[0] / l, s[1] / l, s[2] / l]
        };
        assert!((g.cos_h[k] - h[2]).abs() < 1e-15);
        assert!((g.i_dot_h[k] - dot(&o, &h)).abs() < 1e-14);
        assert_eq!(g.lam_cos[g.lam_i[k] as usize], i[2]);
        assert_eq!(g.lam_cos[g.lam_o[k] as usize], o[2]);
        assert!(g.g_ts.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
}
