//! `cargo bench --bench kernel`: nanoseconds per pair of the shape kernel on the default sample
//! set (40 × 1,229 pairs), for each distribution at σ = 0.1 and for Löw (B = 700, C = 1.9): the
//! fast pass (AVX2 where the CPU has it), its baseline x86-64 build, the per-pair reference, and
//! Λ alone. Each figure is the median of 51 calls on a one-thread pool: a set this size would
//! otherwise run its pass in two halves on both cores, and the figure would depend on what the
//! other core does.

use facetfit::brdf::{Beckmann, Distribution, Ggx, Std};
use facetfit::fit::{KernelPass, KernelProbe};
use std::time::Instant;

/// Median over 51 calls of `f`, in ns per pair of a set of `n` pairs.
fn median_ns(n: usize, f: &mut dyn FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..51)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[25] / n as f64 * 1e9
}

fn run() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let mut k = KernelProbe::default();
    let n = k.pairs();
    let dists: [(&str, Distribution); 3] = [
        ("std", Std::isotropic(0.1, 3.0)?.into()),
        ("ggx", Ggx::isotropic(0.1)?.into()),
        ("beckmann", Beckmann::isotropic(0.1)?.into()),
    ];
    println!("shape kernel, {n} pairs, ns per pair (median of 51 calls, one thread)");
    println!("model      fast  baseline  reference  (of which Λ)");
    for (name, d) in &dists {
        let mut pass = |p| median_ns(n, &mut || k.cook_torrance(d, 1.5, p));
        let (fast, base, refr) = (
            pass(KernelPass::Fast),
            pass(KernelPass::Baseline),
            pass(KernelPass::Reference),
        );
        let lam = median_ns(n, &mut || k.lambdas(d));
        println!("{name:9} {fast:6.2}  {base:8.2}  {refr:9.2}  ({lam:5.2})");
    }
    let mut pass = |p| median_ns(n, &mut || k.low(1.5, 700.0, 1.9, p));
    let (fast, base, refr) = (
        pass(KernelPass::Fast),
        pass(KernelPass::Baseline),
        pass(KernelPass::Reference),
    );
    println!("low       {fast:6.2}  {base:8.2}  {refr:9.2}");
    let l1 = median_ns(n, &mut || {
        std::hint::black_box(k.l1_sum(0.1, 0.5));
    });
    println!("l1_sum    {l1:6.2}");
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    // `cargo test --benches` runs bench targets with `--bench`-less arguments: time nothing then
    if !std::env::args().any(|a| a == "--bench") {
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(run)
}
