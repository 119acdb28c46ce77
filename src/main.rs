//! The `facetfit` binary: parses the command line and hands it to [`facetfit::cli`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = facetfit::cli::Cli::parse();
    match facetfit::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
