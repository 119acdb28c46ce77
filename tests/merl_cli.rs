//! `facetfit synth` and `facetfit info`, run as the real binary on files in a tempdir.
//! The NBRDF check reads `data/nbrdf/` of this crate (the networks ship with the repository).

mod merl_common;

use merl_common::nbrdf;
use std::process::Command;

use sha2::Digest;

fn facetfit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facetfit"))
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn info_on_an_nbrdf_file_of_blue_acrylic_matches_the_readme_check_value() {
    let net = nbrdf("blue-acrylic.json");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("blue-acrylic.binary");
    run_ok(
        facetfit()
            .arg("synth")
            .arg("-o")
            .arg(&file)
            .arg("--nbrdf")
            .arg(&net),
    );
    let json = run_ok(
        facetfit()
            .arg("info")
            .arg(&file)
            .args(["--json", "--at", "0,0,45,0"]),
    );
    let info: serde_json::Value = serde_json::from_str(&json).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    assert_eq!(bytes.len(), 34_992_012);
    assert_eq!(info["size"], 34_992_012);
    assert_eq!(info["header"], serde_json::json!([90, 90, 180]));
    assert_eq!(
        info["sha256"].as_str().unwrap(),
        hex::encode(sha2::Sha256::digest(&bytes))
    );
    // The bin-centre horizon mask of docs/merl-format.md §1.6.
    assert_eq!(info["valid_cells"], 1_096_216);

    // The README's check: i at the normal, o at 45° in the plane → θh = θd = 22.5°, φd = 180°,
    // giving (0.003608, 0.011463, 0.034224) per sr. Its cell, by hand: θh bin
    // floor(90·sqrt(22.5/90)) = 45, θd bin 22, φd = 180° → clamped to 179, i.e. flat index
    // 179 + 22·180 + 45·16,200 = 733,139. The file holds the network at that cell's centre
    // (θh 23.0°, θd 22.5°, φd 179.5°), so it matches the check value to the cell's width (2 %).
    let at = &info["at"][0];
    assert_eq!(at["bins"], serde_json::json!([45, 22, 179]));
    assert_eq!(at["cell"], 733_139);
    let check = [0.003608, 0.011463, 0.034224];
    let scale = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];
    for c in 0..3 {
        let v = at["value"][c].as_f64().unwrap();
        assert!(
            (v - check[c]).abs() < 0.02 * check[c],
            "channel {c}: {v} vs {}",
            check[c]
        );
        // The raw double at the hand-computed channel-major offset, times its scale factor,
        // is what info reported.
        let o = 12 + 8 * (c * 1_458_000 + 733_139);
        let raw = f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
        assert!((raw * scale[c] - v).abs() <= 1e-15 * v, "{raw} vs {v}");
    }

    // The table form says the same.
    let text = run_ok(facetfit().arg("info").arg(&file));
    assert!(text.contains("valid cells  1096216 of 1458000"), "{text}");
    assert!(text.contains("header       (90, 90, 180)"), "{text}");
}

