//! The MERL index mapping (docs/merl-format.md §1.4), bin centres, and lookups in a [`Merl`]
//! table: the reference nearest cell, and trilinear interpolation between bin centres as an
//! option.
//!
//! Owns: (θh, θd, φd) ↔ cell index, and the bin-centre convention (docs/merl-format.md §2).
//! Must not touch: parsing or writing bytes.

use std::f64::consts::{FRAC_PI_2, PI};

use super::coords::{HalfDiff, dirs_to_half_diff, half_diff_to_dirs};
use super::{CELLS, Merl, N_PHI_D, N_THETA_D, N_THETA_H, SCALE, Vec3};

/// θh → its bin, the reference's non-linear mapping: `floor(sqrt((θh/(π/2))·90·90))`,
/// 0 for θh ≤ 0 (and for NaN), clamped to 89. Bin i covers θh ∈ [(i/90)²·90°, ((i+1)/90)²·90°).
pub fn theta_h_index(theta_h: f64) -> usize {
    if theta_h.is_nan() || theta_h <= 0.0 {
        return 0;
    }
    let t = ((theta_h / FRAC_PI_2) * N_THETA_H as f64 * N_THETA_H as f64).sqrt();
    // `as` truncates toward zero and saturates, so this is the reference's (int) cast.
    (t as usize).min(N_THETA_H - 1)
}

/// θd → its bin, linear 1° bins: `floor(θd/(π/2)·90)`, negative → 0, clamped to 89.
pub fn theta_d_index(theta_d: f64) -> usize {
    if theta_d.is_nan() || theta_d <= 0.0 {
        return 0;
    }
    ((theta_d / FRAC_PI_2 * N_THETA_D as f64) as usize).min(N_THETA_D - 1)
}

/// φd → its bin: folded by reciprocity (φd < 0 → φd + π), then `floor(φd/π·180)` clamped to
/// [0, 179] (so φd = π exactly lands in 179). MERL stores only [0, π).
pub fn phi_d_index(phi_d: f64) -> usize {
    let p = if phi_d < 0.0 { phi_d + PI } else { phi_d };
    if p.is_nan() || p <= 0.0 {
        return 0;
    }
    ((p / PI * N_PHI_D as f64) as usize).min(N_PHI_D - 1)
}

/// The flat index within one channel: φd varies fastest, θh slowest
/// (`phi_d + theta_d·180 + theta_h·180·90`).
pub const fn flat_index(theta_h: usize, theta_d: usize, phi_d: usize) -> usize {
    phi_d + theta_d * N_PHI_D + theta_h * N_PHI_D * N_THETA_D
}

/// The three bin indices (θh, θd, φd) of a flat cell index; inverse of [`flat_index`].
pub const fn split_index(cell: usize) -> (usize, usize, usize) {
    (
        cell / (N_PHI_D * N_THETA_D),
        (cell / N_PHI_D) % N_THETA_D,
        cell % N_PHI_D,
    )
}

/// The cell of half/difference angles under the reference mapping.
pub fn cell_index(theta_h: f64, theta_d: f64, phi_d: f64) -> usize {
    flat_index(
        theta_h_index(theta_h),
        theta_d_index(theta_d),
        phi_d_index(phi_d),
    )
}

/// The cell of a direction pair (nearest-cell reference semantics). Cheap: no trigonometric
/// rotation, three `atan2` and two `sqrt` (see [`dirs_to_half_diff`]).
///
/// `None` when either direction is at or below the horizon (z ≤ 0), is zero or not finite:
/// the table holds no BRDF value there, whatever the cell's content.
pub fn cell_of(i: Vec3, o: Vec3) -> Option<usize> {
    if !(i.z > 0.0 && o.z > 0.0) {
        return None;
    }
    let hd = dirs_to_half_diff(i, o)?;
    Some(cell_index(hd.theta_h, hd.theta_d, hd.phi_d))
}

/// Bin-centre θh of θh bin `i`: ((i + ½)/90)²·90° (radians).
pub fn theta_h_centre(i: usize) -> f64 {
    let u = (i as f64 + 0.5) / N_THETA_H as f64;
    u * u * FRAC_PI_2
}

/// Bin-centre θd of θd bin `j`: (j + ½)° (radians).
pub fn theta_d_centre(j: usize) -> f64 {
    (j as f64 + 0.5) * FRAC_PI_2 / N_THETA_D as f64
}

/// Bin-centre φd of φd bin `k`: (k + ½)° (radians).
pub fn phi_d_centre(k: usize) -> f64 {
    (k as f64 + 0.5) * PI / N_PHI_D as f64
}

/// The bin-centre coordinates of a cell (docs/merl-format.md §2), with φh = 0.
pub fn cell_centre(cell: usize) -> HalfDiff {
    let (ih, id, ip) = split_index(cell);
    HalfDiff {
        theta_h: theta_h_centre(ih),
        phi_h: 0.0,
        theta_d: theta_d_centre(id),
        phi_d: phi_d_centre(ip),
    }
}

/// The bin centre of a cell as a direction pair (i, o), with φh = 0 (the half vector in the
/// xz-plane, so i and o are mirror images about the xz-plane's h). Used by the writer, and by
/// the fitter's cell-centre comparison mode: evaluating a model at this pair is evaluating it
/// where a synthetic file's value was computed. Either direction may lie below the horizon
/// (z ≤ 0); see [`centre_below_horizon`].
pub fn cell_centre_dirs(cell: usize) -> (Vec3, Vec3) {
    half_diff_to_dirs(&cell_centre(cell))
}

