//! The `facetfit` command line: one file per subcommand, each a `clap::Args` struct and a `run`
//! function. This is the crate's edge: errors become `anyhow` here and nowhere else.
//!
//! Owns: argument parsing and printing. Must not touch: library logic (it calls the modules).

pub mod args;
pub mod bench;
pub mod eval;
pub mod export;
pub mod fit;
pub mod fitfile;
pub mod info;
pub mod plot;
pub mod progress;
pub mod render;
pub mod report;
pub mod scene;
pub mod score;
pub mod serve;
pub mod synth;
pub mod token;
pub mod worker;

use clap::{Parser, Subcommand};

/// Fit measured BRDFs with microfacet models, and serve the fits.
#[derive(Debug, Parser)]
#[command(name = "facetfit", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate a model's terms (D, Λ, G1, G, F, f) at one pair of directions.
    Eval(Box<eval::EvalArgs>),
    /// Write a MERL file from an analytic model or an NBRDF network.
    Synth(synth::SynthArgs),
    /// Describe a MERL file: size, header, sha256, valid cells, per-channel statistics.
    Info(info::InfoArgs),
    /// Score a parameter set against a MERL file (ε, RMSE, N).
    Score(score::ScoreArgs),
    /// Fit models to a MERL file.
    Fit(fit::FitArgs),
    /// Render a sphere with a MERL table and its fitted models (PNG, OpenEXR, differences).
    Render(render::RenderArgs),
    /// Benchmark presets: wall time against ε per preset, model and material.
    Bench(bench::BenchArgs),
    /// Write a fit's in-plane curves against the measured table (SVG, PNG, JSON).
    Plot(plot::PlotArgs),
    /// Write a fit as a renderer's material file (Mitsuba 3, pbrt-v4, Blender, glTF).
    Export(export::ExportArgs),
    /// Write a material's page (parameters, curves, renders and differences) as files.
    Report(report::ReportArgs),
    /// Fit the models a renderer needs for a scene of MERL files and write one export file.
    Scene(scene::SceneArgs),
    /// Run the HTTP fitting service.
    Serve(serve::ServeArgs),
    /// Manage the API tokens of a data directory (create, list, revoke).
    Token(token::TokenArgs),
    /// Fit the jobs of a shared PostgreSQL store (`serve --database-url`) on this machine.
    Worker(worker::WorkerArgs),
}

/// Run the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eval(a) => eval::run(*a),
        Command::Synth(a) => synth::run(a),
        Command::Info(a) => info::run(a),
        Command::Score(a) => score::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Render(a) => render::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Export(a) => export::run(a),
        Command::Report(a) => report::run(a),
        Command::Scene(a) => scene::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Token(a) => token::run(a),
        Command::Worker(a) => worker::run(a),
    }
}
