//! `facetfit fit FILE.binary [--models std,ggx,beckmann,low] [--preset fast|thorough|paper] [--seed N]
//! [--fresnel dielectric|conductor] [--json]`: fit models to a MERL file and print the table (or, with `--json`, an array of
//! objects with the fields of the params JSON plus eps, rmse, n_pairs, wall_s, evaluations,
//! preset, seed and the options used). On a terminal, stderr shows a progress bar per model
//! (`super::progress`) unless `--quiet` is given.
//!
//! Owns: argument parsing and printing. Must not touch: the fitting (it calls
//! `fit::fit_material`).

use super::progress::{self, FitBars};
use crate::brdf::ModelKind;
use crate::fit::{
    Comparison, FitOptions, Fresnel, Lookup, ModelFit, Preset, SampleSpec, SmithForm,
    fit_material_reporting,
};
use crate::merl::Merl;
use anyhow::Context;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// The sample set and comparison options shared by `fit`, `score` and `bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct SampleArgs {
    /// Incidence angles (φi = 0), evenly spaced from 0 to --theta-i-max.
    #[arg(long, default_value_t = 40)]
    pub n_incidence: usize,
    /// Outgoing directions (spherical Fibonacci, equal solid angle).
    #[arg(long, default_value_t = 1229)]
    pub n_outgoing: usize,
    /// Largest incidence angle, degrees.
    #[arg(long, default_value_t = 87.75)]
    pub theta_i_max: f64,
    /// Largest outgoing angle, degrees.
    #[arg(long, default_value_t = 90.0)]
    pub theta_o_max: f64,
    /// Where the model is evaluated: exact-pair (the seed's way) or cell-centre (no binning
    /// floor).
    #[arg(long, value_enum, default_value_t)]
    pub comparison: Comparison,
    /// How measured values are read: nearest or trilinear.
    #[arg(long, value_enum, default_value_t)]
    pub lookup: Lookup,
    /// Smith form: separable or height-correlated.
    #[arg(long, value_enum, default_value_t)]
    pub smith: SmithForm,
}

impl SampleArgs {
    /// The sample set.
    pub fn spec(&self) -> SampleSpec {
        SampleSpec {
            n_incidence: self.n_incidence,
            n_outgoing: self.n_outgoing,
            theta_i_max_deg: self.theta_i_max,
            theta_o_max_deg: self.theta_o_max,
        }
    }
}

/// Arguments of `facetfit fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// The MERL file.
    pub file: PathBuf,
    /// Models, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "std,ggx,beckmann,low")]
    pub models: Vec<ModelKind>,
    /// Preset: fast (default), thorough (about 10× fast's effort) or paper (the seed's GA).
    #[arg(long, value_enum, default_value_t)]
    pub preset: Preset,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fresnel term: dielectric (the seed's real index ni) or conductor (a complex index η + iκ
    /// per channel; fast and thorough presets).
    #[arg(long, value_enum, default_value_t)]
    pub fresnel: Fresnel,
    /// Population (paper: 5,000; fast: 24 screened points; thorough: 1,000).
    #[arg(long)]
    pub population: Option<usize>,
    /// GA loops (paper: 100).
    #[arg(long)]
    pub generations: Option<u32>,
    /// Print a JSON array instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress bars on stderr (they are drawn only when stderr is a terminal anyway).
    #[arg(long, short)]
    pub quiet: bool,
    /// Sample set and comparison options.
    #[command(flatten)]
    pub samples: SampleArgs,
}

impl FitArgs {
    /// The fit options these arguments ask for.
    pub fn options(&self) -> FitOptions {
        FitOptions {
            models: self.models.clone(),
            preset: self.preset,
            seed: self.seed,
            samples: self.samples.spec(),
            comparison: self.samples.comparison,
            lookup: self.samples.lookup,
            smith: self.samples.smith,
            fresnel: self.fresnel,
            population: self.population,
            generations: self.generations,
            ..FitOptions::default()
        }
    }
}

