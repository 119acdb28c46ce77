//! Round trip: a file written from a model into a tempdir and read back reproduces the model at
//! every cell centre (computed here from the formulas of docs/merl-format.md §2, not by the
//! library) to 1e-12 after scaling; its invalid cells are exactly the below-horizon cells
//! counted here independently. Plus the writer's noise and drop options, and determinism.

use std::f64::consts::FRAC_PI_2;

use facetfit::merl::*;

const N: usize = 1_458_000;

/// A Lambertian plus a Blinn–Phong-like lobe with a different colour per channel: smooth,
/// strongly varying with θh, and nothing like a constant.
fn model(i: Vec3, o: Vec3) -> [f64; 3] {
    let h = Vec3::new(i.x + o.x, i.y + o.y, i.z + o.z);
    let hz = h.z / h.length();
    let lobe = hz.powi(60) * (1.0 + 0.3 * i.x * o.x);
    [
        0.2 / std::f64::consts::PI + 3.0 * lobe,
        0.05 + 1.5 * lobe,
        0.01 + 0.5 * lobe * i.z,
    ]
}

/// The bin centre of cell (a, b, c) as directions (φh = 0), written out from
/// docs/merl-format.md §2: θh = ((a+½)/90)²·90°, θd = (b+½)°, φd = (c+½)°;
/// i = Ry(θh)·d, o = 2 cosθd·h − i.
fn centre(a: usize, b: usize, c: usize) -> (Vec3, Vec3) {
    let th = ((a as f64 + 0.5) / 90.0).powi(2) * FRAC_PI_2;
    let td = (b as f64 + 0.5).to_radians();
    let pd = (c as f64 + 0.5).to_radians();
    let (sh, ch) = (th.sin(), th.cos());
    let (sd, cd) = (td.sin(), td.cos());
    let i = Vec3::new(
        ch * sd * pd.cos() + sh * cd,
        sd * pd.sin(),
        -sh * sd * pd.cos() + ch * cd,
    );
    let o = Vec3::new(2.0 * cd * sh - i.x, -i.y, 2.0 * cd * ch - i.z);
    (i, o)
}

#[test]
fn written_file_reads_back_as_the_model_at_every_cell_centre() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lobe.binary");
    let written = Merl::from_fn(model, &SynthOptions::default()).unwrap();
    written.write_file(&path).unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().len(), 34_992_012);
    let m = Merl::from_file(&path).unwrap();
    assert_eq!(m.sha256_hex(), written.sha256_hex());

    let mut below = 0usize;
    let mut worst = 0.0f64;
    for a in 0..90 {
        for b in 0..90 {
            for c in 0..180 {
                let cell = c + 180 * b + 180 * 90 * a;
                let (i, o) = centre(a, b, c);
                // Closed forms with φh = 0: i.z = cosθh cosθd − sinθh sinθd cosφd and
                // o.z = cosθh cosθd + sinθh sinθd cosφd.
                if i.z <= 0.0 || o.z <= 0.0 {
                    below += 1;
                    assert_eq!(m.cell_value(cell), None, "cell {cell} below the horizon");
                    assert_eq!(m.cell_raw(cell), Some([-1.0; 3]));
                    continue;
                }
                let got = m
                    .cell_value(cell)
                    .unwrap_or_else(|| panic!("cell {cell} invalid"));
                let want = model(i, o);
                for ch in 0..3 {
                    let rel = (got[ch] - want[ch]).abs() / want[ch];
                    worst = worst.max(rel);
                    assert!(
                        rel <= 1e-12,
                        "cell {cell} channel {ch}: {} vs {}",
                        got[ch],
                        want[ch]
                    );
                }
                // The nearest-cell lookup at the centre directions finds the same value.
                if i.z > 1e-9 && o.z > 1e-9 {
                    assert_eq!(m.lookup(i, o), Some(got), "cell {cell}");
                }
            }
        }
    }
    eprintln!("worst relative error {worst:.2e}, {below} cells below the horizon");
    assert_eq!(m.stats().invalid_cells, below);
    // docs/merl-format.md §1.6's geometric count for bin centres: 1,096,216 valid.
    assert_eq!(m.stats().valid_cells, 1_096_216);
}

#[test]
fn the_writer_is_deterministic_for_any_thread_count() {
    let opts = SynthOptions {
        noise: 0.05,
        drop: 0.02,
        seed: 7,
    };
    let a = Merl::from_fn(model, &opts).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = pool.install(|| Merl::from_fn(model, &opts).unwrap());
    assert_eq!(a.sha256_hex(), b.sha256_hex());
    let c = Merl::from_fn(model, &SynthOptions { seed: 8, ..opts }).unwrap();
    assert_ne!(a.sha256_hex(), c.sha256_hex());
}

