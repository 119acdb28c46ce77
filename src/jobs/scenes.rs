//! Scenes (docs/exports.md, Scenes): a manifest of materials for one renderer becomes one job
//! request per material that fits only the models the renderer can express (Mitsuba 3: GGX
//! and Beckmann; pbrt-v4, Blender, glTF: GGX; `any`: all four), or the models listed
//! explicitly, under the scene's options (preset, seed, Fresnel, and the domain, which
//! restricts the sample set's angles and so is part of the options key). Each request goes
//! through [`super::submit`], so identical requests and stored fits are reused, not refitted.
//!
//! Owns: the manifest's validation (every message names the field), the models per renderer,
//! the options a scene's materials are fitted with, and the scene's submission. Must not touch:
//! HTTP, SQL text, the export files (it asks [`crate::export::Format`] which models it takes).

use super::{JobsError, NormaliseError, Normalised, Request, Runner, Submitted, normalise};
use crate::brdf::ModelKind;
use crate::export::Format;
use crate::fit::{Fresnel, Preset};
use crate::store::{NewSceneMaterial, SceneMaterialRow, SceneRow, Store, StoreError};
use serde::{Deserialize, Serialize};

/// The most materials a scene may have.
pub const MAX_SCENE_MATERIALS: usize = 500;

/// The longest alias and scene name, in characters.
pub const MAX_NAME_CHARS: usize = 64;

/// The renderer a scene is for: one of the export formats, or `any` (every model is fitted,
/// the format is chosen at export).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[schema(description = "The scene's renderer: an export format, or `any`.")]
pub enum Renderer {
    /// Mitsuba 3.
    #[serde(rename = "mitsuba3")]
    Mitsuba3,
    /// pbrt-v4.
    #[serde(rename = "pbrt-v4")]
    PbrtV4,
    /// Blender.
    #[serde(rename = "blender")]
    Blender,
    /// glTF 2.0.
    #[serde(rename = "gltf")]
    Gltf,
    /// Any renderer: all four models are fitted.
    #[serde(rename = "any")]
    Any,
}

impl Renderer {
    /// The renderer's export format (`None` for `any`).
    pub fn format(self) -> Option<Format> {
        match self {
            Renderer::Mitsuba3 => Some(Format::Mitsuba3),
            Renderer::PbrtV4 => Some(Format::PbrtV4),
            Renderer::Blender => Some(Format::Blender),
            Renderer::Gltf => Some(Format::Gltf),
            Renderer::Any => None,
        }
    }

    /// The name in manifests.
    pub fn name(self) -> &'static str {
        self.format().map_or("any", Format::name)
    }

    /// The models fitted when the manifest lists none: those the format expresses, or all
    /// four for `any`.
    pub fn models(self) -> Vec<ModelKind> {
        self.format()
            .map_or_else(|| ModelKind::ALL.to_vec(), |f| f.models().to_vec())
    }
}

impl std::str::FromStr for Renderer {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        if s == "any" {
            return Ok(Renderer::Any);
        }
        let f: Format = s.parse().map_err(|_| {
            format!("unknown renderer '{s}': expected one of mitsuba3, pbrt-v4, blender, gltf, any")
        })?;
        Ok(match f {
            Format::Mitsuba3 => Renderer::Mitsuba3,
            Format::PbrtV4 => Renderer::PbrtV4,
            Format::Blender => Renderer::Blender,
            Format::Gltf => Renderer::Gltf,
        })
    }
}

/// What a scene makes besides its fits.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Output {
    /// The export file only (made on request; no pictures).
    Export,
    /// Per material, once its fits succeed: the measured render and the chosen model's render.
    Renders,
    /// The renders, and the pictures of the material's page (curves, difference images).
    Report,
}

/// The angles a scene is rendered at: the sample set's cut-offs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Largest incidence angle, degrees, in (0, 90).
    #[schema(exclusive_minimum = 0, exclusive_maximum = 90)]
    pub theta_i_max_deg: f64,
    /// Largest outgoing angle, degrees, in (0, 90].
    #[schema(exclusive_minimum = 0, maximum = 90)]
    pub theta_o_max_deg: f64,
}

