//! Stress and property tests: every model evaluated over a dense grid spanning the whole
//! domain (γ from 1.5 + 1e-9 to 1e7, σ from 0.005 to 1, ni from 1 to 3, Löw's A, B, C at their
//! bounds, anisotropic roughness) and directions up to 89.99°, plus proptest properties on
//! random inputs: no NaN or Inf anywhere, f ≥ 0, Λ ≥ 0, G1 ∈ [0, 1], unit finite samples.

use facetfit::brdf::{
    CookTorrance, Distribution, FresnelTerm, Low, Model, ModelKind, ModelParams, Smith, Std, Terms,
    Vec3,
};
use proptest::prelude::*;
use rand::SeedableRng;

const GAMMAS: [f64; 14] = [
    1.5 + 1e-9,
    1.5 + 1e-6,
    1.5001,
    1.51,
    1.55,
    1.6,
    2.0,
    3.0,
    10.0,
    50.0,
    1e3,
    1e5,
    1e6,
    1e7,
];
const SIGMAS: [f64; 6] = [0.005, 0.01, 0.05, 0.2, 0.5, 1.0];
const NIS: [f64; 5] = [1.0, 1.0001, 1.5, 2.2, 3.0];

fn directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for t in [0.0, 1e-6, 10.0, 45.0, 80.0, 89.0, 89.9, 89.99] {
        for p in [0.0, 90.0, 180.0, 235.0] {
            v.push(Vec3::from_spherical_deg(t, p));
        }
    }
    v
}

fn check_terms(t: &Terms, what: &dyn Fn() -> String) {
    for (k, x) in [
        ("D", t.d),
        ("Λi", t.lambda_i),
        ("Λo", t.lambda_o),
        ("S", t.s),
    ] {
        if let Some(x) = x {
            assert!(x.is_finite() && x >= 0.0, "{k} = {x} at {}", what());
        }
    }
    for (k, x) in [
        ("G1i", t.g1_i),
        ("G1o", t.g1_o),
        ("G", Some(t.g)),
        ("F", Some(t.f_fresnel[0])),
        ("F", Some(t.f_fresnel[1])),
        ("F", Some(t.f_fresnel[2])),
    ] {
        if let Some(x) = x {
            assert!((0.0..=1.0).contains(&x), "{k} = {x} at {}", what());
        }
    }
    for x in t.f {
        assert!(x.is_finite() && x >= 0.0, "f = {x} at {}", what());
    }
}

fn sweep(model: &Model, dirs: &[Vec3]) -> usize {
    let mut n = 0;
    for &i in dirs {
        for &o in dirs {
            let t = model
                .eval_terms(i, o)
                .unwrap_or_else(|| panic!("directions above the horizon: {i:?} {o:?}"));
            check_terms(&t, &|| format!("{model:?} i={i:?} o={o:?}"));
            let f = model.eval(i, o);
            assert_eq!(f, t.f, "eval and eval_terms agree");
            n += 1;
        }
    }
    n
}

#[test]
fn stress_grid_over_the_whole_domain() {
    let dirs = directions();
    let mut n = 0;
    let ct = |kind, sigma, gamma, ni| {
        ModelParams::cook_torrance(kind, [0.0, 0.5, 1.0], [0.0, 1.0, 3.0], ni, sigma, gamma)
    };
    for &sigma in &SIGMAS {
        for &ni in &NIS {
            for &g in &GAMMAS {
                let m = ct(ModelKind::Std, sigma, Some(g), ni).to_model().unwrap();
                n += sweep(&m, &dirs);
            }
            for (kind, g) in [
                (ModelKind::Ggx, None),
                (ModelKind::Beckmann, None),
                (ModelKind::Std, None),
            ] {
                let m = ct(kind, sigma, g, ni).to_model().unwrap();
                n += sweep(&m, &dirs);
            }
        }
    }
    // Anisotropic distributions at the domain corners, both Smith forms.
    for &g in &GAMMAS {
        for (sx, sy) in [(0.005, 1.0), (1.0, 0.005)] {
            for smith in [Smith::Separable, Smith::HeightCorrelated] {
                let m = Model::CookTorrance(CookTorrance {
                    rho: [1.0; 3],
                    ks: [3.0; 3],
                    fresnel: FresnelTerm::Dielectric { ni: 3.0 },
                    dist: Distribution::Std(Std::new(sx, sy, g).unwrap()),
                    smith,
                });
                n += sweep(&m, &dirs);
            }
        }
    }
    for a in [0.0, 100.0] {
        for b in [0.0, 1.0, 1e3, 1e5] {
            for c in [0.0, 0.5, 2.0] {
                for &ni in &NIS {
                    let m = Model::Low(Low {
                        rho: [1.0; 3],
                        a: [a; 3],
                        fresnel: FresnelTerm::Dielectric { ni },
                        b,
                        c,
                    });
                    n += sweep(&m, &dirs);
                }
            }
        }
    }
    eprintln!("stress grid: {n} evaluations, all finite, f ≥ 0, G1, G, F ∈ [0, 1]");
}

