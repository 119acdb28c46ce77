//! `facetfit serve`.

/// Arguments of `facetfit serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {}

/// Run `facetfit serve`.
pub fn run(_args: ServeArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit serve` is not built yet")
}