/// One material of a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SceneMaterial {
    /// The material: its sha256 in the service, a path to a MERL file (relative to the
    /// manifest) on the command line.
    #[schema(pattern = "^[0-9a-f]{64}$")]
    pub material: String,
    /// Its name in the scene and in exported files: a letter or `_`, then letters, digits and
    /// `_`, at most 64 characters (an identifier in every format).
    #[serde(rename = "as")]
    #[schema(pattern = "^[A-Za-z_][A-Za-z0-9_]{0,63}$")]
    pub alias: String,
}

/// A scene's manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The scene's name (1–64 characters, not only spaces).
    #[schema(min_length = 1, max_length = 64, pattern = "\\S")]
    pub name: String,
    /// The renderer: decides the models fitted and the default export format.
    pub renderer: Renderer,
    /// The materials, 1–500, each with a distinct alias.
    #[schema(min_items = 1, max_items = 500)]
    pub materials: Vec<SceneMaterial>,
    /// The models to fit instead of the renderer's (STD and Löw are fitted only when listed
    /// here or with `any`); with a renderer other than `any`, at least one it expresses.
    #[serde(default)]
    #[schema(min_items = 1)]
    pub models: Option<Vec<ModelKind>>,
    /// The angles the scene needs: the sample set is restricted to them (part of the options
    /// key, so a domain fit is a fit of its own). Default: the whole hemisphere.
    #[serde(default)]
    pub domain: Option<Domain>,
    /// The Fresnel term (default dielectric).
    #[serde(default)]
    pub fresnel: Option<Fresnel>,
    /// The preset (default `fast`).
    #[serde(default)]
    pub preset: Option<Preset>,
    /// The seed (default 0).
    #[serde(default, deserialize_with = "super::de_seed")]
    #[schema(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// What to make: `export` (the default: nothing but the fits), `renders`, `report`.
    #[serde(default)]
    pub outputs: Option<Vec<Output>>,
    /// Further fitting options by name, as in a job request (sample counts, budgets, …).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub options: Option<serde_json::Map<String, serde_json::Value>>,
}

/// Why a manifest is refused; each message names the field to change.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The name is empty or too long.
    #[error("`name` must be 1–{MAX_NAME_CHARS} characters; got {0} characters")]
    Name(usize),
    /// No materials.
    #[error("`materials` is empty; list at least one {{\"material\", \"as\"}}")]
    NoMaterials,
    /// Too many materials.
    #[error("`materials` has {0} entries; a scene takes at most {MAX_SCENE_MATERIALS}")]
    TooManyMaterials(usize),
    /// An alias that is not an identifier.
    #[error(
        "`materials[{index}].as` is '{alias}'; an alias must be a letter or _, then letters, \
         digits or _, at most {MAX_NAME_CHARS} characters (it names the material in every \
         export format)"
    )]
    Alias {
        /// Its index.
        index: usize,
        /// The alias.
        alias: String,
    },
    /// Two materials with one alias.
    #[error(
        "`materials[{second}].as` '{alias}' is also the alias of materials[{first}]; aliases must be distinct"
    )]
    DuplicateAlias {
        /// The alias.
        alias: String,
        /// The first index.
        first: usize,
        /// The repeat.
        second: usize,
    },
    /// A domain angle out of range.
    #[error("`domain.{field}` must be in {range} degrees; got {value}")]
    Domain {
        /// The field.
        field: &'static str,
        /// Its range in words.
        range: &'static str,
        /// The value.
        value: f64,
    },
    /// A field given both at the top level and inside `options`.
    #[error("`options.{0}` repeats a field of the manifest; give it once, at the top level")]
    Repeated(&'static str),
    /// `models` is empty.
    #[error("`models` is empty; omit it to fit the renderer's models, or name some")]
    NoModels,
    /// The models listed include none the renderer expresses.
    #[error(
        "`models` lists none of the models {renderer} takes ({takes}); add one of them or \
         use the renderer `any`",
        renderer = .0.renderer(), takes = .0.models_text()
    )]
    NoExpressibleModel(Format),
    /// A material is refused (not an id, not stored).
    #[error("`materials[{index}].material`: {source}")]
    Material {
        /// Its index.
        index: usize,
        /// Why.
        source: JobsError,
    },
    /// The options are invalid.
    #[error("{0}")]
    Options(#[from] NormaliseError),
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What a manifest asks for, checked: the models, the further options of every material's
/// request, and the outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The models fitted per material, sorted.
    pub models: Vec<ModelKind>,
    /// The further options of each request (`options`, `fresnel` and the domain merged).
    pub extra: serde_json::Map<String, serde_json::Value>,
    /// The outputs, sorted, without duplicates (`[export]` by default).
    pub outputs: Vec<Output>,
}

