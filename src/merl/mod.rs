//! The MERL `.binary` format: parse and validate, write (from a model or an NBRDF network),
//! Rusinkiewicz half/difference coordinates, nearest-cell and trilinear lookup.
//!
//! Owns: the byte layout and the index mapping of `docs/merl-format.md`. Must not touch:
//! fitting, storage, HTTP.
//!
//! A file is a 12-byte header of three little-endian `i32` (90, 90, 180) = (θh, θd, φd bins),
//! then 3 × 1,458,000 little-endian `f64`, channel-major (all red, then green, then blue),
//! φd fastest and θh slowest within a channel. A cell is *invalid* (unmeasured) when any of
//! its three channels is negative; raw values times [`SCALE`] are BRDF values in 1/sr.

mod coords;
mod decode;
mod lookup;
mod nbrdf;
mod write;

/// Directions are the model core's vectors (local frame, n = (0, 0, 1)).
pub use crate::brdf::Vec3;
pub use coords::{
    HalfDiff, dir_from_spherical, dirs_to_half_diff, half_diff_to_dirs, half_diff_to_std,
    std_to_half_diff,
};
pub use decode::MerlDecoder;
pub use lookup::{
    cell_centre, cell_centre_dirs, cell_index, cell_of, centre_below_horizon, flat_index,
    phi_d_centre, phi_d_index, split_index, theta_d_centre, theta_d_index, theta_h_centre,
    theta_h_index,
};
pub use nbrdf::{Nbrdf, NbrdfError};
pub use write::SynthOptions;

use serde::Serialize;
use sha2::{Digest, Sha256};

/// Number of θh bins.
pub const N_THETA_H: usize = 90;
/// Number of θd bins.
pub const N_THETA_D: usize = 90;
/// Number of φd bins (φd ∈ [0, π) after folding by reciprocity).
pub const N_PHI_D: usize = 180;
/// Cells per channel: 90 · 90 · 180.
pub const CELLS: usize = N_THETA_H * N_THETA_D * N_PHI_D;
/// The header: three little-endian `i32`.
pub const HEADER_BYTES: usize = 12;
/// The exact size of every MERL file: 12 + 3 · 1,458,000 · 8.
pub const FILE_BYTES: usize = HEADER_BYTES + 3 * CELLS * 8;
/// The header's dimensions, in file order.
pub const DIMS: [i32; 3] = [N_THETA_H as i32, N_THETA_D as i32, N_PHI_D as i32];
/// Raw value × scale = BRDF in 1/sr, per channel (R 1/1500, G 1.15/1500, B 1.66/1500).
pub const SCALE: [f64; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];
/// Channel names, for messages.
pub const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// What a valid file looks like, appended to every format error so that a user who uploaded
/// the wrong thing learns what the right thing is.
const VALID_FILE: &str = "a MERL .binary file is exactly 34,992,012 bytes: a 12-byte header of \
    three little-endian int32 (90, 90, 180), then 3 × 1,458,000 little-endian float64 values, \
    all red, then all green, then all blue; measured values are finite and ≥ 0, unmeasured \
    cells negative (conventionally −1)";

/// Where one value sits in a file: its channel and its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ValuePos {
    /// 0 red, 1 green, 2 blue.
    pub channel: usize,
    /// Flat cell index within the channel.
    pub cell: usize,
}

impl ValuePos {
    /// From the position of a value among the 3 · 1,458,000 doubles.
    pub fn from_value_index(k: usize) -> Self {
        ValuePos {
            channel: k / CELLS,
            cell: k % CELLS,
        }
    }

    /// Byte offset of the value in the file.
    pub fn byte_offset(&self) -> usize {
        HEADER_BYTES + 8 * (self.channel * CELLS + self.cell)
    }
}

impl std::fmt::Display for ValuePos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (ih, id, ip) = split_index(self.cell);
        write!(
            f,
            "{} channel, cell {} (θh bin {ih}, θd bin {id}, φd bin {ip}), byte offset {}",
            CHANNELS.get(self.channel).copied().unwrap_or("?"),
            self.cell,
            grouped(self.byte_offset() as u64)
        )
    }
}

