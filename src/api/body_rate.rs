//! The minimum rate of every request body: a body that is not finished and delivers fewer than
//! `min_bytes` in a window of `window` while the handler waits for it is cut off, and the
//! request is answered `408` problem+json with `Connection: close`, whatever the handler made of
//! the broken body. A client that sends one byte now and then therefore cannot hold a handler
//! (and its connection) for longer than one window, which a per-chunk idle timeout would let it.
//!
//! Time only counts against the client while the handler is waiting for data: a window that
//! ends while the handler was busy elsewhere (writing to disk) starts over instead of failing.
//!
//! Owns: the body's rate limit and its 408. Must not touch: what handlers answer otherwise.

use super::error::problem_response;
use axum::body::{Body, BodyDataStream, Bytes, HttpBody};
use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::Response;
use futures_util::{Stream, StreamExt};
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::time::{Instant, Sleep};

/// The minimum body rate: at least `min_bytes` in every `window` until the body ends.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BodyRate {
    /// Bytes a window must deliver.
    pub min_bytes: u64,
    /// The window.
    pub window: Duration,
}

/// The error a handler reads from a body that fell below the rate.
#[derive(Debug, thiserror::Error)]
#[error("the request body arrived slower than {min_bytes} bytes in {window_s:.1} s")]
struct TooSlow {
    min_bytes: u64,
    window_s: f64,
}

/// A request body held to a [`BodyRate`].
struct RateLimited {
    inner: BodyDataStream,
    rate: BodyRate,
    /// Bytes received in the current window.
    got: u64,
    /// The end of the current window; armed at the first poll.
    timer: Option<Pin<Box<Sleep>>>,
    /// Set when the body was cut off, so the middleware answers 408.
    too_slow: Arc<AtomicBool>,
}

impl RateLimited {
    fn restart(&mut self, now: Instant) {
        self.got = 0;
        let end = now + self.rate.window;
        match &mut self.timer {
            Some(t) => t.as_mut().reset(end),
            None => self.timer = Some(Box::pin(tokio::time::sleep_until(end))),
        }
    }

    fn window_over(&self, now: Instant) -> bool {
        self.timer.as_ref().is_some_and(|t| t.deadline() <= now)
    }
}

impl Stream for RateLimited {
    type Item = Result<Bytes, axum::Error>;

    fn poll_next(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        let this = self.get_mut();
        if this.too_slow.load(Ordering::Relaxed) {
            return Poll::Ready(None);
        }
        if this.timer.is_none() {
            this.restart(Instant::now());
        }
        loop {
            match this.inner.poll_next_unpin(cx) {
                Poll::Ready(Some(Ok(chunk))) => {
                    let now = Instant::now();
                    if this.window_over(now) {
                        // the window ended while the handler was not waiting: start over
                        this.restart(now);
                    }
                    this.got += chunk.len() as u64;
                    if this.got >= this.rate.min_bytes {
                        this.restart(now);
                    }
                    return Poll::Ready(Some(Ok(chunk)));
                }
                Poll::Ready(other) => return Poll::Ready(other),
                Poll::Pending => {}
            }
            let Some(timer) = this.timer.as_mut() else {
                return Poll::Pending;
            };
            if timer.as_mut().poll(cx).is_pending() {
                return Poll::Pending;
            }
            // the window ended while the handler waited for data that did not come
            if this.got < this.rate.min_bytes {
                this.too_slow.store(true, Ordering::Relaxed);
                return Poll::Ready(Some(Err(axum::Error::new(TooSlow {
                    min_bytes: this.rate.min_bytes,
                    window_s: this.rate.window.as_secs_f64(),
                }))));
            }
            this.restart(Instant::now());
        }
    }
}

/// Middleware: hold the request body to the rate; answer 408 when it fell below.
pub(crate) async fn enforce_body_rate(
    State(rate): State<BodyRate>,
    req: Request,
    next: Next,
) -> Response {
    let (parts, body) = req.into_parts();
    if body.is_end_stream() {
        return next.run(Request::from_parts(parts, body)).await;
    }
    let too_slow = Arc::new(AtomicBool::new(false));
    let limited = RateLimited {
        inner: body.into_data_stream(),
        rate,
        got: 0,
        timer: None,
        too_slow: too_slow.clone(),
    };
    let resp = next
        .run(Request::from_parts(parts, Body::from_stream(limited)))
        .await;
    if !too_slow.load(Ordering::Relaxed) {
        return resp;
    }
    let mut out = problem_response(
        StatusCode::REQUEST_TIMEOUT,
        &format!(
            "the request body arrived too slowly: fewer than {} bytes in {:.1} s; send it \
             again at a steady rate (the server requires at least this much per window)",
            rate.min_bytes,
            rate.window.as_secs_f64()
        ),
    );
    out.headers_mut()
        .insert(header::CONNECTION, HeaderValue::from_static("close"));
    out
}
