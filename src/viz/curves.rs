//! The numbers behind an in-plane plot: the measured table and a model evaluated in the plane
//! of incidence at three incidence angles, for each RGB channel.
//!
//! Geometry: i = (sin θi, 0, cos θi) and o(θo) = (−sin θo, 0, cos θo), so θo = θi is the mirror
//! direction and negative θo lies on the side of the incident light (θo = −θi is
//! retro-reflection). θo runs from −89° to 89° in 1° steps; ±90° is the horizon, where neither
//! the table nor the models have a value. The measured values are the reference nearest-cell
//! lookup ([`Merl::lookup`]); the model is [`ModelParams::to_model_with`] with the fit's Smith
//! form. Both are the BRDF f in 1/sr, without the cosine.
//!
//! Owns: the sampling of the curves and their JSON shape. Must not touch: drawing (plot.rs).

use super::VizError;
use crate::brdf::{ModelParams, Smith, Vec3};
use crate::merl::Merl;
use serde::Serialize;

/// The incidence angles of every in-plane plot, degrees.
pub const THETA_I_DEG: [f64; 3] = [10.0, 45.0, 80.0];

/// The outgoing angles, degrees: −89 to 89 in 1° steps.
pub fn theta_o_deg() -> Vec<f64> {
    (-89..=89).map(f64::from).collect()
}

/// The incident direction at θi (degrees).
pub fn incident(theta_i_deg: f64) -> Vec3 {
    let t = theta_i_deg.to_radians();
    Vec3::new(t.sin(), 0.0, t.cos())
}

/// The outgoing direction at signed θo (degrees): positive on the mirror side.
pub fn outgoing(theta_o_deg: f64) -> Vec3 {
    let t = theta_o_deg.to_radians();
    Vec3::new(-t.sin(), 0.0, t.cos())
}

/// One channel's curve: one value per θo, `None` where the measured cell is invalid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Channels {
    /// Red.
    pub r: Vec<Option<f64>>,
    /// Green.
    pub g: Vec<Option<f64>>,
    /// Blue.
    pub b: Vec<Option<f64>>,
}

impl Channels {
    fn from_values(values: impl Iterator<Item = Option<[f64; 3]>>) -> Self {
        let (mut r, mut g, mut b) = (Vec::new(), Vec::new(), Vec::new());
        for v in values {
            // a non-finite value is no value: nothing NaN or infinite leaves the crate
            let v = v.filter(|v| v.iter().all(|c| c.is_finite()));
            r.push(v.map(|v| v[0]));
            g.push(v.map(|v| v[1]));
            b.push(v.map(|v| v[2]));
        }
        Self { r, g, b }
    }

    /// The channel `c` (0 red, 1 green, 2 blue).
    pub fn channel(&self, c: usize) -> &[Option<f64>] {
        match c {
            0 => &self.r,
            1 => &self.g,
            _ => &self.b,
        }
    }
}

/// The curves at one incidence angle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Incidence {
    /// θi, degrees.
    pub theta_i_deg: f64,
    /// The measured table's values.
    pub measured: Channels,
    /// The model's values.
    pub model: Channels,
}

/// Everything an in-plane plot draws: what `GET /v1/fits/{id}/curves.json` returns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curves {
    /// The material's name (or its sha256 when it has none).
    pub material: String,
    /// The model's name (`std`, `ggx`, `beckmann`, `low`).
    pub model: String,
    /// What the values are.
    pub quantity: &'static str,
    /// The geometry of θo, in words.
    pub geometry: &'static str,
    /// The outgoing angles, degrees; every value array is indexed like it.
    pub theta_o_deg: Vec<f64>,
    /// One entry per incidence angle of [`THETA_I_DEG`].
    pub incidences: Vec<Incidence>,
}

impl Curves {
    /// Evaluate the measured table and the model along the three in-plane curves.
    pub fn compute(
        material: &str,
        merl: &Merl,
        params: &ModelParams,
        smith: Smith,
    ) -> Result<Curves, VizError> {
        let model = params.to_model_with(smith)?;
        let theta_o = theta_o_deg();
        let incidences = THETA_I_DEG
            .iter()
            .map(|&ti| {
                let i = incident(ti);
                let dirs = || theta_o.iter().map(|&to| outgoing(to));
                Incidence {
                    theta_i_deg: ti,
                    measured: Channels::from_values(dirs().map(|o| merl.lookup(i, o))),
                    model: Channels::from_values(dirs().map(|o| Some(model.eval(i, o)))),
                }
            })
            .collect();
        Ok(Curves {
            material: material.to_string(),
            model: params.model.name().to_string(),
            quantity: "BRDF f (1/sr), without the cosine",
            geometry: "in the plane of incidence: i = (sin θi, 0, cos θi), o = (−sin θo, 0, cos θo); \
                       θo = θi is the mirror direction",
            theta_o_deg: theta_o,
            incidences,
        })
    }

    /// The smallest and largest positive value over every curve (the log axis's range), or
    /// `None` when there is none.
    pub fn positive_range(&self) -> Option<(f64, f64)> {
        let all = self.incidences.iter().flat_map(|inc| {
            (0..3).flat_map(move |c| {
                inc.measured
                    .channel(c)
                    .iter()
                    .chain(inc.model.channel(c))
                    .flatten()
                    .copied()
            })
        });
        all.filter(|v| *v > 0.0).fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mirror_direction_is_at_theta_o_equal_theta_i() {
        for ti in THETA_I_DEG {
            let i = incident(ti);
            let o = outgoing(ti);
            // the mirror of i about n = (0, 0, 1) is (−ix, −iy, iz)
            assert!((o.x + i.x).abs() < 1e-15 && (o.z - i.z).abs() < 1e-15);
        }
        assert_eq!(theta_o_deg().len(), 179);
        assert_eq!(theta_o_deg()[0], -89.0);
    }
}
