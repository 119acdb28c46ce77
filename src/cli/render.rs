//! `facetfit render MATERIAL.binary [--fit FITS.json] [--model std,ggx,…] [--size N] [--spp N]
//! [--env sky|studio] [--seed N] --out DIR`: sphere renders of a measured table and of its
//! fits (docs/rendering.md), as PNG (tone-mapped sRGB) and OpenEXR (linear), with a
//! false-colour relative-difference PNG per model.
//!
//! Owns: argument parsing, reading the inputs, writing the files and printing. Must not touch:
//! the renderer (`viz::render`), the difference image (`viz::difference`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use super::fitfile::{self, FitEntry};
use crate::brdf::ModelKind;
use crate::merl::Merl;
use crate::viz::difference::difference_png;
use crate::viz::image::{Image, encode_exr, encode_png};
use crate::viz::render::{
    Environment, RenderSettings, TONE_MAP, render_measured, render_model_with,
};

/// The render settings' flags, shared with `report`.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderFlags {
    /// Image width and height in pixels, in [16, 1024].
    #[arg(long, default_value_t = RenderSettings::default().size)]
    pub size: u32,
    /// Samples per pixel, in [1, 1024].
    #[arg(long, default_value_t = RenderSettings::default().spp)]
    pub spp: u32,
    /// The lighting.
    #[arg(long, value_enum, default_value_t)]
    pub env: Environment,
    /// Seed of the per-pixel random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl RenderFlags {
    /// The settings, bounds checked.
    pub fn settings(&self) -> anyhow::Result<RenderSettings> {
        let s = RenderSettings {
            size: self.size,
            spp: self.spp,
            env: self.env,
            seed: self.seed,
            ..RenderSettings::default()
        };
        s.check()?;
        Ok(s)
    }
}

/// Arguments of `facetfit render`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example:\n  facetfit fit gold-paint.binary --json > fits.json\n  \
    facetfit render gold-paint.binary --fit fits.json --size 256 --spp 64 --out renders/"
)]
pub struct RenderArgs {
    /// The MERL file.
    pub file: PathBuf,
    /// Fitted models: the JSON array `facetfit fit --json` prints, or one parameter set.
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Render only these models of the fit file (comma-separated: std, ggx, beckmann, low).
    #[arg(long, value_delimiter = ',', requires = "fit")]
    pub model: Vec<ModelKind>,
    /// Size, samples, environment, seed.
    #[command(flatten)]
    pub render: RenderFlags,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
}

/// The file stem of each fit: its model's name, numbered from the second fit of a model on
/// (`ggx`, `ggx-2`).
pub fn stems(fits: &[FitEntry]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (k, f) in fits.iter().enumerate() {
        let n = fits[..k]
            .iter()
            .filter(|g| g.params.model == f.params.model)
            .count();
        out.push(if n == 0 {
            f.params.model.name().to_string()
        } else {
            format!("{}-{}", f.params.model.name(), n + 1)
        });
    }
    out
}

fn write(dir: &Path, name: &str, bytes: &[u8], secs: f64) -> anyhow::Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    println!("wrote {} ({secs:.2} s)", path.display());
    Ok(())
}

/// The PNG and EXR of a render, `secs` its render time.
fn write_render(dir: &Path, stem: &str, img: &Image, secs: f64) -> anyhow::Result<()> {
    write(
        dir,
        &format!("{stem}.png"),
        &encode_png(img, TONE_MAP)?,
        secs,
    )?;
    write(dir, &format!("{stem}.exr"), &encode_exr(img)?, secs)
}

/// Render the measured table and each fit into `dir`: `measured.png/.exr`, and per fit
/// `<stem>.png/.exr` and `<stem>-difference.png`.
pub fn render_all(
    merl: &Merl,
    fits: &[FitEntry],
    settings: &RenderSettings,
    dir: &Path,
) -> anyhow::Result<()> {
    let t = Instant::now();
    let measured = render_measured(merl, settings)?;
    write_render(dir, "measured", &measured, t.elapsed().as_secs_f64())?;
    for (fit, name) in fits.iter().zip(stems(fits)) {
        let t = Instant::now();
        let img = render_model_with(&fit.params, fit.smith, settings)
            .with_context(|| format!("rendering {name}"))?;
        let secs = t.elapsed().as_secs_f64();
        write_render(dir, &name, &img, secs)?;
        let t = Instant::now();
        let diff = difference_png(&img, &measured)?;
        write(
            dir,
            &format!("{name}-difference.png"),
            &diff,
            t.elapsed().as_secs_f64(),
        )?;
    }
    Ok(())
}

/// Run `facetfit render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let settings = args.render.settings()?;
    let fits = match &args.fit {
        Some(p) => fitfile::read(p, &args.model)?,
        None => Vec::new(),
    };
    let merl =
        Merl::from_file(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    render_all(&merl, &fits, &settings, &args.out)
}
