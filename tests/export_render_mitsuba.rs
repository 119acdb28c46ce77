//! The Mitsuba 3 export rendered by Mitsuba 3 itself: a GGX and a Beckmann dielectric model are
//! exported, each BSDF is rendered by Mitsuba (`tools/export/mitsuba_render.py`, variant
//! `scalar_rgb`, the `direct` integrator) on facetfit's sphere scene under a constant
//! environment of radiance L, and by facetfit's renderer under `EnvLight::uniform(L)`, and the
//! two images are compared ring by ring with a third value computed by neither renderer: the
//! ring's expected mean L·a(μ), a(μ) = ∫ f(i, o) i_z dω_i the directional albedo of facetfit's
//! BRDF by quadrature at view cosine μ, averaged over each pixel's footprint.
//!
//! Rings: the pixels whose whole footprint lies on the sphere (silhouette pixels mix sphere and
//! background, which the renderers draw differently), binned by the radius of the pixel centre
//! into [`RINGS`] rings of equal area.
//!
//! Noise: each renderer renders with two seeds; a pixel's value is the mean of the two, and the
//! variance of that mean is (A − B)²/4, unbiased whatever the pixel's expected value. Pixels have
//! independent random streams, so a ring mean over N pixels has variance Σ(A − B)²/(4N²).
//! Bounds are 4.5 standard errors (a false failure about once in 10⁵ per check) plus:
//!
//! * the quadrature's error, [`QUADRATURE_TOL`] relative, for the analytic value (the rule at
//!   half the nodes differs from it by less than that);
//! * for Mitsuba, the model tolerance: the ring's difference between Mitsuba's own albedo of the
//!   exported BSDF (`tools/export/mitsuba_albedo.py`, its `BSDF.eval` at the coarse rule's
//!   nodes) and facetfit's by the same rule, which cancels the rule's error. The test requires
//!   that measured difference to stay within the documented one: [`BECKMANN_BOUND`] of the
//!   specular albedo for Beckmann (Mitsuba's G1 is a rational approximation of the erf form),
//!   and [`F32_TOL`] (single precision) for GGX. At these parameters it is at most 9.3e-8 of
//!   the albedo for GGX and 1.1e-3 for Beckmann, in the outermost ring, and under 1e-6 in the
//!   three inner rings (μ > 0.79): at α 0.15 Mitsuba's G1 departs from the erf form by under
//!   1e-4 up to θ = 72° (it is 1 where 1/(α tan θ) ≥ 1.6, θ ≤ 76.5°) and by up to 0.3 %
//!   beyond. Plus [`F32_TOL`].
//!
//! The test prints every ring's values and the largest differences in standard errors (about
//! 2–3 when the export is right). Exporting α = σ² instead of σ moves Mitsuba's rings by up to
//! 295 (GGX, σ 0.3) and 117 (Beckmann, σ 0.15) standard errors, and its BSDF's albedo by 88 %
//! and 13 %.
//!
//! A second test checks the framing directly: a black sphere in front of the emitter makes each
//! silhouette pixel's value its coverage, which both renderers must match with the exact
//! coverage (the sum over the 228 silhouette pixels has a standard error of 0.25 pixel, so a
//! radius off by 0.01 pixel, 0.03 %, or a centre off by 0.02 pixel would fail it).
//!
//! `FACETFIT_PYTHON` names a Python with `mitsuba` installed (`.ci/run` makes one and sets
//! `FACETFIT_EXPORT_TESTS=required`); without it the test says it is skipped, unless
//! `FACETFIT_EXPORT_TESTS=required`, when it fails.

use facetfit::brdf::{ModelKind, ModelParams, Smith, Vec3};
use facetfit::export::{self, Format, Material};
use facetfit::viz::render::{
    EnvLight, Environment, FRAME_HALF, RenderSettings, Strategy, image_to_world, render_model_in,
};
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

