//! `facetfit export FITS.json --format mitsuba3|pbrt-v4|blender|gltf [--name NAME] [--out FILE]`:
//! write the fit a renderer can express as that renderer's file (the same text as
//! `GET /v1/fits/{id}/export`), choosing the best-ε fit of the models the format takes, and say
//! on stderr which fit was exported and why.
//!
//! Owns: argument parsing and printing only. Must not touch: the mappings (it calls `export`).

use super::fitfile;
use crate::export::{self, Candidate, Format, Material};
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `facetfit export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The fits: what `facetfit fit --json` prints (an array), or one fit object.
    pub fits: PathBuf,
    /// The renderer's format: mitsuba3 (GGX, Beckmann), pbrt-v4, blender or gltf (GGX).
    #[arg(long, value_parser = |s: &str| s.parse::<Format>())]
    pub format: Format,
    /// The material's name in the file (default: the fit file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Write the file here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let fits = fitfile::read(&args.fits, &[])?;
    let candidates: Vec<Candidate> = fits
        .iter()
        .map(|f| Candidate {
            label: f.params.model.name().to_string(),
            params: f.params.clone(),
            eps: f.eps,
        })
        .collect();
    let choice = export::choose(&candidates, args.format, None)
        .with_context(|| format!("{}: nothing to export", args.fits.display()))?;
    let fit = &fits[choice.index];
    let name = super::plot::material_name(args.name.as_deref(), &args.fits);
    let text = export::write(
        args.format,
        &[Material {
            name,
            params: fit.params.clone(),
            smith: fit.smith,
            note: choice.note.clone(),
        }],
    )?;
    if choice.note.is_empty() {
        eprintln!(
            "exported the {} fit for {}",
            fit.params.model,
            args.format.renderer()
        );
    } else {
        eprintln!("{}", choice.note);
    }
    match &args.out {
        Some(path) => {
            std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?
        }
        None => print!("{text}"),
    }
    Ok(())
}
