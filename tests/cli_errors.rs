//! The CLI as a user meets it: bad input to `facetfit eval`, `synth` and `info` must fail with
//! exit code 1 (our error) or 2 (clap's usage error), never a panic (101), and with a message
//! that names the parameter and its range. Only cases that tests/brdf_eval.rs and
//! tests/merl_*.rs do not already cover are here. `info --json` is checked on a file built
//! byte by byte in this test, whose statistics and lookups are computed here independently.
//! `eval` and `score` with an STD γ far above its limit (docs/std-math.md §4) give Beckmann's
//! values.

use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .args(args)
        .output()
        .expect("run facetfit");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Assert a failure with `code` whose stderr contains every needle and no panic.
fn fails(args: &[&str], code: i32, needles: &[&str]) {
    let (c, _, err) = run(args);
    assert_eq!(c, code, "{args:?}: exit code {c}, stderr: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: '{err}' should mention '{n}'");
    }
}

const DIRS: [&str; 6] = ["--ni", "1.5", "--theta-i", "30", "--theta-o", "20"];

fn eval_with<'a>(model: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["eval"];
    v.extend_from_slice(model);
    v
}

#[test]
fn eval_rejects_each_bad_parameter_by_name_and_range() {
    let std_ = ["--model", "std", "--gamma", "2", "--ks", "1"];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["--sigma", "0"], vec!["sigma = 0", "[0.005, 1]"]),
        (vec!["--sigma", "NaN"], vec!["sigma = NaN", "[0.005, 1]"]),
        (
            vec!["--sigma", "1.0001"],
            vec!["sigma = 1.0001", "[0.005, 1]"],
        ),
        (
            vec!["--sigma", "0.3", "--rho", "1.5"],
            vec!["rho (red) = 1.5", "[0, 1]"],
        ),
        (
            vec!["--sigma", "0.3", "--rho", "0,0,-0.1"],
            vec!["rho (blue)", "[0, 1]"],
        ),
    ];
    for (extra, needles) in cases {
        let mut a = eval_with(&std_);
        a.extend(extra);
        a.extend(DIRS);
        fails(&a, 1, &needles);
    }
    // an unknown --smith is clap's usage error (the option is a ValueEnum), with the choices
    let mut a = eval_with(&std_);
    a.extend(["--sigma", "0.3", "--smith", "weird"]);
    a.extend(DIRS);
    fails(&a, 2, &["'weird'", "--smith", "separable"]);
    // ni, γ and the directions, each alone.
    let ct = ["--model", "std", "--sigma", "0.3", "--ks", "1"];
    let more: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "0.5",
                "--theta-i",
                "30",
                "--theta-o",
                "20",
            ],
            vec!["ni = 0.5", "[1, 3]"],
        ),
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "nan",
                "--theta-i",
                "30",
                "--theta-o",
                "20",
            ],
            vec!["ni = NaN", "[1, 3]"],
        ),
        (
            vec![
                "--gamma",
                "NaN",
                "--ni",
                "1.5",
                "--theta-i",
                "30",
                "--theta-o",
                "20",
            ],
            vec!["gamma = NaN", "(1.5, ∞)"],
        ),
        // exactly 3/2: the open end of the range
        (
            vec![
                "--gamma",
                "1.5",
                "--ni",
                "1.5",
                "--theta-i",
                "30",
                "--theta-o",
                "20",
            ],
            vec!["gamma = 1.5", "(1.5, ∞)"],
        ),
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "1.5",
                "--theta-i",
                "nan",
                "--theta-o",
                "20",
            ],
            vec!["--theta-i = NaN", "[0, 90)"],
        ),
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "1.5",
                "--theta-i",
                "-5",
                "--theta-o",
                "20",
            ],
            vec!["--theta-i = -5", "[0, 90)"],
        ),
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "1.5",
                "--theta-i",
                "30",
                "--theta-o",
                "20",
                "--phi-o",
                "inf",
            ],
            vec!["--phi-o = inf", "finite"],
        ),
        (
            vec![
                "--gamma",
                "2",
                "--ni",
                "1.5",
                "--theta-i",
                "30",
                "--theta-o",
                "90",
            ],
            vec!["--theta-o = 90", "[0, 90)"],
        ),
    ];
    for (extra, needles) in more {
        let mut a = eval_with(&ct);
        a.extend(extra);
        fails(&a, 1, &needles);
    }
}

