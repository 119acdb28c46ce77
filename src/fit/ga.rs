//! The seed's genetic algorithm (Algorithms 1 and 2 and the text around them), generic over the
//! objective: the `paper` preset runs it with the seed's numbers.
//!
//! One run minimises ε over a box of parameters:
//! 1. **Initial population**: `population` individuals (5,000 in the seed), every parameter drawn
//!    uniformly in its range (a range open at its lower end, like γ ∈ (1.5, 50], is sampled as
//!    (lo, hi]).
//! 2. Each of `generations` loops (nbLoopMax = 100) runs **selection, crossover, mutation**, then
//!    evaluates the individuals that changed.
//!
//! Choices the seed leaves open, made here (and tested):
//! - **Selection** ("individuals are randomly removed according to their distance to the best
//!   one"): the population is ranked by ε (ties by position); the individual of rank r is removed
//!   with probability r/(P−1). So the best (r = 0) is never removed, the worst always is, and half
//!   the population is removed on average. Rank is the distance used because ε of a random
//!   population is heavy-tailed: a distance in ε would remove almost nobody but the outliers.
//! - **Crossover** (Algorithm 2) refills the population to exactly P: p1 is the best with
//!   probability 0.7, else a random survivor; p2 is a random survivor; one ξ2 per child decides
//!   for all its parameters: mean of p1 and p2 (ξ2 < 0.33), p1's (ξ2 < 0.66) or p2's. A child
//!   that is an exact copy of a parent inherits the parent's ε (the objective is deterministic),
//!   and so does any individual equal bit for bit to another one of the population.
//! - **Mutation**: every individual but the best (position 0 after selection, where the best
//!   survivor stays) mutates with probability 0.5; one parameter, chosen uniformly, is then
//!   regenerated uniformly in its range (probability 0.8) or "slightly changed" (0.2): moved by
//!   a uniform step in ±1 % of its range, reflected at the bounds.
//! - The result is the best individual of the last generation.
//!
//! Every random draw comes from a stream keyed by (seed, model, channel, generation, purpose,
//! index) and evaluations run in parallel (rayon) as pure functions, so the output is
//! bit-identical whatever the thread count.
//!
//! Owns: the GA. Must not touch: what the objective computes.

use super::rng::{Purpose, StreamKey};
use rayon::prelude::*;
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::sync::atomic::{AtomicBool, Ordering};

/// Individuals evaluated between two progress reports and cancellation checks: ~0.5 s of a
/// `paper` fit on two cores.
pub(crate) const CHUNK: usize = 1024;

/// A parameter's range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Range {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` itself is excluded (γ > 1.5).
    pub open_lo: bool,
}

impl Range {
    /// A closed range.
    pub(crate) fn closed(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            hi,
            open_lo: false,
        }
    }

    /// Uniform in the range from u ∈ [0, 1): [lo, hi) when closed, (lo, hi] when open at lo.
    fn draw(&self, u: f64) -> f64 {
        if self.open_lo {
            self.hi - (self.hi - self.lo) * u
        } else {
            self.lo + (self.hi - self.lo) * u
        }
    }

    /// Reflect into the range, then clamp; an open lower end is never reached.
    fn fold(&self, mut x: f64) -> f64 {
        if x < self.lo {
            x = 2.0 * self.lo - x;
        }
        if x > self.hi {
            x = 2.0 * self.hi - x;
        }
        x = x.clamp(self.lo, self.hi);
        if self.open_lo && x <= self.lo {
            x = self.lo + (self.hi - self.lo) * 1e-9;
        }
        x
    }
}

/// The GA's numbers. `seed()` gives the seed's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GaConfig {
    /// Population size P (5,000).
    pub population: usize,
    /// Loops (nbLoopMax = 100).
    pub generations: u32,
    /// Probability that p1 is the best individual (0.7).
    pub p_best_parent: f64,
    /// Mutation probability of each individual but the best (0.5).
    pub p_mutation: f64,
    /// Probability that a mutation regenerates its parameter (0.8); otherwise a slight change.
    pub p_regenerate: f64,
    /// Half-width of a slight change, as a fraction of the parameter's range (0.01).
    pub slight: f64,
}