fn unit_dir() -> impl Strategy<Value = Vec3> {
    (0.0..89.99f64, -360.0..360.0f64).prop_map(|(t, p)| Vec3::from_spherical_deg(t, p))
}

fn rgb(hi: f64) -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(0.0..=hi)
}

fn params() -> impl Strategy<Value = ModelParams> {
    let ct = (
        prop_oneof![
            Just(ModelKind::Std),
            Just(ModelKind::Ggx),
            Just(ModelKind::Beckmann)
        ],
        rgb(1.0),
        rgb(3.0),
        1.0..=3.0f64,
        0.005..=1.0f64,
        // ln(γ − 1.5) uniform: γ from 1.5 + 1e-9 to 1.5 + 1e7
        -20.7..16.1f64,
        any::<bool>(),
    )
        .prop_map(|(kind, rho, ks, ni, sigma, lg, beck)| {
            ModelParams::cook_torrance(
                kind,
                rho,
                ks,
                ni,
                sigma,
                match kind {
                    ModelKind::Std if !beck => Some(1.5 + lg.exp()),
                    _ => None,
                },
            )
        });
    let low = (
        rgb(1.0),
        rgb(100.0),
        1.0..=3.0f64,
        0.0..=1e5f64,
        0.0..=2.0f64,
    )
        .prop_map(|(rho, a, ni, b, c)| ModelParams::low(rho, a, ni, b, c));
    prop_oneof![3 => ct, 1 => low]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn models_are_finite_and_bounded(p in params(), i in unit_dir(), o in unit_dir()) {
        let m = p.to_model().unwrap();
        let t = m.eval_terms(i, o).unwrap();
        check_terms(&t, &|| format!("{p:?} {i:?} {o:?}"));
        let back = m.eval(o, i);
        for (b, f) in back.iter().zip(t.f) {
            prop_assert!((b - f).abs() <= 1e-13 * f.abs().max(1e-300));
        }
    }

    #[test]
    fn distributions_are_finite_and_bounded(
        sx in 0.005..=1.0f64,
        sy in 0.005..=1.0f64,
        lg in -20.7..16.1f64,
        v in unit_dir(),
        m in unit_dir(),
        seed in any::<u64>(),
    ) {
        let d = Distribution::Std(Std::new(sx, sy, 1.5 + lg.exp()).unwrap());
        let l = d.lambda(v);
        prop_assert!(l.is_finite() && l >= 0.0, "Λ = {}", l);
        let g1 = d.g1(v, m);
        prop_assert!((0.0..=1.0).contains(&g1));
        prop_assert!(d.d(m).is_finite() && d.d(m) >= 0.0);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let s = d.sample_visible(v, &mut rng);
        prop_assert!(s.is_finite() && (s.length() - 1.0).abs() < 1e-12 && s.z >= 0.0);
        prop_assert!(d.pdf_visible(v, s).is_finite());
        let s = d.sample_ndf((seed % 1000) as f64 / 1000.0, ((seed >> 20) % 1000) as f64 / 1000.0);
        prop_assert!(s.is_finite() && s.z >= 0.0);
        prop_assert!(d.pdf_ndf(s).is_finite());
    }
}
