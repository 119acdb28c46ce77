//! `facetfit info`.

/// Arguments of `facetfit info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {}

/// Run `facetfit info`.
pub fn run(_args: InfoArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit info` is not built yet")
}
