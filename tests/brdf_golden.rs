//! Independent golden values for D, Λ, G1, F, G_TS, Löw's lobe and the full Cook–Torrance and
//! Löw models, read from `tests/data/brdf_golden.csv`. The CSV is written by
//! `tools/golden/gen_brdf_golden.py` with mpmath at 40 digits from the formulas of docs/std-math.md
//! and docs/conventions.md (nothing there reads src/brdf); regenerate it with
//! `python3 tools/golden/gen_brdf_golden.py --check` (mpmath in a venv). The conductor Fresnel
//! values are `tests/data/conductor_fresnel.csv`, written by
//! `tools/golden/gen_conductor_fresnel.py` (mpmath at 50 digits, through the complex refraction
//! angle rather than the real form the crate uses).
//!
//! Tolerances, each from docs/std-math.md or from the conditioning of the inputs, never fitted to
//! the code under test:
//! * D: relative 2e-14·max(1, |ln(D·π σx σy m_z⁴)|) — the exponent γ·log1p(e/c) (e for
//!   Beckmann) carries its absolute rounding into D, and also bounds how much the f64 rounding
//!   of the half vector h is amplified. Golden D below 1e-290 (the subnormal range): |D| ≤ 1e-290.
//! * Λ: relative, per γ, from the accuracy table of §3.3 (C recipe / double closed form):
//!   2e-12 for γ ≤ 50 (and GGX and Beckmann), 5e-11 up to 1e3, 1e-9 up to 1e5, 1e-8 up to 1e7;
//!   plus an absolute 1e-15 for STD and Beckmann, whose Λ = t1 − Q cancels near normal
//!   incidence (§3.3 caveat, §4). GGX's rationalised form has no cancellation: no floor.
//! * G1: absolute, from the same table: 2e-14 (γ ≤ 50), 1e-12 (1e3), 2e-12 (1e5), 2e-10 (1e7).
//! * F: relative 1e-13 (dielectric and conductor). G_TS: relative 1e-14.
//! * Löw's S = (1 + B(1 − h_z))^(−C): relative 1e-14 + 4e-16·C·B, the conditioning of 1 − h_z
//!   under the f64 rounding of h (B up to 1e5).
//! * Full models: the sum of the term tolerances.

use facetfit::brdf::{
    Beckmann, CookTorrance, Distribution, FresnelTerm, Ggx, Low, Smith, Std, Vec3,
    fresnel_conductor, fresnel_dielectric, g_ts,
};
use std::collections::BTreeMap;
use std::f64::consts::PI;

const CSV: &str = include_str!("data/brdf_golden.csv");

struct Row<'a> {
    line: usize,
    cols: BTreeMap<&'a str, &'a str>,
}

