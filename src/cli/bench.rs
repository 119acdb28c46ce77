//! `facetfit bench`.

/// Arguments of `facetfit bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {}

/// Run `facetfit bench`.
pub fn run(_args: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit bench` is not built yet")
}
