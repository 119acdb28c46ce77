//! `facetfit synth`: write a MERL file from an analytic model (`--model` with its parameters)
//! or from an NBRDF network (`--nbrdf FILE.json`), optionally with seeded noise and extra
//! invalid cells.
//!
//! Owns: argument parsing and printing only. Must not touch: the writer's logic (it calls
//! `merl::Merl::from_fn` / `from_nbrdf`).

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};

use super::args;
use crate::brdf::{ModelKind, ModelParams};
use crate::merl::{CELLS, Merl, Nbrdf, SynthOptions};

/// The model and its parameters, with the flag names and meanings of `facetfit eval`
/// (whose arguments also hold the directions, so they are not reused as a struct).
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// The analytic model: std, ggx, beckmann or low.
    #[arg(long)]
    pub model: Option<ModelKind>,
    /// Diffuse albedo ρ: r,g,b (or one value for all three), each in [0, 1].
    #[arg(long, value_parser = |s: &str| args::rgb("rho", s), default_value = "0,0,0", allow_negative_numbers = true)]
    pub rho: [f64; 3],
    /// Specular factor ρs (Cook–Torrance models): r,g,b or one value, each in [0, 3].
    #[arg(long, value_parser = |s: &str| args::rgb("ks", s), allow_negative_numbers = true)]
    pub ks: Option<[f64; 3]>,
    /// Refractive index of the dielectric Fresnel term, in [1, 3].
    #[arg(long, allow_negative_numbers = true)]
    pub ni: Option<f64>,
    /// Conductor Fresnel: η of the complex index η + iκ, r,g,b or one value, each in [0.05, 4]
    /// (with --kappa, instead of --ni).
    #[arg(long, value_parser = |s: &str| args::rgb("eta", s), allow_negative_numbers = true)]
    pub eta: Option<[f64; 3]>,
    /// Conductor Fresnel: κ of the complex index η + iκ, r,g,b or one value, each in [0, 10].
    #[arg(long, value_parser = |s: &str| args::rgb("kappa", s), allow_negative_numbers = true)]
    pub kappa: Option<[f64; 3]>,
    /// Roughness σ (std, ggx, beckmann), in [0.005, 1].
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// STD shape γ > 1.5 (std only); `inf` means the Beckmann limit.
    #[arg(long, value_parser = parse_gamma, allow_negative_numbers = true)]
    pub gamma: Option<Gamma>,
    /// Löw's lobe height A: r,g,b or one value, each in [0, 100].
    #[arg(long = "A", value_parser = |s: &str| args::rgb("A", s), allow_negative_numbers = true)]
    pub a: Option<[f64; 3]>,
    /// Löw's B, in [0, 1e5].
    #[arg(long = "B", allow_negative_numbers = true)]
    pub b: Option<f64>,
    /// Löw's C, in [0, 2].
    #[arg(long = "C", allow_negative_numbers = true)]
    pub c: Option<f64>,
}

/// A parsed `--gamma`: a number, or `inf` (the Beckmann limit).
#[derive(Debug, Clone, Copy)]
pub struct Gamma(pub Option<f64>);

fn parse_gamma(s: &str) -> Result<Gamma, args::ArgError> {
    args::gamma(s).map(Gamma)
}

impl ModelArgs {
    /// The parameter set the flags describe. Which flags a model needs or must not have is
    /// checked by `ModelParams::to_model`, as for `facetfit eval`.
    pub fn params(&self) -> anyhow::Result<ModelParams> {
        let Some(model) = self.model else {
            bail!("give --model std|ggx|beckmann|low with its parameters, or --nbrdf FILE.json");
        };
        if self.ni.is_none() && self.eta.is_none() && self.kappa.is_none() {
            bail!("--model {model} needs --ni (a dielectric), or --eta and --kappa (a conductor)");
        }
        if model == ModelKind::Std && self.gamma.is_none() {
            bail!("--model std needs --gamma (γ > 1.5, or 'inf' for the Beckmann limit)");
        }
        Ok(ModelParams {
            model,
            rho: self.rho,
            ks: self.ks,
            a: self.a,
            ni: self.ni,
            eta: self.eta,
            kappa: self.kappa,
            sigma: self.sigma,
            gamma: self.gamma.and_then(|g| g.0),
            b: self.b,
            c: self.c,
        })
    }
}

/// Arguments of `facetfit synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Output MERL file.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// An NBRDF network (such as data/nbrdf/*.json) instead of an analytic model.
    #[arg(long, conflicts_with = "model")]
    pub nbrdf: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Log-normal multiplicative noise: value × exp(noise·z − noise²/2), z ~ N(0,1).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Fraction of the valid cells written invalid (−1), in [0, 1).
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Seed of the per-cell noise and drop streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Build the table of an analytic model.
fn from_model(params: &ModelParams, opts: &SynthOptions) -> anyhow::Result<Merl> {
    let model = params.to_model().context("invalid model parameters")?;
    if let Err(w) = params.check_user_range() {
        eprintln!("note: {w}; written anyway");
    }
    Ok(Merl::from_fn(|i, o| model.eval(i, o), opts)?)
}

/// Run `facetfit synth`.
pub fn run(args: SynthArgs) -> anyhow::Result<()> {
    let opts = SynthOptions {
        noise: args.noise,
        drop: args.drop,
        seed: args.seed,
    };
    let t = Instant::now();
    let (merl, what, floored) = match &args.nbrdf {
        Some(path) => {
            let net = Nbrdf::from_file(path)
                .with_context(|| format!("cannot load the NBRDF network {}", path.display()))?;
            let (m, floored) = Merl::from_nbrdf(&net, &opts)?;
            (m, format!("NBRDF {}", net.material()), floored)
        }
        None => {
            let p = args.model.params()?;
            let m = from_model(&p, &opts)?;
            (m, format!("{} {}", p.model, serde_json::to_string(&p)?), 0)
        }
    };
    let built = t.elapsed();
    merl.write_file(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let s = merl.stats();
    let mut out = std::io::stdout().lock();
    writeln!(out, "wrote {} from {what}", args.out.display())?;
    writeln!(
        out,
        "valid cells {} of {CELLS}, noise {}, drop {}, seed {}; built in {:.2} s",
        s.valid_cells,
        opts.noise,
        opts.drop,
        opts.seed,
        built.as_secs_f64()
    )?;
    if floored > 0 {
        writeln!(
            out,
            "{floored} negative network outputs (BRDF ≈ 0) stored as 0"
        )?;
    }
    writeln!(out, "sha256 {}", merl.sha256_hex())?;
    Ok(())
}
