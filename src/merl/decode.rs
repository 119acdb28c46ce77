//! Decoding MERL bytes: the header and length checks, the one-pass little-endian decode with
//! its NaN/Inf tally, and the incremental [`MerlDecoder`] for streamed uploads.
//!
//! Owns: bytes → raw table. Must not touch: per-cell validity and statistics (in `mod.rs`).

use sha2::{Digest, Sha256};

use super::{CELLS, DIMS, FILE_BYTES, HEADER_BYTES, Merl, MerlError, ValuePos};

/// The header as three little-endian i32.
fn read_dims(h: &[u8; HEADER_BYTES]) -> [i32; 3] {
    std::array::from_fn(|k| {
        i32::from_le_bytes([h[4 * k], h[4 * k + 1], h[4 * k + 2], h[4 * k + 3]])
    })
}

fn check_dims(h: &[u8; HEADER_BYTES]) -> Result<(), MerlError> {
    let dims = read_dims(h);
    if dims == DIMS {
        Ok(())
    } else {
        Err(MerlError::BadHeader { dims })
    }
}

fn check_len(len: u64) -> Result<(), MerlError> {
    use std::cmp::Ordering;
    match len.cmp(&(FILE_BYTES as u64)) {
        Ordering::Less => Err(MerlError::TooShort { len }),
        Ordering::Greater => Err(MerlError::TooLong { len }),
        Ordering::Equal => Ok(()),
    }
}

/// The header first (a file that is not MERL at all is best told so), then the length.
pub(super) fn check_header_and_len(bytes: &[u8]) -> Result<(), MerlError> {
    if let Some((h, _)) = bytes.split_first_chunk::<HEADER_BYTES>() {
        check_dims(h)?;
    }
    check_len(bytes.len() as u64)
}

/// Tally of NaN and ±Inf values, with the first one's position.
#[derive(Debug, Default)]
pub(super) struct NonFinite {
    count: u64,
    nan: u64,
    first: Option<usize>,
}

impl NonFinite {
    #[inline]
    pub(super) fn note(&mut self, k: usize, v: f64) {
        if !v.is_finite() {
            self.count += 1;
            if v.is_nan() {
                self.nan += 1;
            }
            if self.first.is_none() {
                self.first = Some(k);
            }
        }
    }

    pub(super) fn check(&self) -> Result<(), MerlError> {
        match self.first {
            None => Ok(()),
            Some(k) => Err(MerlError::NonFinite {
                count: self.count,
                nan: self.nan,
                first: ValuePos::from_value_index(k),
            }),
        }
    }
}

/// Decode `src` (whole 8-byte values) onto the end of `dst`, tallying non-finite values;
/// `base` is the value index of `src[0]`.
#[inline]
fn decode_into(src: &[[u8; 8]], dst: &mut Vec<f64>, base: usize, nf: &mut NonFinite) {
    dst.extend(src.iter().map(|b| f64::from_le_bytes(*b)));
    // A separate pass over the freshly written (cache-hot) values keeps the decode loop
    // branch-free and vectorisable.
    if dst[dst.len() - src.len()..].iter().any(|v| !v.is_finite()) {
        for (k, v) in dst[dst.len() - src.len()..].iter().enumerate() {
            nf.note(base + k, *v);
        }
    }
}

/// Decode a whole body (the bytes after the header, exactly 3 · 1,458,000 values: the caller
/// checked the length) into a new table.
pub(super) fn decode_body(body: &[u8]) -> Result<Vec<f64>, MerlError> {
    let (values, _) = body.as_chunks::<8>();
    let mut data = Vec::with_capacity(3 * CELLS);
    let mut nf = NonFinite::default();
    // in 64 KiB blocks, so that the non-finite check reads cache-hot values
    const BLOCK: usize = 64 * 1024 / 8;
    for (k, block) in values[..values.len().min(3 * CELLS)]
        .chunks(BLOCK)
        .enumerate()
    {
        decode_into(block, &mut data, k * BLOCK, &mut nf);
    }
    nf.check()?;
    Ok(data)
}

/// An incremental parser for a MERL file arriving in chunks (an upload stream): push each
/// chunk as it comes, then [`MerlDecoder::finish`]. It decodes into the table as bytes arrive
/// (no buffer of the whole file), hashes them, and fails at the first chunk once the header is
/// known to be wrong; excess bytes past the expected size are counted, not stored, so the
/// error can say by how much the file is too long.
#[derive(Debug)]
pub struct MerlDecoder {
    header: [u8; HEADER_BYTES],
    header_len: usize,
    carry: [u8; 8],
    carry_len: usize,
    data: Vec<f64>,
    total: u64,
    hasher: Sha256,
    nonfinite: NonFinite,
}

impl Default for MerlDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl MerlDecoder {
    /// A decoder expecting the first byte of a file.
    pub fn new() -> Self {
        MerlDecoder {
            header: [0; HEADER_BYTES],
            header_len: 0,
            carry: [0; 8],
            carry_len: 0,
            data: Vec::new(),
            total: 0,
            hasher: Sha256::new(),
            nonfinite: NonFinite::default(),
        }
    }

    /// Bytes pushed so far.
    pub fn bytes_seen(&self) -> u64 {
        self.total
    }

    /// Feed the next chunk. Errs as soon as the header is complete and wrong
    /// ([`MerlError::BadHeader`]); every other problem is reported by `finish`.
    pub fn push(&mut self, mut chunk: &[u8]) -> Result<(), MerlError> {
        self.total += chunk.len() as u64;
        self.hasher.update(chunk);
        if self.header_len < HEADER_BYTES {
            let take = (HEADER_BYTES - self.header_len).min(chunk.len());
            self.header[self.header_len..self.header_len + take].copy_from_slice(&chunk[..take]);
            self.header_len += take;
            chunk = &chunk[take..];
            if self.header_len < HEADER_BYTES {
                return Ok(());
            }
            check_dims(&self.header)?;
            self.data.reserve_exact(3 * CELLS);
        }
        // Complete a value split across chunks.
        if self.carry_len > 0 && !chunk.is_empty() {
            let take = (8 - self.carry_len).min(chunk.len());
            self.carry[self.carry_len..self.carry_len + take].copy_from_slice(&chunk[..take]);
            self.carry_len += take;
            chunk = &chunk[take..];
            if self.carry_len == 8 {
                self.carry_len = 0;
                let one = [self.carry];
                self.decode(&one);
            }
        }
        let (values, rest) = chunk.as_chunks::<8>();
        self.decode(values);
        if !rest.is_empty() {
            self.carry[..rest.len()].copy_from_slice(rest);
            self.carry_len = rest.len();
        }
        Ok(())
    }

    /// Decode whole values, ignoring those past the table's end (counted in `total`).
    fn decode(&mut self, values: &[[u8; 8]]) {
        let room = 3 * CELLS - self.data.len();
        let values = &values[..values.len().min(room)];
        if !values.is_empty() {
            let base = self.data.len();
            decode_into(values, &mut self.data, base, &mut self.nonfinite);
        }
    }

    /// The end of the input: check the length, the values and the cells, and return the table.
    pub fn finish(self) -> Result<Merl, MerlError> {
        check_len(self.total)?;
        self.nonfinite.check()?;
        Merl::validated(self.data, self.hasher.finalize().into())
    }
}