/// Thousands separators, for byte counts in messages.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (k, ch) in s.chars().enumerate() {
        if k > 0 && (s.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

/// "1 byte", "1,000 bytes".
fn nbytes(n: u64) -> String {
    if n == 1 {
        "1 byte".to_string()
    } else {
        format!("{} bytes", grouped(n))
    }
}

fn header_hint(dims: &[i32; 3]) -> &'static str {
    let swapped = dims.map(i32::swap_bytes);
    if swapped == DIMS {
        " (these are (90, 90, 180) byte-swapped: the file was written big-endian)"
    } else if dims.iter().map(|&d| i128::from(d)).product::<i128>() == CELLS as i128 {
        " (the product is right but the order is not; MERL's order is (θh, θd, φd))"
    } else {
        ""
    }
}

/// Everything that can be wrong with a MERL file, each with its own message. The Display text
/// is meant for users (the service shows it with HTTP 422): it says what is wrong, where, and
/// what a valid file looks like.
#[derive(Debug, thiserror::Error)]
pub enum MerlError {
    /// Fewer bytes than a MERL file has.
    #[error(
        "not a MERL file: it is {}, {} shorter than a MERL file (truncated?); {VALID_FILE}",
        nbytes(*len),
        nbytes((FILE_BYTES as u64).saturating_sub(*len))
    )]
    TooShort {
        /// The file's length.
        len: u64,
    },
    /// More bytes than a MERL file has.
    #[error(
        "not a MERL file: it is {}, {} longer than a MERL file; {VALID_FILE}",
        nbytes(*len),
        nbytes(len.saturating_sub(FILE_BYTES as u64))
    )]
    TooLong {
        /// The file's length.
        len: u64,
    },
    /// The header is not (90, 90, 180).
    #[error(
        "not a MERL file: its header reads ({}, {}, {}), not (90, 90, 180){}; {VALID_FILE}",
        dims[0], dims[1], dims[2], header_hint(dims)
    )]
    BadHeader {
        /// The three header integers as read (little-endian).
        dims: [i32; 3],
    },
    /// Some values are NaN or ±Inf.
    #[error(
        "the file holds {count} non-finite value{} ({nan} NaN, {inf} ±Inf); the first is in the \
         {first}; {VALID_FILE}",
        if *count == 1 { "" } else { "s" }, inf = count.saturating_sub(*nan)
    )]
    NonFinite {
        /// How many values are NaN or ±Inf.
        count: u64,
        /// How many of them are NaN.
        nan: u64,
        /// The first one, in file order.
        first: ValuePos,
    },
    /// One channel is negative everywhere, so no cell can be valid.
    #[error(
        "the {} channel has no valid value: all of its 1,458,000 values are negative \
         (negative marks an unmeasured cell); {VALID_FILE}",
        CHANNELS.get(*channel).copied().unwrap_or("?")
    )]
    ChannelAllInvalid {
        /// 0 red, 1 green, 2 blue.
        channel: usize,
    },
    /// Every cell has some negative channel.
    #[error(
        "the file is entirely invalid: each of its 1,458,000 cells has a negative value in some \
         channel (negative marks an unmeasured cell), so it holds no measurement; a real MERL \
         file has about 1.1 million valid cells; {VALID_FILE}"
    )]
    NoValidCells,
    /// Reading the input failed. The I/O error is part of the message and deliberately not a
    /// `source()`, so that error chains (`{:#}`) do not print it twice.
    #[error("could not read the MERL data: {0}")]
    Io(std::io::Error),
    /// A value table of the wrong length was handed to the constructor.
    #[error("a MERL table holds 3 × 1,458,000 = 4,374,000 values, not {0}")]
    WrongValueCount(usize),
    /// A model handed to the writer returned a value that cannot be stored.
    #[error(
        "the model returned {value} for the {} channel at cell {cell} (θh bin {}, θd bin {}, \
         φd bin {}); a stored BRDF value must be finite and ≥ 0",
        CHANNELS.get(*channel).copied().unwrap_or("?"),
        split_index(*cell).0, split_index(*cell).1, split_index(*cell).2
    )]
    ModelValue {
        /// Flat cell index.
        cell: usize,
        /// 0 red, 1 green, 2 blue.
        channel: usize,
        /// The offending value (1/sr).
        value: f64,
    },
    /// Writer options out of range.
    #[error("invalid synthesis option: {0}")]
    BadOption(String),
}

