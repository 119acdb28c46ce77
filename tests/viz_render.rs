//! The sphere renderer against independently computed values: the white furnace (albedos by
//! quadrature), a MERL table written from a model against the model, the three estimators
//! against each other, the encodings, the bounds, determinism over thread counts, and
//! `facetfit render` end to end.
//!
//! Noise bounds: pixels have independent random streams, so an image mean over N pixels has
//! standard error σ/√N with σ estimated from the same pixels; where the pixels' expected values
//! differ, σ is estimated from two renders with different seeds (var = mean (A − B)²/2), in
//! which the expected values cancel. Bounds are 4.5 standard errors (a false failure about
//! once in 10⁵ runs per check) plus, where stated, an allowance for a deterministic error.

use facetfit::brdf::{ModelKind, ModelParams, Smith, Vec3};
use facetfit::merl::{Merl, SynthOptions};
use facetfit::viz::VizError;
use facetfit::viz::difference::{BAR_PANEL, difference_png};
use facetfit::viz::image::{Image, encode_exr, encode_png};
use facetfit::viz::render::{
    BACKGROUND, EnvLight, Environment, RenderSettings, Strategy, TONE_MAP, image_to_world,
    render_measured, render_measured_in, render_model, render_model_in, render_model_with,
};
use std::f64::consts::PI;
use std::sync::OnceLock;

const K: f64 = 4.5;

fn settings(size: u32, spp: u32, seed: u64, strategy: Strategy) -> RenderSettings {
    RenderSettings {
        size,
        spp,
        env: Environment::Sky,
        seed,
        strategy,
    }
}

/// The pixels whose whole footprint lies on the sphere within radius `r_max`.
fn covered(size: u32, r_max: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for y in 0..size {
        for x in 0..size {
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            let inside = corners.iter().all(|(dx, dy)| {
                let (wx, wy) = image_to_world(f64::from(x) + dx, f64::from(y) + dy, size);
                wx * wx + wy * wy < r_max * r_max
            });
            if inside {
                out.push((x, y));
            }
        }
    }
    out
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

fn ggx_params() -> ModelParams {
    ModelParams::cook_torrance(ModelKind::Ggx, [0.15, 0.2, 0.3], [0.8; 3], 1.5, 0.3, None)
}

/// A MERL table written from [`ggx_params`] (built once per test binary).
fn ggx_merl() -> &'static Merl {
    static M: OnceLock<Merl> = OnceLock::new();
    M.get_or_init(|| {
        let m = ggx_params().to_model().expect("valid");
        Merl::from_fn(|i, o| m.eval(i, o), &SynthOptions::default()).expect("writes")
    })
}

/// The directional albedo ∫ f(i, o) i_z dω_i of an isotropic model at view cosine μ, by a
/// midpoint rule in (cos θ_i, φ) (φ over [0, π], doubled: the view lies in the xz-plane).
fn albedo(p: &ModelParams, mu: f64) -> f64 {
    let m = p.to_model().expect("valid");
    let o = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
    let (nt, np) = (300, 150);
    let mut s = 0.0;
    for a in 0..nt {
        let ct = (a as f64 + 0.5) / nt as f64;
        let st = (1.0 - ct * ct).sqrt();
        for b in 0..np {
            let ph = (b as f64 + 0.5) * PI / np as f64;
            let i = Vec3::new(st * ph.cos(), st * ph.sin(), ct);
            s += m.eval(i, o)[1] * ct;
        }
    }
    2.0 * s * (1.0 / nt as f64) * (PI / np as f64)
}

