//! The pbrt-v4, glTF and Blender exports checked against their formats and the documented
//! values (docs/exports.md), each value computed here from the parameters, not read back from
//! the writer:
//! - pbrt-v4: a tokenizer of the scene format (directives, quoted strings, `"type name"`
//!   parameter declarations each followed by a `[ … ]` value list) reads the file back;
//! - glTF: the document is parsed with serde_json, and loaded with `pygltflib` when
//!   `FACETFIT_PYTHON` names a Python that has it (required with `FACETFIT_EXPORT_TESTS=required`);
//! - Blender: the script runs in Blender's Python module (PyPI `bpy`, in the same
//!   `FACETFIT_PYTHON`), and the Principled BSDF inputs it set are read back.

use facetfit::brdf::{FresnelTerm, ModelKind, ModelParams, Smith};
use facetfit::export::{self, Format, Material};
use std::collections::BTreeMap;
use std::process::Command;

fn ggx() -> ModelParams {
    ModelParams::cook_torrance(
        ModelKind::Ggx,
        [0.12, 0.05, 0.03],
        [0.3, 0.4, 0.5],
        1.6,
        0.16,
        Some(2.0),
    )
}

fn material(name: &str, params: ModelParams) -> Material {
    Material {
        name: name.into(),
        params,
        smith: Smith::Separable,
        note: "a note".into(),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Word(String),
    Str(String),
    Num(f64),
    Open,
    Close,
}

/// pbrt-v4's lexical grammar: `#` comments to the end of the line, quoted strings with
/// backslash escapes, `[` and `]`, and bare words (directives, numbers, `true`/`false`).
fn tokens(text: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let mut cs = text.chars().peekable();
    while let Some(c) = cs.next() {
        match c {
            '#' => {
                for c in cs.by_ref() {
                    if c == '\n' {
                        break;
                    }
                }
            }
            '"' => {
                let mut s = String::new();
                loop {
                    match cs.next().expect("unterminated string") {
                        '"' => break,
                        '\\' => s.push(match cs.next().expect("escape") {
                            'n' => '\n',
                            't' => '\t',
                            'r' => '\r',
                            c => c,
                        }),
                        c => s.push(c),
                    }
                }
                out.push(Token::Str(s));
            }
            '[' => out.push(Token::Open),
            ']' => out.push(Token::Close),
            c if c.is_whitespace() => {}
            c => {
                let mut w = c.to_string();
                while let Some(&n) = cs.peek() {
                    if n.is_whitespace() || "[]\"#".contains(n) {
                        break;
                    }
                    w.push(n);
                    cs.next();
                }
                out.push(match w.parse::<f64>() {
                    Ok(x) => Token::Num(x),
                    Err(_) => Token::Word(w),
                });
            }
        }
    }
    out
}

/// One `MakeNamedMaterial`: its name and its parameters by name, with their declared types.
type Params = BTreeMap<String, (String, Vec<Token>)>;

/// The named materials of a pbrt-v4 file; panics on anything outside the grammar.
fn named_materials(text: &str) -> BTreeMap<String, Params> {
    let toks = tokens(text);
    let mut out = BTreeMap::new();
    let mut k = 0;
    while k < toks.len() {
        assert_eq!(
            toks[k],
            Token::Word("MakeNamedMaterial".into()),
            "directive at {k}"
        );
        let Token::Str(name) = &toks[k + 1] else {
            panic!("MakeNamedMaterial takes a quoted name: {:?}", toks[k + 1]);
        };
        k += 2;
        let mut params = Params::new();
        while let Some(Token::Str(decl)) = toks.get(k) {
            let (ty, pname) = decl.split_once(' ').expect("\"type name\"");
            assert!(
                ["string", "float", "bool", "rgb", "spectrum", "integer"].contains(&ty),
                "{ty}"
            );
            assert_eq!(toks[k + 1], Token::Open, "{decl} takes [ … ]");
            let end = k
                + 2
                + toks[k + 2..]
                    .iter()
                    .position(|t| *t == Token::Close)
                    .expect("]");
            let values = toks[k + 2..end].to_vec();
            let ok = values.iter().all(|v| match ty {
                "string" => matches!(v, Token::Str(_)),
                "bool" => matches!(v, Token::Word(w) if w == "true" || w == "false"),
                _ => matches!(v, Token::Num(x) if x.is_finite()),
            });
            assert!(ok, "{decl}: {values:?}");
            if ty == "rgb" {
                assert_eq!(values.len(), 3, "{decl}");
            }
            params.insert(pname.to_string(), (ty.to_string(), values));
            k = end + 1;
        }
        out.insert(name.clone(), params);
    }
    out
}

fn nums(p: &Params, name: &str) -> Vec<f64> {
    p[name]
        .1
        .iter()
        .map(|t| match t {
            Token::Num(x) => *x,
            t => panic!("{name}: {t:?}"),
        })
        .collect()
}

#[test]
fn pbrt_v4_text_follows_the_grammar_with_the_documented_values() {
    let name = "red \"plastic\"";
    let p = ggx();
    let text = export::write(Format::PbrtV4, &[material(name, p.clone())]).expect("export");
    let mats = named_materials(&text);
    assert_eq!(mats.len(), 3, "{text}");
    let mix = &mats[name];
    assert_eq!(mix["type"].1, vec![Token::Str("mix".into())]);
    let d = format!("{name}/diffuse");
    let c = format!("{name}/conductor");
    assert_eq!(
        mix["materials"].1,
        vec![Token::Str(d.clone()), Token::Str(c.clone())]
    );
    // grey mean ρs = 0.4 carried by the amount, the diffuse reflectance ρ/(1 − 0.4)
    let s = (0.3 + 0.4 + 0.5) / 3.0;
    assert!(close(nums(mix, "amount")[0], s));
    let diffuse = nums(&mats[&d], "reflectance");
    for (k, r) in [0.12, 0.05, 0.03].iter().enumerate() {
        assert!(close(diffuse[k], r / (1.0 - s)), "{diffuse:?}");
    }
    let cond = &mats[&c];
    assert_eq!(cond["type"].1, vec![Token::Str("conductor".into())]);
    assert_eq!(nums(cond, "roughness"), vec![0.16]);
    assert_eq!(cond["remaproughness"].1, vec![Token::Word("false".into())]);
    assert_eq!(nums(cond, "eta"), vec![1.6; 3]);
    assert_eq!(nums(cond, "k"), vec![0.0; 3]);
}

fn python() -> Option<String> {
    match std::env::var("FACETFIT_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            assert!(
                std::env::var("FACETFIT_EXPORT_TESTS").as_deref() != Ok("required"),
                "FACETFIT_EXPORT_TESTS=required but FACETFIT_PYTHON is unset"
            );
            eprintln!("skipped the Python half: FACETFIT_PYTHON is unset");
            None
        }
    }
}

