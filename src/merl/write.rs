//! Writing MERL files: serialise a [`Merl`] to bytes or a file, and build tables from a BRDF
//! closure or an NBRDF network at every cell's bin centre, with optional seeded noise and
//! extra invalid cells.
//!
//! Owns: raw table → bytes, and model → raw table. Must not touch: parsing (a written table is
//! validated by the same code as a parsed one).

use std::io::Write;

use rayon::prelude::*;

use super::lookup::{cell_centre, cell_centre_dirs};
use super::{CELLS, FILE_BYTES, Merl, MerlError, Nbrdf, SCALE, Vec3, header_bytes};

/// Options of the synthetic writer.
///
/// Noise is multiplicative and log-normal, independent per cell and channel:
/// `value × exp(noise·z − noise²/2)` with z ~ N(0, 1), so values stay ≥ 0 and the mean factor
/// is exactly 1 (for small `noise` this is `value × (1 + noise·z)` to first order). `drop` is
/// the probability that a cell above the horizon is written invalid (−1 in all channels), as
/// unmeasured cells are in real files. Both come from a per-cell random stream derived from
/// (`seed`, cell index), so the output does not depend on thread scheduling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthOptions {
    /// Log-normal noise level (σ of the log of the factor), ≥ 0; 0 writes exact values.
    pub noise: f64,
    /// Fraction of valid cells made invalid, in [0, 1).
    pub drop: f64,
    /// Seed of the per-cell streams.
    pub seed: u64,
}

impl Default for SynthOptions {
    /// Exact values, no extra invalid cells.
    fn default() -> Self {
        SynthOptions {
            noise: 0.0,
            drop: 0.0,
            seed: 0,
        }
    }
}

impl SynthOptions {
    fn check(&self) -> Result<(), MerlError> {
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Err(MerlError::BadOption(format!(
                "noise must be a finite number ≥ 0, got {}",
                self.noise
            )));
        }
        if !(self.drop >= 0.0 && self.drop < 1.0) {
            return Err(MerlError::BadOption(format!(
                "drop must be in [0, 1), got {}",
                self.drop
            )));
        }
        Ok(())
    }
}

/// SplitMix64 step: a small, well-mixed counter-based generator for per-cell streams.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The random stream of one cell, a function of (seed, cell) only.
struct CellStream(u64);

