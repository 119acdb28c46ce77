//! Fuzzing the parser with proptest over mutated byte strings (truncations, extensions, bit
//! flips, header edits, NaN/Inf and negative injection, random short inputs): it never panics,
//! a rejection always carries a message, an acceptance always yields a table with no
//! non-finite value, and the streaming decoder (fed in random chunk sizes) agrees with
//! `from_bytes`. Case counts are small so that CI spends a few seconds here (each full-size
//! case parses a 35 MB file twice); raise them with PROPTEST_CASES for a longer run.

use std::sync::OnceLock;

use facetfit::merl::*;
use proptest::prelude::*;

const N: usize = 1_458_000;

fn base() -> &'static [u8] {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        let mut b = Vec::with_capacity(34_992_012);
        for d in [90i32, 90, 180] {
            b.extend_from_slice(&d.to_le_bytes());
        }
        for k in 0..3 * N {
            let v = if k % 13 == 0 {
                -1.0
            } else {
                (k % 97) as f64 * 0.5
            };
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    })
}

/// PROPTEST_CASES if set (for a longer local run), else the CI default.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Append(Vec<u8>),
    FlipBit(usize),
    Header(usize, i32),
    SetValue(usize, f64),
    NegateChannel(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let special = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-1.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE / 2.0),
        any::<f64>(),
    ];
    prop_oneof![
        (0usize..34_992_012).prop_map(Mutation::Truncate),
        prop::collection::vec(any::<u8>(), 1..20).prop_map(Mutation::Append),
        (0usize..34_992_012 * 8).prop_map(Mutation::FlipBit),
        (0usize..3, any::<i32>()).prop_map(|(k, v)| Mutation::Header(k, v)),
        (0usize..3 * N, special).prop_map(|(k, v)| Mutation::SetValue(k, v)),
        (0usize..3).prop_map(Mutation::NegateChannel),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    match m {
        Mutation::Truncate(n) => bytes.truncate(*n),
        Mutation::Append(extra) => bytes.extend_from_slice(extra),
        Mutation::FlipBit(bit) => {
            if let Some(b) = bytes.get_mut(bit / 8) {
                *b ^= 1 << (bit % 8);
            }
        }
        Mutation::Header(k, v) => {
            if bytes.len() >= 12 {
                bytes[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        Mutation::SetValue(k, v) => {
            let o = 12 + 8 * k;
            if bytes.len() >= o + 8 {
                bytes[o..o + 8].copy_from_slice(&v.to_le_bytes());
            }
        }
        Mutation::NegateChannel(c) => {
            for k in c * N..(c + 1) * N {
                let o = 12 + 8 * k;
                if bytes.len() >= o + 8 {
                    bytes[o..o + 8].copy_from_slice(&(-2.0f64).to_le_bytes());
                }
            }
        }
    }
}

/// Parse with `from_bytes` and with the streaming decoder; check the invariants and agreement.
fn check(bytes: &[u8], chunk: usize) -> Result<(), TestCaseError> {
    let a = Merl::from_bytes(bytes);
    let mut dec = MerlDecoder::new();
    let mut b = Ok(());
    for c in bytes.chunks(chunk.max(1)) {
        b = dec.push(c);
        if b.is_err() {
            break;
        }
    }
    let b = b.and_then(|()| dec.finish());
    match (&a, &b) {
        (Ok(x), Ok(y)) => {
            prop_assert!(x.raw().iter().all(|v| v.is_finite()));
            prop_assert!(x.stats().valid_cells > 0);
            prop_assert_eq!(x.sha256_hex(), y.sha256_hex());
            prop_assert_eq!(x.stats(), y.stats());
        }
        (Err(x), Err(y)) => {
            prop_assert!(!x.to_string().is_empty());
            prop_assert_eq!(x.to_string(), y.to_string());
        }
        _ => prop_assert!(false, "from_bytes and the decoder disagree: {a:?} vs {b:?}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(16), max_shrink_iters: 32, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_never_panic(
        muts in prop::collection::vec(mutation(), 1..4),
        chunk in 1usize..2_000_000,
    ) {
        let mut bytes = base().to_vec();
        for m in &muts {
            apply(&mut bytes, m);
        }
        check(&bytes, chunk)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(512), ..ProptestConfig::default() })]

    #[test]
    fn short_random_inputs_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..200),
        chunk in 1usize..50,
    ) {
        check(&bytes, chunk)?;
        prop_assert!(Merl::from_bytes(&bytes).is_err());
    }
}