#[test]
fn eval_rejects_wrong_and_missing_model_fields() {
    let cases: Vec<(Vec<&str>, i32, Vec<&str>)> = vec![
        (
            vec!["--model", "std", "--sigma", "0.3", "--gamma", "2"],
            1,
            vec!["ks is required by model std"],
        ),
        (
            vec!["--model", "ggx", "--ks", "1"],
            1,
            vec!["sigma is required by model ggx"],
        ),
        (
            vec![
                "--model", "ggx", "--sigma", "0.3", "--gamma", "3", "--ks", "1",
            ],
            1,
            vec!["gamma = 3", "2 or null"],
        ),
        (
            vec![
                "--model", "beckmann", "--sigma", "0.3", "--gamma", "3", "--ks", "1",
            ],
            1,
            vec!["gamma = 3", "Beckmann"],
        ),
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "2", "--ks", "1,2,3,4",
            ],
            1,
            vec!["--ks", "got 4 values"],
        ),
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "2", "--ks", "x",
            ],
            1,
            vec!["--ks: 'x' is not a number"],
        ),
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "two", "--ks", "1",
            ],
            1,
            vec!["--gamma: 'two' is not a number"],
        ),
        (
            vec!["--model", "low", "--A", "1", "--B", "1"],
            1,
            vec!["C is required by model low"],
        ),
        (
            vec!["--model", "low", "--A", "1", "--B", "1e6", "--C", "1"],
            1,
            vec!["B = 1000000", "[0, 100000]"],
        ),
        // A negative value needs `=` (clap reads `--B -1` as a flag); then the range error.
        (
            vec!["--model", "low", "--A", "1", "--B=-1", "--C", "1"],
            1,
            vec!["B = -1", "[0, 100000]"],
        ),
        (
            vec!["--model", "low", "--A", "1", "--B", "1", "--C", "inf"],
            1,
            vec!["C = inf", "[0, 2]"],
        ),
        (
            vec!["--model", "low", "--A", "1", "--B", "1", "--C", "2.5"],
            1,
            vec!["C = 2.5", "[0, 2]"],
        ),
        (
            vec!["--model", "low", "--A", "1,1,-1", "--B", "1", "--C", "1"],
            1,
            vec!["A (blue)", "[0, 100]"],
        ),
        (
            vec![
                "--model", "low", "--A", "1", "--B", "1", "--C", "1", "--sigma", "0.3",
            ],
            1,
            vec!["--model low takes --A, --B and --C"],
        ),
        (
            vec!["--model", "foo", "--sigma", "0.3", "--ks", "1"],
            2,
            vec!["unknown model 'foo'", "std, ggx, beckmann, low"],
        ),
    ];
    for (args, code, needles) in cases {
        let mut a = eval_with(&args);
        a.extend(DIRS);
        fails(&a, code, &needles);
    }
    // A missing required flag is clap's usage error.
    fails(
        &[
            "eval",
            "--model",
            "ggx",
            "--sigma",
            "0.3",
            "--ks",
            "1",
            "--theta-i",
            "3",
            "--theta-o",
            "2",
        ],
        2,
        &["--ni"],
    );
    fails(
        &[
            "eval",
            "--model",
            "ggx",
            "--sigma",
            "0.3",
            "--ks",
            "1",
            "--ni",
            "1.5",
            "--theta-o",
            "2",
        ],
        2,
        &["--theta-i"],
    );
}