impl Row<'_> {
    fn s(&self, k: &str) -> &str {
        self.cols.get(k).copied().unwrap_or("")
    }
    fn f(&self, k: &str) -> f64 {
        let s = self.s(k);
        match s {
            "inf" => f64::INFINITY,
            _ => s
                .parse()
                .unwrap_or_else(|e| panic!("line {}: column {k} = '{s}': {e}", self.line)),
        }
    }
    fn opt(&self, k: &str) -> Option<f64> {
        (!self.s(k).is_empty()).then(|| self.f(k))
    }
    fn v(&self, p: char) -> Vec3 {
        Vec3::new(
            self.f(&format!("{p}x")),
            self.f(&format!("{p}y")),
            self.f(&format!("{p}z")),
        )
    }
    fn what(&self) -> String {
        let keys = [
            "kind", "dist", "sx", "sy", "gamma", "smith", "ni", "rho", "spec", "B", "C", "theta_i",
            "phi_i", "theta_o", "phi_o",
        ];
        keys.iter()
            .filter(|k| !self.s(k).is_empty())
            .map(|k| format!("{k}={}", self.s(k)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

fn rows() -> Vec<Row<'static>> {
    let mut lines = CSV
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    let (_, header) = lines.next().expect("header");
    let names: Vec<&str> = header.split(',').collect();
    lines
        .map(|(n, l)| {
            let vals: Vec<&str> = l.split(',').collect();
            assert_eq!(vals.len(), names.len(), "line {}", n + 1);
            Row {
                line: n + 1,
                cols: names.iter().copied().zip(vals).collect(),
            }
        })
        .collect()
}

/// Worst discrepancy per quantity (in units of its tolerance), and every failure.
#[derive(Default)]
struct Tally {
    worst: BTreeMap<String, (f64, f64, String)>,
    failures: Vec<String>,
    checked: usize,
}

impl Tally {
    /// Record got vs want for `q`; `err` is the discrepancy measure, `tol` its tolerance.
    fn check(&mut self, q: &str, row: &Row, got: f64, want: f64, err: f64, tol: f64) {
        self.checked += 1;
        let entry = self
            .worst
            .entry(q.to_string())
            .or_insert((0.0, 0.0, String::new()));
        if err > entry.0 || err.is_nan() {
            *entry = (err, tol, format!("line {}: {}", row.line, row.what()));
        }
        if err.is_nan() || err > tol {
            self.failures.push(format!(
                "{q} at line {} ({}): got {got:e}, want {want:e}, error {err:e} > {tol:e}",
                row.line,
                row.what()
            ));
        }
    }
    fn rel(&mut self, q: &str, row: &Row, got: f64, want: f64, tol: f64) {
        let err = if want == got {
            0.0
        } else {
            ((got - want) / want).abs()
        };
        self.check(q, row, got, want, err, tol);
    }
    fn abs(&mut self, q: &str, row: &Row, got: f64, want: f64, tol: f64) {
        let err = if want == got { 0.0 } else { (got - want).abs() };
        self.check(q, row, got, want, err, tol);
    }
    fn finish(self, name: &str) {
        eprintln!("{name}: {} values checked", self.checked);
        for (q, (err, tol, at)) in &self.worst {
            eprintln!("  max {q:<28} {err:9.2e} (tolerance {tol:7.1e}) at {at}");
        }
        assert!(
            self.failures.is_empty(),
            "{} golden values out of tolerance:\n{}",
            self.failures.len(),
            self.failures.join("\n")
        );
    }
}

fn dist_of(r: &Row) -> Distribution {
    let (sx, sy) = (r.f("sx"), r.f("sy"));
    match r.s("dist") {
        "std" => Std::new(sx, sy, r.f("gamma")).expect("golden STD").into(),
        "ggx" => Ggx::new(sx, sy).expect("golden GGX").into(),
        "beckmann" => Beckmann::new(sx, sy).expect("golden Beckmann").into(),
        other => panic!("line {}: unknown dist {other}", r.line),
    }
}

/// Relative tolerance of Λ and absolute tolerance of G1 for a distribution (docs/std-math.md §3.3).
fn lambda_tols(d: &Distribution) -> (f64, f64, f64) {
    match d {
        Distribution::Ggx(_) => (2e-12, 0.0, 2e-14),
        Distribution::Beckmann(_) => (2e-12, 1e-15, 2e-14),
        Distribution::Std(s) => {
            let g = s.gamma();
            let (rel, g1) = if g <= 50.0 {
                (2e-12, 2e-14)
            } else if g <= 1e3 {
                (5e-11, 1e-12)
            } else if g <= 1e5 {
                (1e-9, 2e-12)
            } else {
                (1e-8, 2e-10)
            };
            (rel, 1e-15, g1)
        }
    }
}

/// The exponent |ln(D·π σx σy m_z⁴)| from the golden D: how many absolute units of rounding
/// the exp carries into D.
fn d_tol(d: &Distribution, m: Vec3, want: f64) -> f64 {
    let (sx, sy) = d.roughness();
    let arg = (want * PI * sx * sy * m.z.powi(4)).ln().abs();
    2e-14 * arg.max(1.0)
}

fn check_d(t: &mut Tally, q: &str, r: &Row, got: f64, want: f64, tol: f64) {
    if want < 1e-290 {
        t.abs(q, r, got, want, 1e-290);
    } else {
        t.rel(q, r, got, want, tol);
    }
}

/// Pass when |ΔΛ| ≤ rel·Λ + floor. Reported as a relative error where Λ > 1e-12 (where the
/// relative figure means something) and as an absolute one below, where only the floor binds.
fn check_lambda(t: &mut Tally, q: &str, r: &Row, got: f64, want: f64, rel: f64, floor: f64) {
    let err = if got == want { 0.0 } else { (got - want).abs() };
    if want > 1e-12 {
        t.check(
            &format!("{q} rel"),
            r,
            got,
            want,
            err / want,
            rel + floor / want,
        );
    } else {
        t.check(
            &format!("{q} abs (Λ≤1e-12)"),
            r,
            got,
            want,
            err,
            rel * want + floor,
        );
    }
}

#[test]
fn distributions_match_the_mpmath_golden_values() {
    let mut t = Tally::default();
    for r in rows().iter().filter(|r| r.s("kind") == "ndf") {
        let d = dist_of(r);
        let v = r.v('i');
        let kind = format!("{}(γ={})", r.s("dist"), r.s("gamma"));
        let want_d = r.f("D");
        check_d(&mut t, "D", r, d.d(v), want_d, d_tol(&d, v, want_d));
        let (rel, floor, g1tol) = lambda_tols(&d);
        let want_l = r.f("lambda_i");
        let got_l = d.lambda(v);
        check_lambda(&mut t, &format!("Λ {kind}"), r, got_l, want_l, rel, floor);
        t.abs(
            &format!("G1 {kind}"),
            r,
            d.g1(v, Vec3::N),
            r.f("G1_i"),
            g1tol,
        );
    }
    t.finish("ndf rows");
}

#[test]
fn fresnel_matches_the_mpmath_golden_values() {
    let mut t = Tally::default();
    for r in rows().iter().filter(|r| r.s("kind") == "fresnel") {
        let (c, n) = (r.f("ix"), r.f("ni"));
        t.rel("F", r, fresnel_dielectric(c, n), r.f("F"), 1e-13);
    }
    t.finish("fresnel rows");
}

#[test]
fn conductor_fresnel_matches_the_mpmath_golden_values() {
    let csv = include_str!("data/conductor_fresnel.csv");
    let mut n = 0;
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |k: usize| cells[k].parse::<f64>().unwrap();
        let (eta, kappa, cos, want) = (num(1), num(2), num(4), num(5));
        let got = fresnel_conductor(cos, eta, kappa);
        assert!(
            ((got - want) / want).abs() <= 1e-13,
            "{line}: got {got:e}, relative error {:e}",
            (got - want) / want
        );
        // either side of the half vector
        assert_eq!(fresnel_conductor(-cos, eta, kappa), got, "{line}");
        n += 1;
    }
    assert_eq!(n, 72, "the golden table's rows");
}

#[test]
fn conductor_fresnel_tends_to_the_dielectric_as_kappa_vanishes_and_stays_in_0_1() {
    for eta in [0.05, 0.5, 0.99, 1.0001, 1.5, 3.0, 40.0] {
        for k in 0..=100 {
            let c = f64::from(k) / 100.0;
            let dielectric = fresnel_dielectric(c, eta);
            // the conductor path (kappa ≠ 0) at a vanishing kappa, on both sides of the critical
            // angle of eta < 1: the dielectric's value (a larger kappa moves F by O(kappa), and by
            // more near the critical angle, where the derivative diverges)
            let f = fresnel_conductor(c, eta, 1e-300);
            assert!(
                (f - dielectric).abs() <= 1e-13 * dielectric.max(1e-3),
                "eta {eta}, cos {c}: {f:e} vs dielectric {dielectric:e}"
            );
            for kappa in [1e-3, 0.5, 3.0, 1e3] {
                let f = fresnel_conductor(c, eta, kappa);
                assert!(
                    (0.0..=1.0).contains(&f),
                    "eta {eta}, kappa {kappa}, cos {c}: {f}"
                );
            }
        }
        // normal incidence: ((eta − 1)² + kappa²) / ((eta + 1)² + kappa²), exactly
        let kappa = 2.5;
        let want = ((eta - 1.0).powi(2) + kappa * kappa) / ((eta + 1.0).powi(2) + kappa * kappa);
        let got = fresnel_conductor(1.0, eta, kappa);
        assert!(
            ((got - want) / want).abs() < 1e-14,
            "eta {eta}: {got} vs {want}"
        );
        assert_eq!(fresnel_conductor(0.0, eta, kappa), 1.0, "grazing");
    }
}

#[test]
fn cook_torrance_matches_the_mpmath_golden_values() {
    let mut t = Tally::default();
    for r in rows().iter().filter(|r| r.s("kind") == "ct") {
        let dist = dist_of(r);
        let smith = match r.s("smith") {
            "separable" => Smith::Separable,
            "correlated" => Smith::HeightCorrelated,
            s => panic!("line {}: smith {s}", r.line),
        };
        let (rho, ks) = (r.f("rho"), r.f("spec"));
        let m = CookTorrance {
            rho: [rho; 3],
            ks: [ks; 3],
            fresnel: FresnelTerm::Dielectric { ni: r.f("ni") },
            dist,
            smith,
        };
        let (i, o) = (r.v('i'), r.v('o'));
        let terms = m.eval_terms(i, o).expect("above the horizon");
        assert_eq!(m.eval(i, o), terms.f, "eval and eval_terms disagree");
        let (rel, floor, g1tol) = lambda_tols(&dist);
        let want_d = r.f("D");
        let dtol = d_tol(&dist, terms.h, want_d);
        check_d(&mut t, "D(h)", r, terms.d.unwrap_or(f64::NAN), want_d, dtol);
        for (k, got) in [("lambda_i", terms.lambda_i), ("lambda_o", terms.lambda_o)] {
            let got = got.unwrap_or(f64::NAN);
            check_lambda(&mut t, "Λ (ct)", r, got, r.f(k), rel, floor);
        }
        for (k, got) in [("G1_i", terms.g1_i), ("G1_o", terms.g1_o)] {
            t.abs("G1 (ct)", r, got.unwrap_or(f64::NAN), r.f(k), g1tol);
        }
        t.abs("G (ct)", r, terms.g, r.f("G"), 2.0 * g1tol);
        t.rel("F (ct)", r, terms.f_fresnel[0], r.f("F"), 1e-13);
        // f = ρ/π + ρs·F·D·G/(4 i_z o_z): relative tolerance of the specular part.
        let want_f = r.f("f");
        // G's relative error: Λ's relative tolerance twice, plus the cancellation floor of Λ
        // (absolute in Λ, so relative to G it is at most 2·floor).
        let spec_tol = dtol + 2.0 * rel + 2.0 * floor + 1e-13;
        let tol = spec_tol * (want_f - rho / PI).abs() + 1e-15 * want_f;
        t.rel("f (ct)", r, terms.f[0], want_f, tol / want_f.max(1e-300));
    }
    t.finish("cook–torrance rows");
}

#[test]
fn low_matches_the_mpmath_golden_values() {
    let mut t = Tally::default();
    for r in rows().iter().filter(|r| r.s("kind") == "low") {
        let (rho, a, b, c) = (r.f("rho"), r.f("spec"), r.f("B"), r.f("C"));
        let m = Low {
            rho: [rho; 3],
            a: [a; 3],
            fresnel: FresnelTerm::Dielectric { ni: r.f("ni") },
            b,
            c,
        };
        let (i, o) = (r.v('i'), r.v('o'));
        let terms = m.eval_terms(i, o).expect("above the horizon");
        assert_eq!(m.eval(i, o), terms.f, "eval and eval_terms disagree");
        let stol = 1e-14 + 4e-16 * c * b;
        t.rel("S", r, terms.s.unwrap_or(f64::NAN), r.f("S"), stol);
        t.rel("G_TS", r, terms.g, r.f("G"), 1e-14);
        t.rel("G_TS (public fn)", r, g_ts(i, o, terms.h), r.f("G"), 1e-14);
        t.rel("F (low)", r, terms.f_fresnel[0], r.f("F"), 1e-13);
        let want_f = r.f("f");
        let tol = (stol + 1e-13 + 1e-14) * (want_f - rho / PI).abs() + 1e-15 * want_f;
        t.rel("f (low)", r, terms.f[2], want_f, tol / want_f.max(1e-300));
        assert!(r.opt("D").is_none(), "Löw rows carry no D");
    }
    t.finish("löw rows");
}
