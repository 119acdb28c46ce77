//! Renderer-ready files from fitted parameters: Mitsuba 3 XML, pbrt-v4 scene text, a Blender
//! Python script and a glTF 2.0 materials document (docs/exports.md), and the choice of which
//! fit of a material to export when a renderer lacks the fitted model's distribution.
//!
//! Owns: the formats, the models each can express, the choice among fits, and the text of each
//! file (escaping included). Must not touch: I/O, storage, HTTP, fitting — everything here is a
//! pure function of its arguments.

mod blender;
mod gltf;
mod mitsuba;
mod pbrt;

use crate::brdf::{ModelKind, ModelParams, Smith};

/// A renderer's file format.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[schema(description = "A renderer's file format.")]
pub enum Format {
    /// Mitsuba 3 scene XML (`<bsdf>` elements).
    #[serde(rename = "mitsuba3")]
    Mitsuba3,
    /// pbrt-v4 scene text (`MakeNamedMaterial`).
    #[serde(rename = "pbrt-v4")]
    PbrtV4,
    /// A Python script for Blender's `bpy` that builds node materials.
    #[serde(rename = "blender")]
    Blender,
    /// A glTF 2.0 JSON document with materials only.
    #[serde(rename = "gltf")]
    Gltf,
}

impl Format {
    /// Every format, in the order the docs list them.
    pub const ALL: [Format; 4] = [
        Format::Mitsuba3,
        Format::PbrtV4,
        Format::Blender,
        Format::Gltf,
    ];

    /// The name on the command line and in the query.
    pub fn name(self) -> &'static str {
        match self {
            Format::Mitsuba3 => "mitsuba3",
            Format::PbrtV4 => "pbrt-v4",
            Format::Blender => "blender",
            Format::Gltf => "gltf",
        }
    }

    /// The renderer's name in messages.
    pub fn renderer(self) -> &'static str {
        match self {
            Format::Mitsuba3 => "Mitsuba 3",
            Format::PbrtV4 => "pbrt-v4",
            Format::Blender => "Blender",
            Format::Gltf => "glTF 2.0",
        }
    }

    /// The models whose distribution the format has (Mitsuba 3: GGX and Beckmann; the others:
    /// GGX only). STD and Löw have no equivalent in any of them.
    pub fn models(self) -> &'static [ModelKind] {
        match self {
            Format::Mitsuba3 => &[ModelKind::Ggx, ModelKind::Beckmann],
            Format::PbrtV4 | Format::Blender | Format::Gltf => &[ModelKind::Ggx],
        }
    }

    /// Whether the format expresses `model`.
    pub fn expresses(self, model: ModelKind) -> bool {
        self.models().contains(&model)
    }

    /// The file's media type.
    pub fn content_type(self) -> &'static str {
        match self {
            Format::Mitsuba3 => "application/xml",
            Format::PbrtV4 => "text/plain; charset=utf-8",
            Format::Blender => "text/x-python; charset=utf-8",
            Format::Gltf => "model/gltf+json",
        }
    }

    /// The file name extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Mitsuba3 => "xml",
            Format::PbrtV4 => "pbrt",
            Format::Blender => "py",
            Format::Gltf => "gltf",
        }
    }

    /// The models as text: `ggx, beckmann`.
    pub fn models_text(self) -> String {
        names(self.models())
    }
}

fn names(models: &[ModelKind]) -> String {
    models
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join(", ")
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s || (s == "pbrt" && *f == Format::PbrtV4))
            .ok_or_else(|| {
                format!(
                    "unknown export format '{s}': expected one of mitsuba3, pbrt-v4, blender, gltf"
                )
            })
    }
}

/// Why a file could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// No fit among the candidates has a model the format expresses.
    #[error(
        "{renderer} takes {takes} fits; there is none among the fits given ({given})",
        renderer = .format.renderer(), takes = .format.models_text()
    )]
    NoExpressibleFit {
        /// The format.
        format: Format,
        /// The models of the fits given, as text.
        given: String,
    },
    /// A material's model is not one the format expresses.
    #[error(
        "{renderer} has no {model} equivalent (it takes {takes})",
        renderer = .format.renderer(), takes = .format.models_text()
    )]
    NotExpressible {
        /// The format.
        format: Format,
        /// The model.
        model: ModelKind,
    },
    /// A parameter the mapping needs is absent or not finite.
    #[error("material '{name}': parameter {param} is missing or not finite")]
    BadParameter {
        /// The material.
        name: String,
        /// The parameter.
        param: &'static str,
    },
}

