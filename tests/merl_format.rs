//! The MERL layout and index mapping pinned with hand-computed expectations
//! (docs/merl-format.md §1.3–1.5): scale factors, channel-major offsets, θh sqrt truncation, θd
//! linear bins, φd folding and clamping, the half/difference conversions, bin centres and the
//! trilinear option.

use std::f64::consts::PI;

use facetfit::merl::*;

const N: usize = 1_458_000;

/// A file's bytes built by hand (independently of the writer): header, then every raw value
/// from `value(k)` for k in 0..3N, little-endian.
fn hand_file(value: impl Fn(usize) -> f64) -> Vec<u8> {
    let mut b = Vec::with_capacity(34_992_012);
    for d in [90i32, 90, 180] {
        b.extend_from_slice(&d.to_le_bytes());
    }
    for k in 0..3 * N {
        b.extend_from_slice(&value(k).to_le_bytes());
    }
    b
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

#[test]
fn constants_are_the_reference_ones() {
    assert_eq!(CELLS, 90 * 90 * 180);
    assert_eq!(FILE_BYTES, 34_992_012);
    assert_eq!(SCALE[0], 1.0 / 1500.0);
    assert_eq!(SCALE[1], 1.15 / 1500.0); // tray_rust's bug: 1.0/1500 here
    assert_eq!(SCALE[2], 1.66 / 1500.0);
}

#[test]
fn channel_major_offsets_and_scale_factors() {
    // Cell (θh bin 10, θd bin 20, φd bin 30): 30 + 20·180 + 10·180·90 = 165,630.
    let cell = 165_630;
    assert_eq!(flat_index(10, 20, 30), cell);
    assert_eq!(split_index(cell), (10, 20, 30));
    // R at value index `cell`, G at N + cell, B at 2N + cell; 1500 raw = 1 (R), 1.15 (G),
    // 1.66 (B) per sr.
    let bytes = hand_file(|k| {
        if k == cell || k == N + cell || k == 2 * N + cell {
            1500.0
        } else if k == cell + 1 {
            3000.0
        } else {
            0.5
        }
    });
    // Byte offsets of the three values of `cell`, by hand: 12 + 8·k.
    assert_eq!(
        &bytes[12 + 8 * (N + cell)..12 + 8 * (N + cell) + 8],
        &1500.0f64.to_le_bytes()
    );
    let m = Merl::from_bytes(&bytes).unwrap();
    assert_eq!(m.cell_raw(cell), Some([1500.0, 1500.0, 1500.0]));
    let v = m.cell_value(cell).unwrap();
    assert!((v[0] - 1.0).abs() < 1e-15);
    assert!((v[1] - 1.15).abs() < 1e-15);
    assert!((v[2] - 1.66).abs() < 1e-15);
    // Its neighbour in φd differs only in red.
    assert_eq!(m.cell_raw(cell + 1), Some([3000.0, 0.5, 0.5]));
    // Lookup through directions lands in the same cell: its bin centre.
    let (i, o) = cell_centre_dirs(cell);
    assert_eq!(cell_of(i, o), Some(cell));
    assert_eq!(m.lookup(i, o), Some(v));
    assert_eq!(m.stats().valid_cells, N);
}

#[test]
fn theta_h_is_sqrt_mapped_and_truncated() {
    // floor(90·sqrt(θh/90°)), by hand:
    assert_eq!(theta_h_index(0.0), 0);
    assert_eq!(theta_h_index(-0.1), 0);
    assert_eq!(theta_h_index(f64::NAN), 0);
    assert_eq!(theta_h_index(deg(0.001)), 0); // 0.30
    assert_eq!(theta_h_index(deg(0.02)), 1); // 1.34
    assert_eq!(theta_h_index(deg(1.0)), 9); // 9.49 (a linear mapping would give 1)
    assert_eq!(theta_h_index(deg(5.0)), 21); // 21.21
    assert_eq!(theta_h_index(deg(22.4)), 44); // 44.90
    assert_eq!(theta_h_index(deg(22.6)), 45); // 45.10
    assert_eq!(theta_h_index(deg(45.0)), 63); // 63.64
    assert_eq!(theta_h_index(deg(89.9)), 89); // 89.95
    assert_eq!(theta_h_index(deg(90.0)), 89); // 90 → clamped
    assert_eq!(theta_h_index(deg(120.0)), 89);
}

#[test]
fn theta_d_is_linear_and_clamped() {
    assert_eq!(theta_d_index(deg(-1.0)), 0);
    assert_eq!(theta_d_index(deg(0.5)), 0);
    assert_eq!(theta_d_index(deg(1.5)), 1);
    assert_eq!(theta_d_index(deg(45.7)), 45);
    assert_eq!(theta_d_index(deg(89.5)), 89);
    assert_eq!(theta_d_index(deg(90.0)), 89);
    assert_eq!(theta_d_index(deg(135.0)), 89);
}

#[test]
fn phi_d_is_folded_by_reciprocity_and_clamped() {
    assert_eq!(phi_d_index(deg(0.5)), 0);
    assert_eq!(phi_d_index(deg(90.5)), 90);
    assert_eq!(phi_d_index(deg(179.5)), 179);
    assert_eq!(phi_d_index(PI), 179); // index 180 clamped
    // Negative φd gains π (not −φd, which would be bilateral symmetry):
    assert_eq!(phi_d_index(deg(-0.5)), 179); // 179.5°
    assert_eq!(phi_d_index(deg(-90.5)), 89); // 89.5°; −φd would give 90
    assert_eq!(phi_d_index(deg(-179.5)), 0); // 0.5°
    assert_eq!(phi_d_index(deg(200.0)), 179);
}

#[test]
fn half_diff_of_the_nbrdf_check_geometry() {
    // i at the normal, o at 45° in the incidence plane: h at 22.5°, and i seen from h is 22.5°
    // away on the far side (φd = 180°).
    for hd in [
        std_to_half_diff(0.0, 0.0, deg(45.0), 0.0),
        dirs_to_half_diff(Vec3::new(0.0, 0.0, 1.0), dir_from_spherical(deg(45.0), 0.0)).unwrap(),
    ] {
        assert!((hd.theta_h - deg(22.5)).abs() < 1e-12, "{hd:?}");
        assert!((hd.theta_d - deg(22.5)).abs() < 1e-12, "{hd:?}");
        assert!((hd.phi_d.abs() - PI).abs() < 1e-12, "{hd:?}");
        assert!(hd.phi_h.abs() < 1e-12, "{hd:?}");
    }
    // By hand: θh bin floor(90·sqrt(0.25)) = 45, θd bin 22, φd = π → 179 (or −π → 0).
    let cell = cell_of(Vec3::new(0.0, 0.0, 1.0), dir_from_spherical(deg(45.0), 0.0)).unwrap();
    let (ih, id, ip) = split_index(cell);
    assert_eq!((ih, id), (45, 22));
    assert!(ip == 179 || ip == 0, "φd bin {ip}");
    // Mirror directions: θd = 0, θh = θi.
    let hd = std_to_half_diff(deg(30.0), deg(10.0), deg(30.0), deg(190.0));
    assert!((hd.theta_h - 0.0).abs() < 1e-7 && (hd.theta_d - deg(30.0)).abs() < 1e-12);
    let hd = std_to_half_diff(deg(30.0), deg(10.0), deg(30.0), deg(10.0));
    assert!((hd.theta_h - deg(30.0)).abs() < 1e-12 && hd.theta_d.abs() < 1e-7);
}

/// A deterministic scatter of direction pairs over both hemispheres' upper halves.
fn pairs(n: usize) -> Vec<(f64, f64, f64, f64)> {
    let mut s = 0x1234_5678_9abc_def0u64;
    let mut u = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            (
                u() * 1.55,
                (u() - 0.5) * 2.0 * PI,
                u() * 1.55,
                (u() - 0.5) * 2.0 * PI,
            )
        })
        .collect()
}

