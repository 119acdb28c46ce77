//! `facetfit score FILE.binary --params FIT.json`: ε, RMSE and N of a parameter set (one params
//! object, or the array `facetfit fit --json` prints), with the sample set's definition and the
//! comparison mode.
//!
//! Owns: argument parsing and printing. Must not touch: the metrics (`fit::score`).

use super::fit::SampleArgs;
use crate::brdf::ModelParams;
use crate::fit::score::score_params;
use crate::merl::Merl;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `facetfit score`.
#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// The MERL file.
    pub file: PathBuf,
    /// The parameters: a params JSON object, or an array of them.
    #[arg(long)]
    pub params: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Sample set and comparison options.
    #[command(flatten)]
    pub samples: SampleArgs,
}

/// Run `facetfit score`.
pub fn run(args: ScoreArgs) -> anyhow::Result<()> {
    let merl =
        Merl::from_file(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let text = std::fs::read_to_string(&args.params)
        .with_context(|| format!("reading {}", args.params.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not JSON", args.params.display()))?;
    let items = match value {
        serde_json::Value::Array(a) => a,
        v => vec![v],
    };
    let mut out = Vec::new();
    for item in items {
        // extra fields (eps, options, … from `fit --json`) are ignored
        let p: ModelParams = serde_json::from_value(item)
            .with_context(|| format!("{}: not a parameter set", args.params.display()))?;
        let r = score_params(
            &merl,
            &p,
            &args.samples.spec(),
            args.samples.comparison,
            args.samples.lookup,
            args.samples.smith,
        )?;
        out.push((p, r));
    }
    if args.json {
        let arr: Vec<serde_json::Value> = out
            .iter()
            .map(|(p, r)| {
                serde_json::json!({
                    "model": p.model, "eps": r.eps, "rmse": r.rmse, "n_pairs": r.n_pairs,
                    "n_candidates": r.n_candidates, "sample_set": r.sample_set,
                    "samples": r.samples, "comparison": r.comparison, "lookup": r.lookup,
                    "smith": r.smith,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&arr)?);
    } else {
        for (p, r) in &out {
            println!(
                "{:<9} eps {:.6e} rmse {:.6e} N {} (of {}) | comparison {:?} lookup {:?} smith {:?} | set: {}",
                p.model,
                r.eps,
                r.rmse,
                r.n_pairs,
                r.n_candidates,
                r.comparison,
                r.lookup,
                r.smith,
                r.sample_set
            );
        }
    }
    Ok(())
}