/// The values of `eval --json` for an STD case against mpmath (40 digits; produced by
/// `facetfit eval … --json | python3 tools/golden/check_eval.py`, which evaluates
/// tools/golden/gen_brdf_golden.py's formulas at the echoed angles). The directions are built
/// from degrees here, so the tolerance carries the f64 rounding of sin/cos of the angles.
#[allow(clippy::excessive_precision)] // the mpmath digits, kept as printed
#[test]
fn eval_json_matches_mpmath_at_an_off_plane_std_pair() {
    let (c, out, err) = run(&[
        "eval",
        "--model",
        "std",
        "--sigma",
        "0.0904",
        "--gamma",
        "1.6027",
        "--ni",
        "2.2645",
        "--rho",
        "0.1,0.2,0.3",
        "--ks",
        "1,0.5,2",
        "--theta-i",
        "70",
        "--phi-i",
        "10",
        "--theta-o",
        "55",
        "--phi-o",
        "200",
        "--json",
    ]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let want = [
        ("D", 1.03177812499606),
        ("F", 0.20302912147409165),
        ("lambda_i", 0.20049188487480816),
        ("lambda_o", 0.091204778534661178),
        ("G1_i", 0.83299188657512981),
        ("G1_o", 0.91641827425175252),
        ("G", 0.76336898716089204),
    ];
    for (k, w) in want {
        let g = v[k].as_f64().unwrap_or(f64::NAN);
        assert!(((g - w) / w).abs() < 1e-13, "{k}: {g} vs {w}");
    }
    let f = [0.2356178526863873, 0.16555540927076225, 0.50306669399115366];
    for (ch, w) in f.iter().enumerate() {
        let g = v["f"][ch].as_f64().unwrap_or(f64::NAN);
        assert!(((g - w) / w).abs() < 1e-13, "f[{ch}]: {g} vs {w}");
    }
}

#[test]
fn synth_rejects_bad_parameters_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("x.binary");
    let o = out.to_str().expect("utf-8 path");
    let cases: Vec<(Vec<&str>, i32, Vec<&str>)> = vec![
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "1.4", "--ni", "1.5", "--ks", "1",
            ],
            1,
            vec!["gamma = 1.4", "(1.5, ∞)"],
        ),
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "nan", "--ni", "1.5", "--ks", "1",
            ],
            1,
            vec!["gamma = NaN"],
        ),
        (
            vec![
                "--model", "std", "--sigma", "0.3", "--gamma", "2", "--ni", "0.5", "--ks", "1",
            ],
            1,
            vec!["ni = 0.5", "[1, 3]"],
        ),
        (
            vec!["--model", "ggx", "--sigma", "0", "--ni", "1.5", "--ks", "1"],
            1,
            vec!["sigma = 0", "[0.005, 1]"],
        ),
        (
            vec![
                "--model",
                "ggx",
                "--sigma",
                "0.3",
                "--ni",
                "1.5",
                "--ks",
                "1",
                "--noise=-1",
            ],
            1,
            vec!["noise", "≥ 0", "-1"],
        ),
        (
            vec![
                "--model", "ggx", "--sigma", "0.3", "--ni", "1.5", "--ks", "1", "--noise", "nan",
            ],
            1,
            vec!["noise", "NaN"],
        ),
        (
            vec![
                "--model", "ggx", "--sigma", "0.3", "--ni", "1.5", "--ks", "1", "--drop", "1",
            ],
            1,
            vec!["drop", "[0, 1)"],
        ),
        (
            vec![
                "--model", "low", "--A", "1", "--B", "1", "--C", "1", "--ni", "1.5", "--ks", "1",
            ],
            1,
            vec!["ks is not used by model low"],
        ),
        (
            vec![
                "--model", "ggx", "--sigma", "0.3", "--ni", "1.5", "--ks", "1", "--nbrdf", "n.json",
            ],
            2,
            vec!["cannot be used with"],
        ),
    ];
    for (args, code, needles) in cases {
        let mut a = vec!["synth"];
        a.extend(args);
        a.extend(["-o", o]);
        fails(&a, code, &needles);
        assert!(!out.exists(), "{a:?} left a file behind");
    }
    let missing = dir.path().join("no/such/dir/x.binary");
    let m = missing.to_str().expect("utf-8 path");
    fails(
        &[
            "synth", "--model", "ggx", "--sigma", "0.3", "--ni", "1.5", "--ks", "1", "-o", m,
        ],
        1,
        &["cannot write", "no/such/dir"],
    );
}

const N: usize = 90 * 90 * 180;
const SCALE: [f64; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];

