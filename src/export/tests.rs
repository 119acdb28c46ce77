//! Unit tests of the mappings: the choice, escaping, √α, and each writer's values.

use super::*;
use crate::brdf::fresnel_conductor;

fn ct(model: ModelKind, sigma: f64) -> ModelParams {
    let gamma = (model == ModelKind::Ggx).then_some(2.0);
    ModelParams::cook_torrance(model, [0.1, 0.2, 0.3], [0.4, 0.5, 0.6], 1.5, sigma, gamma)
}

fn cand(model: ModelKind, eps: f64) -> Candidate {
    let params = if model == ModelKind::Low {
        ModelParams::low([0.1; 3], [1.0; 3], 1.5, 10.0, 0.5)
    } else {
        ct(model, 0.2)
    };
    Candidate {
        label: model.name().into(),
        params,
        eps: Some(eps),
    }
}

fn mat(name: &str, params: ModelParams) -> Material {
    Material {
        name: name.into(),
        params,
        smith: Smith::Separable,
        note: String::new(),
    }
}

#[test]
fn formats_parse_and_print_their_names() {
    for f in Format::ALL {
        assert_eq!(f.name().parse::<Format>(), Ok(f));
        assert_eq!(f.to_string(), f.name());
        let json = serde_json::to_string(&f).unwrap();
        assert_eq!(json, format!("\"{}\"", f.name()));
    }
    assert_eq!("PBRT".parse::<Format>(), Ok(Format::PbrtV4));
    assert!(
        "obj"
            .parse::<Format>()
            .unwrap_err()
            .contains("mitsuba3, pbrt-v4")
    );
}

#[test]
fn choose_takes_the_best_expressible_fit_and_says_why() {
    let fits = [
        cand(ModelKind::Std, 0.010),
        cand(ModelKind::Ggx, 0.0123),
        cand(ModelKind::Beckmann, 0.011),
        cand(ModelKind::Low, 0.009),
    ];
    let c = choose(&fits, Format::Mitsuba3, None).unwrap();
    assert_eq!(c.index, 2, "Beckmann has the lower ε of Mitsuba's two");
    assert!(c.note.contains("Beckmann fit"), "{}", c.note);
    assert!(
        c.note
            .ends_with("; std and low have no Mitsuba 3 equivalent"),
        "{}",
        c.note
    );
    let c = choose(&fits, Format::PbrtV4, None).unwrap();
    assert_eq!(c.index, 1);
    // the fit asked for is STD: the note names it
    let c = choose(&fits, Format::Mitsuba3, Some(0)).unwrap();
    assert_eq!(c.index, 2);
    assert!(
        c.note.starts_with(
            "STD has no Mitsuba 3 equivalent; exported the Beckmann fit (beckmann, ε 0.0110)"
        ),
        "{}",
        c.note
    );
    // an expressible fit asked for is exported as it is, with no note
    let c = choose(&fits, Format::Gltf, Some(1)).unwrap();
    assert_eq!((c.index, c.note.as_str()), (1, ""));
    let c = choose(&fits, Format::Gltf, Some(2)).unwrap();
    assert_eq!(c.index, 1);
    assert!(
        c.note.starts_with("Beckmann has no glTF 2.0 equivalent"),
        "{}",
        c.note
    );
    let e = choose(&fits[3..], Format::Blender, None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "Blender takes ggx fits; there is none among the fits given (low)"
    );
    // a lone expressible fit needs no note
    let c = choose(&fits[1..2], Format::Blender, None).unwrap();
    assert_eq!((c.index, c.note.as_str()), (0, ""));
}

#[test]
fn a_model_the_format_lacks_is_refused_by_the_writer() {
    let e = write(Format::PbrtV4, &[mat("a", ct(ModelKind::Beckmann, 0.2))]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "pbrt-v4 has no beckmann equivalent (it takes ggx)"
    );
    let mut p = ct(ModelKind::Ggx, 0.2);
    p.sigma = Some(f64::NAN);
    assert!(matches!(
        write(Format::Gltf, &[mat("a", p)]),
        Err(ExportError::BadParameter { param: "sigma", .. })
    ));
}

#[test]
fn xml_escapes_every_special_character() {
    assert_eq!(
        mitsuba::xml_escape("a<b>&\"c'\n"),
        "a&lt;b&gt;&amp;&quot;c&apos; "
    );
    let text = write(
        Format::Mitsuba3,
        &[mat("x\"><bsdf", ct(ModelKind::Ggx, 0.2))],
    )
    .unwrap();
    assert!(text.contains("id=\"x&quot;&gt;&lt;bsdf\""), "{text}");
    assert!(!text.contains("x\"><bsdf"));
}

