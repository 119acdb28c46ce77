//! The accept loop: HTTP/1.1 connections served by hyper with a clock per connection, a bound
//! on open connections, and a graceful shutdown.
//!
//! * **Request head:** a connection must deliver a complete request head within
//!   `header_timeout`, counted from the accept (for its first request) or from the first byte
//!   of the next request; otherwise it is closed without an answer.
//! * **Keep-alive idle:** between requests (the last response sent, no byte of the next one yet)
//!   a connection is closed quietly after `keep_alive_idle`. A response the client does not
//!   read counts as idle once hyper has taken its whole body, so a client that stops reading
//!   is dropped the same way.
//! * The clocks are kept here instead of with hyper's `header_read_timeout`: hyper (1.13)
//!   starts that timer whenever the connection waits for a head, which includes the idle time
//!   after a response, so it would close keep-alive connections after the head timeout and
//!   the two limits could not differ. Bodies have their own limits (`super::body_rate`, the
//!   upload deadline in `super::materials`), which apply while a request is in flight.
//! * **Bound:** at most `max_connections` are served at a time; one past the bound is answered
//!   `503` with `Retry-After` (a small problem+json written straight to the socket) and closed,
//!   so descriptors never run out. Accept errors (EMFILE and the like) back off instead of
//!   spinning.
//! * **HTTP/2 is not offered:** the service speaks HTTP/1.1 (curl, browsers, proxies); a
//!   prior-knowledge HTTP/2 preface is a malformed HTTP/1 request and the connection closes.
//!
//! Owns: sockets and connection lifetimes. Must not touch: routes or handlers.

use super::error::Problem;
use axum::Router;
use axum::body::{Body, Bytes, HttpBody};
use axum::http::Request;
use hyper::body::{Frame, Incoming, SizeHint};
use hyper_util::rt::TokioIo;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Notify, Semaphore};
use tokio::task::JoinSet;
use tokio::time::Instant;
use tokio_util::sync::CancellationToken;
use tower::ServiceExt;

/// Connection limits of the accept loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// A request head must be complete within this long.
    pub header_timeout: Duration,
    /// A connection idle between requests for this long is closed.
    pub keep_alive_idle: Duration,
    /// Connections served at a time.
    pub max_connections: usize,
}

/// Connections over the bound that are being answered 503 at a time; past this they are closed
/// at once (each holds a descriptor while it is answered).
const REJECTING_MAX: usize = 64;
/// How long a refused connection's request is read (and discarded) after the 503, so the
/// client reads the answer instead of a reset.
const REJECT_LINGER: Duration = Duration::from_millis(500);
/// The first and the longest pause after an accept error.
const ACCEPT_BACKOFF: (Duration, Duration) = (Duration::from_millis(10), Duration::from_secs(1));

/// Where a connection is between requests, and since when.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// Waiting for (the rest of) a request head.
    Head(Instant),
    /// No request in flight and no byte of the next one yet.
    Idle(Instant),
    /// This many requests in flight (a response not yet taken whole by hyper).
    Busy(usize),
}

/// One connection's clock, shared by its socket (which sees bytes arrive), its service (which
/// sees requests start and responses end) and its task (which closes it when time is up).
#[derive(Debug)]
struct Clock {
    phase: Mutex<Phase>,
    /// Wakes the task when the phase changes to one with an earlier deadline.
    changed: Notify,
}

impl Clock {
    fn set(&self, f: impl FnOnce(Phase) -> Phase) {
        if let Ok(mut p) = self.phase.lock() {
            *p = f(*p);
        }
        self.changed.notify_one();
    }

    fn bytes_arrived(&self) {
        let started = self.phase.lock().is_ok_and(|mut p| {
            let idle = matches!(*p, Phase::Idle(_));
            if idle {
                *p = Phase::Head(Instant::now());
            }
            idle
        });
        if started {
            self.changed.notify_one();
        }
    }

    fn request_started(&self) {
        self.set(|p| match p {
            Phase::Busy(n) => Phase::Busy(n + 1),
            _ => Phase::Busy(1),
        });
    }