#[test]
fn a_lambertian_sphere_in_the_white_furnace_renders_its_albedo() {
    let rho = [0.5, 0.4, 0.3];
    let p = ModelParams::cook_torrance(ModelKind::Ggx, rho, [0.0; 3], 1.5, 0.3, None);
    let env = EnvLight::uniform(1.0);
    let px = covered(32, 1.0);
    assert!(px.len() > 400);
    // BRDF sampling of a Lambertian surface is exact: f·cos/pdf = ρ for every sample.
    let img = render_model_in(&p, &settings(32, 16, 1, Strategy::Bsdf), &env).expect("renders");
    for &(x, y) in &px {
        let v = img.get(x, y);
        for c in 0..3 {
            assert!((f64::from(v[c]) - rho[c]).abs() < 1e-6, "({x}, {y}): {v:?}");
        }
    }
    // a table written from the same Lambertian, cosine-sampled: exact as well
    let merl = Merl::from_fn(|_, _| rho.map(|r| r / PI), &SynthOptions::default()).expect("writes");
    let img =
        render_measured_in(&merl, &settings(32, 16, 1, Strategy::Bsdf), &env).expect("renders");
    for &(x, y) in &px {
        let v = img.get(x, y);
        for c in 0..3 {
            assert!(
                (f64::from(v[c]) - rho[c]).abs() < 1e-6,
                "table ({x}, {y}): {v:?}"
            );
        }
    }
    // light sampling and MIS are noisy but unbiased: the mean residual within its bound
    for strategy in [Strategy::Light, Strategy::Mis] {
        let img = render_model_in(&p, &settings(32, 32, 2, strategy), &env).expect("renders");
        for (c, rho_c) in rho.iter().enumerate() {
            let r: Vec<f64> = px
                .iter()
                .map(|&(x, y)| f64::from(img.get(x, y)[c]) - rho_c)
                .collect();
            let (m, sd) = mean_sd(&r);
            // plus the f32 rounding of ρ, should the residuals come out constant
            let bound = K * sd / (r.len() as f64).sqrt() + 1e-6;
            assert!(m.abs() < bound, "{strategy:?} channel {c}: {m} vs ±{bound}");
        }
    }
}

#[test]
fn a_specular_sphere_in_the_white_furnace_renders_its_quadrature_albedo() {
    // A GGX conductor without a diffuse term: its albedo < 1 (masking and F < 1) varies over
    // the sphere; each pixel's expectation is the albedo averaged over its footprint.
    let p = ModelParams::cook_torrance(ModelKind::Ggx, [0.0; 3], [1.0; 3], 1.5, 0.4, None)
        .with_fresnel(facetfit::brdf::FresnelTerm::Conductor {
            eta: [0.2; 3],
            kappa: [4.0; 3],
        });
    let size = 32;
    let px = covered(size, 0.9);
    // albedo(μ) tabulated on μ ∈ [0.40, 1] (the pixels' μ > 0.43), linear interpolation:
    // its error, h²/8·|A''| with h = 0.005, is below 1e-5 here.
    let (lo, n) = (0.40, 121);
    let h = (1.0 - lo) / (n - 1) as f64;
    let table: Vec<f64> = (0..n).map(|k| albedo(&p, lo + k as f64 * h)).collect();
    let at = |mu: f64| {
        let t = ((mu - lo) / h).clamp(0.0, (n - 1) as f64 - 1e-9);
        let k = t.floor() as usize;
        table[k] + (t - k as f64) * (table[k + 1] - table[k])
    };
    let expected = |x: u32, y: u32| {
        let g = 4;
        let mut s = 0.0;
        for a in 0..g {
            for b in 0..g {
                let (wx, wy) = image_to_world(
                    f64::from(x) + (a as f64 + 0.5) / g as f64,
                    f64::from(y) + (b as f64 + 0.5) / g as f64,
                    size,
                );
                s += at((1.0 - wx * wx - wy * wy).sqrt());
            }
        }
        s / (g * g) as f64
    };
    let env = EnvLight::uniform(1.0);
    for strategy in [Strategy::Bsdf, Strategy::Mis] {
        let img = render_model_in(&p, &settings(size, 64, 3, strategy), &env).expect("renders");
        let r: Vec<f64> = px
            .iter()
            .map(|&(x, y)| f64::from(img.get(x, y)[1]) - expected(x, y))
            .collect();
        let (m, sd) = mean_sd(&r);
        // allowance: the 4×4 footprint rule's error (< 1e-4 of a smooth albedo ≈ 0.9)
        let bound = K * sd / (r.len() as f64).sqrt() + 1e-4;
        assert!(
            m.abs() < bound,
            "{strategy:?}: mean residual {m} vs ±{bound}"
        );
        assert!(table.iter().all(|&a| a > 0.5 && a < 1.0), "{table:?}");
    }
}

/// Per-pixel noise variance of a render setting, from two seeds, and the pair's mean image.
fn noise(render: &dyn Fn(u64) -> Image) -> (Vec<f64>, f64) {
    noise_of(&two_seeds(render))
}

/// [`noise`] of a pair of renders.
fn noise_of((a, b): &(Image, Image)) -> (Vec<f64>, f64) {
    let mut means = Vec::with_capacity(a.pixels.len());
    let mut var = 0.0;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let (ya, yb) = (f64::from(pa[1]), f64::from(pb[1]));
        means.push(0.5 * (ya + yb));
        var += 0.5 * (ya - yb) * (ya - yb);
    }
    let var = var / a.pixels.len() as f64;
    (means, var)
}