/// Whether `alias` is an identifier in every export format.
pub fn is_alias(alias: &str) -> bool {
    let mut chars = alias.chars();
    alias.len() <= MAX_NAME_CHARS
        && chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Check `m` (everything but the materials' existence) and say what its requests fit.
pub fn plan(m: &Manifest) -> Result<Plan, SceneError> {
    let name_chars = m.name.chars().count();
    if name_chars == 0 || name_chars > MAX_NAME_CHARS || m.name.trim().is_empty() {
        return Err(SceneError::Name(name_chars));
    }
    if m.materials.is_empty() {
        return Err(SceneError::NoMaterials);
    }
    if m.materials.len() > MAX_SCENE_MATERIALS {
        return Err(SceneError::TooManyMaterials(m.materials.len()));
    }
    let mut seen = std::collections::HashMap::new();
    for (index, sm) in m.materials.iter().enumerate() {
        if !is_alias(&sm.alias) {
            return Err(SceneError::Alias {
                index,
                alias: sm.alias.clone(),
            });
        }
        if let Some(first) = seen.insert(sm.alias.as_str(), index) {
            return Err(SceneError::DuplicateAlias {
                alias: sm.alias.clone(),
                first,
                second: index,
            });
        }
    }
    let mut models = match &m.models {
        Some(list) if list.is_empty() => return Err(SceneError::NoModels),
        Some(list) => list.clone(),
        None => m.renderer.models(),
    };
    models.sort();
    models.dedup();
    if let Some(f) = m.renderer.format()
        && !models.iter().any(|k| f.expresses(*k))
    {
        return Err(SceneError::NoExpressibleModel(f));
    }
    let mut extra = m.options.clone().unwrap_or_default();
    if let Some(fresnel) = m.fresnel {
        if extra.contains_key("fresnel") {
            return Err(SceneError::Repeated("fresnel"));
        }
        extra.insert("fresnel".into(), fresnel.name().into());
    }
    if let Some(d) = m.domain {
        if !(d.theta_i_max_deg.is_finite() && d.theta_i_max_deg > 0.0 && d.theta_i_max_deg < 90.0) {
            return Err(SceneError::Domain {
                field: "theta_i_max_deg",
                range: "(0, 90)",
                value: d.theta_i_max_deg,
            });
        }
        if !(d.theta_o_max_deg.is_finite() && d.theta_o_max_deg > 0.0 && d.theta_o_max_deg <= 90.0)
        {
            return Err(SceneError::Domain {
                field: "theta_o_max_deg",
                range: "(0, 90]",
                value: d.theta_o_max_deg,
            });
        }
        let samples = extra
            .entry("samples")
            .or_insert_with(|| serde_json::Value::Object(Default::default()));
        let serde_json::Value::Object(samples) = samples else {
            return Err(SceneError::Repeated("samples"));
        };
        for (field, value) in [
            ("theta_i_max_deg", d.theta_i_max_deg),
            ("theta_o_max_deg", d.theta_o_max_deg),
        ] {
            if samples.contains_key(field) {
                return Err(SceneError::Repeated(if field == "theta_i_max_deg" {
                    "samples.theta_i_max_deg"
                } else {
                    "samples.theta_o_max_deg"
                }));
            }
            samples.insert(field.into(), value.into());
        }
    }
    let mut outputs = m.outputs.clone().unwrap_or_else(|| vec![Output::Export]);
    if outputs.is_empty() {
        outputs.push(Output::Export);
    }
    outputs.sort();
    outputs.dedup();
    Ok(Plan {
        models,
        extra,
        outputs,
    })
}

/// The normalised request of material `sha256` of a scene planned as `plan`.
pub fn normalise_material(
    m: &Manifest,
    plan: &Plan,
    sha256: &str,
) -> Result<Normalised, SceneError> {
    Ok(normalise(
        sha256,
        Some(plan.models.clone()),
        m.preset,
        m.seed,
        Some(plan.extra.clone()),
    )?)
}

/// A material of a submitted scene: its row, and the fits of the models it needs that were
/// stored already when the scene was submitted.
#[derive(Debug, Clone, PartialEq)]
pub struct SubmittedMaterial {
    /// The stored row.
    pub row: SceneMaterialRow,
    /// Ids of the fits reused.
    pub reused_fits: Vec<i64>,
}

/// A submitted scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SubmittedScene {
    /// The scene.
    pub scene: SceneRow,
    /// Its materials, in manifest order.
    pub materials: Vec<SubmittedMaterial>,
    /// The plan.
    pub plan: Plan,
}

/// Check `m`, then submit one request per material through `runner` (identical requests and
/// stored fits are reused) and store the scene. Nothing is queued unless every material
/// exists and every request normalises. The jobs are `owner`'s and count against its quota
/// of `max_active_jobs` (`None`: no quota); a quota reached part-way leaves the jobs queued
/// before it (an identical scene sent again reuses them) and stores no scene.
pub async fn submit_scene(
    runner: &Runner,
    store: &Store,
    m: Manifest,
    owner: Option<String>,
    max_active_jobs: Option<i64>,
) -> Result<SubmittedScene, SceneError> {
    // the materials first (after their count): a manifest naming a material this store does
    // not have is 404 whatever else it says
    if m.materials.is_empty() {
        return Err(SceneError::NoMaterials);
    }
    if m.materials.len() > MAX_SCENE_MATERIALS {
        return Err(SceneError::TooManyMaterials(m.materials.len()));
    }
    for (index, sm) in m.materials.iter().enumerate() {
        let sha = &sm.material;
        if !crate::store::is_sha256_hex(sha) {
            return Err(SceneError::Material {
                index,
                source: JobsError::NotAMaterialId(sha.clone()),
            });
        }
        if store.get_material(sha).await?.is_none() {
            return Err(SceneError::Material {
                index,
                source: JobsError::NoSuchMaterial(sha.clone()),
            });
        }
    }
    let plan = plan(&m)?;
    let mut normalised = Vec::with_capacity(m.materials.len());
    for sm in &m.materials {
        normalised.push(normalise_material(&m, &plan, &sm.material)?);
    }
    let names: Vec<&str> = plan.models.iter().map(|k| k.name()).collect();
    let models_json = serde_json::to_string(&names).map_err(NormaliseError::Encode)?;
    let mut rows = Vec::with_capacity(m.materials.len());
    let mut reused = Vec::with_capacity(m.materials.len());
    for (index, (sm, norm)) in m.materials.iter().zip(&normalised).enumerate() {
        let stored: Vec<i64> = store
            .fits_for_key(&sm.material, &norm.fit_key)
            .await?
            .into_iter()
            .filter(|f| names.contains(&f.model.as_str()))
            .map(|f| f.id)
            .collect();
        let submitted = runner
            .submit(Request {
                material: sm.material.clone(),
                models: Some(plan.models.clone()),
                preset: m.preset,
                seed: m.seed,
                options: Some(plan.extra.clone()),
                owner: owner.clone(),
                max_active_jobs,
            })
            .await
            .map_err(|source| SceneError::Material { index, source })?;
        let (job_id, queued) = match &submitted {
            Submitted::Queued(j) => (Some(j.id), true),
            Submitted::Identical(j) => (Some(j.id), false),
            Submitted::AlreadyFitted(_) => (None, false),
        };
        rows.push(NewSceneMaterial {
            alias: sm.alias.clone(),
            material_sha256: sm.material.clone(),
            fit_key: norm.fit_key.clone(),
            models: models_json.clone(),
            job_id,
            queued,
        });
        reused.push(stored);
    }
    let manifest = serde_json::to_string(&m).map_err(NormaliseError::Encode)?;
    let (scene, rows) = store
        .insert_scene(&m.name, m.renderer.name(), &manifest, &rows)
        .await?;
    Ok(SubmittedScene {
        scene,
        materials: rows
            .into_iter()
            .zip(reused)
            .map(|(row, reused_fits)| SubmittedMaterial { row, reused_fits })
            .collect(),
        plan,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(renderer: Renderer) -> Manifest {
        Manifest {
            name: "s".into(),
            renderer,
            materials: vec![SceneMaterial {
                material: "ab".repeat(32),
                alias: "bottle".into(),
            }],
            models: None,
            domain: None,
            fresnel: None,
            preset: None,
            seed: None,
            outputs: None,
            options: None,
        }
    }

    #[test]
    fn each_renderer_fits_the_models_its_format_takes() {
        use ModelKind::*;
        let models = |r| plan(&manifest(r)).unwrap().models;
        assert_eq!(models(Renderer::Mitsuba3), vec![Ggx, Beckmann]);
        for r in [Renderer::PbrtV4, Renderer::Blender, Renderer::Gltf] {
            assert_eq!(models(r), vec![Ggx], "{r:?}");
        }
        assert_eq!(models(Renderer::Any), vec![Std, Ggx, Beckmann, Low]);
        let mut m = manifest(Renderer::PbrtV4);
        m.models = Some(vec![Low, Std]);
        assert!(matches!(
            plan(&m),
            Err(SceneError::NoExpressibleModel(Format::PbrtV4))
        ));
        m.models = Some(vec![Std, Ggx, Std]);
        assert_eq!(plan(&m).unwrap().models, vec![Std, Ggx]);
        assert_eq!(plan(&m).unwrap().outputs, vec![Output::Export]);
    }

    #[test]
    fn the_domain_is_part_of_the_options_key() {
        let sha = "ab".repeat(32);
        let full = manifest(Renderer::Mitsuba3);
        let mut dom = full.clone();
        dom.domain = Some(Domain {
            theta_i_max_deg: 60.0,
            theta_o_max_deg: 60.0,
        });
        let key = |m: &Manifest| normalise_material(m, &plan(m).unwrap(), &sha).unwrap();
        let (a, b) = (key(&full), key(&dom));
        assert_ne!(a.fit_key, b.fit_key);
        assert_eq!(b.options.samples.theta_i_max_deg, 60.0);
        assert_eq!(b.options.samples.theta_o_max_deg, 60.0);
        assert_eq!(a.options.samples, crate::fit::SampleSpec::default());
        assert_eq!(key(&dom), b, "the same domain, the same key");
        dom.domain = Some(Domain {
            theta_i_max_deg: 90.0,
            theta_o_max_deg: 60.0,
        });
        let err = plan(&dom).unwrap_err().to_string();
        assert!(err.contains("domain.theta_i_max_deg"), "{err}");
    }

    #[test]
    fn fresnel_and_options_reach_the_request_once() {
        let sha = "ab".repeat(32);
        let mut m = manifest(Renderer::Mitsuba3);
        m.fresnel = Some(Fresnel::Conductor);
        m.options = serde_json::json!({"population": 30}).as_object().cloned();
        let n = normalise_material(&m, &plan(&m).unwrap(), &sha).unwrap();
        assert_eq!(n.options.fresnel, Fresnel::Conductor);
        assert_eq!(n.options.population, Some(30));
        let plain = manifest(Renderer::Mitsuba3);
        let p = normalise_material(&plain, &plan(&plain).unwrap(), &sha).unwrap();
        assert_ne!(n.fit_key, p.fit_key);
        m.options = serde_json::json!({"fresnel": "dielectric"})
            .as_object()
            .cloned();
        assert!(matches!(plan(&m), Err(SceneError::Repeated("fresnel"))));
        m.fresnel = None;
        m.domain = Some(Domain {
            theta_i_max_deg: 45.0,
            theta_o_max_deg: 45.0,
        });
        m.options = serde_json::json!({"samples": {"theta_o_max_deg": 30}})
            .as_object()
            .cloned();
        let err = plan(&m).unwrap_err().to_string();
        assert!(err.contains("options.samples.theta_o_max_deg"), "{err}");
    }

    #[test]
    fn aliases_must_be_distinct_identifiers() {
        for bad in ["", "1a", "a-b", "a b", "ä", &"a".repeat(65)] {
            assert!(!is_alias(bad), "{bad:?}");
        }
        for good in ["a", "_x", "Bottle_2", &"a".repeat(64)] {
            assert!(is_alias(good), "{good:?}");
        }
        let mut m = manifest(Renderer::Gltf);
        m.materials.push(m.materials[0].clone());
        let err = plan(&m).unwrap_err().to_string();
        assert!(err.contains("materials[1].as"), "{err}");
        m.materials.clear();
        assert!(matches!(plan(&m), Err(SceneError::NoMaterials)));
    }
}