impl GaConfig {
    /// The seed's GA with the given population and loop count.
    pub(crate) fn paper(population: usize, generations: u32) -> Self {
        GaConfig {
            population,
            generations,
            p_best_parent: 0.7,
            p_mutation: 0.5,
            p_regenerate: 0.8,
            slight: 0.01,
        }
    }
}

/// The state of one GA run: individuals (flattened, `dim` parameters each) and their ε (None until
/// evaluated).
pub(crate) struct Ga<'a> {
    ranges: &'a [Range],
    cfg: GaConfig,
    key: StreamKey,
    /// Parameters, `dim` per individual.
    pub(crate) x: Vec<f64>,
    /// ε per individual.
    pub(crate) eps: Vec<Option<f64>>,
    /// Objective evaluations so far.
    pub(crate) evaluations: u64,
}

/// Map NaN to +∞ so a broken individual is simply the worst.
fn finite_or_inf(e: f64) -> f64 {
    if e.is_nan() { f64::INFINITY } else { e }
}

impl<'a> Ga<'a> {
    /// A new uniformly random population (not yet evaluated).
    pub(crate) fn new(ranges: &'a [Range], cfg: GaConfig, key: StreamKey) -> Self {
        let dim = ranges.len();
        let p = cfg.population.max(1);
        let mut x = Vec::with_capacity(p * dim);
        for i in 0..p {
            let mut s = key.stream(0, Purpose::Init, i as u64);
            for r in ranges {
                x.push(r.draw(s.uniform()));
            }
        }
        Ga {
            ranges,
            cfg: GaConfig {
                population: p,
                ..cfg
            },
            key,
            x,
            eps: vec![None; p],
            evaluations: 0,
        }
    }

    fn dim(&self) -> usize {
        self.ranges.len()
    }

    /// Number of individuals.
    pub(crate) fn len(&self) -> usize {
        self.eps.len()
    }

    /// Parameters of individual i.
    pub(crate) fn get(&self, i: usize) -> &[f64] {
        let d = self.dim();
        &self.x[i * d..(i + 1) * d]
    }

    /// Evaluate every individual whose ε is unknown, in parallel.
    #[cfg(test)]
    pub(crate) fn evaluate(&mut self, objective: &(dyn Fn(&[f64]) -> f64 + Sync)) {
        let never = AtomicBool::new(false);
        self.evaluate_reporting(objective, &mut |_, _| {}, &never);
    }

    /// [`Self::evaluate`] in chunks of [`CHUNK`] individuals, calling `on_chunk(evaluations,
    /// best ε)` after each chunk of a generation that needs more than one, and stopping early
    /// (false) when `cancel` is set: a generation of 5,000 takes seconds, and the service shows
    /// progress and honours a cancel within it. The chunking does not change any result.
    pub(crate) fn evaluate_reporting(
        &mut self,
        objective: &(dyn Fn(&[f64]) -> f64 + Sync),
        on_chunk: &mut dyn FnMut(u64, f64),
        cancel: &AtomicBool,
    ) -> bool {
        let d = self.dim();
        // An individual equal bit for bit to another of the population takes its ε instead of
        // being evaluated again: the objective is a pure function of the parameters, so the
        // result is the same bits. Such copies arise as the means of two copies of the best, or
        // mutations that redraw a copy's parameter into another copy's.
        let bits = |i: usize| -> Vec<u64> { self.get(i).iter().map(|v| v.to_bits()).collect() };
        let mut first: HashMap<Vec<u64>, usize> = HashMap::with_capacity(self.len());
        for i in (0..self.len()).filter(|&i| self.eps[i].is_some()) {
            first.entry(bits(i)).or_insert(i);
        }
        let (mut todo, mut copies) = (Vec::new(), Vec::new());
        for i in (0..self.len()).filter(|&i| self.eps[i].is_none()) {
            match first.entry(bits(i)) {
                Entry::Occupied(e) => copies.push((i, *e.get())),
                Entry::Vacant(e) => {
                    e.insert(i);
                    todo.push(i);
                }
            }
        }
        for chunk in todo.chunks(CHUNK) {
            if cancel.load(Ordering::Relaxed) {
                return false;
            }
            let x = &self.x;
            let vals: Vec<f64> = chunk
                .par_iter()
                .map(|&i| finite_or_inf(objective(&x[i * d..(i + 1) * d])))
                .collect();
            for (&i, v) in chunk.iter().zip(vals) {
                self.eps[i] = Some(v);
            }
            self.evaluations += chunk.len() as u64;
            if todo.len() > CHUNK {
                on_chunk(self.evaluations, self.best().1);
            }
        }
        for (i, src) in copies {
            self.eps[i] = self.eps[src];
        }
        true
    }