#[test]
fn noise_is_log_normal_with_unit_mean_and_drop_removes_the_asked_fraction() {
    let noise = 0.05;
    let drop = 0.1;
    let clean = Merl::from_fn(model, &SynthOptions::default()).unwrap();
    let noisy = Merl::from_fn(
        model,
        &SynthOptions {
            noise,
            drop,
            seed: 42,
        },
    )
    .unwrap();
    let mut dropped = 0usize;
    let mut valid = 0usize;
    let (mut s1, mut s2, mut sr) = (0.0, 0.0, 0.0);
    let mut n = 0.0;
    for cell in 0..N {
        let Some(c) = clean.cell_value(cell) else {
            assert_eq!(noisy.cell_value(cell), None);
            continue;
        };
        valid += 1;
        let Some(v) = noisy.cell_value(cell) else {
            dropped += 1;
            assert_eq!(noisy.cell_raw(cell), Some([-1.0; 3]));
            continue;
        };
        for ch in 0..3 {
            assert!(v[ch] >= 0.0);
            let r = v[ch] / c[ch];
            let l = r.ln();
            s1 += l;
            s2 += l * l;
            sr += r;
            n += 1.0;
        }
    }
    let frac = dropped as f64 / valid as f64;
    // Binomial: σ = sqrt(0.1·0.9/1.1e6) ≈ 2.9e-4; allow 6σ.
    assert!((frac - drop).abs() < 2e-3, "dropped fraction {frac}");
    let mean_log = s1 / n;
    let sd_log = (s2 / n - mean_log * mean_log).sqrt();
    // log factor ~ N(−σ²/2, σ²): mean −0.00125, sd 0.05; standard errors ~3e-5.
    assert!(
        (mean_log + noise * noise / 2.0).abs() < 3e-4,
        "mean log {mean_log}"
    );
    assert!((sd_log - noise).abs() < 3e-4, "sd log {sd_log}");
    assert!((sr / n - 1.0).abs() < 3e-4, "mean factor {}", sr / n);
}

#[test]
fn bad_models_and_options_are_refused() {
    let e = Merl::from_fn(|_, _| [0.1, f64::NAN, 0.1], &SynthOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("the model returned NaN for the green channel"),
        "{e}"
    );
    let e = Merl::from_fn(|_, _| [-0.1, 0.1, 0.1], &SynthOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("returned -0.1 for the red channel"),
        "{e}"
    );
    let e = Merl::from_fn(
        model,
        &SynthOptions {
            drop: 1.0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("drop must be in [0, 1)"), "{e}");
    let e = Merl::from_fn(
        model,
        &SynthOptions {
            noise: -1.0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("noise must be"), "{e}");
}

/// The four models of the model core, through a file and back.
#[test]
fn every_model_of_the_core_round_trips_through_a_file() {
    use facetfit::brdf::{ModelKind, ModelParams};
    let ct = |model, gamma| {
        ModelParams::cook_torrance(model, [0.3, 0.1, 0.05], [1.0, 0.8, 0.5], 1.5, 0.1, gamma)
    };
    let low = ModelParams::low([0.2, 0.1, 0.05], [20.0, 15.0, 10.0], 1.5, 400.0, 0.8);
    let dir = tempfile::tempdir().unwrap();
    for p in [
        ct(ModelKind::Std, Some(3.0)),
        ct(ModelKind::Ggx, None),
        ct(ModelKind::Beckmann, None),
        low,
    ] {
        let model = p.to_model().unwrap();
        let path = dir.path().join(format!("{}.binary", p.model));
        Merl::from_fn(|i, o| model.eval(i, o), &SynthOptions::default())
            .unwrap()
            .write_file(&path)
            .unwrap();
        let m = Merl::from_file(&path).unwrap();
        let mut below = 0;
        let mut worst = 0.0f64;
        for a in 0..90 {
            for b in 0..90 {
                for c in 0..180 {
                    let cell = c + 180 * b + 180 * 90 * a;
                    let (i, o) = centre(a, b, c);
                    if i.z <= 0.0 || o.z <= 0.0 {
                        below += 1;
                        assert_eq!(m.cell_value(cell), None);
                        continue;
                    }
                    let got = m.cell_value(cell).unwrap();
                    let want = model.eval(i, o);
                    for ch in 0..3 {
                        let rel = (got[ch] - want[ch]).abs() / want[ch];
                        worst = worst.max(rel);
                        assert!(rel <= 1e-12, "{} cell {cell}: {got:?} vs {want:?}", p.model);
                    }
                }
            }
        }
        eprintln!("{}: worst relative error {worst:.2e}", p.model);
        assert_eq!(m.stats().invalid_cells, below);
    }
}
