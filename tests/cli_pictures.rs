//! `facetfit plot`, `report` and `bench`'s plot, run as a user runs them: a GGX material
//! written by `synth`, fitted by `fit --json`, then
//! - `plot` writes SVG, PNG and JSON whose numbers are the MERL lookup and the fitted model
//!   evaluated here at the same angles;
//! - `report` writes a page whose every picture and link is a file beside it, and which names
//!   each fitted model's parameters;
//! - `bench` writes `wall_eps.svg` and `wall_eps.png` beside its CSVs;
//! - bad input is refused with a message naming it.

use facetfit::brdf::{ModelParams, Vec3};
use facetfit::merl::Merl;
use std::path::Path;
use std::process::Command;

fn facetfit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facetfit"))
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("facetfit runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let r = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .expect("a PNG");
    let info = r.info();
    (info.width, info.height)
}

/// A material and its fits, written by the CLI into `dir`.
fn material_and_fits(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let material = dir.join("ggx.binary");
    ok(facetfit()
        .args([
            "synth",
            "--model",
            "ggx",
            "--rho",
            "0.1,0.08,0.05",
            "--ks",
            "0.6,0.5,0.4",
        ])
        .args(["--ni", "1.5", "--sigma", "0.2", "--gamma", "2", "--out"])
        .arg(&material));
    let fits = dir.join("fits.json");
    let json = ok(facetfit()
        .arg("fit")
        .arg(&material)
        .args(["--models", "ggx,low", "--json"]));
    std::fs::write(&fits, json).expect("writes the fits");
    (material, fits)
}

#[test]
fn plot_writes_the_curves_of_each_fit() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let (material, fits) = material_and_fits(dir.path());
    let out = dir.path().join("plots");
    let printed = ok(facetfit()
        .arg("plot")
        .arg(&material)
        .arg("--fit")
        .arg(&fits)
        .arg("--out")
        .arg(&out));
    assert_eq!(
        printed.lines().count(),
        6,
        "two fits × three files: {printed}"
    );
    assert_eq!(png_size(&out.join("ggx-curves.png")), (1200, 420));
    let svg = std::fs::read_to_string(out.join("low-curves.svg")).expect("an SVG");
    assert!(svg.starts_with("<svg") && svg.contains("</svg>"));

    let merl = Merl::from_file(&material).expect("the table");
    let all: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fits).expect("fits")).expect("JSON");
    for fit in all.as_array().expect("an array") {
        let model_name = fit["model"].as_str().expect("a model");
        let mut p = fit.clone();
        for extra in [
            "eps",
            "rmse",
            "n_pairs",
            "wall_s",
            "evaluations",
            "preset",
            "seed",
            "warnings",
            "options",
        ] {
            p.as_object_mut().expect("an object").remove(extra);
        }
        let params: ModelParams = serde_json::from_value(p).expect("parameters");
        let model = params.to_model().expect("a model");
        let c: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("{model_name}-curves.json"))).expect("JSON"),
        )
        .expect("the curves parse");
        let theta_o = c["theta_o_deg"].as_array().expect("θo");
        for inc in c["incidences"].as_array().expect("incidences") {
            let ti = inc["theta_i_deg"].as_f64().expect("θi").to_radians();
            let i = Vec3::new(ti.sin(), 0.0, ti.cos());
            for (k, to) in theta_o.iter().enumerate() {
                let t = to.as_f64().expect("θo").to_radians();
                let o = Vec3::new(-t.sin(), 0.0, t.cos());
                let (m, f) = (merl.lookup(i, o), model.eval(i, o));
                for (ch, name) in ["r", "g", "b"].iter().enumerate() {
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs();
                    let got = inc["measured"][name][k].as_f64();
                    assert!(
                        match (got, m) {
                            (Some(g), Some(m)) => close(g, m[ch]),
                            (None, None) => true,
                            _ => false,
                        },
                        "{model_name} measured θi {ti} θo {to}: {got:?} vs {m:?}"
                    );
                    let got = inc["model"][name][k].as_f64().expect("a model value");
                    assert!(
                        close(got, f[ch]),
                        "{model_name} model θo {to}: {got} vs {}",
                        f[ch]
                    );
                }
            }
        }
    }

    // bad input names what is wrong
    let fail = |args: &[&str], needle: &str| {
        let r = facetfit()
            .arg("plot")
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    };
    let m = material.to_str().expect("utf-8");
    let f = fits.to_str().expect("utf-8");
    fail(&[m, "--fit", f, "--scale", "cubic"], "cubic");
    fail(
        &[m, "--fit", f, "--models", "std"],
        "no fit of the model(s) asked for (std)",
    );
    fail(&[m, "--fit", "nowhere.json"], "nowhere.json");
}

#[test]
fn report_writes_a_page_whose_pictures_are_beside_it() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let (material, fits) = material_and_fits(dir.path());
    let out = dir.path().join("page");
    ok(facetfit()
        .arg("report")
        .arg(&material)
        .arg("--fit")
        .arg(&fits)
        .args(["--size", "32", "--spp", "4", "--name", "a <GGX> test"])
        .arg("--out")
        .arg(&out));
    let page = std::fs::read_to_string(out.join("report.html")).expect("the page");
    assert!(page.contains("a &lt;GGX&gt; test"), "the name is escaped");
    let targets: Vec<&str> = page
        .split("src=\"")
        .chain(page.split("href=\"").skip(1))
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .filter(|s| !s.starts_with("data:"))
        .collect();
    // the measured render; per fit its curves (SVG and JSON), render and difference
    assert_eq!(targets.len(), 1 + 4 * 2, "{targets:?}");
    for t in &targets {
        assert!(out.join(t).is_file(), "{t} is not beside the page");
    }
    assert_eq!(png_size(&out.join("measured.png")), (32, 32));
    let (w, h) = png_size(&out.join("low-difference.png"));
    assert!(w > 32 && h >= 32, "the difference image has its colour bar");
    for model in ["ggx", "low"] {
        assert!(
            page.contains(&format!("<td class=\"l\">{model}</td>")),
            "{model} in the table"
        );
    }
    let r = facetfit()
        .arg("report")
        .arg(&material)
        .arg("--fit")
        .arg(&fits)
        .args(["--spp", "5000"])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("spp = 5000"));
}

#[test]
fn bench_writes_its_wall_time_against_eps_plot() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let (material, _) = material_and_fits(dir.path());
    let out = dir.path().join("bench");
    ok(facetfit()
        .args([
            "bench",
            "--presets",
            "fast",
            "--models",
            "ggx",
            "--no-analytic",
            "--no-nbrdf",
            "--quiet",
        ])
        .arg("--materials")
        .arg(&material)
        .arg("--out")
        .arg(&out));
    assert_eq!(png_size(&out.join("wall_eps.png")), (1200, 420));
    let svg = std::fs::read_to_string(out.join("wall_eps.svg")).expect("the SVG");
    // one fit: its marker in the ggx panel, and the legend's there (the first panel with points)
    assert_eq!(svg.matches("<circle").count(), 2);
    assert!(svg.contains("fast\n</text>"), "the legend names the preset");
    assert!(out.join("bench.csv").is_file() && out.join("summary.csv").is_file());
}