    /// Position of the best evaluated individual (lowest ε, then lowest position).
    pub(crate) fn best(&self) -> (usize, f64) {
        let mut b = (0, f64::INFINITY);
        for (i, e) in self.eps.iter().enumerate() {
            if let Some(e) = e
                && *e < b.1
            {
                b = (i, *e);
            }
        }
        b
    }

    /// Selection of generation g: returns the survivors' positions in rank order (best first).
    pub(crate) fn select(&self, g: u32) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&a, &b| {
            let (ea, eb) = (
                self.eps[a].unwrap_or(f64::INFINITY),
                self.eps[b].unwrap_or(f64::INFINITY),
            );
            ea.total_cmp(&eb).then(a.cmp(&b))
        });
        let p = order.len();
        if p <= 1 {
            return order;
        }
        let mut s = self.key.stream(g as u64, Purpose::Select, 0);
        let mut keep = Vec::with_capacity(p);
        for (r, &i) in order.iter().enumerate() {
            let p_remove = r as f64 / (p - 1) as f64;
            let u = s.uniform();
            if r == 0 || u >= p_remove {
                keep.push(i);
            }
        }
        keep
    }

    /// Crossover of generation g: the new population is the survivors (in rank order) followed by
    /// children that refill it to P.
    pub(crate) fn crossover(&mut self, g: u32, survivors: &[usize]) {
        let d = self.dim();
        let p = self.cfg.population;
        let mut x = Vec::with_capacity(p * d);
        let mut eps = Vec::with_capacity(p);
        for &i in survivors {
            x.extend_from_slice(self.get(i));
            eps.push(self.eps[i]);
        }
        let n_sur = survivors.len();
        for c in 0..p.saturating_sub(n_sur) {
            let mut s = self.key.stream(g as u64, Purpose::Cross, c as u64);
            let xi1 = s.uniform();
            let xi2 = s.uniform();
            let p1 = if xi1 < self.cfg.p_best_parent {
                0
            } else {
                s.below(n_sur)
            };
            let p2 = s.below(n_sur);
            for j in 0..d {
                let (a, b) = (x[p1 * d + j], x[p2 * d + j]);
                x.push(if xi2 < 0.33 {
                    0.5 * (a + b)
                } else if xi2 < 0.66 {
                    a
                } else {
                    b
                });
            }
            eps.push(if xi2 < 0.33 {
                if p1 == p2 { eps[p1] } else { None }
            } else if xi2 < 0.66 {
                eps[p1]
            } else {
                eps[p2]
            });
        }
        self.x = x;
        self.eps = eps;
    }

    /// Mutation of generation g: every individual but position 0 (the best) w.p. `p_mutation`.
    pub(crate) fn mutate(&mut self, g: u32) {
        let d = self.dim();
        for i in 1..self.len() {
            let mut s = self.key.stream(g as u64, Purpose::Mutate, i as u64);
            if s.uniform() >= self.cfg.p_mutation {
                continue;
            }
            let j = s.below(d);
            let r = self.ranges[j];
            let u = s.uniform();
            let v = s.uniform();
            let old = self.x[i * d + j];
            self.x[i * d + j] = if u < self.cfg.p_regenerate {
                r.draw(v)
            } else {
                r.fold(old + (2.0 * v - 1.0) * self.cfg.slight * (r.hi - r.lo))
            };
            self.eps[i] = None;
        }
    }
}