/// Image width and height in pixels.
const SIZE: u32 = 64;
/// Samples per pixel of each render.
const SPP: u32 = 512;
/// The environment's radiance.
const L: f64 = 1.0;
/// The two seeds each renderer renders with.
const SEEDS: [u64; 2] = [11, 12];
/// Rings of equal area over the disk.
const RINGS: usize = 8;
/// Standard errors of every bound.
const K: f64 = 4.5;
/// The analytic value's quadrature error, relative. The test requires the rule at half the
/// nodes in μ, θ and φ to agree with it within this: both rules are of second order, so the
/// coarse rule's error is about four times the fine one's, and the fine one's is about a third
/// of their difference.
const QUADRATURE_TOL: f64 = 3e-4;
/// Mitsuba's single precision, relative.
const F32_TOL: f64 = 1e-4;
/// The most Mitsuba's Beckmann G may differ from the exact one, relative: its G1 is within
/// 0.35 % of the erf form (docs/exports.md), so G = G1(i)·G1(o) is within 0.7 %.
const BECKMANN_BOUND: f64 = 7e-3;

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

fn models() -> Vec<(&'static str, ModelParams)> {
    vec![
        (
            "ggx",
            ModelParams::cook_torrance(
                ModelKind::Ggx,
                [0.12, 0.06, 0.03],
                [0.6, 1.2, 2.4],
                1.5,
                0.3,
                None,
            ),
        ),
        (
            "beckmann",
            ModelParams::cook_torrance(
                ModelKind::Beckmann,
                [0.04, 0.08, 0.15],
                [2.4, 1.2, 0.6],
                1.5,
                0.15,
                None,
            ),
        ),
    ]
}

/// The pixels whose whole footprint lies on the sphere, with their ring.
fn ring_pixels() -> Vec<(u32, u32, usize)> {
    let mut out = Vec::new();
    for y in 0..SIZE {
        for x in 0..SIZE {
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            let inside = corners.iter().all(|(dx, dy)| {
                let (wx, wy) = image_to_world(f64::from(x) + dx, f64::from(y) + dy, SIZE);
                wx * wx + wy * wy < 1.0
            });
            if inside {
                let (wx, wy) = image_to_world(f64::from(x) + 0.5, f64::from(y) + 0.5, SIZE);
                let ring = (((wx * wx + wy * wy) * RINGS as f64) as usize).min(RINGS - 1);
                out.push((x, y, ring));
            }
        }
    }
    out
}

/// The directional albedo per channel of `p` at view cosine μ, by a midpoint rule in
/// (θ_i, φ_i) with `nt` × `np` nodes (φ over [0, π], doubled: the view lies in the xz-plane).
/// Uniform steps in angle rather than in cos θ resolve a lobe near the horizon as well as one
/// near the normal.
fn albedo(p: &ModelParams, mu: f64, nt: usize, np: usize) -> [f64; 3] {
    let m = p.to_model().expect("valid");
    let o = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let (dt, dp) = (0.5 * PI / nt as f64, PI / np as f64);
    let mut s = [0.0; 3];
    for a in 0..nt {
        let t = (a as f64 + 0.5) * dt;
        let (st, ct) = t.sin_cos();
        for b in 0..np {
            let ph = (b as f64 + 0.5) * dp;
            let i = Vec3::new(st * ph.cos(), st * ph.sin(), ct);
            let f = m.eval(i, o);
            for c in 0..3 {
                s[c] += f[c] * ct * st;
            }
        }
    }
    s.map(|v| 2.0 * v * dt * dp)
}

/// a(μ) tabulated at `n` + 1 equally spaced μ in [0, 1], read by linear interpolation.
struct AlbedoTable(Vec<[f64; 3]>);

impl AlbedoTable {
    fn new(p: &ModelParams, n: usize, nt: usize, np: usize) -> Self {
        AlbedoTable(
            (0..=n)
                .map(|k| albedo(p, k as f64 / n as f64, nt, np))
                .collect(),
        )
    }

    fn at(&self, mu: f64) -> [f64; 3] {
        let n = self.0.len() - 1;
        let u = mu.clamp(0.0, 1.0) * n as f64;
        let k = (u as usize).min(n - 1);
        let w = u - k as f64;
        std::array::from_fn(|c| self.0[k][c] * (1.0 - w) + self.0[k + 1][c] * w)
    }
}

