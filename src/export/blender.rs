//! A Python script for Blender (`bpy`, Blender 4.x) that builds one node material per fit: a
//! Principled BSDF into the material output. A dielectric fit sets Base Color = ρ, Metallic 0,
//! Roughness = √α (Blender's α = r²), IOR = ni and Specular Tint = ρs (at most 1); a conductor
//! fit sets Metallic 1 and Base Color = ρs·F(0°) per channel (at most 1). The distribution is
//! single-scatter GGX.
//!
//! What Blender cannot say: the Principled BSDF's Fresnel and layering are its own (the diffuse
//! base sits under the specular layer, not beside it), ρs above 1 is clipped, and a metal has
//! no diffuse term.
//!
//! Owns: this file's text. Must not touch: anything outside the writer.

use super::{Fresnel, Spec, header_lines, num, num3};
use std::fmt::Write;

/// `s` as a Python string literal: JSON's string syntax is a subset of Python's.
pub(super) fn py_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"material\"".into())
}

/// The node values of a spec: base colour, metallic, IOR and specular tint.
pub(super) fn values(s: &Spec) -> ([f64; 3], f64, f64, [f64; 3]) {
    let clip = |x: f64| x.clamp(0.0, 1.0);
    match s.fresnel {
        Fresnel::Dielectric(ni) => (s.rho.map(clip), 0.0, ni, s.ks.map(clip)),
        Fresnel::Conductor { eta, .. } => {
            let f0 = s.fresnel.f0();
            let mean = eta.iter().sum::<f64>() / 3.0;
            (
                std::array::from_fn(|c| clip(s.ks[c] * f0[c])),
                1.0,
                mean.max(1.0),
                [1.0; 3],
            )
        }
    }
}

const PRELUDE: &str = r#"import bpy


def _set(node, names, value):
    """Set the first of the inputs `names` that the node has (input names vary by version)."""
    for name in names:
        if name in node.inputs:
            node.inputs[name].default_value = value
            return
    print("facetfit: the Principled BSDF has no input", names[0])


def facetfit_material(name, base_color, metallic, roughness, ior, specular_tint):
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.distribution = "GGX"
    _set(bsdf, ["Base Color"], (*base_color, 1.0))
    _set(bsdf, ["Metallic"], metallic)
    _set(bsdf, ["Roughness"], roughness)
    _set(bsdf, ["IOR"], ior)
    _set(bsdf, ["Specular Tint"], (*specular_tint, 1.0))
    mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


"#;

pub(super) fn write(specs: &[Spec]) -> String {
    let mut out = String::new();
    for line in header_lines(super::Format::Blender, specs) {
        let _ = writeln!(out, "# {line}");
    }
    out.push_str(concat!(
        "# Run inside Blender (blender --python this.py, or the Text editor). Approximations\n",
        "# (docs/exports.md): the Principled BSDF layers its diffuse base under the specular\n",
        "# layer with its own Fresnel; Specular Tint carries rho_s up to 1.\n",
    ));
    out.push_str(PRELUDE);
    for s in specs {
        let (base, metallic, ior, tint) = values(s);
        let _ = writeln!(
            out,
            "facetfit_material({}, ({}), {}, {}, {}, ({}))",
            py_string(&s.m.name),
            num3(base, ", "),
            num(metallic),
            num(s.roughness()),
            num(ior),
            num3(tint, ", ")
        );
    }
    out
}
