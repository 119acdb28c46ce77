//! The HTML pages: a material's report (the seed's per-material page: the in-plane curves of
//! every model fitted, the parameter table, the renders beside their relative differences) and
//! the service's index. Plain HTML with one inline style sheet and no script: it works offline
//! and in any browser. Pictures are `<img>` elements whose addresses the caller chooses (the
//! server's routes, or the files the CLI writes beside the page).
//!
//! Owns: the pages' markup and escaping. Must not touch: how the pictures are made.

use crate::brdf::{ModelKind, ModelParams};
use crate::viz::render::RenderSettings;
use std::fmt::Write;

/// Escape text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:1.5em;color:#222;max-width:1300px}\
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em}\
table{border-collapse:collapse;font-size:.85em}td,th{border:1px solid #ccc;padding:.3em .5em;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}\
img{max-width:100%;border:1px solid #ddd}figure{display:inline-block;margin:.4em;vertical-align:top}\
figcaption{font-size:.85em;text-align:center}.muted{color:#666;font-size:.85em}code{font-size:.9em}";

fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <link rel=\"icon\" href=\"data:,\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    )
}

/// One fit on a material's page.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFit {
    /// The model's name.
    pub model: String,
    /// The preset it was fitted with.
    pub preset: String,
    /// ε.
    pub eps: f64,
    /// RMSE.
    pub rmse: f64,
    /// The parameters as (name, value) cells, in table order.
    pub params: Vec<(String, String)>,
    /// Where its curve plot is (SVG).
    pub curves_href: String,
    /// Where its numbers are (JSON), if anywhere.
    pub curves_json_href: Option<String>,
    /// Where its render is.
    pub render_href: String,
    /// Where its relative-difference image is.
    pub difference_href: String,
}

/// A material's page.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The material's name.
    pub material: String,
    /// Its sha256.
    pub sha256: String,
    /// Where the render of the measured table is.
    pub measured_render_href: String,
    /// The render settings, in words (size, samples, environment).
    pub render_settings: String,
    /// The fits shown, one per model.
    pub fits: Vec<ReportFit>,
    /// Links at the top of the page: (text, address).
    pub links: Vec<(String, String)>,
}

/// A number as a table cell: four significant digits.
pub fn cell(x: f64) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
        format!("{x:.3e}")
    } else {
        format!("{}", (x * 1e4).round() / 1e4)
    }
}

/// A model's parameters as the report's (name, value) cells.
pub fn param_cells(p: &ModelParams) -> Vec<(String, String)> {
    let rgb = |v: &[f64; 3]| format!("{}, {}, {}", cell(v[0]), cell(v[1]), cell(v[2]));
    let mut out = vec![("ρ".to_string(), rgb(&p.rho))];
    if let Some(ks) = &p.ks {
        out.push(("ρs".into(), rgb(ks)));
    }
    if let Some(a) = &p.a {
        out.push(("A".into(), rgb(a)));
    }
    if let Some(ni) = p.ni {
        out.push(("ni".into(), cell(ni)));
    }
    if let Some(eta) = &p.eta {
        out.push(("η".into(), rgb(eta)));
    }
    if let Some(kappa) = &p.kappa {
        out.push(("κ".into(), rgb(kappa)));
    }
    if let Some(s) = p.sigma {
        out.push(("σ".into(), cell(s)));
    }
    match (p.model, p.gamma) {
        (ModelKind::Low, _) => {}
        (_, Some(g)) => out.push(("γ".into(), cell(g))),
        (_, None) => out.push(("γ".into(), "∞".into())),
    }
    if let Some(b) = p.b {
        out.push(("B".into(), cell(b)));
    }
    if let Some(c) = p.c {
        out.push(("C".into(), cell(c)));
    }
    out
}

/// Render settings in words, for pages.
pub fn describe_settings(s: &RenderSettings) -> String {
    format!(
        "{0}×{0} pixels, {1} samples per pixel, the {2} environment, seed {3}",
        s.size, s.spp, s.env, s.seed
    )
}

