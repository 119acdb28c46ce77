//! A material's page and the index in a real browser: Debian's Chromium, headless, driven by
//! playwright-core (`tools/browser/check_page.mjs`), loads the pages of a server with real fits
//! and reports what a user would see go wrong. Each page must show no console error and no
//! uncaught error, every request must succeed (no 404 or other failure in its network log),
//! every image must load with its natural size, and the screenshot must not be blank.
//!
//! `.ci/run` installs Chromium and playwright-core and sets `FACETFIT_BROWSER_TESTS=required`,
//! so there a missing browser fails the test. Elsewhere (a plain `cargo test` on a machine
//! without Chromium) the test says what it needs and passes without running.

mod service_support;

use facetfit::jobs::Engine;
use serde_json::json;
use service_support::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const CHROMIUM: &str = "/usr/bin/chromium";

/// The script and its node_modules, or why the test cannot run here.
fn browser_tools() -> Result<PathBuf, String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/browser");
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| CHROMIUM.to_string());
    if !Path::new(&chromium).exists() {
        return Err(format!(
            "no Chromium at {chromium} (Debian's package `chromium`)"
        ));
    }
    if !dir.join("node_modules/playwright-core").exists() {
        return Err(format!(
            "no playwright-core in {} (run `npm ci --prefix tools/browser`)",
            dir.display()
        ));
    }
    match std::process::Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => Ok(dir.join("check_page.mjs")),
        _ => Err("no node on PATH".into()),
    }
}

/// Load `url` in Chromium; the report and the screenshot's decoded pixels.
fn check_page(script: &Path, url: &str, shot: &Path) -> (serde_json::Value, (u32, u32, Vec<u8>)) {
    let out = std::process::Command::new("node")
        .arg(script)
        .arg(url)
        .arg(shot)
        .arg("180000")
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "check_page.mjs failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("check_page.mjs prints one JSON object");
    let bytes = std::fs::read(shot).expect("the screenshot was written");
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = dec.read_info().expect("the screenshot is a PNG");
    let mut buf = vec![0; r.output_buffer_size().expect("a size")];
    let info = r.next_frame(&mut buf).expect("a frame");
    buf.truncate(info.buffer_size());
    let channels = info.color_type.samples();
    let rgb: Vec<u8> = buf.chunks(channels).flat_map(|c| c[..3].to_vec()).collect();
    (report, (info.width, info.height, rgb))
}

fn assert_clean(report: &serde_json::Value, what: &str) {
    assert_eq!(report["status"], 200, "{what}: {report}");
    for list in [
        "console_errors",
        "page_errors",
        "bad_responses",
        "failed_requests",
    ] {
        assert_eq!(
            report[list].as_array().map(Vec::len),
            Some(0),
            "{what}: {list} in {report}"
        );
    }
}

/// The share of pixels that differ from the most common colour: 0 for a blank page.
fn non_background_share(rgb: &[u8]) -> f64 {
    let mut counts = std::collections::HashMap::new();
    for px in rgb.chunks(3) {
        *counts.entry([px[0], px[1], px[2]]).or_insert(0usize) += 1;
    }
    let n = rgb.len() / 3;
    let most = counts.values().copied().max().unwrap_or(n);
    1.0 - most as f64 / n as f64
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_material_page_loads_cleanly_in_chromium() {
    let script = match browser_tools() {
        Ok(s) => s,
        Err(why) => {
            assert!(
                std::env::var("FACETFIT_BROWSER_TESTS").as_deref() != Ok("required"),
                "the browser test is required here but cannot run: {why}"
            );
            eprintln!("skipping the browser test: {why}");
            return;
        }
    };
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let bytes = ggx_merl(0.2);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    let options = json!({"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8, "polish_evals": 60});
    srv.fit_to_success(
        json!({"material": sha, "models": ["std", "low"], "seed": 1, "options": options}),
    )
    .await;
    let shots = tempfile::tempdir().expect("a temp dir");

    let url = srv.url(&format!("/v1/materials/{sha}/report.html?size=64&spp=8"));
    let shot = shots.path().join("report.png");
    let (script2, shot2) = (script.clone(), shot.clone());
    let (report, (w, h, rgb)) =
        tokio::task::spawn_blocking(move || check_page(&script2, &url, &shot2))
            .await
            .expect("the check ran");
    assert_clean(&report, "report.html");
    let images = report["images"].as_array().expect("images");
    assert_eq!(
        images.len(),
        1 + 2 * 3,
        "measured render; curves, render, difference per fit"
    );
    for img in images {
        assert!(
            img["width"].as_u64().is_some_and(|w| w > 0) && img["complete"] == true,
            "an image did not load: {img}"
        );
    }
    assert!(w >= 1300 && h > 900, "a full-page screenshot: {w}×{h}");
    let share = non_background_share(&rgb);
    assert!(
        share > 0.05,
        "the screenshot is nearly blank ({share:.3} non-background)"
    );

    let url = srv.url("/");
    let shot = shots.path().join("index.png");
    let (report, (_, _, rgb)) =
        tokio::task::spawn_blocking(move || check_page(&script, &url, &shot))
            .await
            .expect("the check ran");
    assert_clean(&report, "the index");
    assert!(
        non_background_share(&rgb) > 0.005,
        "the index shows something"
    );
    srv.stop().await;
}
