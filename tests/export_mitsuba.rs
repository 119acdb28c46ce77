//! The Mitsuba 3 export checked by Mitsuba 3 itself: the exported XML of a GGX, a Beckmann and
//! a conductor GGX model is loaded with the `mitsuba` Python package (variant `scalar_rgb`) by
//! `tools/export/mitsuba_eval.py`, evaluated at the default sample set's 49,160 pairs (40 θi ×
//! 1,229 outgoing directions, docs/conventions.md, Sample set) and compared with facetfit's
//! own f(i, o) per channel.
//!
//! Bounds: GGX (dielectric and conductor Fresnel) within 1e-4 relative, which leaves room for
//! Mitsuba's single precision only; Beckmann within 1e-2, since Mitsuba's Beckmann G1 is a
//! rational approximation of the erf form (docs/exports.md gives the measured value).
//!
//! `FACETFIT_PYTHON` names a Python with `mitsuba` installed (`.ci/run` makes one and sets
//! `FACETFIT_EXPORT_TESTS=required`); without it the test says it is skipped, unless
//! `FACETFIT_EXPORT_TESTS=required`, when it fails.

use facetfit::brdf::{FresnelTerm, ModelKind, ModelParams, Smith, Vec3};
use facetfit::export::{self, Format, Material};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The Python to run, or `None` when the test is skipped.
fn python() -> Option<String> {
    match std::env::var("FACETFIT_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            assert!(
                std::env::var("FACETFIT_EXPORT_TESTS").as_deref() != Ok("required"),
                "FACETFIT_EXPORT_TESTS=required but FACETFIT_PYTHON is unset: set it to a Python \
                 with mitsuba installed (.ci/run makes one)"
            );
            eprintln!("skipped: FACETFIT_PYTHON is unset (a Python with mitsuba installed)");
            None
        }
    }
}

/// The default sample set's pairs: θi = j·87.75°/39 at φi = 0, and the spherical Fibonacci
/// set cos θo = 1 − (k + ½)/1229, φo = 2π·frac(k/Φ).
fn pairs() -> Vec<(Vec3, Vec3)> {
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let outgoing: Vec<Vec3> = (0..1229)
        .map(|k| {
            let kf = k as f64;
            let cz = 1.0 - (kf + 0.5) / 1229.0;
            let sz = (1.0 - cz * cz).max(0.0).sqrt();
            let phi = 2.0 * std::f64::consts::PI * (kf * inv_phi).fract();
            Vec3::new(sz * phi.cos(), sz * phi.sin(), cz)
        })
        .collect();
    let mut out = Vec::with_capacity(40 * 1229);
    for j in 0..40 {
        let t = (87.75 * j as f64 / 39.0).to_radians();
        let i = Vec3::new(t.sin(), 0.0, t.cos());
        out.extend(outgoing.iter().map(|o| (i, *o)));
    }
    out
}

fn models() -> Vec<(&'static str, ModelParams)> {
    let rho = [0.12, 0.05, 0.03];
    let ks = [0.8, 1.4, 2.6];
    vec![
        (
            "ggx",
            ModelParams::cook_torrance(ModelKind::Ggx, rho, ks, 1.6, 0.15, Some(2.0)),
        ),
        (
            "beckmann",
            ModelParams::cook_torrance(ModelKind::Beckmann, rho, ks, 1.45, 0.3, None),
        ),
        (
            "ggx-conductor",
            ModelParams::cook_torrance(
                ModelKind::Ggx,
                [0.02; 3],
                [0.9, 1.0, 1.1],
                1.5,
                0.25,
                Some(2.0),
            )
            .with_fresnel(FresnelTerm::Conductor {
                eta: [0.18, 0.42, 1.37],
                kappa: [3.42, 2.35, 1.77],
            }),
        ),
    ]
}

fn write_lines(path: &Path, lines: impl Iterator<Item = [f64; 3]>) {
    let mut s = String::new();
    for v in lines {
        let _ = writeln!(s, "{:e} {:e} {:e}", v[0], v[1], v[2]);
    }
    std::fs::write(path, s).expect("write");
}

#[test]
fn mitsuba_evaluates_the_exported_bsdfs_as_facetfit_does() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    let models = models();
    let materials: Vec<Material> = models
        .iter()
        .map(|(name, p)| Material {
            name: (*name).into(),
            params: p.clone(),
            smith: Smith::Separable,
            note: String::new(),
        })
        .collect();
    let xml = export::write(Format::Mitsuba3, &materials).expect("export");
    let xml_path = dir.path().join("export.xml");
    std::fs::write(&xml_path, &xml).expect("write xml");
    let pairs = pairs();
    assert_eq!(pairs.len(), 49_160);
    let pairs_path = dir.path().join("pairs.txt");
    let mut s = String::new();
    for (i, o) in &pairs {
        let _ = writeln!(
            s,
            "{:e} {:e} {:e} {:e} {:e} {:e}",
            i.x, i.y, i.z, o.x, o.y, o.z
        );
    }
    std::fs::write(&pairs_path, s).expect("write pairs");
    let mut cmd = Command::new(&py);
    cmd.arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/export/mitsuba_eval.py"))
        .arg(&xml_path)
        .arg(&pairs_path);
    for (name, p) in &models {
        let m = p.to_model().expect("model");
        let path = dir.path().join(format!("{name}.txt"));
        write_lines(&path, pairs.iter().map(|(i, o)| m.eval(*i, *o)));
        cmd.arg(format!("{name}={}", path.display()));
    }
    let out = cmd
        .output()
        .expect("run the Python named by FACETFIT_PYTHON");
    assert!(
        out.status.success(),
        "mitsuba_eval.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    eprintln!("{report:#}");
    let max_rel = |name: &str| {
        assert_eq!(report[name]["pairs"], 49_160, "{name}");
        report[name]["max_rel"].as_f64().expect("max_rel")
    };
    for (name, bound) in [("ggx", 1e-4), ("ggx-conductor", 1e-4), ("beckmann", 1e-2)] {
        let e = max_rel(name);
        eprintln!("{name}: max relative difference {e:.3e} over 49,160 pairs (bound {bound:e})");
        assert!(
            e <= bound,
            "{name}: {e:e} > {bound:e}: {:#}",
            report[name]["at"]
        );
    }
    // Beckmann's difference is Mitsuba's approximate G1, not round-off: it is well above GGX's
    assert!(
        max_rel("beckmann") > 10.0 * max_rel("ggx"),
        "Beckmann agrees better than expected: {report:#}"
    );
}