    fn response_taken(&self) {
        self.set(|p| match p {
            Phase::Busy(n) if n > 1 => Phase::Busy(n - 1),
            _ => Phase::Idle(Instant::now()),
        });
    }

    /// When the connection must be closed, if no request is in flight.
    fn deadline(&self, limits: &Limits) -> Option<Instant> {
        match *self.phase.lock().ok()? {
            Phase::Head(t) => Some(t + limits.header_timeout),
            Phase::Idle(t) => Some(t + limits.keep_alive_idle),
            Phase::Busy(_) => None,
        }
    }
}

/// The socket, telling the clock when bytes arrive.
struct Watched {
    stream: TcpStream,
    clock: Arc<Clock>,
}

impl AsyncRead for Watched {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        let r = Pin::new(&mut this.stream).poll_read(cx, buf);
        if buf.filled().len() > before {
            this.clock.bytes_arrived();
        }
        r
    }
}

impl AsyncWrite for Watched {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().stream).poll_write(cx, buf)
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().stream).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().stream).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}

/// A response body that tells the clock when hyper has taken all of it (dropped it).
struct Timed {
    inner: Body,
    clock: Arc<Clock>,
}

impl Drop for Timed {
    fn drop(&mut self) {
        self.clock.response_taken();
    }
}

impl HttpBody for Timed {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        Pin::new(&mut self.get_mut().inner).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}

/// Serve `app` on `listener` until `stop` is cancelled; then stop accepting (the listener is
/// closed), let each connection finish its request in flight, and return when all are closed.
/// The caller bounds the wait (dropping this future drops every connection).
pub(crate) async fn run(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    stop: CancellationToken,
) -> io::Result<()> {
    let slots = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let rejecting = Arc::new(Semaphore::new(REJECTING_MAX));
    let refused = Arc::new(AtomicU64::new(0));
    let mut conns = JoinSet::new();
    let mut backoff = ACCEPT_BACKOFF.0;
    let mut last_refusal_log: Option<Instant> = None;
    loop {
        let accepted = tokio::select! {
            () = stop.cancelled() => break,
            Some(_) = conns.join_next(), if !conns.is_empty() => continue,
            r = listener.accept() => r,
        };
        let stream = match accepted {
            Ok((stream, _peer)) => {
                backoff = ACCEPT_BACKOFF.0;
                stream
            }
            Err(e) => {
                // EMFILE/ENFILE/ENOBUFS/ENOMEM persist until something closes: wait instead of
                // retrying at once (which would spin and flood the log)
                if !is_transient_accept_error(&e) {
                    tracing::warn!(error = %e, pause_ms = backoff.as_millis() as u64, "accept failed");
                    tokio::select! {
                        () = stop.cancelled() => break,
                        () = tokio::time::sleep(backoff) => {}
                    }
                    backoff = (backoff * 2).min(ACCEPT_BACKOFF.1);
                }
                continue;
            }
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            let n = refused.fetch_add(1, Ordering::Relaxed) + 1;
            if last_refusal_log.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                last_refusal_log = Some(Instant::now());
                tracing::warn!(
                    max_connections = limits.max_connections,
                    refused_so_far = n,
                    "connection bound reached: answering 503"
                );
            }
            if let Ok(permit) = rejecting.clone().try_acquire_owned() {
                conns.spawn(async move {
                    refuse(stream).await;
                    drop(permit);
                });
            }
            continue;
        };
        let _ = stream.set_nodelay(true);
        let app = app.clone();
        let stop = stop.clone();
        conns.spawn(async move {
            serve_connection(stream, app, limits, stop).await;
            drop(slot);
        });
    }
    // stop accepting: close the listening socket before waiting for the connections
    drop(listener);
    while conns.join_next().await.is_some() {}
    Ok(())
}

/// Errors that concern one connection only (it was reset before it was accepted).
fn is_transient_accept_error(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::ConnectionAborted
            | io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionRefused
            | io::ErrorKind::Interrupted
    )
}

