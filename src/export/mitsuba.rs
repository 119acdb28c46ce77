//! Mitsuba 3 XML: one `blendbsdf` per material, weight ½, of a `diffuse` (reflectance 2ρ) and a
//! `roughconductor` (the fit's distribution, α = σ, the fit's complex index, specular
//! reflectance 2ρs as an unbounded sRGB spectrum). Mitsuba's `blendbsdf` evaluates
//! (1 − w)·f₀ + w·f₁, so the sum is ρ/π + ρs·F·D·G/(4|i·n||o·n|): the model itself, with
//! Mitsuba's separable Smith G and its conductor Fresnel (the dielectric's at κ = 0).
//!
//! Owns: this file's text. Must not touch: anything outside the writer.

use super::{Fresnel, Spec, header_lines, num, num3};
use crate::brdf::{ModelKind, Smith};
use std::fmt::Write;

/// `s` escaped for an XML attribute value or text.
pub(super) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // XML 1.0 has no other control characters; a line break in an id becomes a space
            c if (c as u32) < 0x20 => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Comment text: XML comments cannot hold `--`.
fn comment(s: &str) -> String {
    xml_escape(s).replace("--", "- -")
}

pub(super) fn write(specs: &[Spec]) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    for line in header_lines(super::Format::Mitsuba3, specs) {
        let _ = writeln!(out, "<!-- {} -->", comment(&line));
    }
    out.push_str(
        "<!-- Load with mi.load_file(path) (a scene of BSDFs) and look the BSDFs up by id. -->\n",
    );
    out.push_str(
        "<!-- 2 rho and 2 rho_s may exceed 1, which Mitsuba refuses in a bounded <rgb>: \
         both are unbounded sRGB spectra. -->\n",
    );
    out.push_str("<scene version=\"3.0.0\">\n");
    for s in specs {
        let dist = match s.model {
            ModelKind::Beckmann => "beckmann",
            _ => "ggx",
        };
        if s.smith() == Smith::HeightCorrelated {
            out.push_str(
                "    <!-- Mitsuba's Smith G is separable; this fit's is height-correlated, \
                 so grazing values differ. -->\n",
            );
        }
        if s.model == ModelKind::Beckmann {
            out.push_str(
                "    <!-- Mitsuba's Beckmann G1 is a rational approximation of the erf form \
                 (within 0.35 %). -->\n",
            );
        }
        let (eta, k) = match s.fresnel {
            Fresnel::Dielectric(n) => (
                format!("<float name=\"eta\" value=\"{}\"/>", num(n)),
                "<float name=\"k\" value=\"0\"/>".to_string(),
            ),
            Fresnel::Conductor { eta, kappa } => (
                format!("<rgb name=\"eta\" value=\"{}\"/>", num3(eta, ", ")),
                format!("<rgb name=\"k\" value=\"{}\"/>", num3(kappa, ", ")),
            ),
        };
        let _ = write!(
            out,
            concat!(
                "    <bsdf type=\"blendbsdf\" id=\"{id}\">\n",
                "        <float name=\"weight\" value=\"0.5\"/>\n",
                "        <bsdf type=\"diffuse\">\n",
                "            <spectrum type=\"srgb\" name=\"reflectance\">\n",
                "                <rgb name=\"color\" value=\"{diffuse}\"/>\n",
                "                <boolean name=\"unbounded\" value=\"true\"/>\n",
                "            </spectrum>\n",
                "        </bsdf>\n",
                "        <bsdf type=\"roughconductor\">\n",
                "            <string name=\"distribution\" value=\"{dist}\"/>\n",
                "            <float name=\"alpha\" value=\"{alpha}\"/>\n",
                "            {eta}\n",
                "            {k}\n",
                "            <spectrum type=\"srgb\" name=\"specular_reflectance\">\n",
                "                <rgb name=\"color\" value=\"{spec}\"/>\n",
                "                <boolean name=\"unbounded\" value=\"true\"/>\n",
                "            </spectrum>\n",
                "        </bsdf>\n",
                "    </bsdf>\n",
            ),
            id = xml_escape(&s.m.name),
            diffuse = num3(s.rho.map(|x| 2.0 * x), ", "),
            dist = dist,
            alpha = num(s.alpha),
            eta = eta,
            k = k,
            spec = num3(s.ks.map(|x| 2.0 * x), ", "),
        );
    }
    out.push_str("</scene>\n");
    out
}
