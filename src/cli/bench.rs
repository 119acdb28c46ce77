//! `facetfit bench [--materials DIR_OR_FILES] [--presets fast,thorough,paper] [--out DIR]`: runs presets
//! on analytic materials it synthesises and on the NBRDF materials of `data/nbrdf/`
//! (written through the MERL writer in memory), and prints wall time against ε per preset, model
//! and material, writing the same as `bench.csv` (and `summary.csv`: per material and model,
//! each preset's ε and wall time of all models, and the ε ratios fast/thorough and fast/paper;
//! `wall_eps.svg` and `wall_eps.png`: each model's wall time against its ε, per preset). On a
//! terminal, stderr shows a progress bar per model while a material is fitted (`--quiet`: none).
//!
//! The "all models" wall and CPU times are those of a user's fit of a file: parsing the file's
//! bytes (held in memory, so no disk time), preparing the sample set and fitting every model.
//! Synthesising a material's table (from an NBRDF network or analytic parameters) is not timed.
//! A model's own `wall_s` runs from its start to its end; models run concurrently, so those do
//! not add up to the material's wall time.
//!
//! Owns: argument parsing, material synthesis for the run, printing. Must not touch: the fitting.

use super::fit::SampleArgs;
use super::progress::{self, FitBars};
use crate::brdf::{ModelKind, ModelParams};
use crate::fit::{FitOptions, Fresnel, ModelFit, Preset, fit_material_reporting};
use crate::merl::{Merl, Nbrdf, SynthOptions};
use crate::viz::summary::{BenchPoint, bench_png, bench_svg};
use anyhow::Context;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Arguments of `facetfit bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// MERL files, or folders of `.binary` files, to add to the run.
    #[arg(long, num_args = 1..)]
    pub materials: Vec<PathBuf>,
    /// Folder of NBRDF networks (default `data/nbrdf` of the current folder when it exists, else
    /// the crate's own `data/nbrdf`).
    #[arg(long)]
    pub nbrdf: Option<PathBuf>,
    /// Only these NBRDF materials (comma-separated names); default all.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Skip the NBRDF materials.
    #[arg(long)]
    pub no_nbrdf: bool,
    /// Skip the built-in analytic materials.
    #[arg(long)]
    pub no_analytic: bool,
    /// Presets, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "fast")]
    pub presets: Vec<Preset>,
    /// Models, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "std,ggx,beckmann,low")]
    pub models: Vec<ModelKind>,
    /// Population of every preset: screened points of fast and thorough, the GA's population
    /// of paper (the presets' own by default: 24, 240, 5,000).
    #[arg(long)]
    pub population: Option<usize>,
    /// Population of the paper preset alone (before `--population`).
    #[arg(long)]
    pub paper_population: Option<usize>,
    /// Loops of the paper preset (the seed's 100 by default).
    #[arg(long)]
    pub paper_generations: Option<u32>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fresnel term of every fit: dielectric or conductor (fast presets; the `fresnel` column
    /// of bench.csv records it).
    #[arg(long, value_enum, default_value_t)]
    pub fresnel: Fresnel,
    /// Output folder for the CSV files.
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// No progress bars on stderr (they are drawn only when stderr is a terminal anyway).
    #[arg(long, short)]
    pub quiet: bool,
    /// Sample set and comparison options.
    #[command(flatten)]
    pub samples: SampleArgs,
}

/// The NBRDF folder when `--nbrdf` is not given: `data/nbrdf` here (a checkout), else the one the
/// binary was built from.
fn default_nbrdf_dir() -> PathBuf {
    let here = PathBuf::from("data/nbrdf");
    if here.is_dir() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/nbrdf")
    }
}

/// The built-in analytic materials: (name, parameters).
pub fn analytic_materials() -> Vec<(String, ModelParams)> {
    let ct = |model, rho, ks, ni, sigma, gamma| {
        ModelParams::cook_torrance(model, rho, ks, ni, sigma, gamma)
    };
    vec![
        (
            "analytic-std-s0.1-g3".into(),
            ct(
                ModelKind::Std,
                [0.1, 0.2, 0.05],
                [1.0, 0.8, 0.6],
                1.5,
                0.1,
                Some(3.0),
            ),
        ),
        (
            "analytic-std-s0.3-g1.6".into(),
            ct(
                ModelKind::Std,
                [0.3, 0.25, 0.2],
                [0.5, 0.6, 0.7],
                1.8,
                0.3,
                Some(1.6),
            ),
        ),
        (
            "analytic-beckmann-s0.05".into(),
            ct(
                ModelKind::Beckmann,
                [0.02, 0.03, 0.04],
                [1.0, 1.0, 1.0],
                1.3,
                0.05,
                None,
            ),
        ),
        (
            "analytic-low".into(),
            ModelParams::low([0.05, 0.06, 0.05], [18.0, 17.0, 17.2], 1.3, 700.0, 1.9),
        ),
    ]
}

fn synth(p: &ModelParams) -> anyhow::Result<Merl> {
    let model = p.to_model()?;
    Ok(Merl::from_fn(
        |i, o| model.eval(i, o),
        &SynthOptions::default(),
    )?)
}

enum Source {
    Analytic(Box<ModelParams>),
    Nbrdf(PathBuf),
    File(PathBuf),
}

/// The material as the bytes of its MERL file: synthesised materials are written through the
/// MERL writer in memory (untimed), files are read as they are.
fn load(src: &Source) -> anyhow::Result<Vec<u8>> {
    match src {
        Source::Analytic(p) => Ok(synth(p)?.to_bytes()),
        Source::Nbrdf(path) => {
            let net = Nbrdf::from_file(path).with_context(|| format!("{}", path.display()))?;
            Ok(Merl::from_nbrdf(&net, &SynthOptions::default())?
                .0
                .to_bytes())
        }
        Source::File(path) => {
            std::fs::read(path).with_context(|| format!("reading {}", path.display()))
        }
    }
}

fn materials(args: &BenchArgs) -> anyhow::Result<Vec<(String, Source)>> {
    let mut out = Vec::new();
    if !args.no_analytic {
        for (n, p) in analytic_materials() {
            out.push((n, Source::Analytic(Box::new(p))));
        }
    }
    if !args.no_nbrdf {
        let dir = args.nbrdf.clone().unwrap_or_else(default_nbrdf_dir);
        match std::fs::read_dir(&dir) {
            Ok(rd) => {
                let mut files: Vec<PathBuf> = rd
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "json"))
                    .collect();
                files.sort();
                for f in files {
                    let name = f
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    if args.only.is_empty() || args.only.contains(&name) {
                        out.push((name, Source::Nbrdf(f)));
                    }
                }
            }
            Err(e) => eprintln!(
                "note: no NBRDF materials ({}: {e}); running without them",
                dir.display()
            ),
        }
    }
    for p in &args.materials {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "binary"))
                .collect();
            files.sort();
            for f in files {
                out.push((f.display().to_string(), Source::File(f)));
            }
        } else {
            out.push((p.display().to_string(), Source::File(p.clone())));
        }
    }
    Ok(out)
}

/// CPU seconds (user + system, all threads) this process has used so far, from
/// `/proc/self/stat` (Linux, 100 clock ticks per second); 0 elsewhere. Printed beside wall time
/// because the benchmark machine is shared: CPU time / 2 is what an idle 2-core machine would need
/// at best.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // fields after the ")" that closes the command name: state is field 3, utime 14, stime 15
    let Some(rest) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Per material and preset: wall time of all models and ε per model.
type Summary = (f64, Vec<(ModelKind, f64)>);

/// The presets in the order of the summary's columns.
const SUMMARY_PRESETS: [Preset; 3] = [Preset::Fast, Preset::Thorough, Preset::Paper];

/// `summary.csv`: a row per material and model with each preset's ε and wall time of all
/// models (empty where the preset did not run) and the ratios fast/thorough and fast/paper of
/// ε; the ratios are printed too.
fn write_summary(
    path: &Path,
    names: &[String],
    summary: &BTreeMap<(String, Preset), Summary>,
) -> anyhow::Result<()> {
    let mut sum = std::fs::File::create(path)?;
    let mut head = vec!["material".to_string(), "model".to_string()];
    for p in SUMMARY_PRESETS {
        head.push(format!("{p}_eps"));
    }
    for p in SUMMARY_PRESETS {
        head.push(format!("{p}_wall_all_models_s"));
    }
    head.push("eps_ratio_fast_over_thorough".into());
    head.push("eps_ratio_fast_over_paper".into());
    writeln!(sum, "{}", head.join(","))?;
    let cell = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or_default();
    for name in names {
        let runs: Vec<Option<&Summary>> = SUMMARY_PRESETS
            .iter()
            .map(|&p| summary.get(&(name.clone(), p)))
            .collect();
        let Some(models) = runs.iter().flatten().next().map(|r| &r.1) else {
            continue;
        };
        for (model, _) in models {
            let eps: Vec<Option<f64>> = runs
                .iter()
                .map(|r| r.and_then(|r| r.1.iter().find(|(m, _)| m == model).map(|x| x.1)))
                .collect();
            let ratio = |j: usize| match (eps[0], eps[j]) {
                (Some(f), Some(o)) if o > 0.0 => Some(f / o),
                _ => None,
            };
            let (r_t, r_p) = (ratio(1), ratio(2));
            if r_t.is_some() || r_p.is_some() {
                println!(
                    "{name:<26} {model:<9} fast/thorough {} fast/paper {}",
                    cell(r_t, &|r| format!("{r:.4}")),
                    cell(r_p, &|r| format!("{r:.4}"))
                );
            }
            let mut row = vec![name.clone(), model.to_string()];
            row.extend(eps.iter().map(|e| cell(*e, &|e| format!("{e:e}"))));
            row.extend(
                runs.iter()
                    .map(|r| cell(r.map(|r| r.0), &|w| format!("{w:.4}"))),
            );
            row.push(cell(r_t, &|r| format!("{r:.6}")));
            row.push(cell(r_p, &|r| format!("{r:.6}")));
            writeln!(sum, "{}", row.join(","))?;
        }
    }
    Ok(())
}

/// Run `facetfit bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let mats = materials(&args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let csv_path = args.out.join("bench.csv");
    let mut csv = std::fs::File::create(&csv_path)
        .with_context(|| format!("creating {}", csv_path.display()))?;
    writeln!(
        csv,
        "preset,material,model,eps,rmse,n_pairs,wall_s,evaluations,population,generations,comparison,lookup,n_incidence,n_outgoing,theta_i_max_deg,theta_o_max_deg,seed,params,fresnel"
    )?;
    let spec = args.samples.spec();
    println!(
        "set: {} | comparison {:?} lookup {:?} smith {:?}",
        spec.describe(),
        args.samples.comparison,
        args.samples.lookup,
        args.samples.smith
    );
    // (material, preset) -> (total wall, [(model, eps)])
    let mut summary: BTreeMap<(String, Preset), Summary> = BTreeMap::new();
    let show_bars = progress::wanted(args.quiet);
    let mut points: Vec<BenchPoint> = Vec::new();
    for (name, src) in &mats {
        let t = std::time::Instant::now();
        let bytes = match load(src) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("skipping {name}: {e:#}");
                continue;
            }
        };
        eprintln!("{name}: file ready in {:.2} s", t.elapsed().as_secs_f64());
        for &preset in &args.presets {
            let opts = FitOptions {
                models: args.models.clone(),
                preset,
                seed: args.seed,
                samples: spec,
                comparison: args.samples.comparison,
                lookup: args.samples.lookup,
                smith: args.samples.smith,
                fresnel: args.fresnel,
                population: match preset {
                    Preset::Paper => args.paper_population.or(args.population),
                    Preset::Fast | Preset::Thorough => args.population,
                },
                generations: (preset == Preset::Paper)
                    .then_some(args.paper_generations)
                    .flatten(),
                ..FitOptions::default()
            };
            // timed as a user runs a fit on a file: parse, prepare, fit (not the synthesis)
            let t = std::time::Instant::now();
            let cpu0 = cpu_seconds();
            let merl = Merl::from_bytes(&bytes).with_context(|| format!("parsing {name}"))?;
            let bars = FitBars::new(&opts, show_bars);
            let fits: Vec<ModelFit> = fit_material_reporting(
                &merl,
                &opts,
                &|p| bars.update(p),
                &|f| bars.finish(f),
                &AtomicBool::new(false),
            )
            .with_context(|| format!("fitting {name} with {}", preset.name()))?;
            // the results print below, on stdout
            bars.clear();
            drop(merl);
            let total = t.elapsed().as_secs_f64();
            let cpu = cpu_seconds() - cpu0;
            points.extend(fits.iter().map(|f| BenchPoint {
                preset: preset.name().to_string(),
                model: f.params.model.name().to_string(),
                material: name.clone(),
                wall_s: f.wall_s,
                eps: f.eps,
            }));
            for f in &fits {
                let o = &f.options;
                println!(
                    "{:<6} {:<26} {:<9} eps {:.5e} rmse {:.5e} wall {:>8.3} s evals {:>8}",
                    preset.name(),
                    name,
                    f.params.model,
                    f.eps,
                    f.rmse,
                    f.wall_s,
                    f.evaluations
                );
                writeln!(
                    csv,
                    "{},{},{},{:e},{:e},{},{:.4},{},{},{},{:?},{:?},{},{},{},{},{},\"{}\",{}",
                    preset.name(),
                    name,
                    f.params.model,
                    f.eps,
                    f.rmse,
                    f.n_pairs,
                    f.wall_s,
                    f.evaluations,
                    o.population.unwrap_or(0),
                    o.generations.unwrap_or(0),
                    o.comparison,
                    o.lookup,
                    o.samples.n_incidence,
                    o.samples.n_outgoing,
                    o.samples.theta_i_max_deg,
                    o.samples.theta_o_max_deg,
                    o.seed,
                    serde_json::to_string(&f.params)?.replace('"', "'"),
                    o.fresnel.name()
                )?;
            }
            csv.flush()?;
            println!(
                "{:<6} {:<26} all models {:.3} s wall, {:.3} s CPU",
                preset.name(),
                name,
                total,
                cpu
            );
            writeln!(
                csv,
                "{},{},all,,,,{:.4},,,,,,,,,,{},\"cpu_s={:.3}\"",
                preset.name(),
                name,
                total,
                args.seed,
                cpu
            )?;
            summary.insert(
                (name.clone(), preset),
                (
                    total,
                    fits.iter().map(|f| (f.params.model, f.eps)).collect(),
                ),
            );
        }
    }
    let sum_path = args.out.join("summary.csv");
    let names: Vec<String> = mats.iter().map(|(n, _)| n.clone()).collect();
    write_summary(&sum_path, &names, &summary)?;
    let svg_path = args.out.join("wall_eps.svg");
    let png_path = args.out.join("wall_eps.png");
    std::fs::write(&svg_path, bench_svg(&points)?)
        .with_context(|| format!("writing {}", svg_path.display()))?;
    std::fs::write(&png_path, bench_png(&points)?)
        .with_context(|| format!("writing {}", png_path.display()))?;
    eprintln!(
        "wrote {}, {}, {} and {}",
        csv_path.display(),
        sum_path.display(),
        svg_path.display(),
        png_path.display()
    );
    Ok(())
}
