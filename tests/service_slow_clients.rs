//! Slow and idle clients against the real binary on a real SQLite data directory, with short
//! limits set through `serve`'s flags: a drip-fed upload does not hold back a normal one and is
//! answered 408; an upload past its total deadline is answered 408; idle connections and
//! half-sent heads are closed after their timeouts while `/healthz` keeps answering; past
//! `--max-connections` a connection is answered 503 with `Retry-After`; with a descriptor limit
//! of 256, 300 held connections end in 503s, not in accept errors; a stalled `/v1/jobs` body is
//! answered 408. Durations are printed; assertions are on order and outcome, with
//! upper bounds only where the limit itself is the point (the limit plus [`SLACK`]).

mod service_support;

use service_support::{MERL_BYTES, lambertian_merl, sha256_hex};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// What a limit may be late by on a loaded 2-core machine.
const SLACK: Duration = Duration::from_secs(5);

/// `facetfit serve` on an ephemeral port over its own data directory, with its log collected.
struct Server {
    _child: tokio::process::Child,
    addr: String,
    log: Arc<Mutex<Vec<String>>>,
    _data: tempfile::TempDir,
}

impl Server {
    async fn start(args: &[&str]) -> Server {
        Self::start_with_nofile(None, args).await
    }

    /// Start it under a shell's `ulimit -n` (soft and hard) when `nofile` is given.
    async fn start_with_nofile(nofile: Option<u32>, args: &[&str]) -> Server {
        let data = tempfile::tempdir().unwrap();
        let bin = env!("CARGO_BIN_EXE_facetfit");
        let mut cmd = match nofile {
            Some(n) => {
                let mut c = tokio::process::Command::new("sh");
                c.args(["-c", &format!("ulimit -n {n} && exec \"$0\" \"$@\""), bin]);
                c
            }
            None => tokio::process::Command::new(bin),
        };
        let mut child = cmd
            .args(["serve", "--listen", "127.0.0.1:0"])
            .args(args)
            .env("FACETFIT_DATA_DIR", data.path())
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("the facetfit binary starts");
        let mut lines = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
        let log = Arc::new(Mutex::new(Vec::new()));
        let addr = loop {
            let line = tokio::time::timeout(Duration::from_secs(60), lines.next_line())
                .await
                .expect("the server serves within 60 s")
                .unwrap()
                .unwrap_or_else(|| panic!("the server exited: {:?}", log.lock().unwrap()));
            log.lock().unwrap().push(line.clone());
            if line.contains("facetfit serving")
                && let Some(rest) = line.split("addr=").nth(1)
            {
                break rest.split_whitespace().next().unwrap().to_string();
            }
        };
        let sink = log.clone();
        tokio::spawn(async move {
            while let Ok(Some(l)) = lines.next_line().await {
                sink.lock().unwrap().push(l);
            }
        });
        Server {
            _child: child,
            addr,
            log,
            _data: data,
        }
    }

    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    fn log_text(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }
}

/// Read one response (head lowercased, body as text); `None` when the connection closed first.
async fn read_response(s: &mut TcpStream) -> Option<(String, String)> {
    let mut out = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        if let Some(end) = out.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&out[..end]).to_lowercase();
            let len = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .and_then(|v| v.trim().parse::<usize>().ok())
                .unwrap_or(0);
            if out.len() >= end + 4 + len {
                let body = String::from_utf8_lossy(&out[end + 4..end + 4 + len]).into_owned();
                return Some((head, body));
            }
        }
        match s.read(&mut buf).await {
            Ok(0) | Err(_) => return None,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
}

