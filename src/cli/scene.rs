//! `facetfit scene MANIFEST.json [--renderer R] [--format F] [--out FILE] [--pictures DIR]`:
//! the scene of `POST /v1/scenes` on local files. Each manifest material is a path to a MERL
//! `.binary` file (relative to the manifest); the models the renderer expresses (or those
//! listed) are fitted here under the scene's options, and one export file is written for the
//! whole scene, as `GET /v1/scenes/{id}/export` writes it. The manifest's `renders` output
//! writes each material's measured render and its exported fit's render into `DIR/<alias>/`,
//! and `report` its page with every fit (as `facetfit report` does); `export` alone writes no
//! picture.
//!
//! Owns: argument parsing and printing only. Must not touch: which models a renderer needs
//! (jobs::scenes), the fit, the file formats (export), the pictures (render, report).

use super::fitfile::FitEntry;
use super::render::{RenderFlags, render_all};
use super::report::write_report;
use crate::export::{self, Candidate, Format, Material};
use crate::jobs::scenes::{self, Manifest, Output, Renderer};
use crate::merl::Merl;
use crate::viz::plot::Scale;
use anyhow::Context;
use sha2::{Digest, Sha256};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// Arguments of `facetfit scene`.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// The manifest: {"name", "renderer", "materials": [{"material": PATH, "as": ALIAS}, …],
    /// and optionally "models", "domain", "fresnel", "preset", "seed", "options"}.
    pub manifest: PathBuf,
    /// The renderer, instead of the manifest's: mitsuba3, pbrt-v4, blender, gltf or any.
    #[arg(long, value_parser = |s: &str| s.parse::<Renderer>())]
    pub renderer: Option<Renderer>,
    /// The export format (default: the renderer's; required with `any`).
    #[arg(long, value_parser = |s: &str| s.parse::<Format>())]
    pub format: Option<Format>,
    /// Write the file here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The folder for the pictures of the manifest's `renders` and `report` outputs, one
    /// sub-folder per alias (needed, with `--out`, when the manifest asks for either).
    #[arg(long)]
    pub pictures: Option<PathBuf>,
    /// Size, samples, environment and seed of the renders.
    #[command(flatten)]
    pub render: RenderFlags,
}

pub fn run(args: SceneArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&args.manifest)
        .with_context(|| format!("reading {}", args.manifest.display()))?;
    let mut manifest: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a scene manifest", args.manifest.display()))?;
    if let Some(r) = args.renderer {
        manifest.renderer = r;
    }
    let format = args
        .format
        .or(manifest.renderer.format())
        .context("the renderer is `any`: give --format mitsuba3, pbrt-v4, blender or gltf")?;
    let plan = scenes::plan(&manifest)?;
    let report = plan.outputs.contains(&Output::Report);
    let pictures = if report || plan.outputs.contains(&Output::Renders) {
        let dir = args.pictures.clone().context(
            "the manifest's outputs ask for pictures: give --pictures DIR, the folder to write \
             them into",
        )?;
        // the pictures' progress lines go to standard output
        anyhow::ensure!(
            args.out.is_some(),
            "the manifest's outputs ask for pictures: give --out FILE for the export too \
             (standard output carries the pictures' progress)"
        );
        Some(dir)
    } else {
        if args.pictures.is_some() {
            eprintln!("note: the manifest's outputs ask for no pictures; --pictures is unused");
        }
        None
    };
    let settings = args.render.settings()?;
    let base = args
        .manifest
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default();
    let mut materials = Vec::with_capacity(manifest.materials.len());
    for (index, sm) in manifest.materials.iter().enumerate() {
        let path = base.join(&sm.material);
        let bytes = std::fs::read(&path)
            .with_context(|| format!("materials[{index}].material: reading {}", path.display()))?;
        let sha = hex::encode(Sha256::digest(&bytes));
        let merl = Merl::from_bytes(&bytes)
            .with_context(|| format!("materials[{index}].material: {}", path.display()))?;
        let norm = scenes::normalise_material(&manifest, &plan, &sha)?;
        let models: Vec<&str> = norm.models.iter().map(|m| m.name()).collect();
        eprintln!("{}: fitting {} …", sm.alias, models.join(", "));
        let fits = crate::fit::fit_material(&merl, &norm.options, &|_| {}, &AtomicBool::new(false))
            .with_context(|| format!("{}: the fit failed", sm.alias))?;
        let candidates: Vec<Candidate> = fits
            .iter()
            .map(|f| Candidate {
                label: f.params.model.name().to_string(),
                params: f.params.clone(),
                eps: Some(f.eps),
            })
            .collect();
        let choice = export::choose(&candidates, format, None)
            .with_context(|| format!("{}: nothing to export", sm.alias))?;
        let fit = &fits[choice.index];
        for f in &fits {
            eprintln!("{}: {} ε {:.6}", sm.alias, f.params.model, f.eps);
        }
        if !choice.note.is_empty() {
            eprintln!("{}: {}", sm.alias, choice.note);
        }
        if let Some(dir) = &pictures {
            let entries: Vec<FitEntry> = fits
                .iter()
                .map(|f| FitEntry {
                    params: f.params.clone(),
                    smith: f.options.smith.into(),
                    eps: Some(f.eps),
                    rmse: Some(f.rmse),
                    preset: Some(f.options.preset.name().to_string()),
                })
                .collect();
            let dir = dir.join(&sm.alias);
            if report {
                write_report(&merl, &sm.alias, &entries, &settings, Scale::Log, &dir)?;
            } else {
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("creating the folder {}", dir.display()))?;
                let chosen = &entries[choice.index..=choice.index];
                render_all(&merl, chosen, &settings, &dir)?;
            }
        }
        materials.push(Material {
            name: sm.alias.clone(),
            params: fit.params.clone(),
            smith: fit.options.smith.into(),
            note: choice.note,
        });
    }
    let text = export::write(format, &materials)?;
    match &args.out {
        Some(p) => {
            std::fs::write(p, &text).with_context(|| format!("writing {}", p.display()))?;
            eprintln!(
                "wrote {} ({} materials for {})",
                p.display(),
                materials.len(),
                format.renderer()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}