/// The material's page.
pub fn report(r: &Report) -> String {
    let mut h = head(&format!("{} — facetfit", r.material));
    let _ = writeln!(h, "<h1>{}</h1>", escape(&r.material));
    let _ = writeln!(
        h,
        "<p class=\"muted\">material <code>{}</code>",
        escape(&r.sha256)
    );
    for (text, href) in &r.links {
        let _ = write!(h, " · <a href=\"{}\">{}</a>", escape(href), escape(text));
    }
    h.push_str("</p>\n");
    if r.fits.is_empty() {
        h.push_str("<p>No fits of this material are stored yet: queue a job (<code>POST /v1/jobs</code>).</p>\n</body>\n</html>\n");
        return h;
    }
    // the parameter table: one row per fit, the union of the parameters as columns
    let mut names: Vec<&str> = Vec::new();
    for f in &r.fits {
        for (n, _) in &f.params {
            if !names.contains(&n.as_str()) {
                names.push(n);
            }
        }
    }
    h.push_str("<h2>Parameters</h2>\n<table>\n<tr><th class=\"l\">model</th><th class=\"l\">preset</th><th>ε</th><th>RMSE</th>");
    for n in &names {
        let _ = write!(h, "<th>{}</th>", escape(n));
    }
    h.push_str("</tr>\n");
    for f in &r.fits {
        let _ = write!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td>",
            escape(&f.model),
            escape(&f.preset),
            cell(f.eps),
            cell(f.rmse)
        );
        for n in &names {
            let v = f.params.iter().find(|(k, _)| k == n).map_or("", |(_, v)| v);
            let _ = write!(h, "<td>{}</td>", escape(v));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h.push_str("<h2>In-plane curves</h2>\n<p class=\"muted\">Dots: the measured table; lines: the model; θi = 10°, 45°, 80°; θo = θi is the mirror direction.</p>\n");
    for f in &r.fits {
        let _ = write!(
            h,
            "<figure><img src=\"{}\" alt=\"in-plane curves of {}\" width=\"1200\" height=\"420\"><figcaption>{}",
            escape(&f.curves_href),
            escape(&f.model),
            escape(&f.model)
        );
        if let Some(j) = &f.curves_json_href {
            let _ = write!(h, " · <a href=\"{}\">numbers (JSON)</a>", escape(j));
        }
        h.push_str("</figcaption></figure>\n");
    }
    let _ = writeln!(
        h,
        "<h2>Renders</h2>\n<p class=\"muted\">{}. Each model's render is beside its relative difference from the measured render.</p>",
        escape(&r.render_settings)
    );
    let _ = writeln!(
        h,
        "<figure><img src=\"{}\" alt=\"render of the measured table\"><figcaption>measured</figcaption></figure>",
        escape(&r.measured_render_href)
    );
    for f in &r.fits {
        let _ = writeln!(
            h,
            "<div><figure><img src=\"{}\" alt=\"render of {m}\"><figcaption>{m}</figcaption></figure>\
             <figure><img src=\"{}\" alt=\"relative difference of {m}\"><figcaption>{m}: relative difference</figcaption></figure></div>",
            escape(&f.render_href),
            escape(&f.difference_href),
            m = escape(&f.model)
        );
    }
    h.push_str("</body>\n</html>\n");
    h
}

/// One material on the index page.
#[derive(Debug, Clone, PartialEq)]
pub struct IndexMaterial {
    /// The material's name.
    pub name: String,
    /// Its sha256.
    pub sha256: String,
    /// How many fits of it are stored.
    pub fits: i64,
}

/// The service's index page: every stored material with a link to its page, the summary plots
/// and the API's documents.
pub fn index(materials: &[IndexMaterial], total: i64) -> String {
    let mut h = head("facetfit");
    h.push_str("<h1>facetfit</h1>\n<p>Measured BRDFs fitted with STD, GGX, Beckmann and Löw models. \
                <a href=\"/openapi.yaml\">API (OpenAPI)</a> · <a href=\"/v1/fits\">fits (JSON)</a> · \
                <a href=\"/v1/fits?format=csv\">fits (CSV)</a> · <a href=\"/v1/jobs\">jobs</a></p>\n");
    h.push_str(
        "<h2>Summary</h2>\n<p><a href=\"/v1/summary/eps.svg\">ε per material</a> · \
                <a href=\"/v1/summary/rmse.svg\">RMSE per material</a></p>\n",
    );
    let _ = writeln!(h, "<h2>Materials ({total})</h2>");
    if materials.is_empty() {
        h.push_str(
            "<p>None stored yet: upload a MERL file (<code>POST /v1/materials</code>).</p>\n",
        );
    } else {
        h.push_str("<table>\n<tr><th class=\"l\">material</th><th class=\"l\">sha256</th><th>fits</th></tr>\n");
        for m in materials {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\"><a href=\"/v1/materials/{sha}/report.html\">{}</a></td>\
                 <td class=\"l\"><code>{sha}</code></td><td>{}</td></tr>",
                escape(&m.name),
                m.fits,
                sha = escape(&m.sha256)
            );
        }
        h.push_str("</table>\n");
    }
    if total > materials.len() as i64 {
        let _ = writeln!(
            h,
            "<p class=\"muted\">The first {} of {total}; <code>GET /v1/materials?offset=…</code> lists the rest.</p>",
            materials.len()
        );
    }
    h.push_str("</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
    }

    #[test]
    fn cells_keep_four_digits() {
        assert_eq!(cell(0.123456), "0.1235");
        assert_eq!(cell(1.5e-5), "1.500e-5");
        assert_eq!(cell(f64::NAN), "—");
    }
}
