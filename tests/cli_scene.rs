//! `facetfit scene`, run as a user runs it, from a directory other than the manifest's: the
//! materials are paths relative to the manifest; a Mitsuba 3 scene fits GGX and Beckmann only
//! and writes one `<bsdf id=alias>` per material whose α is the σ of the best-ε of the fits
//! `facetfit fit` makes with the same options (the independent value); a domain gives the fits
//! of `fit --theta-i-max/--theta-o-max`; `--renderer pbrt-v4` fits GGX alone; `any` needs
//! `--format`; a bad alias is refused naming the field. With `FACETFIT_PYTHON` (a Python with
//! `mitsuba`), Mitsuba 3 itself loads the scene file and builds one BSDF per alias.

use std::path::Path;
use std::process::{Command, Output};

fn facetfit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facetfit"))
}

fn ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("runs facetfit");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn synth(path: &Path, sigma: &str) {
    ok(facetfit()
        .args(["synth", "--model", "ggx", "--rho", "0.1,0.08,0.05"])
        .args([
            "--ks",
            "0.6,0.5,0.4",
            "--ni",
            "1.5",
            "--sigma",
            sigma,
            "--gamma",
            "2",
        ])
        .arg("--out")
        .arg(path));
}

/// The best-ε fit among GGX and Beckmann by `facetfit fit` with the scene's options.
fn best_fit(material: &Path, extra: &[&str]) -> serde_json::Value {
    let out = ok(facetfit()
        .arg("fit")
        .arg(material)
        .args([
            "--models",
            "ggx,beckmann",
            "--seed",
            "1",
            "--json",
            "--quiet",
        ])
        .args([
            "--n-incidence",
            "6",
            "--n-outgoing",
            "200",
            "--population",
            "8",
        ])
        .args(extra));
    let fits: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).expect("fit JSON");
    assert_eq!(fits.len(), 2);
    fits.into_iter()
        .min_by(|a, b| {
            a["eps"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["eps"].as_f64().unwrap())
        })
        .expect("a fit")
}

fn alpha_of(xml: &str, id: &str) -> (String, f64) {
    let block = xml
        .split(&format!("<bsdf type=\"blendbsdf\" id=\"{id}\">"))
        .nth(1)
        .unwrap_or_else(|| panic!("no bsdf {id}: {xml}"));
    let value = |name: &str| {
        let tag = format!("name=\"{name}\" value=\"");
        block
            .split(&tag)
            .nth(1)
            .expect(name)
            .split('"')
            .next()
            .unwrap()
            .to_string()
    };
    (value("distribution"), value("alpha").parse().expect("α"))
}