/// A raw value for (channel, cell) that is distinct per cell and channel; cells with
/// cell % 7 == 3 are invalid (−1 in all channels).
fn raw(ch: usize, cell: usize) -> f64 {
    if cell % 7 == 3 {
        -1.0
    } else {
        (ch as f64 + 1.0) * 0.25 + (cell % 1000) as f64 * 0.5 + (cell / 1000) as f64 * 1e-3
    }
}

fn merl_bytes() -> Vec<u8> {
    let mut b = Vec::with_capacity(12 + 3 * N * 8);
    for d in [90i32, 90, 180] {
        b.extend_from_slice(&d.to_le_bytes());
    }
    for ch in 0..3 {
        for cell in 0..N {
            b.extend_from_slice(&raw(ch, cell).to_le_bytes());
        }
    }
    b
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write test file");
    p.to_str().expect("utf-8 path").to_string()
}

#[test]
fn info_json_statistics_and_lookups_of_a_hand_built_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bytes = merl_bytes();
    let p = write(dir.path(), "built.binary", &bytes);
    // (45,0,45,0): θh = 45°, θd = 0 → bins (⌊90·√½⌋ = 63, 0, 0), cell 63·180·90.
    let (c, out, err) = run(&[
        "info",
        &p,
        "--json",
        "--at",
        "45,0,45,0",
        "--at",
        "95,0,30,0",
    ]);
    assert_eq!(c, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let valid = (0..N).filter(|c| c % 7 != 3).count();
    assert_eq!(v["valid_cells"].as_u64(), Some(valid as u64));
    assert_eq!(v["invalid_cells"].as_u64(), Some((N - valid) as u64));
    assert_eq!(v["size"].as_u64(), Some(bytes.len() as u64));
    for ch in 0..3 {
        let vals: Vec<f64> = (0..N).map(|c| raw(ch, c)).filter(|x| *x >= 0.0).collect();
        let min = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let max = vals.iter().copied().fold(0.0, f64::max);
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        for (kind, s) in [("raw", 1.0), ("scaled", SCALE[ch])] {
            let st = &v[kind][ch];
            for (k, w) in [("min", min * s), ("mean", mean * s), ("max", max * s)] {
                let g = st[k].as_f64().unwrap_or(f64::NAN);
                assert!(((g - w) / w).abs() < 1e-12, "{kind}[{ch}].{k}: {g} vs {w}");
            }
        }
    }
    let at = &v["at"][0];
    let cell = 63 * 180 * 90;
    assert_eq!(at["cell"].as_u64(), Some(cell as u64));
    for ch in 0..3 {
        let g = at["value"][ch].as_f64().unwrap_or(f64::NAN);
        let w = raw(ch, cell) * SCALE[ch];
        assert!(((g - w) / w).abs() < 1e-15, "at[{ch}]: {g} vs {w}");
    }
    // θi = 95° is below the horizon: no cell, no value, and no error.
    assert!(v["at"][1]["value"].is_null() && v["at"][1]["cell"].is_null());
}