#[test]
fn gltf_document_has_the_documented_values_and_loads_with_pygltflib() {
    let conductor = ggx().with_fresnel(FresnelTerm::Conductor {
        eta: [0.18, 0.42, 1.37],
        kappa: [3.42, 2.35, 1.77],
    });
    let text = export::write(
        Format::Gltf,
        &[material("plastic", ggx()), material("gold", conductor)],
    )
    .expect("export");
    let doc: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(doc["asset"]["version"], "2.0");
    let used: Vec<&str> = doc["extensionsUsed"]
        .as_array()
        .expect("extensionsUsed")
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert_eq!(used, ["KHR_materials_ior", "KHR_materials_specular"]);
    let m = &doc["materials"][0];
    assert_eq!(m["name"], "plastic");
    let pbr = &m["pbrMetallicRoughness"];
    assert!(
        close(pbr["roughnessFactor"].as_f64().unwrap(), 0.4),
        "√0.16"
    );
    assert_eq!(pbr["metallicFactor"], 0.0);
    assert_eq!(
        pbr["baseColorFactor"],
        serde_json::json!([0.12, 0.05, 0.03, 1.0])
    );
    assert_eq!(m["extensions"]["KHR_materials_ior"]["ior"], 1.6);
    assert_eq!(
        m["extensions"]["KHR_materials_specular"]["specularColorFactor"],
        serde_json::json!([0.3, 0.4, 0.5])
    );
    let g = &doc["materials"][1];
    assert_eq!(g["pbrMetallicRoughness"]["metallicFactor"], 1.0);
    assert!(g.get("extensions").is_none());
    // base colour ρs·F(0°), F(0°) = ((η−1)² + κ²)/((η+1)² + κ²)
    let base = g["pbrMetallicRoughness"]["baseColorFactor"]
        .as_array()
        .unwrap();
    for (k, (e, kk, s)) in [(0.18, 3.42, 0.3), (0.42, 2.35, 0.4), (1.37, 1.77, 0.5)]
        .into_iter()
        .enumerate()
    {
        let f0 = ((e - 1.0f64).powi(2) + kk * kk) / ((e + 1.0f64).powi(2) + kk * kk);
        assert!(close(base[k].as_f64().unwrap(), s * f0), "{k}");
    }
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("m.gltf");
    std::fs::write(&path, &text).expect("write");
    let script = "import sys, pygltflib\n\
                  g = pygltflib.GLTF2().load(sys.argv[1])\n\
                  m = g.materials[0]\n\
                  print(g.asset.version, len(g.materials), m.name, \
                  m.pbrMetallicRoughness.roughnessFactor, m.extensions['KHR_materials_ior']['ior'])\n";
    let out = Command::new(py)
        .args(["-c", script])
        .arg(&path)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    let f: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(&f[..3], ["2.0", "2", "plastic"], "{line}");
    assert!(close(f[3].parse::<f64>().unwrap(), 0.4), "{line}");
    assert_eq!(f[4], "1.6");
}

