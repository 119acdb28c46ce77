//! `facetfit eval` end to end: the JSON keys, values checked against formulas written out here
//! independently of the library, and clear errors for bad input.

use std::process::Command;

fn eval(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .arg("eval")
        .args(args)
        .output()
        .expect("run facetfit");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn json_has_every_key_and_the_ggx_values() {
    // GGX at γ = 2 written out by hand: i at 30°, o at 45° opposite, σ = 0.3, n = 1.5.
    let (ok, out, err) = eval(&[
        "--model",
        "std",
        "--sigma",
        "0.3",
        "--gamma",
        "2",
        "--ni",
        "1.5",
        "--rho",
        "0.1,0.2,0.3",
        "--ks",
        "1,0.5,2",
        "--theta-i",
        "30",
        "--phi-i",
        "0",
        "--theta-o",
        "45",
        "--phi-o",
        "180",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    for k in [
        "D", "lambda_i", "lambda_o", "G1_i", "G1_o", "G", "F", "f", "model", "params", "theta_i",
        "phi_i", "theta_o", "phi_o",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    let (ti, to) = (30f64.to_radians(), 45f64.to_radians());
    let i = [ti.sin(), 0.0, ti.cos()];
    let o = [-to.sin(), 0.0, to.cos()];
    let hs = [i[0] + o[0], 0.0, i[2] + o[2]];
    let hl = (hs[0] * hs[0] + hs[2] * hs[2]).sqrt();
    let h = [hs[0] / hl, 0.0, hs[2] / hl];
    let a2 = 0.09;
    let tan2 = (h[0] * h[0]) / (h[2] * h[2]);
    let d = 1.0 / (std::f64::consts::PI * a2 * h[2].powi(4) * (1.0 + tan2 / a2).powi(2));
    let lam = |th: f64| ((1.0 + a2 * th.tan().powi(2)).sqrt() - 1.0) / 2.0;
    let (li, lo) = (lam(ti), lam(to));
    let c = i[0] * h[0] + i[2] * h[2];
    let n = 1.5_f64;
    // Snell form of the unpolarised Fresnel reflectance.
    let st = (1.0 - c * c).sqrt() / n;
    let ct = (1.0 - st * st).sqrt();
    let rs = (c - n * ct) / (c + n * ct);
    let rp = (n * c - ct) / (n * c + ct);
    let f = 0.5 * (rs * rs + rp * rp);
    let g = 1.0 / ((1.0 + li) * (1.0 + lo));
    let spec = f * d * g / (4.0 * i[2] * o[2]);
    let get = |k: &str| v[k].as_f64().expect(k);
    assert!(rel(get("D"), d) < 1e-12);
    assert!(rel(get("lambda_i"), li) < 1e-12);
    assert!(rel(get("lambda_o"), lo) < 1e-12);
    assert!(rel(get("G"), g) < 1e-12);
    assert!(rel(get("F"), f) < 1e-10);
    let fv = v["f"].as_array().expect("f array");
    for (ch, (rho, ks)) in [(0.1, 1.0), (0.2, 0.5), (0.3, 2.0)].into_iter().enumerate() {
        let expect = rho / std::f64::consts::PI + ks * spec;
        assert!(rel(fv[ch].as_f64().expect("f"), expect) < 1e-10);
    }
    assert_eq!(v["params"]["gamma"].as_f64(), Some(2.0));
}

#[test]
fn low_model_table_and_json() {
    // Specular configuration: h = n, so S = A, G_TS = 1 and F is taken at |i·h| = cos 30°.
    let (ok, out, err) = eval(&[
        "--model",
        "low",
        "--A",
        "20",
        "--B",
        "300",
        "--C",
        "0.6",
        "--ni",
        "1.5",
        "--theta-i",
        "30",
        "--theta-o",
        "30",
        "--phi-o",
        "180",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert!(v["D"].is_null() && v["lambda_i"].is_null());
    let c = 30f64.to_radians().cos();
    let g = (1.5f64 * 1.5 + c * c - 1.0).sqrt();
    let f = 0.5
        * ((g - c) / (g + c)).powi(2)
        * (1.0 + ((c * (g + c) - 1.0) / (c * (g - c) + 1.0)).powi(2));
    let expect = f * 20.0 / (std::f64::consts::PI * c * c);
    let got = v["f"][0].as_f64().expect("f");
    assert!(rel(got, expect) < 1e-12, "{got} vs {expect}");
    let (ok, table, _) = eval(&[
        "--model",
        "low",
        "--A",
        "20",
        "--B",
        "300",
        "--C",
        "0.6",
        "--ni",
        "1.5",
        "--theta-i",
        "30",
        "--theta-o",
        "30",
    ]);
    assert!(
        ok && table.contains("S(h)") && table.contains("f (sr⁻¹)"),
        "{table}"
    );
}

#[test]
fn bad_input_gives_clear_errors() {
    let base = ["--ni", "1.5", "--theta-i", "30", "--theta-o", "20"];
    let cases: [(&[&str], &str); 7] = [
        (
            &[
                "--model", "std", "--sigma", "0.3", "--gamma", "1.4", "--ks", "1",
            ],
            "gamma",
        ),
        (
            &[
                "--model", "std", "--sigma", "2", "--gamma", "2", "--ks", "1",
            ],
            "sigma",
        ),
        (
            &["--model", "std", "--sigma", "0.3", "--ks", "1"],
            "--gamma",
        ),
        (&["--model", "ggx", "--sigma", "0.3", "--ks", "1,2"], "--ks"),
        (
            &["--model", "ggx", "--sigma", "0.3", "--ks", "1", "--B", "3"],
            "--model low",
        ),
        (
            &["--model", "low", "--A", "200", "--B", "3", "--C", "1"],
            "A (red)",
        ),
        (
            &[
                "--model", "low", "--A", "2", "--B", "3", "--C", "1", "--ks", "1",
            ],
            "--A",
        ),
    ];
    for (args, needle) in cases {
        let all: Vec<&str> = args.iter().chain(base.iter()).copied().collect();
        let (ok, _, err) = eval(&all);
        assert!(!ok, "{all:?} should fail");
        assert!(
            err.contains(needle),
            "{all:?}: error '{err}' should mention {needle}"
        );
    }
    let (ok, _, err) = eval(&[
        "--model",
        "ggx",
        "--sigma",
        "0.3",
        "--ks",
        "1",
        "--ni",
        "1.5",
        "--theta-i",
        "90",
        "--theta-o",
        "20",
    ]);
    assert!(!ok && err.contains("[0, 90)"), "{err}");
    // γ above the user range is evaluated with a note (fits of the fast preset may carry it).
    let (ok, _, err) = eval(&[
        "--model",
        "std",
        "--sigma",
        "0.3",
        "--gamma",
        "1e4",
        "--ks",
        "1",
        "--ni",
        "1.5",
        "--theta-i",
        "30",
        "--theta-o",
        "20",
    ]);
    assert!(ok && err.contains("(1.5, 50]"), "{err}");
}