#[test]
fn fast_and_reference_conversions_agree_and_invert() {
    for (ti, pi, to, po) in pairs(20_000) {
        let r = std_to_half_diff(ti, pi, to, po);
        let (i, o) = (dir_from_spherical(ti, pi), dir_from_spherical(to, po));
        let f = dirs_to_half_diff(i, o).unwrap();
        assert!((r.theta_h - f.theta_h).abs() < 1e-7, "{r:?} {f:?}");
        assert!((r.theta_d - f.theta_d).abs() < 1e-7, "{r:?} {f:?}");
        // φh and φd are undefined (atan2 of ~0) when θh resp. θd is ~0.
        if r.theta_h > 1e-6 {
            let dp = (r.phi_h - f.phi_h).rem_euclid(2.0 * PI);
            assert!(dp.min(2.0 * PI - dp) < 1e-7, "{r:?} {f:?}");
        }
        if r.theta_d > 1e-6 && r.theta_h > 1e-6 {
            let dp = (r.phi_d - f.phi_d).rem_euclid(2.0 * PI);
            assert!(dp.min(2.0 * PI - dp) < 1e-7, "{r:?} {f:?}");
        }
        // Back to directions: the same pair.
        let (i2, o2) = half_diff_to_dirs(&f);
        for (a, b) in [(i, i2), (o, o2)] {
            assert!((a.x - b.x).abs() + (a.y - b.y).abs() + (a.z - b.z).abs() < 1e-12);
        }
        let (ti2, pi2, to2, po2) = half_diff_to_std(&r);
        let close = |a: f64, b: f64| {
            let d = (a - b).rem_euclid(2.0 * PI);
            d.min(2.0 * PI - d) < 1e-7
        };
        assert!((ti - ti2).abs() < 1e-7 && (to - to2).abs() < 1e-7);
        if ti > 1e-6 {
            assert!(close(pi, pi2), "{pi} {pi2}");
        }
        if to > 1e-6 {
            assert!(close(po, po2), "{po} {po2}");
        }
    }
}

