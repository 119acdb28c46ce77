//! The progress bars of `facetfit fit`, run as the real binary: drawn on a terminal (a real
//! pseudo-terminal from util-linux's `script`), never with `--quiet` or when stderr is not a
//! terminal, and `--json` on stdout stays clean in every case.

use std::path::{Path, PathBuf};
use std::process::Command;

fn facetfit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facetfit"))
}

/// A small GGX material written by `facetfit synth`.
fn material(dir: &Path) -> PathBuf {
    let file = dir.join("ggx.binary");
    let out = facetfit()
        .args(["synth", "--model", "ggx", "--rho", "0.1", "--ks", "0.5"])
        .args(["--ni", "1.5", "--sigma", "0.2", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    file
}

/// A short `paper` fit (its bar has a length: generations) with these extra arguments.
fn fit_args(file: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["fit", "--models", "ggx", "--preset", "paper"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    a.extend(["--population", "16", "--generations", "4"].map(String::from));
    a.extend(["--n-incidence", "6", "--n-outgoing", "200"].map(String::from));
    a.push(file.display().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// What a terminal shows for `facetfit ARGS`, stdout and stderr together.
fn on_a_terminal(args: &[String]) -> String {
    let bin = env!("CARGO_BIN_EXE_facetfit");
    let line = std::iter::once(bin.to_string())
        .chain(args.iter().map(|a| format!("'{a}'")))
        .collect::<Vec<_>>()
        .join(" ");
    let out = Command::new("script")
        .args(["-q", "-e", "-c", &line, "/dev/null"])
        .env("TERM", "xterm")
        .output()
        .expect("util-linux's script runs");
    assert!(out.status.success(), "{out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_terminal_shows_a_bar_per_model_with_generation_evaluations_and_eps() {
    let dir = tempfile::tempdir().unwrap();
    let file = material(dir.path());
    let screen = on_a_terminal(&fit_args(&file, &[]));
    assert!(screen.contains("generation 4/4"), "{screen}");
    assert!(screen.contains("evaluations, best eps"), "{screen}");
    assert!(screen.contains("ETA"), "{screen}");
    // the finished bar keeps the model's result
    assert!(screen.contains("ggx eps "), "{screen}");
}

#[test]
fn quiet_draws_nothing_on_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let file = material(dir.path());
    let screen = on_a_terminal(&fit_args(&file, &["--quiet", "--json"]));
    assert!(!screen.contains("best eps"), "{screen}");
    assert!(!screen.contains("ETA"), "{screen}");
    let json: serde_json::Value =
        serde_json::from_str(screen.trim()).unwrap_or_else(|e| panic!("{e}: {screen}"));
    assert_eq!(json[0]["model"], "ggx");
}

#[test]
fn without_a_terminal_stderr_is_empty_and_json_parses() {
    let dir = tempfile::tempdir().unwrap();
    let file = material(dir.path());
    let out = facetfit()
        .args(fit_args(&file, &["--json"]))
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json[0]["model"], "ggx");
}