#[test]
fn info_rejects_corrupted_files_with_the_file_name_and_the_reason() {
    let dir = tempfile::tempdir().expect("tempdir");
    let good = merl_bytes();
    let mut perm = good.clone();
    perm[4..8].copy_from_slice(&180i32.to_le_bytes());
    perm[8..12].copy_from_slice(&90i32.to_le_bytes());
    let mut nan = good.clone();
    // red channel, cell 1000 = θd bin 5, φd bin 100 (1000 = 5·180 + 100)
    nan[12 + 8 * 1000..12 + 8 * 1001].copy_from_slice(&f64::NAN.to_le_bytes());
    let mut inf = good.clone();
    let off = 12 + 8 * (2 * N + 5);
    inf[off..off + 8].copy_from_slice(&f64::INFINITY.to_le_bytes());
    let mut longer = good.clone();
    longer.extend_from_slice(&[0, 0]);
    let cases: Vec<(&str, Vec<u8>, Vec<String>)> = vec![
        (
            "empty.binary",
            Vec::new(),
            vec!["it is 0 bytes".into(), "34,992,012 bytes shorter".into()],
        ),
        ("long.binary", longer, vec!["2 bytes longer".into()]),
        (
            "perm.binary",
            perm,
            vec!["header reads (90, 180, 90)".into(), "(θh, θd, φd)".into()],
        ),
        (
            "nan.binary",
            nan,
            vec![
                "1 NaN".into(),
                "red channel, cell 1000 (θh bin 0, θd bin 5, φd bin 100)".into(),
                "byte offset 8,012".into(),
            ],
        ),
        (
            "inf.binary",
            inf,
            vec![
                "1 ±Inf".into(),
                "blue channel, cell 5".into(),
                format!("byte offset {}", group(off)),
            ],
        ),
    ];
    for (name, bytes, needles) in cases {
        let p = write(dir.path(), name, &bytes);
        let mut n: Vec<&str> = needles.iter().map(String::as_str).collect();
        n.push(name);
        fails(&["info", &p], 1, &n);
    }
    let missing = dir.path().join("missing.binary");
    fails(
        &["info", missing.to_str().expect("utf-8")],
        1,
        &["cannot open", "missing.binary"],
    );
    fails(
        &["info", dir.path().to_str().expect("utf-8")],
        1,
        &["directory"],
    );
    let p = write(dir.path(), "ok.binary", &good);
    fails(
        &["info", &p, "--at", "30,0,30"],
        2,
        &["expected four finite angles"],
    );
    fails(
        &["info", &p, "--at", "nan,0,30,0"],
        2,
        &["expected four finite angles"],
    );
}

