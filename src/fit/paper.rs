//! The `paper` preset: the seed's genetic algorithm ([`super::ga`]) on the red shape — with
//! ρs,R fixed to 1 for Cook–Torrance (Löw's red A is a GA parameter) and ρ by the seed's
//! normal-incidence rule — then the GA again on the green and blue factors alone, each
//! evaluation O(log N) through [`SortedL1`] (the same sum, reordered).
//!
//! Owns: the preset's parameter ranges, its objectives and [`SortedL1`]. Must not touch: the
//! GA's operators (`ga.rs`), the kernel, the orchestration of models (`run.rs`).

use super::context::{Candidate, Ctx, Scratch, model_tag, solve};
use super::ga::{self, GaConfig, Range};
use super::kernel::shape::Shape;
use super::lad;
use super::options::FitError;
use super::rng::StreamKey;
use crate::brdf::ModelKind;
use std::sync::atomic::Ordering;

thread_local! {
    /// The `paper` objective's buffers, one per worker thread: an evaluation of the default set
    /// would otherwise allocate and free 0.4 MB 300,000 times per model.
    static PAPER_SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

impl Ctx<'_> {
    pub(super) fn paper_ranges(&self, kind: ModelKind) -> (Vec<Range>, bool) {
        let bd = &self.opts.bounds;
        let mut r = vec![Range::closed(bd.ni[0], bd.ni[1])];
        match kind {
            ModelKind::Low => {
                r.push(Range::closed(0.0, bd.b_max));
                r.push(Range::closed(0.0, bd.c_max));
            }
            _ => {
                r.push(Range::closed(bd.sigma[0], bd.sigma[1]));
                if kind == ModelKind::Std {
                    r.push(Range {
                        lo: bd.gamma[0],
                        hi: bd.gamma[1],
                        open_lo: true,
                    });
                }
            }
        }
        // the red factor is a GA parameter for Löw, and for Cook–Torrance when not fixed to 1
        let factor_param = kind == ModelKind::Low || self.opts.fit_red_ks == Some(true);
        if factor_param {
            let hi = if kind == ModelKind::Low {
                bd.a_max
            } else {
                bd.ks_max
            };
            r.push(Range::closed(0.0, hi));
        }
        (r, factor_param)
    }

    pub(super) fn decode_paper(
        kind: ModelKind,
        x: &[f64],
        factor_param: bool,
    ) -> (Shape, Option<f64>) {
        let mut sh = Shape {
            ni: x[0],
            kappa: 0.0,
            sigma: 0.0,
            gamma: None,
            b: 0.0,
            c: 0.0,
        };
        let next = match kind {
            ModelKind::Low => {
                sh.b = x[1];
                sh.c = x[2];
                3
            }
            ModelKind::Std => {
                sh.sigma = x[1];
                sh.gamma = Some(x[2]);
                3
            }
            ModelKind::Ggx => {
                sh.sigma = x[1];
                sh.gamma = Some(2.0);
                2
            }
            ModelKind::Beckmann => {
                sh.sigma = x[1];
                2
            }
        };
        (sh, factor_param.then(|| x[next]))
    }

    pub(super) fn paper_cfg(&self) -> GaConfig {
        GaConfig::paper(
            self.opts.population.unwrap_or(5000),
            self.opts.generations.unwrap_or(100),
        )
    }

    pub(super) fn paper_fit(&self, kind: ModelKind) -> Result<Candidate, FitError> {
        let (ranges, factor_param) = self.paper_ranges(kind);
        let key = |channel| StreamKey {
            seed: self.opts.seed,
            model: model_tag(kind),
            channel,
        };
        let red_fix = self.red_b_fix(kind);
        let objective = |x: &[f64]| {
            let (sh, bx) = Self::decode_paper(kind, x, factor_param);
            // the GA's own evaluation counter is authoritative; do not double count here
            PAPER_SCRATCH.with_borrow_mut(|sc| {
                let rule = self.rule(kind, 0, bx.or(red_fix));
                let (m, g) = (&self.prep.m[0], &self.prep.geom);
                if let (Some(a), Some(b)) = (rule.a_fix, rule.b_fix) {
                    // the seed's case (ρ by its rule, the red factor fixed or a GA parameter):
                    // the sum alone, the shape never stored
                    return sc
                        .l1_sum(kind, &sh, g, self.smith, (m, a, b))
                        .map_or(f64::INFINITY, |sum| sum / self.n());
                }
                if !sc.fill(kind, &sh, g, self.smith) {
                    return f64::INFINITY;
                }
                solve(m, rule, sc).sum_abs / self.n()
            })
        };
        let base = self.evals.load(Ordering::Relaxed);
        let mut on_gen = |g: u32, e: u64, best: f64| {
            self.evals.store(base + e, Ordering::Relaxed);
            self.report(kind, 0, g, best);
        };
        let red = ga::run(
            &ranges,
            self.paper_cfg(),
            key(0),
            &objective,
            &mut on_gen,
            self.cancel,
        )
        .ok_or(FitError::Cancelled)?;
        let (shape, bx) = Self::decode_paper(kind, &red.best, factor_param);
        let mut sc = Scratch::default();
        if !sc.fill(kind, &shape, &self.prep.geom, self.smith) {
            return Err(FitError::NotFittable(
                "the GA found no evaluable shape".into(),
            ));
        }
        let red_lad = solve(&self.prep.m[0], self.rule(kind, 0, bx.or(red_fix)), &mut sc);
        let (mut a, mut b) = ([red_lad.a, 0.0, 0.0], [red_lad.b, 0.0, 0.0]);
        let s = sc.s.clone();
        for c in 1..3usize {
            let rule = self.rule(kind, c, None);
            let m = &self.prep.m[c];
            let n = self.n();
            let range = [Range::closed(0.0, rule.b_max)];
            let base = self.evals.load(Ordering::Relaxed);
            let mut on_gen = |g: u32, e: u64, best: f64| {
                self.evals.store(base + e, Ordering::Relaxed);
                self.report(kind, c as u8, g, best);
            };
            // with ρ fixed, the sum over b alone in O(log N) per evaluation; else the offset's
            // clamped median for each b
            let sorted = rule.a_fix.map(|a_fix| {
                let r: Vec<f64> = m.iter().map(|v| v - a_fix).collect();
                SortedL1::new(&r, &s)
            });
            let by_sorted = |x: &[f64]| sorted.as_ref().map_or(0.0, |t| t.eval(x[0])) / n;
            let by_median = |x: &[f64]| {
                let r: Vec<f64> = m.iter().zip(&s).map(|(v, s)| v - x[0] * s).collect();
                let mut items = Vec::new();
                let a = lad::offset_nonneg(&r, &mut items).min(rule.a_max);
                lad::l1(m, &s, a, x[0]) / n
            };
            let obj: &(dyn Fn(&[f64]) -> f64 + Sync) = if sorted.is_some() {
                &by_sorted
            } else {
                &by_median
            };
            let out = ga::run(
                &range,
                self.paper_cfg(),
                key(c as u64),
                obj,
                &mut on_gen,
                self.cancel,
            )
            .ok_or(FitError::Cancelled)?;
            let mut sc2 = Scratch {
                s: s.clone(),
                ..Default::default()
            };
            let lad = solve(m, self.rule(kind, c, Some(out.best[0])), &mut sc2);
            a[c] = lad.a;
            b[c] = lad.b;
        }
        Ok(Candidate {
            kind,
            shape,
            a,
            b,
            warm: Default::default(),
            channel_fresnel: None,
            anchor: None,
        })
    }
}

