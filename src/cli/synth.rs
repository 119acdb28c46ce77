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

use crate::brdf::{ModelKind, ModelParams};
use crate::merl::{CELLS, Merl, Nbrdf, SynthOptions};

/// Parse "r,g,b" (or one number for all three channels).
pub fn parse_rgb(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("'{s}': {e}; expected r,g,b"))?;
    match v.as_slice() {
        [x] => Ok([*x; 3]),
        [r, g, b] => Ok([*r, *g, *b]),
        _ => Err(format!(
            "'{s}': expected three comma-separated numbers r,g,b"
        )),
    }
}

/// The model and its parameters, with the flag names of `facetfit eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// The analytic model.
    #[arg(long)]
    pub model: Option<ModelKind>,
    /// Diffuse albedo ρ per channel, r,g,b (the Lambertian term is ρ/π).
    #[arg(long, value_parser = parse_rgb, default_value = "0,0,0")]
    pub rho: [f64; 3],
    /// Cook–Torrance specular factor ρs per channel, r,g,b (std, ggx, beckmann).
    #[arg(long, value_parser = parse_rgb)]
    pub ks: Option<[f64; 3]>,
    /// Refractive index of the Fresnel term.
    #[arg(long, default_value_t = 1.5)]
    pub ni: f64,
    /// Roughness σ (std, ggx, beckmann).
    #[arg(long)]
    pub sigma: Option<f64>,
    /// STD shape γ (std only; ggx is γ = 2, beckmann γ = ∞).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Löw's A per channel, r,g,b (low only).
    #[arg(long = "A", value_parser = parse_rgb)]
    pub a: Option<[f64; 3]>,
    /// Löw's B (low only).
    #[arg(long = "B")]
    pub b: Option<f64>,
    /// Löw's C (low only).
    #[arg(long = "C")]
    pub c: Option<f64>,
}

impl ModelArgs {
    /// The parameter set the flags describe, with the model's required flags checked.
    pub fn params(&self) -> anyhow::Result<ModelParams> {
        let Some(model) = self.model else {
            bail!("give --model std|ggx|beckmann|low (or --nbrdf FILE.json)");
        };
        let need = |v: Option<f64>, flag: &str| {
            v.with_context(|| format!("--model {model} needs --{flag}"))
        };
        let p = match model {
            ModelKind::Low => {
                if self.ks.is_some() || self.sigma.is_some() || self.gamma.is_some() {
                    bail!("--model low takes --A, --B, --C (not --ks, --sigma, --gamma)");
                }
                ModelParams {
                    model,
                    rho: self.rho,
                    ks: None,
                    a: Some(self.a.context("--model low needs --A r,g,b")?),
                    ni: self.ni,
                    sigma: None,
                    gamma: None,
                    b: Some(need(self.b, "B")?),
                    c: Some(need(self.c, "C")?),
                }
            }
            _ => {
                if self.a.is_some() || self.b.is_some() || self.c.is_some() {
                    bail!(
                        "--model {model} takes --ks, --sigma (and --gamma for std), not --A, --B, --C"
                    );
                }
                let gamma = match model {
                    ModelKind::Std => Some(need(self.gamma, "gamma")?),
                    ModelKind::Ggx => {
                        if self.gamma.is_some_and(|g| g != 2.0) {
                            bail!("--model ggx is γ = 2; use --model std for another γ");
                        }
                        Some(2.0)
                    }
                    _ => {
                        if self.gamma.is_some() {
                            bail!("--model beckmann is γ = ∞; use --model std for a finite γ");
                        }
                        None
                    }
                };
                ModelParams {
                    model,
                    rho: self.rho,
                    ks: Some(
                        self.ks
                            .with_context(|| format!("--model {model} needs --ks r,g,b"))?,
                    ),
                    a: None,
                    ni: self.ni,
                    sigma: Some(need(self.sigma, "sigma")?),
                    gamma,
                    b: None,
                    c: None,
                }
            }
        };
        Ok(p)
    }
}

/// Arguments of `facetfit synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Output MERL file.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// An NBRDF network (shared/data/nbrdf/*.json) instead of an analytic model.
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
    let _ = (params, opts);
    bail!("analytic models need the model core (brdf::Model), which is not merged yet; use --nbrdf")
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