#[test]
fn every_bin_centre_maps_back_to_its_cell() {
    for cell in 0..CELLS {
        let c = cell_centre(cell);
        assert_eq!(cell_index(c.theta_h, c.theta_d, c.phi_d), cell);
        let (i, o) = cell_centre_dirs(cell);
        if i.z > 1e-9 && o.z > 1e-9 {
            assert_eq!(cell_of(i, o), Some(cell), "cell {cell}");
        }
    }
    // By hand: cell (0, 0, 0) has θh = (0.5/90)²·90° = 0.002778°, θd = φd = 0.5°.
    let c = cell_centre(0);
    assert!((c.theta_h - deg(0.25 / 90.0)).abs() < 1e-15);
    assert!((c.theta_d - deg(0.5)).abs() < 1e-15 && (c.phi_d - deg(0.5)).abs() < 1e-15);
    let c = cell_centre(flat_index(89, 89, 179));
    assert!((c.theta_h - deg(89.5 * 89.5 / 90.0)).abs() < 1e-13);
    assert!((c.theta_d - deg(89.5)).abs() < 1e-15 && (c.phi_d - deg(179.5)).abs() < 1e-13);
}

#[test]
fn lookup_refuses_below_horizon_and_invalid_cells() {
    // Red negative on cell 165,630 only: that cell is invalid, the rest valid.
    let bad = 165_630;
    let m = Merl::from_bytes(&hand_file(|k| if k == bad { -1.0 } else { 2.0 })).unwrap();
    assert_eq!(m.stats().valid_cells, N - 1);
    assert_eq!(m.stats().invalid_cells, 1);
    let (i, o) = cell_centre_dirs(bad);
    assert_eq!(m.lookup(i, o), None);
    assert!(!m.is_valid(bad) && m.is_valid(bad + 1));
    let up = Vec3::new(0.0, 0.0, 1.0);
    assert_eq!(m.lookup(up, Vec3::new(1.0, 0.0, -0.1)), None);
    assert_eq!(m.lookup(Vec3::new(1.0, 0.0, 0.0), up), None);
    assert_eq!(m.lookup(up, Vec3::new(f64::NAN, 0.0, 1.0)), None);
    assert_eq!(m.cell_value(CELLS), None);
    assert!(m.lookup(up, up).is_some());
}