/// Whether the server closed `s` (EOF or reset) within `within`, and how long it took.
async fn closed_within(s: &mut TcpStream, within: Duration) -> Option<Duration> {
    let t0 = Instant::now();
    let mut buf = [0u8; 1024];
    tokio::time::timeout(within, async {
        loop {
            match s.read(&mut buf).await {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
        }
    })
    .await
    .ok()
    .map(|()| t0.elapsed())
}

fn assert_problem(head: &str, body: &str, status: u16, needle: &str) {
    assert!(head.starts_with(&format!("http/1.1 {status}")), "{head}");
    assert!(
        head.contains("content-type: application/problem+json"),
        "{head}"
    );
    let v: serde_json::Value = serde_json::from_str(body).expect("a JSON problem");
    assert_eq!(v["status"], status, "{body}");
    let detail = v["detail"].as_str().unwrap_or_default();
    assert!(detail.contains(needle), "{detail:?} lacks {needle:?}");
}

/// An upload that declares a whole MERL file and then sends one byte every `every`; returns
/// the answer (or `None` if the connection closed) and when it came, from the request's start.
async fn drip_upload(addr: String, every: Duration) -> (Option<(String, String)>, Duration) {
    let t0 = Instant::now();
    let s = TcpStream::connect(&addr).await.unwrap();
    let (mut rd, mut wr) = s.into_split();
    let head = format!(
        "POST /v1/materials?name=drip HTTP/1.1\r\nHost: x\r\n\
         Content-Type: application/octet-stream\r\nContent-Length: {MERL_BYTES}\r\n\r\n"
    );
    wr.write_all(head.as_bytes()).await.unwrap();
    let writer = tokio::spawn(async move {
        loop {
            tokio::time::sleep(every).await;
            if wr.write_all(&[0u8]).await.is_err() {
                return;
            }
        }
    });
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    let answer = loop {
        match rd.read(&mut buf).await {
            Ok(0) | Err(_) => break None,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
        let text = String::from_utf8_lossy(&out).into_owned();
        if let Some((head, body)) = text.split_once("\r\n\r\n")
            && body.ends_with('}')
        {
            break Some((head.to_lowercase(), body.to_string()));
        }
    };
    writer.abort();
    (answer, t0.elapsed())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_drip_fed_upload_does_not_hold_back_a_normal_one_and_is_answered_408() {
    // one byte a second never trips a per-chunk idle timeout; the rate window (fewer than
    // 1024 bytes in 8 s) does. Three drips: more than the upload permits of up to 6 cores.
    let window = Duration::from_secs(8);
    let srv = Server::start(&["--body-rate-window", "8", "--body-min-bytes", "1024"]).await;
    let drips: Vec<_> = (0..3)
        .map(|_| tokio::spawn(drip_upload(srv.addr.clone(), Duration::from_secs(1))))
        .collect();
    // let the drips reach the handler and start feeding it
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let file = lambertian_merl([0.3, 0.2, 0.1]);
    let sha = sha256_hex(&file);
    let t0 = Instant::now();
    let r = reqwest::Client::new()
        .post(srv.url("/v1/materials"))
        .header("content-type", "application/octet-stream")
        .body(file)
        .send()
        .await
        .unwrap();
    let normal = t0.elapsed();
    assert_eq!(r.status(), 201);
    let unanswered = drips.iter().filter(|d| !d.is_finished()).count();
    println!("normal 35 MB upload beside 3 drips: 201 after {normal:?}");
    assert_eq!(
        unanswered, 3,
        "the normal upload finished while every drip was still unanswered"
    );
    for d in drips {
        let (answer, took) = d.await.unwrap();
        println!("drip answered after {took:?}");
        let (head, body) = answer.expect("the drip is answered, not dropped");
        assert_problem(&head, &body, 408, "fewer than 1024 bytes in 8.0 s");
        assert!(head.contains("connection: close"), "{head}");
        assert!(took < window + SLACK, "{took:?}");
    }
    // the normal material is stored, the drips are not
    let list: serde_json::Value = reqwest::get(srv.url("/v1/materials"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["total"], 1, "{list}");
    assert_eq!(list["items"][0]["id"], sha.as_str());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_upload_that_keeps_the_rate_but_misses_the_deadline_is_408() {
    // 1 byte every 0.3 s satisfies "at least 1 byte a second"; the 3 s deadline stops it
    let srv = Server::start(&[
        "--body-rate-window",
        "1",
        "--body-min-bytes",
        "1",
        "--upload-deadline",
        "3",
    ])
    .await;
    let (answer, took) = drip_upload(srv.addr.clone(), Duration::from_millis(300)).await;
    println!("a 3.3 byte/s upload answered after {took:?}");
    let (head, body) = answer.expect("answered, not dropped");
    assert_problem(&head, &body, 408, "within the 3 s");
    assert!(took < Duration::from_secs(3) + SLACK, "{took:?}");
}

/// Raise this process's soft descriptor limit to `need` (at most the hard limit).
fn ensure_nofile(need: u64) {
    use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
    let lim = getrlimit(Resource::Nofile);
    if lim.current.is_some_and(|c| c < need) {
        let _ = setrlimit(
            Resource::Nofile,
            Rlimit {
                current: lim.maximum,
                maximum: lim.maximum,
            },
        );
    }
    let now = getrlimit(Resource::Nofile).current;
    assert!(
        now.is_none_or(|c| c >= need),
        "this test needs {need} descriptors; the limit is {now:?} (raise ulimit -n)"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_and_half_sent_connections_are_closed_while_healthz_answers() {
    const IDLE: usize = 2000;
    const HALF: usize = 200;
    const KEPT: usize = 20;
    ensure_nofile((IDLE + HALF + KEPT + 200) as u64);
    let (head_s, keep_s) = (3, 6);
    let srv = Server::start(&[
        "--header-timeout",
        &head_s.to_string(),
        "--keep-alive-timeout",
        &keep_s.to_string(),
    ])
    .await;
    let (head_t, keep_t) = (Duration::from_secs(head_s), Duration::from_secs(keep_s));

    // poll /healthz throughout, each poll on a fresh connection with a 2 s client timeout
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poller = {
        let (url, stop) = (srv.url("/healthz"), stop.clone());
        tokio::spawn(async move {
            let client = reqwest::Client::builder()
                .timeout(Duration::from_secs(2))
                .pool_max_idle_per_host(0)
                .build()
                .unwrap();
            let mut lat = Vec::new();
            let mut failures = Vec::new();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let t0 = Instant::now();
                match client.get(&url).send().await {
                    Ok(r) if r.status() == 200 => lat.push(t0.elapsed()),
                    Ok(r) => failures.push(format!("status {}", r.status())),
                    Err(e) => failures.push(e.to_string()),
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            (lat, failures)
        })
    };

    let t_open = Instant::now();
    let mut idle = Vec::with_capacity(IDLE);
    for _ in 0..IDLE {
        idle.push(TcpStream::connect(&srv.addr).await.unwrap());
    }
    let mut half = Vec::with_capacity(HALF);
    for _ in 0..HALF {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Le")
            .await
            .unwrap();
        half.push(s);
    }
    // keep-alive connections: one request each, then idle
    let mut kept = Vec::with_capacity(KEPT);
    for _ in 0..KEPT {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            .await
            .unwrap();
        let (head, _) = read_response(&mut s).await.expect("an answer");
        assert!(head.starts_with("http/1.1 200"), "{head}");
        kept.push((s, Instant::now()));
    }
    println!(
        "opened {IDLE} idle, {HALF} half-sent and {KEPT} keep-alive connections in {:?}",
        t_open.elapsed()
    );

    let watch = |mut s: TcpStream, within: Duration| {
        tokio::spawn(async move { closed_within(&mut s, within).await })
    };
    let idle: Vec<_> = idle.into_iter().map(|s| watch(s, head_t + SLACK)).collect();
    let half: Vec<_> = half.into_iter().map(|s| watch(s, head_t + SLACK)).collect();
    let kept: Vec<_> = kept
        .into_iter()
        .map(|(s, since)| {
            tokio::spawn(async move {
                let mut s = s;
                closed_within(&mut s, keep_t + SLACK)
                    .await
                    .map(|_| since.elapsed())
            })
        })
        .collect();
    for (name, set) in [("idle", idle), ("half-sent", half)] {
        let mut worst = Duration::ZERO;
        let n = set.len();
        for h in set {
            let took = h.await.unwrap().unwrap_or_else(|| {
                panic!(
                    "a {name} connection was still open {:?} after it opened",
                    head_t + SLACK
                )
            });
            worst = worst.max(took);
        }
        println!("{n} {name} connections closed by the server, the last after {worst:?}");
    }
    for h in kept {
        let idle_for = h
            .await
            .unwrap()
            .expect("a keep-alive connection is closed after its idle timeout");
        // closed by the keep-alive clock, well after the shorter head clock would have
        assert!(
            idle_for >= head_t + (keep_t - head_t) / 2,
            "closed after {idle_for:?} idle"
        );
    }
    println!("{KEPT} keep-alive connections closed after {keep_s} s idle");

    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (mut lat, failures) = poller.await.unwrap();
    lat.sort();
    println!(
        "/healthz during all this: {} answers, p50 {:?}, p99 {:?}, max {:?}",
        lat.len(),
        lat[lat.len() / 2],
        lat[(lat.len() * 99 / 100).min(lat.len() - 1)],
        lat[lat.len() - 1]
    );
    assert!(failures.is_empty(), "failed /healthz polls: {failures:?}");
    assert!(lat.len() >= 20, "too few polls: {}", lat.len());
    let log = srv.log_text();
    for bad in [
        "Too many open files",
        "accept failed",
        "connection bound reached",
    ] {
        assert!(!log.contains(bad), "the server log has {bad:?}:\n{log}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_max_connections_a_connection_gets_503_with_retry_after() {
    let srv = Server::start(&["--max-connections", "20"]).await;
    assert!(
        srv.log_text().contains("max_connections=20"),
        "{}",
        srv.log_text()
    );
    let get = b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
    let mut served = Vec::new();
    for _ in 0..20 {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(get).await.unwrap();
        let (head, _) = read_response(&mut s).await.expect("an answer");
        assert!(head.starts_with("http/1.1 200"), "{head}");
        served.push(s);
    }
    for _ in 0..5 {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(get).await.unwrap();
        let (head, body) = read_response(&mut s).await.expect("a 503, not a reset");
        assert_problem(&head, &body, 503, "retry after");
        assert!(head.contains("retry-after: 1"), "{head}");
        assert!(head.contains("connection: close"), "{head}");
        assert!(closed_within(&mut s, SLACK).await.is_some());
    }
    // the first ones are still served on their connections
    served[0].write_all(get).await.unwrap();
    let (head, _) = read_response(&mut served[0]).await.expect("an answer");
    assert!(head.starts_with("http/1.1 200"), "{head}");
    // once some close, new connections are served again (the server sees the closes soon)
    served.truncate(10);
    let t0 = Instant::now();
    loop {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(get).await.unwrap();
        let (head, _) = read_response(&mut s).await.expect("an answer");
        if head.starts_with("http/1.1 200") {
            break;
        }
        assert!(
            t0.elapsed() < SLACK,
            "still refused after closing 10: {head}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    println!(
        "served again {:?} after 10 connections closed",
        t0.elapsed()
    );
    assert!(srv.log_text().contains("connection bound reached"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_jobs_body_is_answered_not_left_hanging() {
    let srv = Server::start(&["--body-rate-window", "2", "--body-min-bytes", "1024"]).await;
    let t0 = Instant::now();
    let mut s = TcpStream::connect(&srv.addr).await.unwrap();
    s.write_all(
        b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
          Content-Length: 2147483648\r\n\r\n{\"mat",
    )
    .await
    .unwrap();
    let (head, body) = tokio::time::timeout(Duration::from_secs(2) + SLACK, read_response(&mut s))
        .await
        .expect("answered within the rate window and the slack")
        .expect("answered, not dropped");
    println!("stalled /v1/jobs body answered after {:?}", t0.elapsed());
    if head.starts_with("http/1.1 413") {
        assert_problem(&head, &body, 413, "2 MiB");
    } else {
        assert_problem(&head, &body, 408, "fewer than 1024 bytes in 2.0 s");
    }
    assert!(head.contains("connection: close"), "{head}");
    assert!(closed_within(&mut s, SLACK).await.is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_256_descriptors_300_connections_get_503s_not_emfile() {
    // the setup: a descriptor limit of 256 and 300 connections held open
    let srv = Server::start_with_nofile(Some(256), &[]).await;
    let log = srv.log_text();
    assert!(log.contains("nofile=256"), "{log}");
    assert!(log.contains("max_connections=128"), "{log}");
    let get = b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
    let (mut held, mut refused) = (Vec::new(), 0);
    for _ in 0..300 {
        let mut s = TcpStream::connect(&srv.addr).await.unwrap();
        s.write_all(get).await.unwrap();
        let (head, body) = tokio::time::timeout(SLACK, read_response(&mut s))
            .await
            .expect("every connection is answered promptly")
            .expect("answered, not dropped");
        if head.starts_with("http/1.1 200") {
            held.push(s);
        } else {
            assert_problem(&head, &body, 503, "retry after");
            refused += 1;
        }
    }
    println!("{} served and held, {refused} answered 503", held.len());
    assert_eq!((held.len(), refused), (128, 172));
    // the held ones are still served; once they close, new connections are served again
    held[0].write_all(get).await.unwrap();
    let (head, _) = read_response(&mut held[0]).await.expect("an answer");
    assert!(head.starts_with("http/1.1 200"), "{head}");
    drop(held);
    let t0 = Instant::now();
    loop {
        // Until the server has seen the held ones close, a new connection is answered 503, or
        // closed at once while 64 refusals are being answered: both mean "not yet".
        let r = reqwest::get(srv.url("/healthz")).await;
        if r.as_ref().is_ok_and(|r| r.status() == 200) {
            break;
        }
        assert!(t0.elapsed() < SLACK, "still refused: {r:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let log = srv.log_text();
    for bad in ["Too many open files", "accept failed"] {
        assert!(!log.contains(bad), "the server log has {bad:?}:\n{log}");
    }
}