#[test]
fn a_scene_of_local_files_fits_what_the_renderer_needs_and_writes_one_file() {
    let dir = tempfile::tempdir().expect("a temp dir");
    std::fs::create_dir(dir.path().join("mats")).unwrap();
    let (a, b) = (
        dir.path().join("mats/a.binary"),
        dir.path().join("mats/b.binary"),
    );
    synth(&a, "0.15");
    synth(&b, "0.35");
    let write = |name: &str, domain: Option<(u32, u32)>, alias_b: &str| {
        let mut m = serde_json::json!({"name": "shelf", "renderer": "mitsuba3", "seed": 1,
            "materials": [{"material": "mats/a.binary", "as": "bottle"},
                          {"material": "mats/b.binary", "as": alias_b}],
            "options": {"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8}});
        if let Some((i, o)) = domain {
            m["domain"] = serde_json::json!({"theta_i_max_deg": i, "theta_o_max_deg": o});
        }
        let p = dir.path().join(name);
        std::fs::write(&p, m.to_string()).unwrap();
        p
    };
    let manifest = write("scene.json", None, "cup");
    let elsewhere = tempfile::tempdir().expect("another dir");
    let out = dir.path().join("shelf.xml");
    let run = ok(facetfit()
        .current_dir(elsewhere.path())
        .arg("scene")
        .arg(&manifest)
        .arg("--out")
        .arg(&out));
    assert!(run.stdout.is_empty(), "--out writes nothing to stdout");
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(err.matches("fitting ggx, beckmann").count(), 2, "{err}");
    assert!(!err.contains("std") && !err.contains("low"), "{err}");
    let xml = std::fs::read_to_string(&out).expect("the file");
    assert_eq!(xml.matches("<bsdf type=\"blendbsdf\"").count(), 2, "{xml}");
    for (alias, material) in [("bottle", &a), ("cup", &b)] {
        let best = best_fit(material, &[]);
        let (dist, alpha) = alpha_of(&xml, alias);
        assert_eq!(dist, best["model"].as_str().unwrap(), "{alias}");
        assert_eq!(alpha, best["sigma"].as_f64().unwrap(), "{alias}: α = σ");
    }

    mitsuba_loads(&out, &["bottle", "cup"]);

    // a domain fits on the restricted sample set
    let domain = write("scene60.json", Some((60, 50)), "cup");
    let run = ok(facetfit().arg("scene").arg(&domain));
    let xml = String::from_utf8(run.stdout).expect("UTF-8");
    let best = best_fit(&a, &["--theta-i-max", "60", "--theta-o-max", "50"]);
    let (dist, alpha) = alpha_of(&xml, "bottle");
    assert_eq!(dist, best["model"].as_str().unwrap());
    assert_eq!(alpha, best["sigma"].as_f64().unwrap());

    // pbrt-v4 takes GGX alone
    let run = ok(facetfit()
        .arg("scene")
        .arg(&manifest)
        .args(["--renderer", "pbrt-v4"]));
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(err.matches("fitting ggx …").count(), 2, "{err}");
    let text = String::from_utf8(run.stdout).expect("UTF-8");
    for alias in ["bottle", "cup"] {
        assert_eq!(
            text.matches(&format!("MakeNamedMaterial \"{alias}\""))
                .count(),
            1
        );
    }

    let run = facetfit()
        .arg("scene")
        .arg(&manifest)
        .args(["--renderer", "any"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--format"));

    let bad = write("bad.json", None, "the cup");
    let run = facetfit().arg("scene").arg(&bad).output().unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("materials[1].as"), "{err}");
}

/// Mitsuba 3 loads `xml` as a scene file and builds each `<bsdf>`; their ids are `ids`.
/// Skipped without `FACETFIT_PYTHON`, unless `FACETFIT_EXPORT_TESTS=required`.
fn mitsuba_loads(xml: &Path, ids: &[&str]) {
    let Some(python) = std::env::var("FACETFIT_PYTHON")
        .ok()
        .filter(|p| !p.is_empty())
    else {
        assert!(
            std::env::var("FACETFIT_EXPORT_TESTS").as_deref() != Ok("required"),
            "FACETFIT_EXPORT_TESTS=required but FACETFIT_PYTHON is unset"
        );
        eprintln!("the Mitsuba 3 check is skipped: FACETFIT_PYTHON is unset");
        return;
    };
    let script = r#"
import sys, xml.etree.ElementTree as ET
import mitsuba as mi
mi.set_variant("scalar_rgb")
mi.load_file(sys.argv[1])
root = ET.parse(sys.argv[1]).getroot()
ids = []
for e in root.findall("bsdf"):
    e.set("version", root.get("version"))
    mi.load_string(ET.tostring(e, encoding="unicode"))
    ids.append(e.get("id"))
print(",".join(ids))
"#;
    let out = Command::new(python)
        .args(["-c", script])
        .arg(xml)
        .output()
        .expect("runs Python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), ids.join(","));
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let r = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .expect("a PNG");
    (r.info().width, r.info().height)
}

/// The file names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_scenes_renders_and_report_outputs_write_pictures_per_alias_and_export_alone_none() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let a = dir.path().join("a.binary");
    synth(&a, "0.2");
    let manifest = |outputs: serde_json::Value| {
        let m = serde_json::json!({"name": "desk", "renderer": "mitsuba3", "seed": 1,
            "materials": [{"material": "a.binary", "as": "lamp"}], "outputs": outputs,
            "options": {"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8}});
        let p = dir.path().join("scene.json");
        std::fs::write(&p, m.to_string()).unwrap();
        p
    };
    let small = ["--size", "16", "--spp", "1"];
    let xml = dir.path().join("desk.xml");

    // renders: the measured table and the exported fit, nothing else
    let pictures = dir.path().join("renders");
    ok(facetfit()
        .arg("scene")
        .arg(manifest(serde_json::json!(["export", "renders"])))
        .arg("--out")
        .arg(&xml)
        .arg("--pictures")
        .arg(&pictures)
        .args(small));
    let (dist, _) = alpha_of(&std::fs::read_to_string(&xml).unwrap(), "lamp");
    let stem = if dist == "ggx" { "ggx" } else { "beckmann" };
    let mut want = vec![
        "measured.exr".to_string(),
        "measured.png".into(),
        format!("{stem}-difference.png"),
        format!("{stem}.exr"),
        format!("{stem}.png"),
    ];
    want.sort();
    assert_eq!(
        names(&pictures.join("lamp")),
        want,
        "the exported fit is {dist}"
    );
    assert_eq!(png_size(&pictures.join("lamp/measured.png")), (16, 16));
    assert_eq!(
        png_size(&pictures.join(format!("lamp/{stem}.png"))),
        (16, 16)
    );

    // report: the page with both fitted models
    let pictures = dir.path().join("report");
    ok(facetfit()
        .arg("scene")
        .arg(manifest(serde_json::json!(["report"])))
        .arg("--out")
        .arg(&xml)
        .arg("--pictures")
        .arg(&pictures)
        .args(small));
    let got = names(&pictures.join("lamp"));
    for f in [
        "report.html",
        "ggx-curves.svg",
        "beckmann-curves.svg",
        "ggx.png",
        "beckmann.png",
    ] {
        assert!(got.contains(&f.to_string()), "{f} missing from {got:?}");
    }
    let html = std::fs::read_to_string(pictures.join("lamp/report.html")).unwrap();
    assert!(html.contains("ggx-curves.svg") && html.contains("beckmann.png"));

    // export alone writes no picture, and pictures need a folder
    let pictures = dir.path().join("none");
    let run = ok(facetfit()
        .arg("scene")
        .arg(manifest(serde_json::json!(["export"])))
        .arg("--out")
        .arg(&xml)
        .arg("--pictures")
        .arg(&pictures));
    assert!(!pictures.exists());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--pictures is unused"));
    let run = facetfit()
        .arg("scene")
        .arg(manifest(serde_json::json!(["renders"])))
        .arg("--out")
        .arg(&xml)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("give --pictures DIR"));
}