/// Minimum, mean and maximum of one channel over the valid cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelStats {
    /// Smallest value.
    pub min: f64,
    /// Mean value.
    pub mean: f64,
    /// Largest value.
    pub max: f64,
}

impl From<std::io::Error> for MerlError {
    fn from(e: std::io::Error) -> Self {
        MerlError::Io(e)
    }
}

impl ChannelStats {
    fn scaled(self, s: f64) -> ChannelStats {
        ChannelStats {
            min: self.min * s,
            mean: self.mean * s,
            max: self.max * s,
        }
    }
}

/// The summary of a validated table. Statistics are over valid cells only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MerlStats {
    /// Cells whose three channels are all ≥ 0.
    pub valid_cells: usize,
    /// Cells with some negative channel (unmeasured).
    pub invalid_cells: usize,
    /// Per channel (R, G, B), raw stored values.
    pub raw: [ChannelStats; 3],
    /// Per channel (R, G, B), scaled to BRDF values in 1/sr.
    pub scaled: [ChannelStats; 3],
}

/// A parsed, validated MERL BRDF table: raw doubles, channel-major; scale factors applied on
/// lookup. Holds at least one valid cell and no NaN or ±Inf, by construction.
#[derive(Debug, Clone)]
pub struct Merl {
    data: Vec<f64>,
    stats: MerlStats,
    sha256: [u8; 32],
}

impl Merl {
    /// Parse and validate a whole file held in memory. This is the upload contract: every
    /// [`MerlError`] says in its Display what is wrong and what a valid file looks like.
    ///
    /// The bytes are decoded straight into the table in one pass (no copy of them is made) while
    /// a scoped thread of its own hashes them (sha256): the two take ~30 and ~20 ms on a 35 MB
    /// file. It is a plain thread, not rayon's pool (hashing on the pool made an upload wait
    /// behind any fit occupying it); when no thread can be started, the hash runs here after
    /// the decode.
    pub fn from_bytes(bytes: &[u8]) -> Result<Merl, MerlError> {
        decode::check_header_and_len(bytes)?;
        let digest = || -> [u8; 32] { Sha256::digest(bytes).into() };
        let (data, sha) = std::thread::scope(|s| {
            let hasher = std::thread::Builder::new()
                .name("merl-sha256".into())
                .spawn_scoped(s, digest);
            let data = decode::decode_body(&bytes[HEADER_BYTES..]);
            let sha = match hasher {
                Ok(h) => h.join().unwrap_or_else(|_| digest()),
                Err(_) => digest(),
            };
            (data, sha)
        });
        Merl::validated(data?, sha)
    }