#[test]
fn trilinear_reproduces_centres_and_interpolates_linearly() {
    // Raw value linear in the θd bin index: v = 100 + 10·j (all channels).
    let m = Merl::from_bytes(&hand_file(|k| 100.0 + 10.0 * ((k % N) / 180 % 90) as f64)).unwrap();
    let cell = flat_index(40, 30, 60);
    let (i, o) = cell_centre_dirs(cell);
    let exact = m.cell_value(cell).unwrap();
    let t = m.lookup_trilinear(i, o).unwrap();
    for c in 0..3 {
        assert!((t[c] - exact[c]).abs() < 1e-9 * exact[c]);
    }
    // Halfway between θd centres 30.5° and 31.5°: raw 405 → ×1/1500 in red.
    let mut hd = cell_centre(cell);
    hd.theta_d = deg(31.0);
    let t = m.interpolate_half_diff(&hd).unwrap();
    assert!((t[0] - 405.0 / 1500.0).abs() < 1e-12, "{t:?}");
    // Non-finite angles have no value (NaN must not leak into a clamp).
    let mut nan = hd;
    nan.theta_d = f64::NAN;
    assert_eq!(m.interpolate_half_diff(&nan), None);
    // Beyond the last θd centre the value clamps to the last bin: 100 + 890.
    hd.theta_d = deg(89.9);
    let t = m.interpolate_half_diff(&hd).unwrap();
    assert!((t[0] - 990.0 / 1500.0).abs() < 1e-12, "{t:?}");
}

#[test]
fn trilinear_wraps_phi_d_and_skips_invalid_neighbours() {
    // φd bin 179 is 1000, bin 0 is 2000, others 1; cell (40, 30, 1) is invalid.
    let invalid = flat_index(40, 30, 1);
    let m = Merl::from_bytes(&hand_file(|k| {
        let cell = k % N;
        match cell % 180 {
            _ if cell == invalid => -1.0,
            179 => 1000.0,
            0 => 2000.0,
            _ => 1.0,
        }
    }))
    .unwrap();
    let mut hd = cell_centre(flat_index(40, 30, 0));
    // φd = 0 exactly sits halfway between the centres of bins 179 (179.5°) and 0 (0.5°).
    hd.phi_d = 0.0;
    let t = m.interpolate_half_diff(&hd).unwrap();
    assert!((t[0] - 1500.0 / 1500.0).abs() < 1e-9, "{t:?}");
    // Halfway between bins 0 and 1, bin 1 invalid: only bin 0 counts.
    hd.phi_d = deg(1.0);
    let t = m.interpolate_half_diff(&hd).unwrap();
    assert!((t[0] - 2000.0 / 1500.0).abs() < 1e-9, "{t:?}");
}

#[test]
fn cheap_cell_of_matches_the_reference_path() {
    // The reference: trigonometric half/difference conversion, then the index mapping.
    // They may differ only where an angle sits within round-off of a bin edge.
    let mut differ = 0;
    for (ti, pi, to, po) in pairs(50_000) {
        let r = std_to_half_diff(ti, pi, to, po);
        let want = cell_index(r.theta_h, r.theta_d, r.phi_d);
        let got = cell_of(dir_from_spherical(ti, pi), dir_from_spherical(to, po)).unwrap();
        if got != want {
            differ += 1;
            let near_edge = |x: f64, scale: f64| (x * scale - (x * scale).round()).abs() < 1e-6;
            let th = (r.theta_h / (PI / 2.0)).sqrt();
            let pd = if r.phi_d < 0.0 { r.phi_d + PI } else { r.phi_d };
            assert!(
                near_edge(th, 90.0)
                    || near_edge(r.theta_d / (PI / 2.0), 90.0)
                    || near_edge(pd / PI, 180.0)
                    || r.theta_h < 1e-6,
                "{r:?}: {got} vs {want}"
            );
        }
    }
    eprintln!("{differ} of 50,000 pairs differ (at bin edges)");
    assert!(differ < 10, "{differ} of 50,000 differ");
}
