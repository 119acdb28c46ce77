//! `facetfit score`.

/// Arguments of `facetfit score`.
#[derive(Debug, clap::Args)]
pub struct ScoreArgs {}

/// Run `facetfit score`.
pub fn run(_args: ScoreArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit score` is not built yet")
}