/// Serve one connection until it closes, its clock runs out, or a shutdown finished its
/// request in flight.
async fn serve_connection(stream: TcpStream, app: Router, limits: Limits, stop: CancellationToken) {
    let clock = Arc::new(Clock {
        phase: Mutex::new(Phase::Head(Instant::now())),
        changed: Notify::new(),
    });
    let io = TokioIo::new(Watched {
        stream,
        clock: clock.clone(),
    });
    let svc_clock = clock.clone();
    let svc = hyper::service::service_fn(move |req: Request<Incoming>| {
        let app = app.clone();
        let clock = svc_clock.clone();
        clock.request_started();
        async move {
            let resp = match app.oneshot(req.map(Body::new)).await {
                Ok(r) => r,
                Err(never) => match never {},
            };
            Ok::<_, std::convert::Infallible>(resp.map(|inner| Timed { inner, clock }))
        }
    });
    let conn = hyper::server::conn::http1::Builder::new()
        .header_read_timeout(None)
        .keep_alive(true)
        .serve_connection(io, svc);
    tokio::pin!(conn);
    let mut stopping = false;
    loop {
        let deadline = clock.deadline(&limits);
        tokio::select! {
            _ = conn.as_mut() => return,
            () = stop.cancelled(), if !stopping => {
                stopping = true;
                conn.as_mut().graceful_shutdown();
            }
            () = clock.changed.notified() => {}
            () = sleep_until_opt(deadline) => {
                if clock.deadline(&limits).is_some_and(|d| d <= Instant::now()) {
                    // time is up: dropping the connection closes the socket
                    return;
                }
            }
        }
    }
}

async fn sleep_until_opt(deadline: Option<Instant>) {
    match deadline {
        Some(d) => tokio::time::sleep_until(d).await,
        None => std::future::pending().await,
    }
}

/// Answer a connection over the bound: 503, `Retry-After`, close.
async fn refuse(mut stream: TcpStream) {
    let problem = Problem {
        type_: "about:blank".into(),
        title: "Service Unavailable".into(),
        status: 503,
        detail: "the server has as many connections open as it serves at a time; retry after \
                 the Retry-After seconds, or close idle connections"
            .into(),
    };
    let body = serde_json::to_string(&problem).unwrap_or_default();
    let resp = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: {}\r\nretry-after: 1\r\n\
         connection: close\r\ncontent-length: {}\r\n\r\n{body}",
        super::error::PROBLEM_JSON,
        body.len()
    );
    let write = async {
        stream.write_all(resp.as_bytes()).await?;
        stream.shutdown().await
    };
    if tokio::time::timeout(REJECT_LINGER, write).await.is_err() {
        return;
    }
    // read what the client sent so that closing sends a FIN, not a reset that could destroy
    // the answer before the client reads it
    let mut sink = [0u8; 4096];
    let _ = tokio::time::timeout(REJECT_LINGER, async {
        while matches!(stream.read(&mut sink).await, Ok(n) if n > 0) {}
    })
    .await;
}

impl Limits {
    /// The default connection bound for a descriptor limit of `nofile`: what is left after a
    /// reserve for the database, the upload temporaries and the runtime, at most 10,000.
    pub(crate) fn default_max_connections(nofile: u64) -> usize {
        let reserve = 64 + nofile / 4;
        let n = nofile.saturating_sub(reserve).clamp(16, 10_000);
        usize::try_from(n).unwrap_or(10_000)
    }
}

/// The soft descriptor limit of this process (Linux; elsewhere an assumed 1024).
pub(crate) fn nofile_limit() -> u64 {
    #[cfg(target_os = "linux")]
    {
        rustix::process::getrlimit(rustix::process::Resource::Nofile)
            .current
            .unwrap_or(1 << 20)
    }
    #[cfg(not(target_os = "linux"))]
    {
        1024
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_bound_leaves_a_reserve_and_is_capped() {
        assert_eq!(Limits::default_max_connections(256), 128);
        assert_eq!(Limits::default_max_connections(1024), 704);
        assert_eq!(Limits::default_max_connections(20_000), 10_000);
        assert_eq!(Limits::default_max_connections(1 << 20), 10_000);
        assert_eq!(Limits::default_max_connections(10), 16);
    }
}
