//! `facetfit info FILE.binary [--json] [--at θi,φi,θo,φo]...`: size, header, sha256, valid
//! cells and per-channel min/mean/max (in 1/sr and raw) of a MERL file, and optionally the
//! looked-up value at given direction pairs.
//!
//! Owns: argument parsing and printing only. Must not touch: parsing logic (it calls
//! `merl::Merl::from_file`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use serde::Serialize;

use crate::merl::{
    CELLS, CHANNELS, ChannelStats, DIMS, FILE_BYTES, Merl, MerlStats, cell_of, dir_from_spherical,
    dirs_to_half_diff, split_index,
};

/// Arguments of `facetfit info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// The MERL `.binary` file.
    pub file: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also look up the BRDF at a direction pair, in degrees: θi,φi,θo,φo (repeatable).
    #[arg(long = "at", value_name = "θi,φi,θo,φo", value_parser = super::args::pair)]
    pub at: Vec<[f64; 4]>,
    /// With --at, interpolate trilinearly between bin centres instead of the nearest cell.
    #[arg(long)]
    pub trilinear: bool,
}

#[derive(Serialize)]
struct Lookup {
    /// θi, φi, θo, φo in degrees, as given.
    pair_deg: [f64; 4],
    /// θh, θd, φd in degrees.
    half_diff_deg: Option<[f64; 3]>,
    /// Flat cell index and its (θh, θd, φd) bins (nearest-cell mapping).
    cell: Option<usize>,
    bins: Option<[usize; 3]>,
    /// "nearest" or "trilinear".
    mode: &'static str,
    /// BRDF in 1/sr, null when invalid or below the horizon.
    value: Option<[f64; 3]>,
}

#[derive(Serialize)]
struct Info<'a> {
    file: String,
    size: u64,
    header: [i32; 3],
    sha256: String,
    cells: usize,
    valid_cells: usize,
    invalid_cells: usize,
    /// Per channel (red, green, blue), over valid cells, in 1/sr.
    scaled: &'a [ChannelStats; 3],
    /// The same, raw stored values.
    raw: &'a [ChannelStats; 3],
    at: Vec<Lookup>,
}

fn lookups(m: &Merl, args: &InfoArgs) -> Vec<Lookup> {
    args.at
        .iter()
        .map(|&p| {
            let r = p.map(f64::to_radians);
            let i = dir_from_spherical(r[0], r[1]);
            let o = dir_from_spherical(r[2], r[3]);
            let hd = dirs_to_half_diff(i, o);
            let cell = cell_of(i, o);
            let value = if args.trilinear {
                m.lookup_trilinear(i, o)
            } else {
                m.lookup(i, o)
            };
            Lookup {
                pair_deg: p,
                half_diff_deg: hd.map(|h| {
                    [
                        h.theta_h.to_degrees(),
                        h.theta_d.to_degrees(),
                        h.phi_d.to_degrees(),
                    ]
                }),
                cell,
                bins: cell.map(|c| {
                    let (a, b, d) = split_index(c);
                    [a, b, d]
                }),
                mode: if args.trilinear {
                    "trilinear"
                } else {
                    "nearest"
                },
                value,
            }
        })
        .collect()
}

fn print_table(out: &mut impl Write, info: &Info<'_>, stats: &MerlStats) -> std::io::Result<()> {
    writeln!(out, "file         {}", info.file)?;
    writeln!(
        out,
        "size         {} bytes (a MERL file is {FILE_BYTES})",
        info.size
    )?;
    writeln!(
        out,
        "header       ({}, {}, {})",
        info.header[0], info.header[1], info.header[2]
    )?;
    writeln!(out, "sha256       {}", info.sha256)?;
    writeln!(
        out,
        "valid cells  {} of {} ({:.2} %); invalid {}",
        stats.valid_cells,
        CELLS,
        100.0 * stats.valid_cells as f64 / CELLS as f64,
        stats.invalid_cells
    )?;
    writeln!(
        out,
        "{:<7} {:>12} {:>12} {:>12}   {:>12} {:>12} {:>12}",
        "channel", "min 1/sr", "mean 1/sr", "max 1/sr", "raw min", "raw mean", "raw max"
    )?;
    for ((name, s), r) in CHANNELS.iter().zip(&stats.scaled).zip(&stats.raw) {
        writeln!(
            out,
            "{:<7} {:>12.6} {:>12.6} {:>12.6}   {:>12.4} {:>12.4} {:>12.4}",
            name, s.min, s.mean, s.max, r.min, r.mean, r.max
        )?;
    }
    for l in &info.at {
        let p = l.pair_deg;
        let where_ = match (l.half_diff_deg, l.bins) {
            (Some(h), Some(b)) => format!(
                "θh {:.4}° θd {:.4}° φd {:.4}° → cell {} (bins {}, {}, {})",
                h[0],
                h[1],
                h[2],
                l.cell.unwrap_or(0),
                b[0],
                b[1],
                b[2]
            ),
            _ => "below the horizon".to_string(),
        };
        let v = match l.value {
            Some(v) => format!("({:.6}, {:.6}, {:.6}) 1/sr", v[0], v[1], v[2]),
            None => "no value (invalid cell or below the horizon)".to_string(),
        };
        writeln!(
            out,
            "at θi {}° φi {}° θo {}° φo {}°: {where_}: {} {v}",
            p[0], p[1], p[2], p[3], l.mode
        )?;
    }
    Ok(())
}

/// Run `facetfit info`.
pub fn run(args: InfoArgs) -> anyhow::Result<()> {
    let size = std::fs::metadata(&args.file)
        .with_context(|| format!("cannot open {}", args.file.display()))?
        .len();
    let m = Merl::from_file(&args.file).with_context(|| args.file.display().to_string())?;
    let stats = *m.stats();
    let info = Info {
        file: args.file.display().to_string(),
        size,
        header: DIMS,
        sha256: m.sha256_hex(),
        cells: CELLS,
        valid_cells: stats.valid_cells,
        invalid_cells: stats.invalid_cells,
        scaled: &stats.scaled,
        raw: &stats.raw,
        at: lookups(&m, &args),
    };
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&info)?)?;
    } else {
        print_table(&mut out, &info, &stats)?;
    }
    Ok(())
}