/// One fit offered to [`choose`].
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// How messages name the fit: its model, or `fit 12`.
    pub label: String,
    /// Its parameters.
    pub params: ModelParams,
    /// Its ε, when known (a fit without one ranks after every fit with one).
    pub eps: Option<f64>,
}

/// The fit [`choose`] picked, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Its index among the candidates.
    pub index: usize,
    /// Empty when the fit asked for is exported; otherwise which model was asked for or
    /// available, and why another was chosen.
    pub note: String,
}

/// The fit to export in `format`: the one at `asked` when the format expresses its model,
/// else the best-ε fit among the models the format expresses, with a note saying so.
pub fn choose(
    fits: &[Candidate],
    format: Format,
    asked: Option<usize>,
) -> Result<Choice, ExportError> {
    if let Some(k) = asked
        && fits
            .get(k)
            .is_some_and(|f| format.expresses(f.params.model))
    {
        return Ok(Choice {
            index: k,
            note: String::new(),
        });
    }
    let rank = |f: &Candidate| f.eps.filter(|e| e.is_finite()).unwrap_or(f64::INFINITY);
    let best = fits
        .iter()
        .enumerate()
        .filter(|(_, f)| format.expresses(f.params.model))
        .min_by(|(_, a), (_, b)| rank(a).total_cmp(&rank(b)));
    let Some((index, chosen)) = best else {
        let mut given: Vec<ModelKind> = fits.iter().map(|f| f.params.model).collect();
        given.sort();
        given.dedup();
        return Err(ExportError::NoExpressibleFit {
            format,
            given: if given.is_empty() {
                "none".into()
            } else {
                names(&given)
            },
        });
    };
    let eps = chosen
        .eps
        .map_or_else(|| "ε unknown".to_string(), |e| format!("ε {}", short(e)));
    let upper = |m: ModelKind| match m {
        ModelKind::Std => "STD",
        ModelKind::Ggx => "GGX",
        ModelKind::Beckmann => "Beckmann",
        ModelKind::Low => "Löw",
    };
    let what = format!(
        "exported the {} fit ({}, {eps})",
        upper(chosen.params.model),
        chosen.label
    );
    let note = match asked.and_then(|k| fits.get(k)) {
        Some(a) => format!(
            "{} has no {} equivalent; {what}, the best-ε fit of the models it takes ({})",
            upper(a.params.model),
            format.renderer(),
            format.models_text()
        ),
        None => {
            let others: Vec<ModelKind> = fits
                .iter()
                .map(|f| f.params.model)
                .filter(|m| !format.expresses(*m))
                .collect();
            if others.is_empty() && fits.len() == 1 {
                String::new()
            } else {
                let mut skipped = others;
                skipped.sort();
                skipped.dedup();
                let verb = if skipped.len() == 1 { "has" } else { "have" };
                let skipped = if skipped.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {} {verb} no {} equivalent",
                        names(&skipped).replace(", ", " and "),
                        format.renderer()
                    )
                };
                format!(
                    "{what}, the best-ε fit of the models {} takes ({}){skipped}",
                    format.renderer(),
                    format.models_text()
                )
            }
        }
    };
    Ok(Choice { index, note })
}

