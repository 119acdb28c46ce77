//! The picture routes of the service, with real fits: a GGX material written by the project's
//! MERL writer is fitted through the queue (GGX and Löw, cheap options), then
//! - the curves' numbers equal the MERL lookup and the stored model evaluated here at the same
//!   angles;
//! - the plots, renders and difference images decode as SVG, PNG and EXR of the requested size
//!   with content, and the render's EXR tone-maps to its PNG;
//! - a second request returns identical bytes from the cache (the metrics count it as cached,
//!   not made), and `If-None-Match` answers 304;
//! - a bound beyond its range or an unknown value is 422 naming it, an unknown parameter 400,
//!   an unknown id 404;
//! - the material's page links pictures that all load, and the index links the page.

mod service_support;

use facetfit::brdf::{ModelParams, Vec3};
use facetfit::jobs::Engine;
use facetfit::merl::Merl;
use facetfit::viz::image::{ToneMap, decode_exr, srgb8};
use serde_json::json;
use service_support::*;
use std::sync::Arc;

fn cheap() -> serde_json::Value {
    json!({"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8, "polish_evals": 60})
}

/// Small renders keep the test quick.
const RENDER: &str = "size=32&spp=4";

struct Png {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

fn decode_png(bytes: &[u8]) -> Png {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes.to_vec()));
    let mut r = dec.read_info().expect("a PNG header");
    let mut buf = vec![0; r.output_buffer_size().expect("a size")];
    let info = r.next_frame(&mut buf).expect("a PNG frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    Png {
        width: info.width,
        height: info.height,
        rgb: buf,
    }
}

/// How many distinct colours an image has: a blank image has one.
fn colours(p: &Png) -> usize {
    let mut seen: Vec<[u8; 3]> = p.rgb.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.len()
}

async fn bytes_of(srv: &TestServer, path: &str) -> (u16, reqwest::header::HeaderMap, Vec<u8>) {
    let r = srv.get(path).await;
    let status = r.status().as_u16();
    let headers = r.headers().clone();
    (status, headers, r.bytes().await.expect("a body").to_vec())
}

fn pictures_metric(metrics: &str, served: &str) -> u64 {
    let needle = format!("facetfit_pictures_total{{served=\"{served}\"}} ");
    metrics
        .lines()
        .find_map(|l| l.strip_prefix(&needle))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no {needle} in the metrics"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fits_are_plotted_rendered_and_cached() {
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let bytes = ggx_merl(0.2);
    let merl = Merl::from_bytes(&bytes).expect("the written table parses");
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    let job = srv
        .fit_to_success(
            json!({"material": sha, "models": ["ggx", "low"], "seed": 1, "options": cheap()}),
        )
        .await;
    let ids: Vec<i64> = job["fits"]
        .as_array()
        .expect("fit ids")
        .iter()
        .map(|v| v.as_i64().expect("an id"))
        .collect();
    assert_eq!(ids.len(), 2, "{job}");

    // the curves' numbers are the lookup and the stored model at the same angles
    for id in &ids {
        let (s, fit) = srv.get_json(&format!("/v1/fits/{id}")).await;
        assert_eq!(s, 200);
        let (_, row) = srv.get_json(&format!("/v1/fits/{id}")).await;
        assert_eq!(row["links"]["plot"], format!("/v1/fits/{id}/plot.svg"));
        assert_eq!(row["links"]["render"], format!("/v1/fits/{id}/render.png"));
        assert_eq!(
            row["links"]["difference"],
            format!("/v1/fits/{id}/difference.png")
        );
        let params: ModelParams = serde_json::from_value(json!({
            "model": row["model"], "rho": row["rho"],
            "ks": if row["specular_kind"] == "ks" { row["specular"].clone() } else { serde_json::Value::Null },
            "A": if row["specular_kind"] == "A" { row["specular"].clone() } else { serde_json::Value::Null },
            "ni": row["ni"], "sigma": row["sigma"], "gamma": row["gamma"], "B": row["B"], "C": row["C"],
        }))
        .unwrap_or_else(|e| panic!("the fit's parameters {fit}: {e}"));
        let model = params.to_model().expect("a valid model");
        let (s, c) = srv.get_json(&format!("/v1/fits/{id}/curves.json")).await;
        assert_eq!(s, 200, "{c}");
        let theta_o: Vec<f64> = c["theta_o_deg"]
            .as_array()
            .expect("θo")
            .iter()
            .map(|v| v.as_f64().expect("a number"))
            .collect();
        assert_eq!(theta_o.len(), 179);
        let incs = c["incidences"].as_array().expect("incidences");
        assert_eq!(
            incs.iter()
                .map(|i| i["theta_i_deg"].as_f64().unwrap())
                .collect::<Vec<_>>(),
            [10.0, 45.0, 80.0]
        );
        let mut compared = 0;
        for inc in incs {
            let ti = inc["theta_i_deg"].as_f64().unwrap().to_radians();
            let i = Vec3::new(ti.sin(), 0.0, ti.cos());
            for (k, to) in theta_o.iter().enumerate() {
                let t = to.to_radians();
                let o = Vec3::new(-t.sin(), 0.0, t.cos());
                let want_m = merl.lookup(i, o);
                let want_f = model.eval(i, o);
                for (ch, name) in ["r", "g", "b"].iter().enumerate() {
                    // JSON carries the shortest round-trip digits; serde_json's default parser
                    // may land one ulp away, hence 1e-15 relative rather than equality
                    let got_m = inc["measured"][name][k].as_f64();
                    match (got_m, want_m.map(|v| v[ch])) {
                        (Some(g), Some(w)) => {
                            assert!(
                                (g - w).abs() <= 1e-15 * w.abs(),
                                "measured at θo {to}: {g} vs {w}"
                            )
                        }
                        (g, w) => assert_eq!(g, w, "measured at θo {to}: a value on one side only"),
                    }
                    let got_f = inc["model"][name][k].as_f64().expect("a model value");
                    assert!(
                        (got_f - want_f[ch]).abs() <= 1e-15 * want_f[ch].abs(),
                        "model at θi {ti} θo {to}: {got_f} vs {}",
                        want_f[ch]
                    );
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 3 * 179 * 3);
    }

    let id = ids[0];
    // plots
    let (s, h, svg) = bytes_of(&srv, &format!("/v1/fits/{id}/plot.svg")).await;
    assert_eq!(s, 200);
    assert_eq!(h["content-type"], "image/svg+xml");
    let svg = String::from_utf8(svg).expect("SVG is text");
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{}",
        &svg[..200]
    );
    assert!(svg.contains("width=\"1200\"") && svg.contains("height=\"420\""));
    assert!(
        svg.matches("<circle").count() > 300,
        "the measured dots are drawn"
    );
    assert!(
        svg.contains("θi = 45°"),
        "the legend names the incidence angles"
    );
    let (s, _, lin) = bytes_of(&srv, &format!("/v1/fits/{id}/plot.svg?scale=linear")).await;
    assert_eq!(s, 200);
    assert_ne!(lin, svg.as_bytes(), "the linear scale is another plot");
    let (s, h, png) = bytes_of(&srv, &format!("/v1/fits/{id}/plot.png")).await;
    assert_eq!((s, h["content-type"].to_str().unwrap()), (200, "image/png"));
    let p = decode_png(&png);
    assert_eq!((p.width, p.height), (1200, 420));
    assert!(colours(&p) > 20, "the plot has content");

    // renders: PNG and EXR of the requested size, the EXR tone-mapping to the PNG
    let (s, _, rpng) = bytes_of(&srv, &format!("/v1/fits/{id}/render.png?{RENDER}")).await;
    assert_eq!(s, 200);
    let rp = decode_png(&rpng);
    assert_eq!((rp.width, rp.height), (32, 32));
    assert!(colours(&rp) > 20, "the sphere is shaded");
    let (s, h, rexr) = bytes_of(&srv, &format!("/v1/fits/{id}/render.exr?{RENDER}")).await;
    assert_eq!(
        (s, h["content-type"].to_str().unwrap()),
        (200, "image/x-exr")
    );
    let linear = decode_exr(&rexr).expect("the EXR decodes");
    assert_eq!((linear.width, linear.height), (32, 32));
    let tone = facetfit::viz::render::TONE_MAP;
    let again: Vec<u8> = linear.to_srgb8(tone);
    assert_eq!(again, rp.rgb, "the PNG is the EXR tone-mapped");
    assert_ne!(tone, ToneMap::Clip);
    assert!(srgb8(1.0) == 255);
    let (s, _, mpng) = bytes_of(&srv, &format!("/v1/materials/{sha}/render.png?{RENDER}")).await;
    assert_eq!(s, 200);
    let mp = decode_png(&mpng);
    assert_eq!((mp.width, mp.height), (32, 32));
    let (s, _, dpng) = bytes_of(&srv, &format!("/v1/fits/{id}/difference.png?{RENDER}")).await;
    assert_eq!(s, 200);
    let dp = decode_png(&dpng);
    assert!(
        dp.width > 32 && dp.height >= 32,
        "the colour bar is beside the image"
    );

    // the cache: identical bytes, counted as cached and not made; 304 on a matching ETag
    let metrics = srv.get_text("/metrics").await;
    let (made, cached) = (
        pictures_metric(&metrics, "made"),
        pictures_metric(&metrics, "cached"),
    );
    for path in [
        format!("/v1/fits/{id}/plot.png"),
        format!("/v1/fits/{id}/render.png?{RENDER}"),
        format!("/v1/fits/{id}/difference.png?{RENDER}"),
    ] {
        let (s, h, again) = bytes_of(&srv, &path).await;
        assert_eq!(s, 200);
        let want = if path.contains("plot") {
            &png
        } else if path.contains("render") {
            &rpng
        } else {
            &dpng
        };
        assert_eq!(&again, want, "{path}: the same bytes");
        let etag = h["etag"].to_str().expect("an ETag").to_string();
        assert!(h["cache-control"].to_str().unwrap().contains("max-age"));
        let r = srv
            .client
            .get(srv.url(&path))
            .header("if-none-match", &etag)
            .send()
            .await
            .expect("a response");
        assert_eq!(r.status(), 304, "{path}");
        assert_eq!(r.headers()["etag"].to_str().unwrap(), etag);
        assert!(r.bytes().await.unwrap().is_empty());
    }
    let metrics = srv.get_text("/metrics").await;
    assert_eq!(
        pictures_metric(&metrics, "made"),
        made,
        "nothing made again"
    );
    assert_eq!(pictures_metric(&metrics, "cached"), cached + 3);
    assert_eq!(pictures_metric(&metrics, "not_modified"), 3);

    // bad requests
    assert_problem(
        srv.get(&format!("/v1/fits/{id}/render.png?size=2000"))
            .await,
        422,
        "size",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{id}/render.png?spp=0")).await,
        422,
        "spp",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{id}/difference.png?spp=5000"))
            .await,
        422,
        "spp",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/materials/{sha}/report.html?size=8"))
            .await,
        422,
        "size",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{id}/render.png?env=moon")).await,
        422,
        "env",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{id}/plot.svg?dpi=3")).await,
        400,
        "dpi",
    )
    .await;
    assert_problem(srv.get("/v1/fits/999/plot.svg").await, 404, "999").await;
    assert_problem(
        srv.get("/v1/fits/x/render.png").await,
        404,
        "positive integers",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/materials/{}/render.png", "0".repeat(64)))
            .await,
        404,
        "no material",
    )
    .await;

    // the page: every picture it links loads; the index links the page
    let page = srv
        .get_text(&format!("/v1/materials/{sha}/report.html?{RENDER}"))
        .await;
    assert!(page.starts_with("<!DOCTYPE html>"));
    let srcs: Vec<&str> = page
        .split("src=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    assert_eq!(
        srcs.len(),
        1 + 2 * 3,
        "measured render, and per fit curves, render, difference"
    );
    for src in srcs {
        let src = src.replace("&amp;", "&");
        let (s, h, body) = bytes_of(&srv, &src).await;
        assert_eq!(s, 200, "{src}");
        assert!(
            h["content-type"].to_str().unwrap().starts_with("image/"),
            "{src}"
        );
        assert!(!body.is_empty());
    }
    for model in ["ggx", "low"] {
        assert!(
            page.contains(&format!("<td class=\"l\">{model}</td>")),
            "the table has {model}"
        );
    }
    let (_, m) = srv.get_json(&format!("/v1/materials/{sha}")).await;
    assert_eq!(
        m["links"]["report"],
        format!("/v1/materials/{sha}/report.html")
    );
    assert_eq!(
        m["links"]["render"],
        format!("/v1/materials/{sha}/render.png")
    );
    let index = srv.get_text("/").await;
    assert!(index.contains(&format!("/v1/materials/{sha}/report.html")));

    // the summary plots name the material and decode
    let (s, _, eps) = bytes_of(&srv, "/v1/summary/eps.svg").await;
    assert_eq!(s, 200);
    assert!(String::from_utf8_lossy(&eps).contains(&sha[..12]));
    let (s, _, rmse) = bytes_of(
        &srv,
        &format!("/v1/summary/rmse.png?preset=fast&material={sha}"),
    )
    .await;
    assert_eq!(s, 200);
    assert!(colours(&decode_png(&rmse)) > 5);
    assert_problem(
        srv.get("/v1/summary/eps.svg?material=xyz").await,
        422,
        "sha256",
    )
    .await;
    srv.stop().await;
}