impl CellStream {
    fn new(seed: u64, cell: usize) -> Self {
        let mut s = seed;
        let a = splitmix(&mut s);
        CellStream(a ^ (cell as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (splitmix(&mut self.0) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two independent standard normals (Box–Muller).
    fn normals(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        (r * c, r * s)
    }
}

/// The value of a cell's three channels, in 1/sr, or `None` to write it invalid.
type CellFn<'a> = dyn Fn(usize) -> Option<[f64; 3]> + Sync + 'a;

/// Fill every cell in parallel from `value(cell)`, apply noise and drop, divide by the scale
/// factors, validate.
fn synthesise(value: &CellFn<'_>, opts: &SynthOptions) -> Result<Merl, MerlError> {
    opts.check()?;
    let mut data = vec![0.0f64; 3 * CELLS];
    let (r, rest) = data.split_at_mut(CELLS);
    let (g, b) = rest.split_at_mut(CELLS);
    r.par_iter_mut()
        .zip(g.par_iter_mut())
        .zip(b.par_iter_mut())
        .enumerate()
        .with_min_len(1024)
        .try_for_each(|(cell, ((r, g), b))| -> Result<(), MerlError> {
            let out = match value(cell) {
                None => [-1.0; 3],
                Some(v) => {
                    for (channel, &x) in v.iter().enumerate() {
                        if !(x.is_finite() && x >= 0.0) {
                            return Err(MerlError::ModelValue {
                                cell,
                                channel,
                                value: x,
                            });
                        }
                    }
                    noisy(v, cell, opts)
                }
            };
            *r = out[0];
            *g = out[1];
            *b = out[2];
            Ok(())
        })?;
    Merl::from_raw(data)
}

/// Raw stored values of a valid cell after drop and noise.
fn noisy(v: [f64; 3], cell: usize, opts: &SynthOptions) -> [f64; 3] {
    let raw = [v[0] / SCALE[0], v[1] / SCALE[1], v[2] / SCALE[2]];
    if opts.noise == 0.0 && opts.drop == 0.0 {
        return raw;
    }
    let mut s = CellStream::new(opts.seed, cell);
    if s.uniform() < opts.drop {
        return [-1.0; 3];
    }
    if opts.noise == 0.0 {
        return raw;
    }
    let (z0, z1) = s.normals();
    let (z2, _) = s.normals();
    let k = -0.5 * opts.noise * opts.noise;
    [
        raw[0] * (opts.noise * z0 + k).exp(),
        raw[1] * (opts.noise * z1 + k).exp(),
        raw[2] * (opts.noise * z2 + k).exp(),
    ]
}

impl Merl {
    /// A table from a BRDF `f(i, o)` in 1/sr, evaluated at each cell's bin centre
    /// ([`cell_centre_dirs`]: θh = ((i+½)/90)²·90°, θd = (j+½)°, φd = (k+½)°, φh = 0) and
    /// divided by the scale factors. Cells whose centre has i or o at or below the horizon are
    /// written −1 in all channels (f is not called there). Runs on rayon's pool; the result is
    /// the same for any thread count. Errs if `f` returns a negative or non-finite value (when
    /// several cells are bad, which one the error names depends on scheduling), or if the table
    /// ends up without valid cells.
    pub fn from_fn<F>(f: F, opts: &SynthOptions) -> Result<Merl, MerlError>
    where
        F: Fn(Vec3, Vec3) -> [f64; 3] + Sync,
    {
        let value = |cell: usize| {
            let (i, o) = cell_centre_dirs(cell);
            if i.z > 0.0 && o.z > 0.0 {
                Some(f(i, o))
            } else {
                None
            }
        };
        synthesise(&value, opts)
    }

    /// A measured-like table from an NBRDF network, evaluated at each cell's bin centre in
    /// half/difference coordinates (the network's own input), with the same horizon mask as
    /// [`Merl::from_fn`]. A network output below 0 (its `exp(·) − 1` output layer can dip
    /// slightly under 0 where the BRDF is ≈ 0) is stored as 0; the count of such values is
    /// returned so that callers can report it.
    pub fn from_nbrdf(net: &Nbrdf, opts: &SynthOptions) -> Result<(Merl, u64), MerlError> {
        let floored = std::sync::atomic::AtomicU64::new(0);
        let value = |cell: usize| {
            let (i, o) = cell_centre_dirs(cell);
            if !(i.z > 0.0 && o.z > 0.0) {
                return None;
            }
            let hd = cell_centre(cell);
            let mut v = net.eval_half_diff(hd.theta_h, hd.theta_d, hd.phi_d);
            for x in &mut v {
                if *x < 0.0 {
                    *x = 0.0;
                    floored.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            }
            Some(v)
        };
        let merl = synthesise(&value, opts)?;
        Ok((merl, floored.into_inner()))
    }

    /// The file's bytes: header, then the channel-major little-endian doubles.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(FILE_BYTES);
        out.extend_from_slice(&header_bytes());
        for v in self.raw() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Write the file to `w` (buffered internally, in 64 KiB blocks).
    pub fn write_to<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        w.write_all(&header_bytes())?;
        let mut buf = Vec::with_capacity(64 * 1024);
        for block in self.raw().chunks(8 * 1024) {
            buf.clear();
            for v in block {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        w.flush()
    }

    /// Write the file to `path` (created or truncated).
    pub fn write_file(&self, path: impl AsRef<std::path::Path>) -> std::io::Result<()> {
        self.write_to(std::fs::File::create(path)?)
    }
}