/// One fit as the JSON object `facetfit fit --json` prints: the params JSON's fields plus the
/// figures and the options.
pub fn fit_json(fit: &ModelFit) -> anyhow::Result<serde_json::Value> {
    let mut v = serde_json::to_value(&fit.params)?;
    if let serde_json::Value::Object(map) = &mut v {
        map.insert("eps".into(), fit.eps.into());
        map.insert("rmse".into(), fit.rmse.into());
        map.insert("n_pairs".into(), fit.n_pairs.into());
        map.insert("wall_s".into(), fit.wall_s.into());
        map.insert("evaluations".into(), fit.evaluations.into());
        map.insert("preset".into(), fit.options.preset.name().into());
        map.insert("seed".into(), fit.options.seed.into());
        map.insert("warnings".into(), serde_json::to_value(&fit.warnings)?);
        map.insert("options".into(), serde_json::to_value(&fit.options)?);
    }
    Ok(v)
}

fn rgb(v: &[f64; 3]) -> String {
    format!("{:.4}-{:.4}-{:.4}", v[0], v[1], v[2])
}

/// The Fresnel parameters of a table row: `ni x`, or `eta r-g-b kappa r-g-b` for a conductor.
fn fresnel_cell(p: &crate::brdf::ModelParams) -> String {
    match (p.ni, p.eta, p.kappa) {
        (Some(ni), _, _) => format!("ni {ni:.4}"),
        (None, Some(eta), Some(kappa)) => format!("eta {} kappa {}", rgb(&eta), rgb(&kappa)),
        _ => String::new(),
    }
}

/// The table row of one fit.
pub fn table_row(f: &ModelFit) -> String {
    let p = &f.params;
    let factor = p.ks.or(p.a).map(|v| rgb(&v)).unwrap_or_default();
    let shape = match p.model {
        ModelKind::Low => format!(
            "{} B {:.2} C {:.4}",
            fresnel_cell(p),
            p.b.unwrap_or(0.0),
            p.c.unwrap_or(0.0)
        ),
        _ => format!(
            "{} sigma {:.4} gamma {}",
            fresnel_cell(p),
            p.sigma.unwrap_or(0.0),
            p.gamma.map_or("inf".to_string(), |g| format!("{g:.4}"))
        ),
    };
    format!(
        "{:<9} rho {} {} {} {:<36} eps {:.5e} rmse {:.5e} N {} {:.3} s {} evals",
        p.model,
        rgb(&p.rho),
        if p.model == ModelKind::Low { "A" } else { "ks" },
        factor,
        shape,
        f.eps,
        f.rmse,
        f.n_pairs,
        f.wall_s,
        f.evaluations
    )
}

/// Run `facetfit fit`.
pub fn run(args: FitArgs) -> anyhow::Result<()> {
    let merl =
        Merl::from_file(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let opts = args.options();
    let bars = FitBars::new(&opts, progress::wanted(args.quiet));
    let fits = fit_material_reporting(
        &merl,
        &opts,
        &|p| bars.update(p),
        &|f| bars.finish(f),
        &AtomicBool::new(false),
    )
    .inspect_err(|_| bars.clear())?;
    if args.json {
        let arr: Vec<serde_json::Value> = fits.iter().map(fit_json).collect::<Result<_, _>>()?;
        println!("{}", serde_json::to_string_pretty(&arr)?);
    } else {
        let o = opts.resolved();
        println!(
            "{} | preset {} seed {} | comparison {:?} lookup {:?} smith {:?} fresnel {}\nset: {}",
            args.file.display(),
            o.preset.name(),
            o.seed,
            o.comparison,
            o.lookup,
            o.smith,
            o.fresnel.name(),
            o.samples.describe()
        );
        for f in &fits {
            println!("{}", table_row(f));
            for w in &f.warnings {
                println!("  warning: {w}");
            }
        }
    }
    Ok(())
}
