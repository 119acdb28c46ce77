//! `facetfit report MATERIAL.binary --fit FITS.json --out DIR [render and plot flags]`: write
//! the material's page as the service serves it (`/v1/materials/{id}/report.html`), as files:
//! `report.html`, each fit's `<stem>-curves.svg` and `.json`, and `render`'s images.
//!
//! Owns: argument parsing and the page's file layout. Must not touch: markup, drawing or
//! rendering (it calls `viz` and `render`).

use super::fitfile::{self, FitEntry};
use super::plot::{material_name, write_timed};
use super::render::{RenderFlags, render_all, stems};
use crate::brdf::ModelKind;
use crate::merl::Merl;
use crate::viz::curves::Curves;
use crate::viz::html::{self, Report, ReportFit};
use crate::viz::plot::{self, Scale};
use crate::viz::render::RenderSettings;
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `facetfit report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The MERL file.
    pub file: PathBuf,
    /// The fits: what `facetfit fit --json` prints.
    #[arg(long)]
    pub fit: PathBuf,
    /// Models of the fit file to show, comma-separated (default: every fit).
    #[arg(long, value_delimiter = ',')]
    pub models: Vec<ModelKind>,
    /// Size, samples, environment and seed of the renders.
    #[command(flatten)]
    pub render: RenderFlags,
    /// Vertical scale of the curves.
    #[arg(long, value_parser = |s: &str| s.parse::<Scale>(), default_value = "log")]
    pub scale: Scale,
    /// The material's name on the page (default: the file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// The folder to write the page and its pictures into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ReportArgs) -> anyhow::Result<()> {
    let settings = args.render.settings()?;
    let fits = fitfile::read(&args.fit, &args.models)?;
    let merl = Merl::from_file(&args.file)
        .with_context(|| format!("reading the MERL file {}", args.file.display()))?;
    let name = material_name(args.name.as_deref(), &args.file);
    write_report(&merl, &name, &fits, &settings, args.scale, &args.out)
}

/// Write the page of `merl`, named `name`, with `fits` into the folder `out` (created if
/// missing): `report.html`, each fit's curves as SVG and JSON, and the renders of
/// [`render_all`]. `facetfit scene` calls it for a scene's `report` output.
pub fn write_report(
    merl: &Merl,
    name: &str,
    fits: &[FitEntry],
    settings: &RenderSettings,
    scale: Scale,
    out: &Path,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the folder {}", out.display()))?;
    let mut shown = Vec::with_capacity(fits.len());
    for (fit, stem) in fits.iter().zip(stems(fits)) {
        let t = Instant::now();
        let curves = Curves::compute(name, merl, &fit.params, fit.smith)?;
        let svg = plot::curves_svg(&curves, scale)?;
        write_timed(out, &format!("{stem}-curves.svg"), svg.as_bytes(), t)?;
        let t = Instant::now();
        let json = serde_json::to_vec_pretty(&curves)?;
        write_timed(out, &format!("{stem}-curves.json"), &json, t)?;
        shown.push(ReportFit {
            model: stem.clone(),
            preset: fit.preset.clone().unwrap_or_else(|| "—".into()),
            eps: fit.eps.unwrap_or(f64::NAN),
            rmse: fit.rmse.unwrap_or(f64::NAN),
            params: html::param_cells(&fit.params),
            curves_href: format!("{stem}-curves.svg"),
            curves_json_href: Some(format!("{stem}-curves.json")),
            render_href: format!("{stem}.png"),
            difference_href: format!("{stem}-difference.png"),
        });
    }
    render_all(merl, fits, settings, out)?;
    let page = Report {
        material: name.to_string(),
        sha256: merl.sha256_hex(),
        measured_render_href: "measured.png".into(),
        render_settings: html::describe_settings(settings),
        fits: shown,
        links: Vec::new(),
    };
    write_timed(
        out,
        "report.html",
        html::report(&page).as_bytes(),
        Instant::now(),
    )
}