/// Whether the bin centre of a cell has i or o at or below the horizon (z ≤ 0): the cells a
/// file written from a model marks invalid.
pub fn centre_below_horizon(cell: usize) -> bool {
    let (i, o) = cell_centre_dirs(cell);
    !(i.z > 0.0 && o.z > 0.0)
}

/// Continuous bin coordinate whose integer values are bin centres, for interpolation.
fn continuous(hd: &HalfDiff) -> (f64, f64, f64) {
    let th = if hd.theta_h > 0.0 {
        ((hd.theta_h / FRAC_PI_2) * N_THETA_H as f64 * N_THETA_H as f64).sqrt()
    } else {
        0.0
    };
    let td = hd.theta_d.max(0.0) / FRAC_PI_2 * N_THETA_D as f64;
    let p = if hd.phi_d < 0.0 {
        hd.phi_d + PI
    } else {
        hd.phi_d
    };
    let pd = p.clamp(0.0, PI) / PI * N_PHI_D as f64;
    (th - 0.5, td - 0.5, pd - 0.5)
}

/// The two neighbouring bins and the weight of the upper one, clamped at the ends.
fn clamped_pair(u: f64, n: usize) -> [(usize, f64); 2] {
    let last = (n - 1) as f64;
    let u = u.clamp(0.0, last);
    let lo = u.floor();
    let w = u - lo;
    let lo = lo as usize;
    [(lo, 1.0 - w), ((lo + 1).min(n - 1), w)]
}

/// The two neighbouring φd bins, periodic: after folding, φd has period π, so bin 179's upper
/// neighbour is bin 0.
fn periodic_pair(u: f64, n: usize) -> [(usize, f64); 2] {
    let lo = u.floor();
    let w = u - lo;
    let lo = lo.rem_euclid(n as f64) as usize % n;
    [(lo, 1.0 - w), ((lo + 1) % n, w)]
}

impl Merl {
    /// The BRDF value (1/sr, scale factors applied) of a cell, or `None` when the cell is
    /// invalid (any channel negative). `cell` must be < 1,458,000 ([`CELLS`]); larger gives
    /// `None`.
    pub fn cell_value(&self, cell: usize) -> Option<[f64; 3]> {
        let raw = self.cell_raw(cell)?;
        if raw[0] >= 0.0 && raw[1] >= 0.0 && raw[2] >= 0.0 {
            Some([raw[0] * SCALE[0], raw[1] * SCALE[1], raw[2] * SCALE[2]])
        } else {
            None
        }
    }

    /// The raw stored doubles (R, G, B) of a cell, unscaled, negative when invalid; `None`
    /// when `cell` ≥ 1,458,000.
    pub fn cell_raw(&self, cell: usize) -> Option<[f64; 3]> {
        if cell >= CELLS {
            return None;
        }
        let d = self.raw();
        Some([d[cell], d[CELLS + cell], d[2 * CELLS + cell]])
    }

    /// The reference nearest-cell lookup: the BRDF (1/sr) of the cell of (i, o). `None` for an
    /// invalid cell and for directions at or below the horizon (see [`cell_of`]).
    pub fn lookup(&self, i: Vec3, o: Vec3) -> Option<[f64; 3]> {
        self.cell_value(cell_of(i, o)?)
    }

    /// Nearest-cell lookup by half/difference angles (φh ignored).
    pub fn lookup_half_diff(&self, hd: &HalfDiff) -> Option<[f64; 3]> {
        self.cell_value(cell_index(hd.theta_h, hd.theta_d, hd.phi_d))
    }

    /// Trilinear interpolation between the bin centres of the 8 surrounding cells, in index
    /// space (θh in its sqrt coordinate, θd and φd linear; θh and θd clamp at the table's ends,
    /// φd wraps with period π). Invalid neighbours are left out and the remaining weights
    /// renormalised; `None` when every neighbour with a non-zero weight is invalid, or the
    /// directions are at or below the horizon. At a bin centre it returns that cell's value.
    pub fn lookup_trilinear(&self, i: Vec3, o: Vec3) -> Option<[f64; 3]> {
        if !(i.z > 0.0 && o.z > 0.0) {
            return None;
        }
        let hd = dirs_to_half_diff(i, o)?;
        self.interpolate_half_diff(&hd)
    }

    /// Trilinear interpolation by half/difference angles; see [`Merl::lookup_trilinear`].
    pub fn interpolate_half_diff(&self, hd: &HalfDiff) -> Option<[f64; 3]> {
        if !(hd.theta_h.is_finite() && hd.theta_d.is_finite() && hd.phi_d.is_finite()) {
            return None;
        }
        let (uh, ud, up) = continuous(hd);
        if !(uh.is_finite() && ud.is_finite() && up.is_finite()) {
            return None;
        }
        let mut acc = [0.0; 3];
        let mut wsum = 0.0;
        for (ih, wh) in clamped_pair(uh, N_THETA_H) {
            for (id, wd) in clamped_pair(ud, N_THETA_D) {
                for (ip, wp) in periodic_pair(up, N_PHI_D) {
                    let w = wh * wd * wp;
                    if w == 0.0 {
                        continue;
                    }
                    if let Some(v) = self.cell_value(flat_index(ih, id, ip)) {
                        for c in 0..3 {
                            acc[c] += w * v[c];
                        }
                        wsum += w;
                    }
                }
            }
        }
        if wsum > 0.0 {
            Some([acc[0] / wsum, acc[1] / wsum, acc[2] / wsum])
        } else {
            None
        }
    }
}