/// The expected value of pixel (x, y): L·a(μ) averaged over its footprint by an 8 × 8 midpoint
/// rule, μ = √(1 − x² − y²) the view cosine at the footprint point.
fn pixel_expectation(table: &AlbedoTable, x: u32, y: u32) -> [f64; 3] {
    let n = 8;
    let mut s = [0.0; 3];
    for a in 0..n {
        for b in 0..n {
            let (wx, wy) = image_to_world(
                f64::from(x) + (a as f64 + 0.5) / n as f64,
                f64::from(y) + (b as f64 + 0.5) / n as f64,
                SIZE,
            );
            let mu = (1.0 - wx * wx - wy * wy).max(0.0).sqrt();
            let v = table.at(mu);
            for c in 0..3 {
                s[c] += v[c];
            }
        }
    }
    s.map(|v| L * v / (n * n) as f64)
}

/// Per ring and channel: the mean of the two seeds' pixel means, and its standard error.
struct RingStats {
    mean: [[f64; 3]; RINGS],
    se: [[f64; 3]; RINGS],
    count: [usize; RINGS],
}

/// `a` and `b` are the two seeds' images, row-major RGB.
fn ring_stats(pixels: &[(u32, u32, usize)], a: &[[f64; 3]], b: &[[f64; 3]]) -> RingStats {
    let mut sum = [[0.0; 3]; RINGS];
    let mut var = [[0.0; 3]; RINGS];
    let mut count = [0usize; RINGS];
    for &(x, y, r) in pixels {
        let k = (y * SIZE + x) as usize;
        count[r] += 1;
        for c in 0..3 {
            sum[r][c] += 0.5 * (a[k][c] + b[k][c]);
            let d = a[k][c] - b[k][c];
            var[r][c] += d * d / 4.0;
        }
    }
    let mut st = RingStats {
        mean: [[0.0; 3]; RINGS],
        se: [[0.0; 3]; RINGS],
        count,
    };
    for r in 0..RINGS {
        let n = count[r] as f64;
        for c in 0..3 {
            st.mean[r][c] = sum[r][c] / n;
            st.se[r][c] = var[r][c].sqrt() / n;
        }
    }
    st
}

fn facetfit_image(p: &ModelParams, seed: u64) -> Vec<[f64; 3]> {
    let s = RenderSettings {
        size: SIZE,
        spp: SPP,
        env: Environment::Sky, // ignored: the environment is the uniform one
        seed,
        strategy: Strategy::Mis,
    };
    let img = render_model_in(p, &s, &EnvLight::uniform(L)).expect("renders");
    img.pixels.iter().map(|v| v.map(f64::from)).collect()
}

/// Mitsuba's render of the exported BSDF `name` of `xml`, or of a black sphere for `None`.
fn mitsuba_image(py: &str, bsdf: Option<(&Path, &str)>, seed: u64, dir: &Path) -> Vec<[f64; 3]> {
    let (xml, name) = bsdf.map_or(("-".into(), "-"), |(x, n)| (x.as_os_str().to_owned(), n));
    let out_path = dir.join(format!("{}-{seed}.txt", bsdf.map_or("black", |b| b.1)));
    let out = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/export/mitsuba_render.py"))
        .arg(xml)
        .arg(name)
        .arg(SIZE.to_string())
        .arg(SPP.to_string())
        .arg(seed.to_string())
        .arg(format!("{L:?}"))
        .arg(format!("{FRAME_HALF:?}"))
        .arg(&out_path)
        .output()
        .expect("run the Python named by FACETFIT_PYTHON");
    assert!(
        out.status.success(),
        "mitsuba_render.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_path).expect("read the render");
    let px: Vec<[f64; 3]> = text
        .lines()
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse().expect("a number"))
                .collect();
            assert_eq!(v.len(), 3, "{l}");
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(px.len(), (SIZE * SIZE) as usize);
    px
}

