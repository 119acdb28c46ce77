//! `facetfit token` against a data directory, with the real binary: a new token's secret is
//! printed once and stored only as its sha256, `list` shows no secret, a taken name is
//! refused, and a revoked token is refused (401) by a server that is already running.

mod service_support;

use service_support::*;

#[test]
fn create_prints_the_secret_once_and_stores_only_its_hash() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, secret, stderr) = token_cli(dir.path(), &["create", "--name", "alice"]);
    assert!(ok, "{stderr}");
    let secret = secret.trim();
    assert!(secret.starts_with("ff_"), "{secret}");
    let hex = &secret[3..];
    assert_eq!(hex.len(), 64, "32 bytes in hex: {secret}");
    assert!(hex.bytes().all(|b| b.is_ascii_hexdigit()));
    assert!(stderr.contains("shown only this once"), "{stderr}");
    let hash = sha256_hex(secret.as_bytes());

    let (ok, list, _) = token_cli(dir.path(), &["list"]);
    assert!(ok);
    assert!(list.contains("alice"), "{list}");
    assert!(!list.contains(hex), "list shows the secret: {list}");
    assert!(!list.contains(&hash), "list shows the hash: {list}");

    // the database holds the hash and nowhere the secret
    let db = std::fs::read(dir.path().join("facetfit.sqlite3")).unwrap();
    let wal = std::fs::read(dir.path().join("facetfit.sqlite3-wal")).unwrap_or_default();
    let has = |needle: &str| {
        [&db, &wal]
            .iter()
            .any(|b| b.windows(needle.len()).any(|w| w == needle.as_bytes()))
    };
    assert!(has(&hash), "the sha256 of the secret is stored");
    assert!(!has(hex), "the secret itself is stored");

    // a second token gets another secret; a taken name is refused
    let other = create_token(dir.path(), "bob", &["--admin"]);
    assert_ne!(other, secret);
    let (ok, _, stderr) = token_cli(dir.path(), &["create", "--name", "alice"]);
    assert!(!ok);
    assert!(stderr.contains("exists already"), "{stderr}");
    let (_, list, _) = token_cli(dir.path(), &["list"]);
    let bob = list.lines().find(|l| l.starts_with("bob")).unwrap();
    assert!(bob.contains("yes"), "bob is an admin: {bob}");
    // a name `?owner=me` could not tell apart is refused
    let (ok, _, stderr) = token_cli(dir.path(), &["create", "--name", "me"]);
    assert!(!ok, "{stderr}");
    let (ok, _, stderr) = token_cli(dir.path(), &["revoke", "nobody"]);
    assert!(!ok);
    assert!(stderr.contains("no token named 'nobody'"), "{stderr}");
}

#[tokio::test]
async fn revoking_a_token_makes_a_running_server_refuse_it() {
    let dir = tempfile::tempdir().unwrap();
    let secret = create_token(dir.path(), "carol", &[]);
    let Started::Serving(child, base, _) =
        start_binary_with(dir.path(), &["--listen", "127.0.0.1:0", "--auth", "all"]).await
    else {
        panic!("the server did not start");
    };
    let client = reqwest::Client::new();
    let get = || async {
        client
            .get(format!("{base}/v1/jobs"))
            .bearer_auth(&secret)
            .send()
            .await
            .unwrap()
    };
    assert_eq!(get().await.status(), 200);
    let (ok, _, stderr) = token_cli(dir.path(), &["revoke", "carol"]);
    assert!(ok, "{stderr}");
    let resp = get().await;
    assert_eq!(
        resp.headers()["www-authenticate"].to_str().unwrap(),
        "Bearer realm=\"facetfit\""
    );
    assert_problem(resp, 401, "the token 'carol' was revoked").await;
    let (_, list, _) = token_cli(dir.path(), &["list"]);
    let carol = list.lines().find(|l| l.starts_with("carol")).unwrap();
    assert!(
        !carol.contains(" - "),
        "the revocation date is listed: {carol}"
    );
    drop(child);
}

/// The `sh` block of the README's "Running a lab-wide server", with `facetfit` the binary
/// under test and the port 8080 replaced by `port`.
fn lab_walkthrough(port: u16) -> String {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let section = readme
        .split("\n## Running a lab-wide server")
        .nth(1)
        .expect("README has a ## Running a lab-wide server section");
    let block = section
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the section has an sh block");
    let bin = env!("CARGO_BIN_EXE_facetfit");
    let mut script = String::from("set -euo pipefail\n");
    for line in block.lines() {
        let line = match line.strip_prefix("facetfit ") {
            Some(rest) => format!("{bin} {rest}"),
            None => line.to_string(),
        };
        script.push_str(&line.replace("8080", &port.to_string()));
        script.push('\n');
    }
    script
}

#[tokio::test]
async fn the_readme_lab_walkthrough_runs_as_written() {
    let work = tempfile::tempdir().unwrap();
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let script = lab_walkthrough(port);
    assert_eq!(script.matches("token create").count(), 2, "{script}");
    let out = tokio::process::Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(work.path())
        .env("RUST_LOG", "warn")
        .output()
        .await
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the walkthrough failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    // token list: a header and the two tokens, root an admin, no secret
    let alice = std::fs::read_to_string(work.path().join("alice.token")).unwrap();
    assert!(alice.trim().starts_with("ff_"));
    assert!(
        !stdout.contains(alice.trim()),
        "a secret was printed: {stdout}"
    );
    let root = lines.iter().find(|l| l.starts_with("root")).unwrap();
    assert!(root.contains("yes"), "{root}");
    assert!(lines.iter().any(|l| l.starts_with("alice")));
    // alice's jobs (none yet), then 401 without a token and 401 once revoked
    let page: serde_json::Value = serde_json::from_str(
        lines
            .iter()
            .find(|l| l.starts_with('{'))
            .expect("the owner=me page"),
    )
    .unwrap();
    assert_eq!(page["items"], serde_json::json!([]));
    assert_eq!(&lines[lines.len() - 2..], ["401", "401"], "{stdout}");
}