#[test]
fn mitsuba_carries_the_documented_values() {
    let mut m = mat("plastic", ct(ModelKind::Beckmann, 0.25));
    m.note = "a -- note".into();
    let text = write(Format::Mitsuba3, &[m]).unwrap();
    for want in [
        "<bsdf type=\"blendbsdf\" id=\"plastic\">",
        "<float name=\"weight\" value=\"0.5\"/>",
        "<rgb name=\"color\" value=\"0.2, 0.4, 0.6\"/>",
        "<string name=\"distribution\" value=\"beckmann\"/>",
        "<float name=\"alpha\" value=\"0.25\"/>",
        "<float name=\"eta\" value=\"1.5\"/>",
        "<float name=\"k\" value=\"0\"/>",
        "<rgb name=\"color\" value=\"0.8, 1, 1.2\"/>",
        "<boolean name=\"unbounded\" value=\"true\"/>",
    ] {
        assert!(text.contains(want), "{want} missing from\n{text}");
    }
    // no `--` inside a comment
    for c in text.split("<!--").skip(1) {
        let body = c.split("-->").next().unwrap();
        assert!(!body.contains("--"), "{body}");
    }
    let cond = ct(ModelKind::Ggx, 0.1).with_fresnel(crate::brdf::FresnelTerm::Conductor {
        eta: [0.2, 0.9, 1.1],
        kappa: [3.0, 2.5, 2.0],
    });
    let text = write(Format::Mitsuba3, &[mat("gold", cond)]).unwrap();
    assert!(
        text.contains("<rgb name=\"eta\" value=\"0.2, 0.9, 1.1\"/>"),
        "{text}"
    );
    assert!(
        text.contains("<rgb name=\"k\" value=\"3, 2.5, 2\"/>"),
        "{text}"
    );
}

#[test]
fn pbrt_keeps_a_grey_rho_s_below_one_in_the_amount() {
    let m = mat("a\"b\\c", ct(ModelKind::Ggx, 0.2));
    let spec = Spec::of(Format::PbrtV4, &m).unwrap();
    let (amount, diffuse, grey) = pbrt::split(&spec);
    assert!(grey);
    assert!((amount - 0.5).abs() < 1e-15, "mean of 0.4, 0.5, 0.6");
    // (1 − amount)·diffuse = ρ: the diffuse term is kept
    for (d, r) in diffuse.iter().zip(m.params.rho) {
        assert!(((1.0 - amount) * d - r).abs() < 1e-15);
    }
    let text = write(Format::PbrtV4, &[m]).unwrap();
    assert!(text.contains("MakeNamedMaterial \"a\\\"b\\\\c\""), "{text}");
    assert!(text.contains("\"bool remaproughness\" [ false ]"), "{text}");
    assert!(text.contains("\"float roughness\" [ 0.2 ]"), "{text}");
    // ρs = 2: no amount carries it; ½ and 2ρ
    let mut p = ct(ModelKind::Ggx, 0.2);
    p.ks = Some([2.0; 3]);
    let m = mat("b", p);
    let (amount, diffuse, grey) = pbrt::split(&Spec::of(Format::PbrtV4, &m).unwrap());
    assert!(!grey);
    assert_eq!(amount, 0.5);
    assert_eq!(diffuse, [0.2, 0.4, 0.6]);
}

#[test]
fn blender_and_gltf_take_the_square_root_of_alpha() {
    let m = mat("m", ct(ModelKind::Ggx, 0.09));
    let spec = Spec::of(Format::Blender, &m).unwrap();
    assert!((spec.roughness() - 0.3).abs() < 1e-15);
    let text = write(Format::Blender, std::slice::from_ref(&m)).unwrap();
    assert!(
        text.contains("facetfit_material(\"m\", (0.1, 0.2, 0.3), 0, 0.3, 1.5, (0.4, 0.5, 0.6))"),
        "{text}"
    );
    let doc: serde_json::Value = serde_json::from_str(&write(Format::Gltf, &[m]).unwrap()).unwrap();
    let pbr = &doc["materials"][0]["pbrMetallicRoughness"];
    assert!((pbr["roughnessFactor"].as_f64().unwrap() - 0.3).abs() < 1e-15);
    assert_eq!(doc["asset"]["version"], "2.0");
}

#[test]
fn python_strings_are_json_strings() {
    assert_eq!(blender::py_string("a\"b\\c\nd"), "\"a\\\"b\\\\c\\nd\"");
}

#[test]
fn conductor_f0_is_the_fresnel_term_at_normal_incidence() {
    let f = Fresnel::Conductor {
        eta: [0.2, 0.9, 1.5],
        kappa: [3.0, 2.5, 0.0],
    };
    let (eta, kappa) = ([0.2, 0.9, 1.5], [3.0, 2.5, 0.0]);
    for (c, f0) in f.f0().iter().enumerate() {
        let want = fresnel_conductor(1.0, eta[c], kappa[c]);
        assert!((f0 - want).abs() <= 1e-14, "{c}: {f0} vs {want}");
    }
}

/// Mitsuba's roughconductor uses the conductor Fresnel; at κ = 0 ours equals the dielectric's,
/// so `eta = ni, k = 0` gives the dielectric fit's F.
#[test]
fn conductor_fresnel_at_zero_kappa_is_the_dielectric() {
    for c in [0.05, 0.3, 0.7, 1.0] {
        for n in [1.1, 1.5, 2.4] {
            assert_eq!(
                fresnel_conductor(c, n, 0.0).to_bits(),
                crate::brdf::fresnel_dielectric(c, n).to_bits()
            );
        }
    }
}
