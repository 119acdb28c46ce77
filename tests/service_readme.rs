//! The README's `## Service` walkthrough, run as written: every line of its first `sh` block
//! (the `curl` commands and the shell assignments between them) runs in bash against a real
//! server on port 0, in a directory holding a MERL file written by the project's writer, and
//! each `curl` command's output is checked.

mod service_support;

use service_support::*;
use std::sync::Arc;

fn walkthrough_block() -> Vec<String> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let section = readme
        .split("\n## Service")
        .nth(1)
        .expect("README has a ## Service section");
    let block = section
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the section has an sh block");
    block
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readme_walkthrough_runs_as_written() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(10)), None, |_| {}).await;
    let work = tempfile::tempdir().unwrap();
    let bytes = lambertian_merl([0.6, 0.4, 0.2]);
    let sha = sha256_hex(&bytes);
    std::fs::write(work.path().join("gold-metallic-paint.binary"), &bytes).unwrap();

    let lines = walkthrough_block();
    let curls: Vec<&String> = lines.iter().filter(|l| l.starts_with("curl ")).collect();
    assert_eq!(
        curls.len(),
        8,
        "the walkthrough's curl commands: {curls:#?}"
    );
    let mut script = String::from("set -euo pipefail\n");
    for (k, line) in lines.iter().enumerate() {
        if line.starts_with("FACETFIT=") {
            script.push_str(&format!("FACETFIT={}\n", srv.base));
            continue;
        }
        script.push_str(line);
        script.push('\n');
        if line.starts_with("curl ") {
            script.push_str(&format!("echo; echo '@@{k}'\n"));
        }
    }
    let out = tokio::process::Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(work.path())
        .output()
        .await
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the walkthrough failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the output of each curl, in order, cut at the markers echoed after each
    let outs: Vec<String> = {
        let mut v = Vec::new();
        let mut rest = stdout.as_str();
        while let Some(pos) = rest.find("\n@@") {
            v.push(rest[..pos].trim().to_string());
            rest = &rest[pos + 3..];
            rest = rest.split_once('\n').map_or("", |(_, r)| r);
        }
        v
    };
    assert_eq!(outs.len(), 8, "{stdout}");
    let json = |s: &str| -> serde_json::Value {
        serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
    };

    let material = json(&outs[0]);
    assert_eq!(material["id"], sha);
    assert_eq!(material["name"], "gold-metallic-paint");
    let job = json(&outs[1]);
    assert_eq!(
        (job["id"].as_i64(), job["status"].as_str()),
        (Some(1), Some("queued"))
    );
    assert_eq!(json(&outs[2])["id"], 1);
    let listed = json(&outs[3]);
    assert_eq!(listed["items"][0]["id"], 1);
    assert_eq!(listed["items"][0]["material"], sha);
    assert!(outs[4].contains("event: done"), "{}", outs[4]);
    assert!(outs[4].contains("\"status\":\"succeeded\""));
    let table = json(&outs[5]);
    assert_eq!(table["total"], 4);
    let csv: Vec<&str> = outs[6].lines().collect();
    assert_eq!(csv.len(), 5, "{}", outs[6]);
    assert!(csv[0].starts_with("id,material,model,preset,rho_r"));
    assert!(csv[1..].iter().all(|l| l.contains(&sha)));
    let ggx: Vec<&str> = outs[7].lines().collect();
    assert_eq!(ggx.len(), 2);
    assert!(ggx[1].contains(",ggx,"));
    srv.stop().await;
}