/// The script run in Blender's Python module (`bpy`) by `tools/export/blender_check.py`, which
/// reads back each material's Principled BSDF inputs (single precision, hence 1e-6).
#[test]
fn blender_builds_the_documented_node_materials() {
    let Some(py) = python() else { return };
    let name = "it's \"odd\"\nname";
    let conductor = ggx().with_fresnel(FresnelTerm::Conductor {
        eta: [0.18, 0.42, 1.37],
        kappa: [3.42, 2.35, 1.77],
    });
    let mut strong = ggx();
    strong.ks = Some([0.5, 1.5, 2.5]);
    let text = export::write(
        Format::Blender,
        &[
            material(name, ggx()),
            material("gold", conductor),
            material("strong", strong),
        ],
    )
    .expect("export");
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("m.py");
    std::fs::write(&path, &text).expect("write");
    let out = Command::new(py)
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tools/export/blender_check.py"
        ))
        .arg(&path)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "blender_check.py failed (is bpy installed?):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().expect("a line");
    let report: serde_json::Value = serde_json::from_str(line).expect("JSON");
    eprintln!("Blender {}", report["blender"]);
    let near = |v: &serde_json::Value, want: f64| {
        let g = v.as_f64().expect("a number");
        assert!(
            (g - want).abs() <= 1e-6 * want.abs().max(1.0),
            "{g} vs {want}"
        );
    };
    let rgb = |v: &serde_json::Value, want: [f64; 3]| {
        for (k, w) in want.iter().enumerate() {
            near(&v[k], *w);
        }
        near(&v[3], 1.0);
    };
    let mats = &report["materials"];
    let m = &mats[name];
    assert_eq!(m["distribution"], "GGX");
    assert_eq!(m["to_surface"], true);
    rgb(&m["base_color"], [0.12, 0.05, 0.03]);
    near(&m["metallic"], 0.0);
    near(&m["roughness"], 0.4);
    near(&m["ior"], 1.6);
    rgb(&m["specular_tint"], [0.3, 0.4, 0.5]);
    // ρs above 1 is clipped in the tint
    rgb(&mats["strong"]["specular_tint"], [0.5, 1.0, 1.0]);
    // a conductor: metallic, base colour ρs·F(0°)
    let g = &mats["gold"];
    near(&g["metallic"], 1.0);
    let f0 = |e: f64, k: f64| ((e - 1.0).powi(2) + k * k) / ((e + 1.0).powi(2) + k * k);
    rgb(
        &g["base_color"],
        [
            0.3 * f0(0.18, 3.42),
            0.4 * f0(0.42, 2.35),
            0.5 * f0(1.37, 1.77),
        ],
    );
}