/// Outcome of a GA run.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GaOutcome {
    /// The best parameters.
    pub best: Vec<f64>,
    /// Their ε.
    pub best_eps: f64,
    /// Objective evaluations spent.
    pub evaluations: u64,
}

/// Run the GA: `on_generation(generation, evaluations, best ε)` after the initial population and
/// after every loop, and within a generation after every [`CHUNK`] evaluations; returns `None`
/// when `cancel` was set (checked before every chunk of evaluations).
pub(crate) fn run(
    ranges: &[Range],
    cfg: GaConfig,
    key: StreamKey,
    objective: &(dyn Fn(&[f64]) -> f64 + Sync),
    on_generation: &mut dyn FnMut(u32, u64, f64),
    cancel: &AtomicBool,
) -> Option<GaOutcome> {
    let mut ga = Ga::new(ranges, cfg, key);
    for g in 0..=cfg.generations {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        if g > 0 {
            let survivors = ga.select(g);
            ga.crossover(g, &survivors);
            ga.mutate(g);
        }
        let mut on_chunk = |e: u64, best: f64| on_generation(g, e, best);
        if !ga.evaluate_reporting(objective, &mut on_chunk, cancel) {
            return None;
        }
        on_generation(g, ga.evaluations, ga.best().1);
    }
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    let (b, e) = ga.best();
    Some(GaOutcome {
        best: ga.get(b).to_vec(),
        best_eps: e,
        evaluations: ga.evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> StreamKey {
        StreamKey {
            seed: 42,
            model: 0,
            channel: 0,
        }
    }

    fn ranges() -> Vec<Range> {
        vec![
            Range::closed(1.0, 3.0),
            Range::closed(0.005, 1.0),
            Range {
                lo: 1.5,
                hi: 50.0,
                open_lo: true,
            },
        ]
    }

    // a smooth bowl with its minimum (0) at (1.7, 0.1, 4)
    fn bowl(x: &[f64]) -> f64 {
        (x[0] - 1.7).powi(2) + (10.0 * (x[1] - 0.1)).powi(2) + ((x[2] - 4.0) / 10.0).powi(2)
    }

    #[test]
    fn initial_population_is_uniform_in_the_ranges() {
        let r = ranges();
        let ga = Ga::new(&r, GaConfig::paper(2000, 0), key());
        assert_eq!(ga.len(), 2000);
        let mean_gamma: f64 = (0..2000).map(|i| ga.get(i)[2]).sum::<f64>() / 2000.0;
        // U(1.5, 50] has mean 25.75 and sd 14; the standard error of 2000 draws is 0.31
        assert!((mean_gamma - 25.75).abs() < 1.5, "{mean_gamma}");
        for i in 0..2000 {
            let x = ga.get(i);
            assert!((1.0..=3.0).contains(&x[0]) && (0.005..=1.0).contains(&x[1]));
            assert!(x[2] > 1.5 && x[2] <= 50.0);
        }
    }

    #[test]
    fn selection_keeps_the_best_removes_by_rank_and_crossover_restores_the_size() {
        let r = ranges();
        let mut ga = Ga::new(&r, GaConfig::paper(1000, 5), key());
        ga.evaluate(&bowl);
        let (b, be) = ga.best();
        let survivors = ga.select(1);
        assert_eq!(survivors[0], b);
        // about half survive (binomial: mean 500.5, sd ≈ 13)
        assert!(
            (survivors.len() as f64 - 500.0).abs() < 80.0,
            "{}",
            survivors.len()
        );
        // survivors are in rank order
        for w in survivors.windows(2) {
            assert!(ga.eps[w[0]] <= ga.eps[w[1]]);
        }
        // the worse half is removed more often than the better half
        let ranked_better = survivors
            .iter()
            .filter(|&&i| {
                ga.eps[i].unwrap_or(f64::INFINITY) <= {
                    let mut e: Vec<f64> = ga.eps.iter().map(|e| e.unwrap_or(0.0)).collect();
                    e.sort_by(f64::total_cmp);
                    e[500]
                }
            })
            .count();
        assert!(ranked_better as f64 > 0.6 * survivors.len() as f64);
        ga.crossover(1, &survivors);
        assert_eq!(ga.len(), 1000);
        assert_eq!(ga.eps[0], Some(be));
        let before: Vec<f64> = ga.get(0).to_vec();
        ga.mutate(1);
        assert_eq!(ga.len(), 1000);
        assert_eq!(ga.get(0), &before[..], "the best is never mutated");
        assert_eq!(ga.eps[0], Some(be));
        // about half of the others were mutated (sd ≈ 16)
        let mutated = (1..1000).filter(|&i| ga.eps[i].is_none()).count();
        assert!(mutated >= 400, "{mutated}");
    }

    #[test]
    fn crossover_children_follow_algorithm_2() {
        let r = ranges();
        let mut ga = Ga::new(&r, GaConfig::paper(400, 1), key());
        ga.evaluate(&bowl);
        let survivors = ga.select(1);
        let parents: Vec<Vec<f64>> = survivors.iter().map(|&i| ga.get(i).to_vec()).collect();
        let n = survivors.len();
        ga.crossover(1, &survivors);
        let (mut copies_of_best, mut means) = (0, 0);
        for c in n..ga.len() {
            let x = ga.get(c);
            let is_copy = parents.iter().any(|p| p[..] == x[..]);
            let is_mean = parents.iter().any(|p| {
                parents
                    .iter()
                    .any(|q| (0..3).all(|j| x[j] == 0.5 * (p[j] + q[j])))
            });
            assert!(is_copy || is_mean, "child {c} is neither a copy nor a mean");
            if x[..] == parents[0][..] {
                copies_of_best += 1;
            }
            if is_mean && !is_copy {
                means += 1;
            }
        }
        let kids = (ga.len() - n) as f64;
        // p1 = best w.p. 0.7, copied w.p. 0.33 → ≥ 0.23 of children are copies of the best
        assert!(
            copies_of_best as f64 > 0.15 * kids,
            "{copies_of_best} of {kids}"
        );
        // means w.p. 0.33
        assert!(
            (means as f64 / kids - 0.33).abs() < 0.1,
            "{means} of {kids}"
        );
    }

    #[test]
    fn individuals_equal_bit_for_bit_are_evaluated_once() {
        use std::sync::atomic::AtomicUsize;
        let r = ranges();
        let mut ga = Ga::new(&r, GaConfig::paper(10, 0), key());
        // 3, 5 and 7 are copies of 1, and 8 of 2: six distinct individuals
        for (dst, src) in [(3, 1), (5, 1), (7, 1), (8, 2)] {
            let v = ga.get(src).to_vec();
            ga.x[dst * 3..dst * 3 + 3].copy_from_slice(&v);
        }
        let calls = AtomicUsize::new(0);
        let counted = |x: &[f64]| {
            calls.fetch_add(1, Ordering::Relaxed);
            bowl(x)
        };
        ga.evaluate(&counted);
        assert_eq!(calls.load(Ordering::Relaxed), 6);
        assert_eq!(ga.evaluations, 6);
        for i in 0..10 {
            assert_eq!(ga.eps[i], Some(bowl(ga.get(i))), "individual {i}");
        }
        // an unevaluated copy of an evaluated individual takes its ε without a call
        let v = ga.get(0).to_vec();
        ga.x[27..30].copy_from_slice(&v);
        ga.eps[9] = None;
        ga.evaluate(&counted);
        assert_eq!(calls.load(Ordering::Relaxed), 6);
        assert_eq!(ga.eps[9], ga.eps[0]);
        // a value equal but not bit for bit (−0 and +0) is evaluated on its own
        ga.x[27] = 0.0;
        ga.x[24] = -0.0;
        ga.x[25..27].copy_from_slice(&[0.5, 2.0]);
        ga.x[28..30].copy_from_slice(&[0.5, 2.0]);
        ga.eps[8] = None;
        ga.eps[9] = None;
        ga.evaluate(&counted);
        assert_eq!(calls.load(Ordering::Relaxed), 8);
    }

    #[test]
    fn the_best_never_gets_worse_and_the_run_converges() {
        let r = ranges();
        let mut trace = Vec::new();
        let out = run(
            &r,
            GaConfig::paper(300, 40),
            key(),
            &bowl,
            &mut |g, _, e| trace.push((g, e)),
            &AtomicBool::new(false),
        );
        let Some(out) = out else {
            panic!("not cancelled, yet no outcome")
        };
        assert_eq!(trace.len(), 41);
        for w in trace.windows(2) {
            assert!(w[1].1 <= w[0].1);
        }
        assert!(out.best_eps < 1e-3, "{}", out.best_eps);
        assert!(out.evaluations < 300 * 41 && out.evaluations > 300);
    }

    #[test]
    fn a_large_generation_reports_progress_and_can_be_cancelled_midway() {
        let r = ranges();
        let p = 5 * CHUNK / 2;
        let mut trace = Vec::new();
        let out = run(
            &r,
            GaConfig::paper(p, 0),
            key(),
            &bowl,
            &mut |g, e, best| trace.push((g, e, best)),
            &AtomicBool::new(false),
        );
        assert!(out.is_some());
        let evals: Vec<u64> = trace.iter().map(|t| t.1).collect();
        let c = CHUNK as u64;
        assert_eq!(evals, vec![c, 2 * c, p as u64, p as u64], "{trace:?}");
        assert!(trace.iter().all(|t| t.0 == 0 && t.2.is_finite()));
        // cancelled after the first chunk: no outcome, and no further chunk was evaluated
        let cancel = AtomicBool::new(false);
        let mut seen = Vec::new();
        let out = run(
            &r,
            GaConfig::paper(p, 3),
            key(),
            &bowl,
            &mut |_, e, _| {
                seen.push(e);
                cancel.store(true, Ordering::Relaxed);
            },
            &cancel,
        );
        assert!(out.is_none());
        assert_eq!(seen, vec![c]);
    }

    #[test]
    fn cancellation_is_honoured_within_a_generation() {
        let r = ranges();
        let cancel = AtomicBool::new(false);
        let mut gens = 0;
        let out = run(
            &r,
            GaConfig::paper(100, 50),
            key(),
            &bowl,
            &mut |g, _, _| {
                gens = g;
                if g == 3 {
                    cancel.store(true, Ordering::Relaxed);
                }
            },
            &cancel,
        );
        assert!(out.is_none());
        assert_eq!(gens, 3);
    }

    #[test]
    fn one_and_two_threads_give_bit_identical_runs() {
        let r = ranges();
        let go = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .ok()
                .and_then(|p| {
                    p.install(|| {
                        run(
                            &r,
                            GaConfig::paper(500, 10),
                            key(),
                            &bowl,
                            &mut |_, _, _| {},
                            &AtomicBool::new(false),
                        )
                    })
                })
        };
        let (a, b) = (go(1), go(2));
        assert!(a.is_some());
        assert_eq!(a, b);
    }
}