#[test]
fn a_merl_table_written_from_a_model_renders_like_the_model() {
    // σ = 0.3: the nearest-cell lookup's binning (θh bins of ≤ 2°, θd and φd bins of 1°) is
    // small against the lobe's width, so the two renders differ by less than 2 % of the image
    // mean (3 % of a block's) beyond the noise: the allowance. Measured: image means 0.3 %
    // apart, blocks under 1.5 %, within their noise.
    let merl = ggx_merl();
    let p = ggx_params();
    let s = |seed| settings(48, 64, seed, Strategy::Mis);
    let ra = two_seeds(&|seed| render_measured(merl, &s(seed)).expect("renders"));
    let rb = two_seeds(&|seed| render_model(&p, &s(seed)).expect("renders"));
    let ((mm, vm), (ma, va)) = (noise_of(&ra), noise_of(&rb));
    let n = mm.len() as f64;
    let (a, b) = (mm.iter().sum::<f64>() / n, ma.iter().sum::<f64>() / n);
    let se = ((vm + va) / (2.0 * n)).sqrt();
    eprintln!("measured {a:.5} model {b:.5} se {se:.2e}");
    assert!((a - b).abs() < K * se + 0.02 * b, "{a} vs {b} (se {se})");
    // and region by region: 12×12-pixel blocks, each block's noise from its own pixels
    let mut checked = 0;
    for by in 0..4 {
        for bx in 0..4 {
            let idx: Vec<usize> = (0..12 * 12)
                .map(|k| (by * 12 + k / 12) * 48 + bx * 12 + k % 12)
                .filter(|&i| ra.0.pixels[i] != [BACKGROUND; 3])
                .collect();
            if idx.len() < 40 {
                continue;
            }
            let stats = |pair: &(Image, Image)| {
                let (mut m, mut v) = (0.0, 0.0);
                for &i in &idx {
                    let (x, y) = (
                        f64::from(pair.0.pixels[i][1]),
                        f64::from(pair.1.pixels[i][1]),
                    );
                    m += 0.5 * (x + y);
                    v += 0.5 * (x - y) * (x - y);
                }
                let n = idx.len() as f64;
                (m / n, v / n / (2.0 * n))
            };
            let ((ma, sa), (mb, sb)) = (stats(&ra), stats(&rb));
            let se = (sa + sb).sqrt();
            eprintln!(
                "block ({bx}, {by}): {:+.4} relative, se {:.4}",
                ma / mb - 1.0,
                se / mb
            );
            assert!(
                (ma - mb).abs() < K * se + 0.03 * mb,
                "block ({bx}, {by}): {ma} vs {mb} (se {se})"
            );
            checked += 1;
        }
    }
    assert!(checked >= 12, "{checked} blocks");
}

fn two_seeds(render: &dyn Fn(u64) -> Image) -> (Image, Image) {
    (render(11), render(12))
}

/// The three estimators agree on the image mean, and MIS is not noisier than the worse one.
fn strategies_agree(render: &dyn Fn(Strategy, u64) -> Image, what: &str) {
    let mut rows = Vec::new();
    for st in [Strategy::Bsdf, Strategy::Light, Strategy::Mis] {
        let (m, v) = noise(&|seed| render(st, seed));
        let n = m.len() as f64;
        rows.push((st, m.iter().sum::<f64>() / n, v, v / (2.0 * n)));
    }
    for (st, m, v, se2) in &rows {
        eprintln!(
            "{what} {st:?}: mean {m:.5} var {v:.3e} se {:.2e}",
            se2.sqrt()
        );
    }
    for a in 0..3 {
        for b in a + 1..3 {
            let (d, se) = (rows[a].1 - rows[b].1, (rows[a].3 + rows[b].3).sqrt());
            assert!(
                d.abs() < K * se,
                "{what}: {:?} {} vs {:?} {} (se {se})",
                rows[a].0,
                rows[a].1,
                rows[b].0,
                rows[b].1
            );
        }
    }
    assert!(
        rows[2].2 <= rows[0].2.max(rows[1].2),
        "{what}: MIS variance"
    );
}