#[test]
fn info_and_synth_report_bad_input_and_exit_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    let short = dir.path().join("short.binary");
    let mut b = Vec::new();
    for d in [90i32, 90, 180] {
        b.extend_from_slice(&d.to_le_bytes());
    }
    b.extend_from_slice(&[0u8; 100]);
    std::fs::write(&short, &b).unwrap();
    let out = facetfit().arg("info").arg(&short).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("it is 112 bytes, 34,991,900 bytes shorter"),
        "{err}"
    );

    let out = facetfit()
        .args(["synth", "-o"])
        .arg(dir.path().join("x.binary"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--model"));
    let out = facetfit()
        .args([
            "synth", "--model", "ggx", "--ks", "1,1,1", "--ni", "1.5", "-o",
        ])
        .arg(dir.path().join("x.binary"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sigma is required by model ggx"), "{err}");
    assert!(!dir.path().join("x.binary").exists());
}

#[test]
fn synth_writes_the_model_the_flags_describe() {
    use facetfit::brdf::{ModelKind, ModelParams};
    use facetfit::merl::{Merl, cell_centre_dirs, flat_index};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("std.binary");
    run_ok(facetfit().arg("synth").arg("-o").arg(&file).args([
        "--model",
        "std",
        "--rho",
        "0.1,0.05,0.02",
        "--ks",
        "1,0.8,0.6",
        "--ni",
        "1.5",
        "--sigma",
        "0.1",
        "--gamma",
        "3",
    ]));
    let m = Merl::from_file(&file).unwrap();
    let model = ModelParams::cook_torrance(
        ModelKind::Std,
        [0.1, 0.05, 0.02],
        [1.0, 0.8, 0.6],
        1.5,
        0.1,
        Some(3.0),
    )
    .to_model()
    .unwrap();
    for (a, b, c) in [(0, 0, 0), (10, 20, 30), (45, 22, 179), (80, 5, 90)] {
        let cell = flat_index(a, b, c);
        let (i, o) = cell_centre_dirs(cell);
        let want = model.eval(i, o);
        let got = m.cell_value(cell).unwrap();
        for ch in 0..3 {
            assert!(
                (got[ch] - want[ch]).abs() <= 1e-12 * want[ch],
                "{got:?} {want:?}"
            );
        }
    }
    // Noise and drop flags reach the writer: fewer valid cells, reproducible by seed.
    let noisy = dir.path().join("noisy.binary");
    let sha = |p: &std::path::Path| Merl::from_file(p).unwrap().sha256_hex();
    let args = [
        "--model", "ggx", "--ks", "0.5", "--ni", "1.4", "--sigma", "0.2", "--noise", "0.02",
        "--drop", "0.01", "--seed", "3",
    ];
    run_ok(facetfit().arg("synth").arg("-o").arg(&noisy).args(args));
    let first = sha(&noisy);
    let n = Merl::from_file(&noisy).unwrap();
    assert!(n.stats().valid_cells < 1_096_216 && n.stats().valid_cells > 1_080_000);
    run_ok(facetfit().arg("synth").arg("-o").arg(&noisy).args(args));
    assert_eq!(sha(&noisy), first);
}

#[test]
fn a_conductor_file_is_written_fitted_and_scored_by_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gold.binary");
    run_ok(
        facetfit()
            .args([
                "synth",
                "--model",
                "ggx",
                "--rho",
                "0.02",
                "--ks",
                "0.9,0.7,0.5",
            ])
            .args([
                "--sigma",
                "0.12",
                "--eta",
                "0.18,0.27,1.2",
                "--kappa",
                "3.42,3.41,7.26",
                "-o",
            ])
            .arg(&file),
    );
    let small = ["--n-incidence", "8", "--n-outgoing", "200"];
    let fit = |json: bool| {
        let mut cmd = facetfit();
        cmd.arg("fit")
            .arg(&file)
            .args(["--models", "ggx", "--fresnel", "conductor", "-q"]);
        cmd.args(small);
        if json {
            cmd.arg("--json");
        }
        run_ok(&mut cmd)
    };
    let table = fit(false);
    assert!(
        table.contains("fresnel conductor") && table.contains(" eta ") && table.contains(" kappa "),
        "{table}"
    );
    let fits: serde_json::Value = serde_json::from_str(&fit(true)).unwrap();
    let f = &fits[0];
    assert!(
        f["ni"].is_null() && f["eta"].is_array() && f["kappa"].is_array(),
        "{f}"
    );
    let params = dir.path().join("params.json");
    let p: serde_json::Map<String, serde_json::Value> =
        ["model", "rho", "ks", "eta", "kappa", "sigma", "gamma"]
            .iter()
            .map(|k| (k.to_string(), f[*k].clone()))
            .collect();
    std::fs::write(&params, serde_json::to_string(&p).unwrap()).unwrap();
    let score = run_ok(
        facetfit()
            .arg("score")
            .arg(&file)
            .arg("--params")
            .arg(&params)
            .args(small),
    );
    let eps = f["eps"].as_f64().unwrap();
    assert!(
        score.contains(&format!("eps {eps:.6e}")),
        "{score} vs {eps}"
    );
    // the paper preset refuses it, saying what to do
    let out = facetfit()
        .arg("fit")
        .arg(&file)
        .args(["--fresnel", "conductor", "--preset", "paper"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("fitted by the fast and thorough presets"),
        "{err}"
    );
}
