//! Criterion benchmarks of the MERL format: parse-and-validate of a 35 MB file held in memory
//! (`Merl::from_bytes`, the upload path; target ≤ 0.1 s on the 2-core machine), the streaming
//! decoder on the same bytes, and the lookup rate (cell index, nearest-cell and trilinear
//! lookups over 50,000 direction pairs, the fitter's sample-set size).
//!
//! Run: `cargo bench --bench merl`.
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facetfit::merl::{Merl, MerlDecoder, SynthOptions, Vec3, cell_of, dir_from_spherical};

/// A glossy analytic table with the usual horizon mask and some noise.
fn table() -> Merl {
    let f = |i: Vec3, o: Vec3| {
        let h = Vec3::new(i.x + o.x, i.y + o.y, i.z + o.z);
        let hz = h.z / h.length();
        let lobe = hz.powi(80);
        [0.1 + 5.0 * lobe, 0.05 + 4.0 * lobe, 0.02 + 3.0 * lobe]
    };
    let opts = SynthOptions {
        noise: 0.02,
        drop: 0.01,
        seed: 1,
    };
    match Merl::from_fn(f, &opts) {
        Ok(m) => m,
        Err(e) => panic!("benchmark table: {e}"),
    }
}

/// 50,000 deterministic direction pairs above the horizon.
fn pairs() -> Vec<(Vec3, Vec3)> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut u = move || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..50_000)
        .map(|_| {
            let i = dir_from_spherical(u() * 1.5, 0.0);
            let o = dir_from_spherical(u().sqrt().asin() * 0.99, u() * std::f64::consts::TAU);
            (i, o)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let bytes = table().to_bytes();
    let mut g = c.benchmark_group("merl_parse");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("from_bytes_35MB", |b| {
        b.iter(|| Merl::from_bytes(black_box(&bytes)).map(|m| m.stats().valid_cells))
    });
    g.bench_function("decoder_64KiB_chunks_35MB", |b| {
        b.iter(|| {
            let mut d = MerlDecoder::new();
            for chunk in black_box(&bytes).chunks(64 * 1024) {
                d.push(chunk)?;
            }
            d.finish().map(|m| m.stats().valid_cells)
        })
    });
    g.finish();

    let m = match Merl::from_bytes(&bytes) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let p = pairs();
    let mut g = c.benchmark_group("merl_lookup");
    g.throughput(Throughput::Elements(p.len() as u64));
    g.bench_function("cell_of_50k", |b| {
        b.iter(|| p.iter().filter_map(|&(i, o)| cell_of(i, o)).sum::<usize>())
    });
    g.bench_function("lookup_nearest_50k", |b| {
        b.iter(|| {
            p.iter()
                .filter_map(|&(i, o)| m.lookup(i, o))
                .map(|v| v[0])
                .sum::<f64>()
        })
    });
    g.bench_function("lookup_trilinear_50k", |b| {
        b.iter(|| {
            p.iter()
                .filter_map(|&(i, o)| m.lookup_trilinear(i, o))
                .map(|v| v[0])
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
