//! pbrt-v4 scene text: per material, a `diffuse` and a `conductor` named material and a `mix`
//! of the two under the material's name. The conductor takes α directly (`"float roughness"`
//! with `"bool remaproughness" false`) and the fit's complex index as RGB spectra.
//!
//! What pbrt-v4 cannot say exactly: its Smith G is height-correlated (the fit's default is
//! separable); its `mix` picks one of the two materials per shading point at random with
//! probability `amount` (the mean is the blend); a conductor has no scale factor, so ρs is
//! carried by `amount`: with a grey mean s̄ = mean(ρs) < 1, amount = s̄ and the diffuse
//! reflectance is ρ/(1 − s̄), which keeps ρ and s̄ exactly and loses the colour of ρs; otherwise
//! amount = ½, the diffuse reflectance is 2ρ (at most 1) and the lobe's scale is lost.
//!
//! Owns: this file's text. Must not touch: anything outside the writer.

use super::{Fresnel, Spec, header_lines, num, num3};
use crate::brdf::Smith;
use std::fmt::Write;

/// `s` as a pbrt-v4 quoted string (the tokenizer reads `\"`, `\\` and `\n`).
pub(super) fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The mix amount (the conductor's probability) and the diffuse reflectance of a spec, and
/// whether ρs is kept as its grey mean.
pub(super) fn split(s: &Spec) -> (f64, [f64; 3], bool) {
    let mean = s.ks.iter().sum::<f64>() / 3.0;
    if mean > 0.0 && mean < 1.0 {
        let diffuse = s.rho.map(|r| r / (1.0 - mean));
        if diffuse.iter().all(|d| *d <= 1.0) {
            return (mean, diffuse, true);
        }
    }
    (0.5, s.rho.map(|r| (2.0 * r).min(1.0)), false)
}

pub(super) fn write(specs: &[Spec]) -> String {
    let mut out = String::new();
    for line in header_lines(super::Format::PbrtV4, specs) {
        let _ = writeln!(out, "# {line}");
    }
    out.push_str(concat!(
        "# Approximations (docs/exports.md): pbrt-v4's Smith G is height-correlated, the fit's\n",
        "# separable unless noted; \"mix\" chooses one material per shading point with probability\n",
        "# \"amount\" for the conductor, so only the mean over points is the blend.\n",
    ));
    for s in specs {
        let (amount, diffuse, grey) = split(s);
        let name = &s.m.name;
        out.push('\n');
        if grey {
            let _ = writeln!(
                out,
                "# rho_s kept as its grey mean {} (amount); its colour is lost",
                num(amount)
            );
        } else {
            let _ = writeln!(
                out,
                "# rho_s = [{}] cannot scale a pbrt-v4 conductor: the lobe has weight 0.5 here",
                num3(s.ks, " ")
            );
            if s.rho.iter().any(|r| 2.0 * r > 1.0) {
                out.push_str(
                    "# 2 rho exceeds 1 in a channel: the diffuse reflectance is clipped at 1\n",
                );
            }
        }
        if s.smith() == Smith::HeightCorrelated {
            out.push_str("# fitted with height-correlated Smith G, as pbrt-v4 evaluates it\n");
        }
        let (eta, k) = match s.fresnel {
            Fresnel::Dielectric(n) => ([n; 3], [0.0; 3]),
            Fresnel::Conductor { eta, kappa } => (eta, kappa),
        };
        let _ = write!(
            out,
            concat!(
                "MakeNamedMaterial {d}\n",
                "    \"string type\" [ \"diffuse\" ]\n",
                "    \"rgb reflectance\" [ {diffuse} ]\n",
                "MakeNamedMaterial {c}\n",
                "    \"string type\" [ \"conductor\" ]\n",
                "    \"float roughness\" [ {alpha} ]\n",
                "    \"bool remaproughness\" [ false ]\n",
                "    \"rgb eta\" [ {eta} ]\n",
                "    \"rgb k\" [ {k} ]\n",
                "MakeNamedMaterial {m}\n",
                "    \"string type\" [ \"mix\" ]\n",
                "    \"string materials\" [ {d} {c} ]\n",
                "    \"float amount\" [ {amount} ]\n",
            ),
            d = quoted(&format!("{name}/diffuse")),
            c = quoted(&format!("{name}/conductor")),
            m = quoted(name),
            diffuse = num3(diffuse, " "),
            alpha = num(s.alpha),
            eta = num3(eta, " "),
            k = num3(k, " "),
            amount = num(amount),
        );
    }
    out
}
