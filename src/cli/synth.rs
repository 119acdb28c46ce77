//! `facetfit synth`.

/// Arguments of `facetfit synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {}

/// Run `facetfit synth`.
pub fn run(_args: SynthArgs) -> anyhow::Result<()> {
    anyhow::bail!("`facetfit synth` is not built yet")
}
