//! NBRDF networks (`data/nbrdf/*.json`): a small MLP fitted to one MERL material,
//! evaluated in half/difference coordinates to give measured-like BRDF values.
//!
//! Owns: reading the JSON and evaluating the network. Must not touch: the table or its bytes
//! (the writer in `write.rs` turns a network into a file).
//!
//! Evaluation (`data/nbrdf/README.md`): x = (sinθh, 0, cosθh, sinθd cosφd, sinθd sinφd, cosθd);
//! hidden layers `relu(W x + b)`; output `exp(W y + b) − 1`, RGB in 1/sr with the MERL scale
//! factors already applied. `weights[o][i]` is row o (output unit), column i (input unit).

use serde::Deserialize;

/// What can be wrong with an NBRDF file. Wrapped errors are part of the message, not a
/// `source()`, so that error chains (`{:#}`) do not print them twice.
#[derive(Debug, thiserror::Error)]
pub enum NbrdfError {
    /// Reading the file failed.
    #[error("could not read the NBRDF file: {0}")]
    Io(std::io::Error),
    /// Not the JSON shape of an NBRDF network.
    #[error(
        "not an NBRDF network (expected {{\"material\", \"layers\": [{{\"weights\", \"bias\"}}, …]}}): {0}"
    )]
    Json(serde_json::Error),
    /// Layer sizes that do not chain from 6 inputs to 3 outputs.
    #[error("NBRDF layers do not fit together: {0}")]
    Shape(String),
    /// A weight or bias is NaN or infinite.
    #[error("NBRDF layer {layer} holds a non-finite number")]
    NonFinite {
        /// 0-based layer index.
        layer: usize,
    },
}

impl From<std::io::Error> for NbrdfError {
    fn from(e: std::io::Error) -> Self {
        NbrdfError::Io(e)
    }
}

impl From<serde_json::Error> for NbrdfError {
    fn from(e: serde_json::Error) -> Self {
        NbrdfError::Json(e)
    }
}

#[derive(Deserialize)]
struct LayerJson {
    weights: Vec<Vec<f64>>,
    bias: Vec<f64>,
}

#[derive(Deserialize)]
struct NbrdfJson {
    #[serde(default)]
    material: String,
    layers: Vec<LayerJson>,
}

/// One dense layer, weights row-major (`outputs × inputs`).
#[derive(Debug, Clone)]
struct Layer {
    inputs: usize,
    outputs: usize,
    w: Vec<f64>,
    b: Vec<f64>,
}

impl Layer {
    fn apply(&self, x: &[f64], y: &mut Vec<f64>) {
        y.clear();
        for o in 0..self.outputs {
            let row = &self.w[o * self.inputs..(o + 1) * self.inputs];
            let s: f64 = row.iter().zip(x).map(|(w, v)| w * v).sum();
            y.push(s + self.b[o]);
        }
    }
}

/// A parsed NBRDF network: 6 inputs, ReLU hidden layers, 3 outputs through `exp(·) − 1`.
#[derive(Debug, Clone)]
pub struct Nbrdf {
    material: String,
    layers: Vec<Layer>,
}

impl Nbrdf {
    /// Parse the JSON of one network, checking that the layers chain 6 → … → 3 and hold only
    /// finite numbers.
    pub fn from_json(text: &str) -> Result<Nbrdf, NbrdfError> {
        let j: NbrdfJson = serde_json::from_str(text)?;
        if j.layers.len() < 2 {
            return Err(NbrdfError::Shape(format!(
                "{} layer(s); expected at least 2",
                j.layers.len()
            )));
        }
        let mut inputs = 6;
        let mut layers = Vec::with_capacity(j.layers.len());
        for (k, l) in j.layers.into_iter().enumerate() {
            let outputs = l.weights.len();
            if l.bias.len() != outputs {
                return Err(NbrdfError::Shape(format!(
                    "layer {k} has {outputs} weight rows but {} biases",
                    l.bias.len()
                )));
            }
            let mut w = Vec::with_capacity(outputs * inputs);
            for (o, row) in l.weights.iter().enumerate() {
                if row.len() != inputs {
                    return Err(NbrdfError::Shape(format!(
                        "layer {k} row {o} has {} columns; the layer's input has {inputs}",
                        row.len()
                    )));
                }
                w.extend_from_slice(row);
            }
            if !w.iter().chain(&l.bias).all(|v| v.is_finite()) {
                return Err(NbrdfError::NonFinite { layer: k });
            }
            layers.push(Layer {
                inputs,
                outputs,
                w,
                b: l.bias,
            });
            inputs = outputs;
        }
        if inputs != 3 {
            return Err(NbrdfError::Shape(format!(
                "the last layer has {inputs} outputs; expected 3 (RGB)"
            )));
        }
        Ok(Nbrdf {
            material: j.material,
            layers,
        })
    }

    /// Read and parse a network file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Nbrdf, NbrdfError> {
        Nbrdf::from_json(&std::fs::read_to_string(path)?)
    }

    /// The material name recorded in the file ("" when absent).
    pub fn material(&self) -> &str {
        &self.material
    }

    /// The network's RGB BRDF (1/sr, scale factors applied) at half/difference angles
    /// (radians; φh = 0 since the data is isotropic). May be slightly negative where the BRDF
    /// is ≈ 0 (the output is `exp(·) − 1`), and is not checked here: the writer rejects
    /// non-finite values.
    pub fn eval_half_diff(&self, theta_h: f64, theta_d: f64, phi_d: f64) -> [f64; 3] {
        let (sh, ch) = theta_h.sin_cos();
        let (sd, cd) = theta_d.sin_cos();
        let (sp, cp) = phi_d.sin_cos();
        let mut x = vec![sh, 0.0, ch, sd * cp, sd * sp, cd];
        let mut y = Vec::with_capacity(32);
        let last = self.layers.len() - 1;
        for (k, layer) in self.layers.iter().enumerate() {
            layer.apply(&x, &mut y);
            if k < last {
                for v in &mut y {
                    *v = v.max(0.0);
                }
            }
            std::mem::swap(&mut x, &mut y);
        }
        [x[0].exp() - 1.0, x[1].exp() - 1.0, x[2].exp() - 1.0]
    }
}
