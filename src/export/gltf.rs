//! glTF 2.0: a materials-only document. A dielectric fit is metallicFactor 0 with base colour ρ,
//! `KHR_materials_ior` (ior = ni) and `KHR_materials_specular` (specularColorFactor = ρs, which
//! glTF applies to the normal-incidence reflectance); a conductor fit is metallicFactor 1 with
//! base colour ρs·F(0°) per channel (at most 1). roughnessFactor is √α (glTF's α = r²).
//!
//! What glTF cannot say: its Fresnel is Schlick's, its Smith G height-correlated, a metal has
//! no diffuse term (a conductor fit's ρ is lost), and colours are clipped at 1.
//!
//! Owns: this file's text. Must not touch: anything outside the writer.

use super::{Fresnel, Spec, header_lines};
use serde_json::{Value, json};

/// The material object of one spec, and the extensions it uses.
pub(super) fn material(s: &Spec) -> (Value, Vec<&'static str>) {
    let clip = |x: f64| x.clamp(0.0, 1.0);
    let mut exts = Vec::new();
    let (base, metallic, extensions) = match s.fresnel {
        Fresnel::Dielectric(ni) => {
            exts.extend(["KHR_materials_ior", "KHR_materials_specular"]);
            (
                s.rho.map(clip),
                0.0,
                json!({
                    "KHR_materials_ior": { "ior": ni },
                    "KHR_materials_specular": {
                        "specularFactor": 1.0,
                        "specularColorFactor": s.ks,
                    },
                }),
            )
        }
        Fresnel::Conductor { .. } => {
            let f0 = s.fresnel.f0();
            (
                std::array::from_fn(|c| clip(s.ks[c] * f0[c])),
                1.0,
                json!({}),
            )
        }
    };
    let mut m = json!({
        "name": s.m.name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [base[0], base[1], base[2], 1.0],
            "metallicFactor": metallic,
            "roughnessFactor": s.roughness(),
        },
        "extras": {
            "facetfit": {
                "model": s.model.name(),
                "params": s.m.params,
                "note": s.m.note,
            }
        }
    });
    if !exts.is_empty() {
        m["extensions"] = extensions;
    }
    (m, exts)
}

pub(super) fn write(specs: &[Spec]) -> String {
    let mut used: Vec<&str> = Vec::new();
    let materials: Vec<Value> = specs
        .iter()
        .map(|s| {
            let (m, exts) = material(s);
            used.extend(exts);
            m
        })
        .collect();
    used.sort_unstable();
    used.dedup();
    let mut doc = json!({
        "asset": {
            "version": "2.0",
            "generator": format!("facetfit {}", env!("CARGO_PKG_VERSION")),
            "extras": { "facetfit": header_lines(super::Format::Gltf, specs) },
        },
        "materials": materials,
    });
    if !used.is_empty() {
        doc["extensionsUsed"] = json!(used);
    }
    // a Value of strings and finite numbers always serialises
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text
}
