//! Criterion benchmark of scalar evaluation throughput: each of the four models (CT-STD,
//! CT-GGX, CT-Beckmann, Löw) at 1024 direction pairs per iteration, Smith Λ per distribution
//! (STD at three γ, GGX, Beckmann) at 1024 directions, and the STD visible-normal sampler.
//! Criterion reports elements per second (one element = one evaluation).
//!
//! Run: `cargo bench --bench models`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use facetfit::brdf::{Beckmann, Distribution, Ggx, ModelKind, ModelParams, Std, Vec3};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

const N: usize = 1024;

/// Direction pairs spread over the hemisphere (cos θ uniform, as a fitter's sample set).
fn pairs() -> Vec<(Vec3, Vec3)> {
    (0..N)
        .map(|k| {
            let u = (k as f64 + 0.5) / N as f64;
            let ti = (u * 0.98).acos();
            let to = ((1.0 - u) * 0.98).acos();
            let po = 2.0 * std::f64::consts::PI * ((k as f64 * 0.618_033_988_75) % 1.0);
            (Vec3::from_spherical(ti, 0.0), Vec3::from_spherical(to, po))
        })
        .collect()
}

fn ct(kind: ModelKind, gamma: Option<f64>) -> ModelParams {
    ModelParams::cook_torrance(kind, [0.1, 0.2, 0.3], [1.0, 0.8, 0.6], 1.5, 0.3, gamma)
}

fn bench(c: &mut Criterion) {
    let p = pairs();
    let mut g = c.benchmark_group("model_eval");
    g.throughput(Throughput::Elements(N as u64));
    let low = ModelParams::low([0.1, 0.2, 0.3], [20.0, 15.0, 10.0], 1.5, 300.0, 0.6);
    for (name, params) in [
        ("ct_std_gamma1.6", ct(ModelKind::Std, Some(1.6))),
        ("ct_std_gamma50", ct(ModelKind::Std, Some(50.0))),
        ("ct_ggx", ct(ModelKind::Ggx, None)),
        ("ct_beckmann", ct(ModelKind::Beckmann, None)),
        ("low", low),
    ] {
        let model = params.to_model().unwrap();
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for &(i, o) in &p {
                    acc += black_box(&model).eval(i, o)[0];
                }
                acc
            })
        });
    }
    g.finish();

    let dirs: Vec<Vec3> = p.iter().map(|x| x.1).collect();
    let mut g = c.benchmark_group("lambda");
    g.throughput(Throughput::Elements(N as u64));
    // Benchmark inputs are constants inside the domain: unwrap cannot fail here.
    let dists: [(&str, Distribution); 5] = [
        ("std_gamma1.6", Std::isotropic(0.3, 1.6).unwrap().into()),
        ("std_gamma5", Std::isotropic(0.3, 5.0).unwrap().into()),
        ("std_gamma50", Std::isotropic(0.3, 50.0).unwrap().into()),
        ("ggx", Ggx::isotropic(0.3).unwrap().into()),
        ("beckmann", Beckmann::isotropic(0.3).unwrap().into()),
    ];
    for (name, d) in dists {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for &v in &dirs {
                    acc += black_box(&d).lambda(v);
                }
                acc
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("sample_visible");
    g.throughput(Throughput::Elements(N as u64));
    for (name, gamma) in [("std_gamma1.6", 1.6), ("std_gamma5", 5.0)] {
        let d = Std::isotropic(0.3, gamma).unwrap();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for &v in &dirs {
                    acc += d.sample_visible(v, &mut rng).z;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