#[test]
fn bsdf_light_and_mis_sampling_agree_for_models_and_the_table() {
    let studio = |st, seed| RenderSettings {
        env: Environment::Studio,
        ..settings(32, 64, seed, st)
    };
    let merl = ggx_merl();
    strategies_agree(
        &|st, seed| render_measured(merl, &studio(st, seed)).expect("renders"),
        "measured",
    );
    for p in [
        ggx_params(),
        ModelParams::cook_torrance(ModelKind::Std, [0.1; 3], [1.5; 3], 1.5, 0.2, Some(1.8)),
        ModelParams::low([0.1; 3], [30.0; 3], 1.5, 200.0, 0.8),
    ] {
        strategies_agree(
            &|st, seed| render_model(&p, &studio(st, seed)).expect("renders"),
            p.model.name(),
        );
    }
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = dec.read_info().expect("header");
    let mut buf = vec![0; r.output_buffer_size().expect("size")];
    let info = r.next_frame(&mut buf).expect("frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn decode_exr(bytes: Vec<u8>) -> (usize, Vec<[f32; 3]>) {
    use exr::prelude::{ReadChannels, ReadLayers};
    let read = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
            |px: &mut (usize, Vec<[f32; 3]>), pos, (r, g, b): (f32, f32, f32)| {
                px.1[pos.y() * px.0 + pos.x()] = [r, g, b]
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .expect("decodes");
    read.layer_data.channel_data.pixels
}

#[test]
fn renders_encode_as_png_and_exr_and_differences_carry_their_bar() {
    let s = settings(40, 16, 0, Strategy::Mis);
    let measured = render_measured(ggx_merl(), &s).expect("renders");
    let low = ModelParams::low([0.15, 0.2, 0.3], [10.0; 3], 1.5, 100.0, 0.9);
    let model = render_model(&low, &s).expect("renders");
    let (w, h, rgb) = decode_png(&encode_png(&measured, TONE_MAP).expect("encodes"));
    assert_eq!((w, h), (40, 40));
    let corner = &rgb[0..3];
    let centre = 3 * (20 * 40 + 20);
    let sum = |p: &[u8]| p.iter().map(|&v| u32::from(v)).sum::<u32>();
    assert!(sum(&rgb[centre..centre + 3]) > sum(corner));
    let distinct: std::collections::BTreeSet<&[u8]> = rgb.chunks(3).collect();
    assert!(distinct.len() > 100, "{} distinct colours", distinct.len());
    let (ew, px) = decode_exr(encode_exr(&model).expect("encodes"));
    assert_eq!((ew, px.len()), (40, 1600));
    assert_eq!(px, model.pixels, "EXR keeps the linear values");
    let (dw, dh, d) = decode_png(&difference_png(&model, &measured).expect("draws"));
    assert_eq!((dw, dh), (40 + BAR_PANEL, 200));
    // the bar's column: yellow at the top, dark purple at the bottom, all distinct from grey
    let at = |x: u32, y: u32| {
        let o = 3 * (y * dw + x) as usize;
        [d[o], d[o + 1], d[o + 2]]
    };
    let bar_x = 40 + 20;
    assert_eq!(at(bar_x, 14), [253, 231, 37]);
    assert_eq!(at(bar_x, 200 - 15), [68, 1, 84]);
    // labels: light text pixels to the right of the bar
    let text = (40 + 36..dw)
        .flat_map(|x| (0..dh).map(move |y| (x, y)))
        .filter(|&(x, y)| at(x, y).iter().all(|&c| c > 150))
        .count();
    assert!(text > 30, "{text} label pixels");
}

#[test]
fn settings_out_of_bounds_are_rejected_by_name() {
    assert!(RenderSettings::default().check().is_ok());
    for (size, spp, name, value) in [
        (0, 64, "size", 0),
        (2000, 64, "size", 2000),
        (256, 0, "spp", 0),
        (256, 5000, "spp", 5000),
    ] {
        let s = RenderSettings {
            size,
            spp,
            ..RenderSettings::default()
        };
        let e = s.check().expect_err("out of bounds");
        match &e {
            VizError::OutOfBounds {
                name: n, value: v, ..
            } => {
                assert_eq!((*n, *v), (name, value));
            }
            other => panic!("{other:?}"),
        }
        assert!(e.to_string().contains(name));
        assert_eq!(render_model(&ggx_params(), &s).expect_err("rejected"), e);
    }
    assert_eq!("studio".parse::<Environment>(), Ok(Environment::Studio));
    assert_eq!(Environment::Sky.to_string(), "sky");
    assert_eq!(
        serde_json::to_string(&Environment::Studio).expect("serialises"),
        "\"studio\""
    );
}

#[test]
fn renders_are_bit_identical_for_any_thread_count() {
    let std = ModelParams::cook_torrance(ModelKind::Std, [0.1; 3], [1.0; 3], 1.5, 0.25, Some(1.7));
    let s = settings(32, 8, 42, Strategy::Mis);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            (
                render_model(&std, &s).expect("renders"),
                render_measured(ggx_merl(), &s).expect("renders"),
            )
        })
    };
    let (a, b) = (run(1), run(2));
    let bits = |i: &Image| -> Vec<u32> { i.pixels.iter().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(bits(&a.0), bits(&b.0));
    assert_eq!(bits(&a.1), bits(&b.1));
    let other = render_model(&std, &RenderSettings { seed: 43, ..s }).expect("renders");
    assert_ne!(bits(&a.0), bits(&other), "the seed changes the streams");
}