/// Σ|r − b s| as a function of b in O(log N) per evaluation, for searches over one factor with
/// everything else fixed (the paper preset's green and blue channels). Exact up to round-off:
/// Σ_{s=0}|r| + Σ_{t<b} s(b − t) + Σ_{t≥b} s(t − b), with t = r/s sorted and prefix sums.
pub(crate) struct SortedL1 {
    t: Vec<f64>,
    cum_w: Vec<f64>,
    cum_wt: Vec<f64>,
    zero_part: f64,
}

impl SortedL1 {
    /// Build from residuals r and shape s (s ≥ 0). Where t = r/s overflows (a large r over a
    /// tiny s: a spike, or a lobe's far tail) the point sorts first (−∞) or last (+∞) and its
    /// term s·t of the prefix sums is r itself, its exact value: s·t = ±∞ would make every
    /// evaluation ∞ or NaN. The finite points are sorted and summed exactly as without them.
    pub(crate) fn new(r: &[f64], s: &[f64]) -> Self {
        let mut zero_part = 0.0;
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(r.len());
        // (s, r) of the points whose t is −∞, and of those whose t is +∞
        let mut low: Vec<(f64, f64)> = Vec::new();
        let mut high: Vec<(f64, f64)> = Vec::new();
        for (r, s) in r.iter().zip(s) {
            if *s > 0.0 {
                let t = r / s;
                match t {
                    f64::NEG_INFINITY => low.push((*s, *r)),
                    f64::INFINITY => high.push((*s, *r)),
                    _ => pts.push((t, *s)),
                }
            } else {
                zero_part += r.abs();
            }
        }
        pts.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let n = low.len() + pts.len() + high.len();
        let mut t = Vec::with_capacity(n);
        let mut cum_w = Vec::with_capacity(n + 1);
        let mut cum_wt = Vec::with_capacity(n + 1);
        let (mut w, mut wt) = (0.0, 0.0);
        cum_w.push(0.0);
        cum_wt.push(0.0);
        let below = low.iter().map(|&(s, r)| (f64::NEG_INFINITY, s, r));
        let finite = pts.iter().map(|&(t, s)| (t, s, s * t));
        let above = high.iter().map(|&(s, r)| (f64::INFINITY, s, r));
        for (ti, s, st) in below.chain(finite).chain(above) {
            t.push(ti);
            w += s;
            wt += st;
            cum_w.push(w);
            cum_wt.push(wt);
        }
        SortedL1 {
            t,
            cum_w,
            cum_wt,
            zero_part,
        }
    }

    /// Σ|r − b s|.
    pub(crate) fn eval(&self, b: f64) -> f64 {
        let j = self.t.partition_point(|t| *t < b);
        let n = self.t.len();
        let (wl, wtl) = (self.cum_w[j], self.cum_wt[j]);
        let (wr, wtr) = (self.cum_w[n] - wl, self.cum_wt[n] - wtl);
        (self.zero_part + (b * wl - wtl) + (wtr - b * wr)).max(0.0)
    }
}
