//! `facetfit render MATERIAL.binary [--fit FITS.json] [--model std,ggx,…] [--size N] [--spp N]
//! [--env sky|studio] [--seed N] --out DIR`: sphere renders of a measured table and of its
//! fits (docs/rendering.md), as PNG (tone-mapped sRGB) and OpenEXR (linear), with a
//! false-colour relative-difference PNG per model.
//!
//! Owns: argument parsing, reading the inputs, writing the files and printing. Must not touch:
//! the renderer (`viz::render`), the difference image (`viz::difference`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};

use crate::brdf::{ModelKind, ModelParams, Smith};
use crate::fit::SmithForm;
use crate::merl::Merl;
use crate::viz::difference::difference_png;
use crate::viz::image::{Image, encode_exr, encode_png};
use crate::viz::render::{
    Environment, RenderSettings, TONE_MAP, render_measured, render_model_with,
};

/// One fit to render: the name its files get, its parameters and the Smith form it was fitted
/// with.
struct Fit {
    name: String,
    params: ModelParams,
    smith: Smith,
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
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
}

/// The parameter sets of a fit file, each with the name its files get. Of the extra fields of
/// `fit --json` (eps, rmse, options, …) only `options.smith` is read (absent: separable).
fn read_fits(path: &Path, only: &[ModelKind]) -> anyhow::Result<Vec<Fit>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let items = match value {
        serde_json::Value::Array(a) => a,
        v => vec![v],
    };
    if items.is_empty() {
        bail!("{}: no parameter sets in the array", path.display());
    }
    let mut out: Vec<Fit> = Vec::new();
    for (k, item) in items.into_iter().enumerate() {
        let smith: Smith = match item.pointer("/options/smith") {
            None | Some(serde_json::Value::Null) => SmithForm::default(),
            Some(v) => serde_json::from_value::<SmithForm>(v.clone()).with_context(|| {
                format!(
                    "{}: item {k}: options.smith is not a Smith form",
                    path.display()
                )
            })?,
        }
        .into();
        let p: ModelParams = serde_json::from_value(item)
            .with_context(|| format!("{}: item {k} is not a parameter set", path.display()))?;
        p.to_model_with(smith)
            .with_context(|| format!("{}: item {k} ({})", path.display(), p.model))?;
        if !only.is_empty() && !only.contains(&p.model) {
            continue;
        }
        let n = out.iter().filter(|f| f.params.model == p.model).count();
        let name = if n == 0 {
            p.model.name().to_string()
        } else {
            format!("{}-{}", p.model.name(), n + 1)
        };
        out.push(Fit {
            name,
            params: p,
            smith,
        });
    }
    for m in only {
        if !out.iter().any(|f| f.params.model == *m) {
            bail!("{}: no fit of model {m} in the file", path.display());
        }
    }
    Ok(out)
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

/// Run `facetfit render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let settings = RenderSettings {
        size: args.size,
        spp: args.spp,
        env: args.env,
        seed: args.seed,
        ..RenderSettings::default()
    };
    settings.check()?;
    let fits = match &args.fit {
        Some(p) => read_fits(p, &args.model)?,
        None => Vec::new(),
    };
    let merl =
        Merl::from_file(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let t = Instant::now();
    let measured = render_measured(&merl, &settings)?;
    write_render(&args.out, "measured", &measured, t.elapsed().as_secs_f64())?;
    for Fit {
        name,
        params,
        smith,
    } in &fits
    {
        let t = Instant::now();
        let img = render_model_with(params, *smith, &settings)
            .with_context(|| format!("rendering {name}"))?;
        let secs = t.elapsed().as_secs_f64();
        write_render(&args.out, name, &img, secs)?;
        let t = Instant::now();
        let diff = difference_png(&img, &measured)?;
        write(
            &args.out,
            &format!("{name}-difference.png"),
            &diff,
            t.elapsed().as_secs_f64(),
        )?;
    }
    Ok(())
}