/// 23328052 → "23,328,052", the CLI's digit grouping.
fn group(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (k, ch) in s.chars().enumerate() {
        if k > 0 && (s.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

/// A negative value written as a separate word (`--B -1`) reaches the range check instead of
/// being taken for a flag by the argument parser.
#[test]
fn negative_values_get_the_range_error_not_a_usage_error() {
    let low = [
        "eval",
        "--model",
        "low",
        "--A",
        "1",
        "--ni",
        "1.5",
        "--theta-i",
        "30",
        "--theta-o",
        "20",
    ];
    let mut a = low.to_vec();
    a.extend(["--B", "-1", "--C", "1"]);
    fails(&a, 1, &["B = -1", "[0, 100000]"]);
    let mut a = low.to_vec();
    a.extend(["--B", "10", "--C", "-1"]);
    fails(&a, 1, &["C = -1", "[0, 2]"]);
    let ct = [
        "eval",
        "--model",
        "std",
        "--gamma",
        "2",
        "--ks",
        "1",
        "--ni",
        "1.5",
        "--theta-i",
        "30",
        "--theta-o",
        "20",
    ];
    let mut a = ct.to_vec();
    a.extend(["--sigma", "-0.1"]);
    fails(&a, 1, &["sigma = -0.1", "[0.005, 1]"]);
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("x.binary");
    let out = out.to_str().expect("utf-8 path");
    fails(
        &[
            "synth", "-o", out, "--model", "ggx", "--sigma", "-0.2", "--ni", "1.5", "--ks", "1",
        ],
        1,
        &["sigma = -0.2", "[0.005, 1]"],
    );
    assert!(!Path::new(out).exists(), "a rejected synth wrote {out}");
}

/// An unreadable path is reported once, not once per level of the error chain.
#[test]
fn io_errors_are_not_printed_twice() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path().to_str().expect("utf-8 path");
    let (c, _, err) = run(&["info", d]);
    assert_eq!(c, 1, "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

/// γ above the limit of docs/std-math.md §4 (1e7) is accepted by `eval` and `score` and gives
/// Beckmann's values: G1 within 0.15/γ of Beckmann's (here equal), Λ equal to Beckmann's closed
/// form e^(−z²)/(2√π z) − ½ erfc(z).
#[test]
fn eval_and_score_with_a_huge_gamma_give_beckmanns_values() {
    let at = [
        "--sigma",
        "0.3",
        "--ni",
        "1.5",
        "--rho",
        "0.1",
        "--ks",
        "1,0.5,2",
        "--theta-i",
        "75",
        "--theta-o",
        "60",
        "--phi-o",
        "150",
        "--json",
    ];
    let eval = |model: &[&str]| -> serde_json::Value {
        let mut a = vec!["eval"];
        a.extend_from_slice(model);
        a.extend(at);
        let (c, out, err) = run(&a);
        assert_eq!(c, 0, "{a:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        serde_json::from_str(&out).expect("JSON")
    };
    let beck = eval(&["--model", "beckmann"]);
    // Λ(i) against the closed form, z = cot θi / σ
    let z = 75f64.to_radians().cos() / (0.3 * 75f64.to_radians().sin());
    let lam = (-z * z).exp() / (2.0 * std::f64::consts::PI.sqrt() * z)
        - 0.5 * facetfit::brdf::special::erfc(z);
    let got = beck["lambda_i"].as_f64().unwrap_or(f64::NAN);
    assert!(((got - lam) / lam).abs() < 1e-12, "{got} vs {lam}");
    for gamma in ["1e8", "1e10", "1e15", "1e100", "1e300"] {
        let g: f64 = gamma.parse().expect("a number");
        let v = eval(&["--model", "std", "--gamma", gamma]);
        assert_eq!(v["params"]["gamma"].as_f64(), Some(g));
        for k in ["D", "lambda_i", "lambda_o", "G1_i", "G1_o", "G", "F", "f"] {
            assert_eq!(v[k], beck[k], "γ = {gamma}: {k}");
        }
        for k in ["G1_i", "G1_o"] {
            let d = (v[k].as_f64().unwrap_or(f64::NAN) - beck[k].as_f64().unwrap_or(0.0)).abs();
            assert!(d <= 0.15 / g, "γ = {gamma}: {k} differs by {d}");
        }
    }
    // the table and the note print γ with an exponent and say which path evaluated it
    let mut a = vec!["eval", "--model", "std", "--gamma", "1e300"];
    a.extend(&at[..at.len() - 1]);
    let (c, out, err) = run(&a);
    assert_eq!(c, 0, "{err}");
    assert!(out.contains("gamma = 1e300 "), "{out}");
    assert!(
        err.contains("gamma = 1e300 ") && err.contains("Beckmann path"),
        "{err}"
    );
    // score: the same ε and RMSE as Beckmann's, on a hand-built file
    let dir = tempfile::tempdir().expect("tempdir");
    let file = write(dir.path(), "built.binary", &merl_bytes());
    let score = |params: &str| -> serde_json::Value {
        let p = write(dir.path(), "p.json", params.as_bytes());
        let (c, out, err) = run(&["score", &file, "--params", &p, "--json"]);
        assert_eq!(c, 0, "{params}: {err}");
        serde_json::from_str(&out).expect("JSON")
    };
    let fields = r#""rho":[0.1,0.1,0.1],"ks":[1,0.5,2],"ni":1.5,"sigma":0.3"#;
    let b = score(&format!(r#"{{"model":"beckmann",{fields}}}"#));
    for gamma in ["1e8", "1e10", "1e15", "1e100", "1e300"] {
        let s = score(&format!(r#"{{"model":"std",{fields},"gamma":{gamma}}}"#));
        for k in ["eps", "rmse", "n_pairs"] {
            assert_eq!(s[0][k], b[0][k], "γ = {gamma}: {k}");
        }
        assert!(s[0]["eps"].as_f64().is_some_and(f64::is_finite), "{s}");
    }
}

/// −0.0 typed by a user (or produced by a term) is printed as 0, in the JSON and in the table.
#[test]
fn eval_prints_no_negative_zero() {
    let a = [
        "eval",
        "--model",
        "ggx",
        "--sigma",
        "0.3",
        "--ks",
        "0",
        "--rho=-0",
        "--phi-i=-0",
        "--phi-o=-0",
        "--theta-i",
        "0",
        "--theta-o",
        "0",
        "--ni",
        "1.5",
    ];
    for json in [true, false] {
        let mut a = a.to_vec();
        if json {
            a.push("--json");
        }
        let (c, out, err) = run(&a);
        assert_eq!(c, 0, "{err}");
        let negative_zero = out
            .split(|ch: char| ch.is_whitespace() || ",[](){}=°:\"".contains(ch))
            .filter_map(|w| w.parse::<f64>().ok())
            .any(|x| x == 0.0 && x.is_sign_negative());
        assert!(!negative_zero, "{out}");
    }
}
