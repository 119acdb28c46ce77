//! Every way an upload can be wrong is rejected with its own message, by `from_bytes`, by the
//! streaming decoder (fed in odd-sized chunks) and by `from_reader`, identically.

use std::sync::OnceLock;

use facetfit::merl::*;

const N: usize = 1_458_000;

/// A valid file: 0.25 + (k mod 7) everywhere, cells whose value index is ≡ 3 (mod 11) invalid
/// in red. Built by hand, not by the writer.
fn base() -> &'static [u8] {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        let mut b = Vec::with_capacity(34_992_012);
        for d in [90i32, 90, 180] {
            b.extend_from_slice(&d.to_le_bytes());
        }
        for k in 0..3 * N {
            let v = if k < N && k % 11 == 3 {
                -1.0
            } else {
                0.25 + (k % 7) as f64
            };
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    })
}

fn set(bytes: &mut [u8], value_index: usize, v: f64) {
    let o = 12 + 8 * value_index;
    bytes[o..o + 8].copy_from_slice(&v.to_le_bytes());
}

/// Parse three ways; they must agree. Returns the error message.
fn reject(bytes: &[u8]) -> String {
    let a = Merl::from_bytes(bytes).expect_err("from_bytes accepted a bad file");
    let mut dec = MerlDecoder::new();
    let mut streamed = Ok(());
    for chunk in bytes.chunks(65_537) {
        streamed = dec.push(chunk);
        if streamed.is_err() {
            break;
        }
    }
    let b = match streamed {
        Err(e) => e,
        Ok(()) => dec.finish().expect_err("the decoder accepted a bad file"),
    };
    let c = Merl::from_reader(bytes).expect_err("from_reader accepted a bad file");
    let (a, b, c) = (a.to_string(), b.to_string(), c.to_string());
    assert_eq!(a, b);
    assert_eq!(a, c);
    // Every message tells what a valid file looks like.
    assert!(a.contains("34,992,012 bytes"), "{a}");
    assert!(a.contains("(90, 90, 180)"), "{a}");
    a
}

#[test]
fn the_base_file_is_valid_and_all_parsers_agree() {
    let a = Merl::from_bytes(base()).unwrap();
    let b = Merl::from_reader(base()).unwrap();
    let mut dec = MerlDecoder::new();
    for chunk in base().chunks(7) {
        dec.push(chunk).unwrap();
    }
    assert_eq!(dec.bytes_seen(), 34_992_012);
    let c = dec.finish().unwrap();
    assert_eq!(a.raw(), b.raw());
    assert_eq!(a.raw(), c.raw());
    let sha = hex::encode(<sha2::Sha256 as sha2::Digest>::digest(base()));
    for m in [&a, &b, &c] {
        assert_eq!(m.sha256_hex(), sha);
    }
    // Red is invalid on cells ≡ 3 (mod 11): ceil((N − 3)/11) of them.
    let invalid = (N - 3).div_ceil(11);
    assert_eq!(a.stats().invalid_cells, invalid);
    assert_eq!(a.stats().valid_cells, N - invalid);
    // Green: value index N + c holds 0.25 + ((N + c) mod 7); over valid cells the min is 0.25
    // and the max 6.25.
    assert_eq!(a.stats().raw[1].min, 0.25);
    assert_eq!(a.stats().raw[1].max, 6.25);
    assert!((a.stats().scaled[2].max - 6.25 * 1.66 / 1500.0).abs() < 1e-15);
    // Writing it back gives the same bytes.
    assert_eq!(a.to_bytes(), base());
}

#[test]
fn shorter_and_longer_files_say_by_how_much() {
    let m = reject(&base()[..34_992_012 - 8]);
    assert!(m.contains("34,992,004 bytes, 8 bytes shorter"), "{m}");
    let m = reject(&base()[..1000]);
    assert!(m.contains("1,000 bytes, 34,991,012 bytes shorter"), "{m}");
    let m = reject(&base()[..5]);
    assert!(m.contains("5 bytes, 34,992,007 bytes shorter"), "{m}");
    let m = reject(&[]);
    assert!(m.contains("0 bytes, 34,992,012 bytes shorter"), "{m}");
    let mut long = base().to_vec();
    long.extend_from_slice(&[0, 0, 0]);
    let m = reject(&long);
    assert!(m.contains("34,992,015 bytes, 3 bytes longer"), "{m}");
}

