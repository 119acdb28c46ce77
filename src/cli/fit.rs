//! `facetfit fit`.

/// Arguments of `facetfit fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {}

/// Run `facetfit fit`.
pub fn run(_args: FitArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit fit` is not built yet")
}