    /// Parse and validate from a reader (a file, a socket), decoding in 64 KiB chunks with no
    /// copy of the whole file; see [`MerlDecoder`] for pushing chunks yourself.
    pub fn from_reader<R: std::io::Read>(mut reader: R) -> Result<Merl, MerlError> {
        let mut dec = MerlDecoder::new();
        let mut buf = vec![0u8; 64 * 1024];
        loop {
            let n = match reader.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e.into()),
            };
            dec.push(&buf[..n])?;
        }
        dec.finish()
    }

    /// Parse and validate a file on disk.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Merl, MerlError> {
        let f = std::fs::File::open(path)?;
        Merl::from_reader(f)
    }

    /// Build from a channel-major table of 3 · 1,458,000 raw doubles (validated like a file;
    /// the sha256 is that of the bytes [`Merl::to_bytes`] would write).
    pub(crate) fn from_raw(data: Vec<f64>) -> Result<Merl, MerlError> {
        if data.len() != 3 * CELLS {
            return Err(MerlError::WrongValueCount(data.len()));
        }
        let mut nf = decode::NonFinite::default();
        for (k, v) in data.iter().enumerate() {
            nf.note(k, *v);
        }
        nf.check()?;
        let mut h = Sha256::new();
        h.update(header_bytes());
        let mut buf = Vec::with_capacity(8 * 4096);
        for chunk in data.chunks(4096) {
            buf.clear();
            for v in chunk {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            h.update(&buf);
        }
        Merl::validated(data, h.finalize().into())
    }

    /// Finite values are established; check validity per cell and per channel, and summarise.
    fn validated(data: Vec<f64>, sha256: [u8; 32]) -> Result<Merl, MerlError> {
        let (r, rest) = data.split_at(CELLS);
        let (g, b) = rest.split_at(CELLS);
        let mut any_nonneg = [false; 3];
        let mut valid = 0usize;
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        let mut sum = [0.0f64; 3];
        for ((&vr, &vg), &vb) in r.iter().zip(g).zip(b) {
            let v = [vr, vg, vb];
            let ok = [vr >= 0.0, vg >= 0.0, vb >= 0.0];
            for c in 0..3 {
                any_nonneg[c] |= ok[c];
            }
            if ok[0] && ok[1] && ok[2] {
                valid += 1;
                for c in 0..3 {
                    min[c] = min[c].min(v[c]);
                    max[c] = max[c].max(v[c]);
                    sum[c] += v[c];
                }
            }
        }
        if let Some(channel) = any_nonneg.iter().position(|&a| !a) {
            return Err(MerlError::ChannelAllInvalid { channel });
        }
        if valid == 0 {
            return Err(MerlError::NoValidCells);
        }
        let chans = [r, g, b];
        let mean = |c: usize| {
            let m = sum[c] / valid as f64;
            if m.is_finite() {
                return m;
            }
            // the sum exceeds the double range (values near f64::MAX): again with every value
            // scaled by 2^-32 (exact), which keeps a sum of 1,458,000 of them finite
            let k = 2f64.powi(32);
            let mut s = 0.0;
            for cell in 0..CELLS {
                if chans.iter().all(|ch| ch[cell] >= 0.0) {
                    s += chans[c][cell] / k;
                }
            }
            s / valid as f64 * k
        };
        let raw: [ChannelStats; 3] = std::array::from_fn(|c| ChannelStats {
            min: min[c],
            mean: mean(c),
            max: max[c],
        });
        let stats = MerlStats {
            valid_cells: valid,
            invalid_cells: CELLS - valid,
            raw,
            scaled: std::array::from_fn(|c| raw[c].scaled(SCALE[c])),
        };
        Ok(Merl {
            data,
            stats,
            sha256,
        })
    }

    /// The 3 · 1,458,000 raw doubles, channel-major (R, then G, then B).
    pub fn raw(&self) -> &[f64] {
        &self.data
    }

    /// Valid-cell count and per-channel statistics.
    pub fn stats(&self) -> &MerlStats {
        &self.stats
    }

    /// The sha256 of the file's bytes (the material's identity in the store).
    pub fn sha256(&self) -> [u8; 32] {
        self.sha256
    }

    /// The sha256 as lowercase hex.
    pub fn sha256_hex(&self) -> String {
        hex::encode(self.sha256)
    }

    /// Whether a cell holds a measurement (all three channels ≥ 0).
    pub fn is_valid(&self, cell: usize) -> bool {
        self.cell_value(cell).is_some()
    }
}

/// The 12 header bytes of every MERL file.
pub(crate) fn header_bytes() -> [u8; HEADER_BYTES] {
    let mut h = [0u8; HEADER_BYTES];
    for (k, d) in DIMS.iter().enumerate() {
        h[4 * k..4 * k + 4].copy_from_slice(&d.to_le_bytes());
    }
    h
}