/// ε as notes print it: four decimals, or four digits with an exponent below 0.001.
fn short(x: f64) -> String {
    if x.abs() >= 1e-3 {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// One material of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Its name in the file (an id, `bsdf id`, a material name).
    pub name: String,
    /// Its parameters; the model must be one the format expresses.
    pub params: ModelParams,
    /// The Smith form it was fitted with.
    pub smith: Smith,
    /// The choice's note (empty for none), written into the file as a comment.
    pub note: String,
}

/// The file text of `materials` in `format`.
pub fn write(format: Format, materials: &[Material]) -> Result<String, ExportError> {
    let specs = materials
        .iter()
        .map(|m| Spec::of(format, m))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(match format {
        Format::Mitsuba3 => mitsuba::write(&specs),
        Format::PbrtV4 => pbrt::write(&specs),
        Format::Blender => blender::write(&specs),
        Format::Gltf => gltf::write(&specs),
    })
}

/// What the writers read of a material, checked finite.
#[derive(Debug, Clone, PartialEq)]
struct Spec<'a> {
    m: &'a Material,
    model: ModelKind,
    rho: [f64; 3],
    ks: [f64; 3],
    /// α = σ.
    alpha: f64,
    fresnel: Fresnel,
}

/// The Fresnel term of a spec.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fresnel {
    Dielectric(f64),
    Conductor { eta: [f64; 3], kappa: [f64; 3] },
}

impl Fresnel {
    /// The reflectance at normal incidence per channel, ((η−1)² + κ²)/((η+1)² + κ²).
    fn f0(self) -> [f64; 3] {
        let f = |n: f64, k: f64| ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        match self {
            Fresnel::Dielectric(n) => [f(n, 0.0); 3],
            Fresnel::Conductor { eta, kappa } => std::array::from_fn(|c| f(eta[c], kappa[c])),
        }
    }
}

impl<'a> Spec<'a> {
    fn of(format: Format, m: &'a Material) -> Result<Spec<'a>, ExportError> {
        let p = &m.params;
        if !format.expresses(p.model) {
            return Err(ExportError::NotExpressible {
                format,
                model: p.model,
            });
        }
        let bad = |param| ExportError::BadParameter {
            name: m.name.clone(),
            param,
        };
        let fin3 = |v: [f64; 3]| v.iter().all(|x| x.is_finite());
        let ks = p.ks.filter(|v| fin3(*v)).ok_or_else(|| bad("ks"))?;
        let alpha = p
            .sigma
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(|| bad("sigma"))?;
        if !fin3(p.rho) {
            return Err(bad("rho"));
        }
        let fresnel = match (p.ni, p.eta, p.kappa) {
            (Some(n), None, None) if n.is_finite() => Fresnel::Dielectric(n),
            (None, Some(eta), Some(kappa)) if fin3(eta) && fin3(kappa) => {
                Fresnel::Conductor { eta, kappa }
            }
            _ => return Err(bad("ni (or eta and kappa)")),
        };
        Ok(Spec {
            m,
            model: p.model,
            rho: p.rho,
            ks,
            alpha,
            fresnel,
        })
    }

    /// Blender's and glTF's roughness r, with r² = α.
    fn roughness(&self) -> f64 {
        self.alpha.sqrt()
    }
}

/// A number as every format writes it: the shortest text that reads back to the same f64
/// (finite by construction of [`Spec`]; −0 written as 0).
fn num(x: f64) -> String {
    format!("{}", x + 0.0)
}

/// Three numbers joined by `sep`.
fn num3(v: [f64; 3], sep: &str) -> String {
    v.map(num).join(sep)
}

/// Text for a comment line: no line breaks (a name could carry one).
fn comment_text(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

/// The lines every file's header says, without a comment marker.
fn header_lines(format: Format, specs: &[Spec]) -> Vec<String> {
    let mut out = vec![format!(
        "facetfit {} export for {} (docs/exports.md)",
        env!("CARGO_PKG_VERSION"),
        format.renderer()
    )];
    for s in specs {
        let mut line = format!(
            "{}: {} fit, rho {}, ks {}, alpha (= sigma) {}, {}",
            comment_text(&s.m.name),
            s.model,
            num3(s.rho, " "),
            num3(s.ks, " "),
            num(s.alpha),
            comment_text(&s.m.params.fresnel_text())
        );
        if s.smith() == Smith::HeightCorrelated {
            line += ", fitted with height-correlated Smith G";
        }
        out.push(line);
        if !s.m.note.is_empty() {
            out.push(format!("  note: {}", comment_text(&s.m.note)));
        }
    }
    out
}

impl Spec<'_> {
    fn smith(&self) -> Smith {
        self.m.smith
    }
}

#[cfg(test)]
mod tests;
