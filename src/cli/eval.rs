//! `facetfit eval`.

/// Arguments of `facetfit eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {}

/// Run `facetfit eval`.
pub fn run(_args: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit eval` is not built yet")
}
