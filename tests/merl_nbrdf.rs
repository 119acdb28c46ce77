//! NBRDF networks: the README's check value, and malformed network files refused by name.
//! The check value reads `data/nbrdf/` of this crate (the networks ship with the repository).

mod merl_common;

use merl_common::nbrdf;

use facetfit::merl::{Nbrdf, NbrdfError};

#[test]
fn blue_acrylic_gives_the_readme_check_value() {
    let path = nbrdf("blue-acrylic.json");
    let net = Nbrdf::from_file(&path).unwrap();
    assert_eq!(net.material(), "blue-acrylic");
    let d = 22.5f64.to_radians();
    let v = net.eval_half_diff(d, d, std::f64::consts::PI);
    let check = [0.003608, 0.011463, 0.034224];
    for c in 0..3 {
        // The README gives six decimals: agree to half a unit in the last one.
        assert!(
            (v[c] - check[c]).abs() <= 0.5e-6,
            "channel {c}: {} vs {}",
            v[c],
            check[c]
        );
    }
}

/// A network of the right shape with every weight and bias `w`.
fn net_json(hidden: usize, out: usize, w: &str) -> String {
    let layer = |o: usize, i: usize| {
        let row = vec![w; i].join(",");
        let rows = vec![format!("[{row}]"); o].join(",");
        format!(
            "{{\"weights\":[{rows}],\"bias\":[{}]}}",
            vec![w; o].join(",")
        )
    };
    format!(
        "{{\"material\":\"t\",\"layers\":[{},{},{}]}}",
        layer(hidden, 6),
        layer(hidden, hidden),
        layer(out, hidden)
    )
}

#[test]
fn a_constant_network_evaluates_by_hand() {
    // All weights and biases 0.01, 4 hidden units: y1 = 0.01·Σx + 0.01 with
    // x = (sin θh, 0, cos θh, sin θd cos φd, sin θd sin φd, cos θd) at θh = θd = φd = 0:
    // Σx = 2, y1 = 0.03; y2 = 0.01·4·0.03 + 0.01 = 0.0112; out = 0.01·4·0.0112 + 0.01.
    let net = Nbrdf::from_json(&net_json(4, 3, "0.01")).unwrap();
    let v = net.eval_half_diff(0.0, 0.0, 0.0);
    let want = (0.01f64 * 4.0 * 0.0112 + 0.01).exp() - 1.0;
    for x in v {
        assert!((x - want).abs() < 1e-15, "{x} vs {want}");
    }
}

#[test]
fn malformed_networks_are_refused() {
    assert!(matches!(Nbrdf::from_json("{"), Err(NbrdfError::Json(_))));
    assert!(matches!(
        Nbrdf::from_json("[1,2]"),
        Err(NbrdfError::Json(_))
    ));
    let e = Nbrdf::from_json(&net_json(4, 2, "0.1")).unwrap_err();
    assert!(e.to_string().contains("expected 3 (RGB)"), "{e}");
    let bad = net_json(4, 3, "0.1").replacen("[0.1,0.1,0.1,0.1,0.1,0.1]", "[0.1,0.1]", 1);
    let e = Nbrdf::from_json(&bad).unwrap_err();
    assert!(e.to_string().contains("has 2 columns"), "{e}");
    let e = Nbrdf::from_json(r#"{"layers":[{"weights":[[1,1,1,1,1,1]],"bias":[]}]}"#).unwrap_err();
    assert!(matches!(e, NbrdfError::Shape(_)), "{e}");
    let e = Nbrdf::from_json(&net_json(4, 3, "1e999")).unwrap_err();
    assert!(
        matches!(e, NbrdfError::Json(_) | NbrdfError::NonFinite { .. }),
        "{e}"
    );
}