/// Mitsuba's own albedo table of the exported BSDF `name` (`tools/export/mitsuba_albedo.py`),
/// by [`albedo`]'s rule with `nt` × `np` nodes at μ = k/`n`.
fn mitsuba_albedo(py: &str, xml: &Path, name: &str, n: usize, nt: usize, np: usize) -> AlbedoTable {
    let out = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/export/mitsuba_albedo.py"))
        .arg(xml)
        .arg(name)
        .args([n, nt, np].map(|v| v.to_string()))
        .output()
        .expect("run the Python named by FACETFIT_PYTHON");
    assert!(
        out.status.success(),
        "mitsuba_albedo.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table: Vec<[f64; 3]> = serde_json::from_slice(&out.stdout).expect("a JSON table");
    assert_eq!(table.len(), n + 1);
    AlbedoTable(table)
}

#[test]
fn mitsuba_renders_the_exported_spheres_as_facetfit_does() {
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
    let pixels = ring_pixels();
    let mut failures = Vec::new();
    for (name, p) in &models {
        let [fa, fb] = SEEDS.map(|s| facetfit_image(p, s));
        let [ma, mb] = SEEDS.map(|s| mitsuba_image(&py, Some((&xml_path, name)), s, dir.path()));
        let ff = ring_stats(&pixels, &fa, &fb);
        let mi = ring_stats(&pixels, &ma, &mb);
        // facetfit's albedo, and at half the nodes in μ, θ and φ for its error; Mitsuba's at
        // the coarse nodes, so that their difference is the BSDFs' alone
        let table = AlbedoTable::new(p, 128, 720, 360);
        let coarse = AlbedoTable::new(p, 64, 360, 180);
        let mitsuba = mitsuba_albedo(&py, &xml_path, name, 64, 360, 180);
        let ring_mean = |t: &AlbedoTable| {
            let mut out = [[0.0; 3]; RINGS];
            for &(x, y, r) in &pixels {
                let e = pixel_expectation(t, x, y);
                for c in 0..3 {
                    out[r][c] += e[c] / ff.count[r] as f64;
                }
            }
            out
        };
        let (want, want_coarse, want_mitsuba) =
            (ring_mean(&table), ring_mean(&coarse), ring_mean(&mitsuba));
        // the documented bound on the BSDFs' difference, relative to the specular albedo
        let model_bound = match p.model {
            ModelKind::Beckmann => BECKMANN_BOUND,
            _ => F32_TOL,
        };
        eprintln!(
            "{name}: ring pixels channel: analytic | facetfit − analytic (se) | \
             mitsuba − analytic (se) | mitsuba − facetfit (se) | Mitsuba's BSDF − facetfit's"
        );
        let mut worst = [0.0f64; 3];
        let (mut worst_quad, mut worst_model) = (0.0f64, 0.0f64);
        for r in 0..RINGS {
            for c in 0..3 {
                let a = want[r][c];
                let quad = (a - want_coarse[r][c]).abs();
                worst_quad = worst_quad.max(quad / a);
                assert!(
                    quad <= QUADRATURE_TOL * a,
                    "{name} ring {r} channel {c}: the quadrature moves by {quad:e} at half the \
                     nodes"
                );
                let model = want_mitsuba[r][c] - want_coarse[r][c];
                let spec = (a - L * p.rho[c]).max(0.0);
                worst_model = worst_model.max(model.abs() / a);
                // the model tolerance: the measured difference, up to the documented bound
                let bound = model_bound * spec + F32_TOL * a;
                if model.abs() > bound {
                    failures.push(format!(
                        "{name} ring {r} channel {c}: Mitsuba's BSDF differs from facetfit's by \
                         {model:e} in albedo, more than {model_bound:e} of the specular {spec:e}"
                    ));
                }
                let tol = model.abs().min(model_bound * spec) + F32_TOL * a;
                let (f, fse) = (ff.mean[r][c], ff.se[r][c]);
                let (m, mse) = (mi.mean[r][c], mi.se[r][c]);
                let dse = (fse * fse + mse * mse).sqrt();
                eprintln!(
                    "  {r} {:3} {c}: {a:.5} | {:+.2e} ({fse:.1e}) | {:+.2e} ({mse:.1e}) | \
                     {:+.2e} ({dse:.1e}) | {model:+.2e}",
                    ff.count[r],
                    f - a,
                    m - a,
                    m - f,
                );
                let checks = [
                    ("facetfit − analytic", f - a, fse, QUADRATURE_TOL * a),
                    ("mitsuba − analytic", m - a, mse, QUADRATURE_TOL * a + tol),
                    ("mitsuba − facetfit", m - f, dse, tol),
                ];
                for (k, (what, d, se, allowance)) in checks.into_iter().enumerate() {
                    worst[k] = worst[k].max(d.abs() / se);
                    let bound = K * se + allowance;
                    if d.abs() > bound {
                        failures.push(format!(
                            "{name} ring {r} channel {c}: {what} = {d:e}, bound {bound:e}"
                        ));
                    }
                }
            }
        }
        eprintln!(
            "{name}: largest |difference| in standard errors: facetfit − analytic {:.2}, \
             mitsuba − analytic {:.2}, mitsuba − facetfit {:.2}; the quadrature at half the \
             nodes moves by {worst_quad:.1e} and Mitsuba's BSDF differs in albedo by \
             {worst_model:.1e}, relative",
            worst[0], worst[1], worst[2]
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The exact fraction of pixel (x, y)'s footprint on the sphere: the footprint's width times
/// the overlap of its y-range with the disk's chord, integrated over x by a 2,000-node
/// midpoint rule (the integrand is continuous; the rule's error is under 1e-5 of a pixel).
fn coverage(x: u32, y: u32) -> f64 {
    let (x0, y1) = image_to_world(f64::from(x), f64::from(y), SIZE);
    let (x1, y0) = image_to_world(f64::from(x + 1), f64::from(y + 1), SIZE);
    let n = 2000;
    let h = (x1 - x0) / n as f64;
    let mut s = 0.0;
    for k in 0..n {
        let wx = x0 + (k as f64 + 0.5) * h;
        let chord = (1.0 - wx * wx).max(0.0).sqrt();
        s += (y1.min(chord) - y0.max(-chord)).max(0.0) * h;
    }
    s / ((x1 - x0) * (y1 - y0))
}

/// The framing itself, which the rings see only through the albedo's change with radius: a
/// black sphere in front of the emitter makes each pixel the background's radiance times the
/// fraction of its samples that miss the sphere. Over the silhouette pixels (exact coverage in
/// (0, 1)), and over each half of the image (left, right, top, bottom, where an offset of the
/// mapping would show), the summed coverage of each renderer must match the exact
/// sum within 4.5 binomial standard errors, √(Σ c(1 − c)/spp), plus 1e-3 for the quadrature.
#[test]
fn mitsuba_frames_the_sphere_as_facetfit_does() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    let mitsuba = mitsuba_image(&py, None, SEEDS[0], dir.path());
    let black = ModelParams::cook_torrance(ModelKind::Ggx, [0.0; 3], [0.0; 3], 1.5, 0.3, None);
    let facetfit = facetfit_image(&black, SEEDS[0]);
    let background = f64::from(facetfit::viz::render::BACKGROUND);
    let half = SIZE / 2;
    let inside = |part: &str, x: u32, y: u32| match part {
        "left" => x < half,
        "right" => x >= half,
        "top" => y < half,
        "bottom" => y >= half,
        _ => true,
    };
    let mut failures = Vec::new();
    for part in ["all", "left", "right", "top", "bottom"] {
        let (mut exact, mut var, mut got_m, mut got_f, mut n) = (0.0, 0.0, 0.0, 0.0, 0);
        for y in 0..SIZE {
            for x in 0..SIZE {
                let c = coverage(x, y);
                if !(c > 0.0 && c < 1.0 && inside(part, x, y)) {
                    continue;
                }
                let k = (y * SIZE + x) as usize;
                n += 1;
                exact += c;
                var += c * (1.0 - c) / f64::from(SPP);
                got_m += 1.0 - mitsuba[k][0] / L;
                got_f += 1.0 - facetfit[k][0] / background;
            }
        }
        let se = var.sqrt();
        let bound = K * se + 1e-3;
        eprintln!(
            "{part}: {n} silhouette pixels, exact coverage {exact:.3}; mitsuba {got_m:.3} \
             ({:+.2} se), facetfit {got_f:.3} ({:+.2} se), se {se:.3}",
            (got_m - exact) / se,
            (got_f - exact) / se,
        );
        for (who, got) in [("mitsuba", got_m), ("facetfit", got_f)] {
            if (got - exact).abs() > bound {
                failures.push(format!(
                    "{part}: {who}'s coverage {got} against the exact {exact} (bound {bound})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
