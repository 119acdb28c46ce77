//! `facetfit export`, run as a user runs it: the fit chosen per format from a file of four
//! fits, the note on stderr, `--name` and `--out`, and the errors for a file with no fit the
//! format takes and for an unknown format.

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

/// STD has the lowest ε and no renderer has it; among Mitsuba's two, Beckmann's ε is lower.
const FITS: &str = r#"[
 {"model":"std","rho":[0.12,0.05,0.03],"ks":[0.8,1.4,2.6],"ni":1.6,"sigma":0.15,"gamma":3.1,"eps":0.0101},
 {"model":"ggx","rho":[0.12,0.05,0.03],"ks":[0.8,1.4,2.6],"ni":1.6,"sigma":0.17,"gamma":2,"eps":0.0123},
 {"model":"beckmann","rho":[0.12,0.05,0.03],"ks":[0.8,1.4,2.6],"ni":1.6,"sigma":0.3,"gamma":null,"eps":0.0111},
 {"model":"low","rho":[0.1,0.1,0.1],"A":[1,1,1],"ni":1.5,"B":100,"C":0.8,"sigma":null,"gamma":null,"eps":0.009}
]"#;

#[test]
fn export_chooses_per_format_and_says_why() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fits = dir.path().join("red-plastic.json");
    std::fs::write(&fits, FITS).expect("write");
    let f = fits.to_str().expect("a UTF-8 path");

    let (code, xml, err) = run(&["export", f, "--format", "mitsuba3"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        xml.contains("<bsdf type=\"blendbsdf\" id=\"red-plastic\">"),
        "{xml}"
    );
    assert!(
        xml.contains("value=\"beckmann\"") && xml.contains("value=\"0.3\""),
        "{xml}"
    );
    assert!(
        err.contains("exported the Beckmann fit (beckmann, ε 0.0111)")
            && err.contains("std and low have no Mitsuba 3 equivalent"),
        "{err}"
    );

    let out = dir.path().join("m.pbrt");
    let (code, stdout, err) = run(&[
        "export",
        f,
        "--format",
        "pbrt-v4",
        "--name",
        "bottle",
        "--out",
        out.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.is_empty(),
        "--out writes nothing to stdout: {stdout}"
    );
    let text = std::fs::read_to_string(&out).expect("the file");
    assert!(text.contains("MakeNamedMaterial \"bottle\""), "{text}");
    assert!(
        text.contains("\"float roughness\" [ 0.17 ]"),
        "the GGX fit: {text}"
    );
    assert!(
        err.contains("exported the GGX fit (ggx, ε 0.0123)"),
        "{err}"
    );

    let low = dir.path().join("low.json");
    std::fs::write(
        &low,
        r#"{"model":"low","rho":[0.1,0.1,0.1],"A":[1,1,1],"ni":1.5,"B":100,"C":0.8}"#,
    )
    .expect("write");
    let (code, _, err) = run(&["export", low.to_str().expect("UTF-8"), "--format", "gltf"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("glTF 2.0 takes ggx fits; there is none among the fits given (low)"),
        "{err}"
    );
    let (code, _, err) = run(&["export", f, "--format", "obj"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("expected one of mitsuba3, pbrt-v4, blender, gltf"),
        "{err}"
    );
}