#[test]
fn wrong_headers_are_named() {
    let mut b = base().to_vec();
    b[0..4].copy_from_slice(&91i32.to_le_bytes());
    let m = reject(&b);
    assert!(m.contains("header reads (91, 90, 180)"), "{m}");
    // Big-endian writer.
    for (k, d) in [90i32, 90, 180].iter().enumerate() {
        b[4 * k..4 * k + 4].copy_from_slice(&d.to_be_bytes());
    }
    let m = reject(&b);
    assert!(m.contains("big-endian"), "{m}");
    // Right product, wrong order: the reference reader would accept it; we do not.
    for (k, d) in [180i32, 90, 90].iter().enumerate() {
        b[4 * k..4 * k + 4].copy_from_slice(&d.to_le_bytes());
    }
    let m = reject(&b);
    assert!(
        m.contains("header reads (180, 90, 90)") && m.contains("order"),
        "{m}"
    );
    // A bad header on a short file (a PNG, say) is reported as a bad header.
    let m = reject(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR");
    assert!(m.contains("header reads"), "{m}");
}

#[test]
fn nan_and_inf_are_counted_and_located() {
    let mut b = base().to_vec();
    // Green channel, cell 100 (value index N + 100): byte offset 12 + 8·1,458,100 = 11,664,812.
    set(&mut b, N + 100, f64::NAN);
    set(&mut b, 2 * N + 5, f64::INFINITY);
    set(&mut b, 2 * N + 6, f64::NEG_INFINITY);
    let m = reject(&b);
    assert!(
        m.contains("3 non-finite values (1 NaN, 2 ±Inf)")
            && m.contains("green channel, cell 100 (θh bin 0, θd bin 0, φd bin 100)")
            && m.contains("byte offset 11,664,812"),
        "{m}"
    );
    let mut b = base().to_vec();
    set(&mut b, 7, f64::NAN);
    let m = reject(&b);
    assert!(
        m.contains("1 non-finite value (1 NaN, 0 ±Inf)") && m.contains("red channel, cell 7 "),
        "{m}"
    );
}

#[test]
fn a_channel_with_no_valid_value_is_named() {
    let mut b = base().to_vec();
    for c in 0..N {
        set(&mut b, 2 * N + c, -1.0);
    }
    let m = reject(&b);
    assert!(m.contains("the blue channel has no valid value"), "{m}");
}

#[test]
fn an_entirely_invalid_file_is_named() {
    // Each channel has valid values, but no cell has all three: red negative on even cells,
    // green negative on odd ones.
    let mut b = base().to_vec();
    for c in 0..N {
        set(&mut b, if c % 2 == 0 { c } else { N + c }, -1.0);
    }
    let m = reject(&b);
    assert!(m.contains("entirely invalid"), "{m}");
}

#[test]
fn negative_values_are_invalid_cells_not_clamped() {
    let mut b = base().to_vec();
    // Cell 10: only blue slightly negative.
    set(&mut b, 10, 5.0);
    set(&mut b, N + 10, 5.0);
    set(&mut b, 2 * N + 10, -1e-9);
    let m = Merl::from_bytes(&b).unwrap();
    assert_eq!(m.cell_value(10), None);
    assert_eq!(m.cell_raw(10), Some([5.0, 5.0, -1e-9]));
    assert!(m.stats().raw[2].min >= 0.0);
}

#[test]
fn the_messages_are_all_different() {
    let mut cases: Vec<Vec<u8>> = Vec::new();
    cases.push(base()[..100].to_vec());
    let mut long = base().to_vec();
    long.push(0);
    assert!(reject(&long).contains("34,992,013 bytes, 1 byte longer"));
    cases.push(long);
    let mut b = base().to_vec();
    b[8..12].copy_from_slice(&360i32.to_le_bytes());
    cases.push(b);
    let mut b = base().to_vec();
    set(&mut b, 0, f64::NAN);
    cases.push(b);
    let mut b = base().to_vec();
    for c in 0..N {
        set(&mut b, c, -1.0);
    }
    cases.push(b.clone());
    for c in 0..N {
        set(&mut b, c, if c % 2 == 0 { -1.0 } else { 1.0 });
        set(&mut b, N + c, if c % 2 == 1 { -1.0 } else { 1.0 });
    }
    cases.push(b);
    let msgs: Vec<String> = cases.iter().map(|c| reject(c)).collect();
    let firsts: Vec<&str> = msgs
        .iter()
        .map(|m| m.split(';').next().unwrap_or(""))
        .collect();
    for a in 0..firsts.len() {
        for b in a + 1..firsts.len() {
            assert_ne!(firsts[a], firsts[b]);
        }
    }
}