fn facetfit() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
}

#[test]
fn facetfit_render_writes_every_file_and_names_bad_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let material = dir.path().join("ggx.binary");
    ggx_merl().write_file(&material).expect("writes");
    // what `fit --json` prints: parameter sets with extra fields
    let fits = dir.path().join("fits.json");
    let mut ggx = serde_json::to_value(ggx_params()).expect("json");
    ggx["eps"] = serde_json::json!(0.01);
    ggx["preset"] = serde_json::json!("fast");
    ggx["options"] = serde_json::json!({"smith": "height-correlated", "seed": 0});
    let low = serde_json::to_value(ModelParams::low([0.15; 3], [10.0; 3], 1.5, 100.0, 0.9))
        .expect("json");
    std::fs::write(&fits, serde_json::to_string(&[ggx, low]).expect("json")).expect("writes");
    let out = dir.path().join("renders");
    let run = facetfit()
        .arg("render")
        .arg(&material)
        .arg("--fit")
        .arg(&fits)
        .args(["--size", "32", "--spp", "4", "--env", "studio", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let names = [
        "measured.png",
        "measured.exr",
        "ggx.png",
        "ggx.exr",
        "ggx-difference.png",
        "low.png",
        "low.exr",
        "low-difference.png",
    ];
    assert_eq!(stdout.lines().count(), names.len(), "{stdout}");
    for name in names {
        assert!(stdout.contains(name), "{name} not reported: {stdout}");
        let bytes = std::fs::read(out.join(name)).expect("written");
        if name.ends_with("difference.png") {
            assert_eq!(decode_png(&bytes).0, 32 + BAR_PANEL);
        } else if name.ends_with(".png") {
            assert_eq!(decode_png(&bytes).0, 32);
        } else {
            assert_eq!(decode_exr(bytes).1.len(), 32 * 32);
        }
    }
    // the studio render is the library's, bit for bit
    let s = RenderSettings {
        env: Environment::Studio,
        ..settings(32, 4, 0, Strategy::Mis)
    };
    let lib = render_measured(ggx_merl(), &s).expect("renders");
    let (_, px) = decode_exr(std::fs::read(out.join("measured.exr")).expect("written"));
    assert_eq!(px, lib.pixels);
    // the fit's options.smith is honoured
    let lib = render_model_with(&ggx_params(), Smith::HeightCorrelated, &s).expect("renders");
    let (_, px) = decode_exr(std::fs::read(out.join("ggx.exr")).expect("written"));
    assert_eq!(px, lib.pixels);
    assert_ne!(px, render_model(&ggx_params(), &s).expect("renders").pixels);

    // bad input: each error names what is wrong
    let fail = |args: &[&str], needle: &str| {
        let r = facetfit()
            .arg("render")
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let m = material.to_str().expect("utf-8");
    fail(&[m, "--size", "2000"], "size = 2000");
    fail(&[m, "--spp", "0"], "spp = 0");
    fail(&["missing.binary"], "missing.binary");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "[{\"model\": \"ggx\", \"rho\": [0.1, 0.1]}]").expect("writes");
    fail(&[m, "--fit", bad.to_str().expect("utf-8")], "fit 1");
    std::fs::write(
        &bad,
        "{\"model\": \"ggx\", \"options\": {\"smith\": \"tilted\"}}",
    )
    .expect("writes");
    fail(&[m, "--fit", bad.to_str().expect("utf-8")], "options.smith");
    let fits = fits.to_str().expect("utf-8");
    fail(
        &[m, "--fit", fits, "--model", "std"],
        "no fit of the model(s) asked for (std)",
    );
}
