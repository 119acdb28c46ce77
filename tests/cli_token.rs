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
