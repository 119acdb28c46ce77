//! `facetfit plot MATERIAL.binary --fit FITS.json [--models ...] [--scale log|linear]
//! [--format svg,png,json] --out DIR`: write each fit's in-plane curves (the same files as
//! `GET /v1/fits/{id}/plot.svg`, `/plot.png` and `/curves.json`).
//!
//! Owns: argument parsing and printing only. Must not touch: drawing (it calls `viz`).

use super::fitfile;
use crate::brdf::ModelKind;
use crate::merl::Merl;
use crate::viz::curves::Curves;
use crate::viz::plot::{self, Scale};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A file format of `plot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotFormat {
    /// The plot as SVG (text in the viewer's sans-serif font).
    Svg,
    /// The plot as PNG (text in the embedded DejaVu Sans).
    Png,
    /// The numbers behind the plot.
    Json,
}

/// Arguments of `facetfit plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The MERL file the fits are of.
    pub file: PathBuf,
    /// The fits: what `facetfit fit --json` prints.
    #[arg(long)]
    pub fit: PathBuf,
    /// Models to plot, comma-separated (default: every fit in the file).
    #[arg(long, value_delimiter = ',')]
    pub models: Vec<ModelKind>,
    /// Vertical scale.
    #[arg(long, value_parser = |s: &str| s.parse::<Scale>(), default_value = "log")]
    pub scale: Scale,
    /// Formats to write, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "svg,png,json"
    )]
    pub format: Vec<PlotFormat>,
    /// The material's name in the titles (default: the file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// The folder to write `<model>-curves.<format>` into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// The material's display name: `--name`, else the file's stem.
pub fn material_name(name: Option<&str>, file: &Path) -> String {
    name.map(str::to_string).unwrap_or_else(|| {
        file.file_stem()
            .map_or_else(|| "material".into(), |s| s.to_string_lossy().into_owned())
    })
}

/// Write `bytes` to `dir/name` and print the path and how long making it took.
pub fn write_timed(dir: &Path, name: &str, bytes: &[u8], started: Instant) -> anyhow::Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
    println!(
        "{}  ({} bytes, {:.1} ms)",
        path.display(),
        bytes.len(),
        started.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

pub fn run(args: PlotArgs) -> anyhow::Result<()> {
    let merl = Merl::from_file(&args.file)
        .with_context(|| format!("reading the MERL file {}", args.file.display()))?;
    let fits = fitfile::read(&args.fit, &args.models)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the folder {}", args.out.display()))?;
    let name = material_name(args.name.as_deref(), &args.file);
    for fit in &fits {
        let model = fit.params.model.name();
        let t = Instant::now();
        let curves = Curves::compute(&name, &merl, &fit.params, fit.smith)?;
        for format in &args.format {
            let t = Instant::now();
            let (bytes, ext) = match format {
                PlotFormat::Svg => (plot::curves_svg(&curves, args.scale)?.into_bytes(), "svg"),
                PlotFormat::Png => (plot::curves_png(&curves, args.scale)?, "png"),
                PlotFormat::Json => (serde_json::to_vec_pretty(&curves)?, "json"),
            };
            write_timed(&args.out, &format!("{model}-curves.{ext}"), &bytes, t)?;
        }
        tracing::debug!(model, ms = t.elapsed().as_secs_f64() * 1e3, "plotted");
    }
    Ok(())
}
