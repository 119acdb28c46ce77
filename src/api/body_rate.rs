//! The minimum rate of every request body: a body that is not finished and delivers fewer than
//! `min_bytes` in a window of `window` while the handler waits for it is cut off, and the
//! request is answered `408` problem+json with `Connection: close`, whatever the handler made of
//! the broken body. A client that sends one byte now and then therefore cannot hold a handler
//! (and its connection) for longer than one window, which a per-chunk idle timeout would let it.
//!
//! Time only counts against the client while the handler is waiting for data: a window that
//! ends while the handler was busy elsewhere (writing to disk) starts over instead of failing.
//! A window that ends while the handler waits fails even when a byte arrives before the task
//! wakes up: on a loaded machine the wake-up comes late, and a drip's next byte often beats it.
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
    /// The last poll returned `Pending`: the handler is waiting for data.
    waiting: bool,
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

    /// Mark the body cut off and make the error its reader gets.
    fn cut_off(&mut self) -> axum::Error {
        self.waiting = false;
        self.too_slow.store(true, Ordering::Relaxed);
        axum::Error::new(TooSlow {
            min_bytes: self.rate.min_bytes,
            window_s: self.rate.window.as_secs_f64(),
        })
    }
}

impl Stream for RateLimited {
    type Item = Result<Bytes, axum::Error>;

    fn poll_next(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        let this = self.get_mut();
        if this.too_slow.load(Ordering::Relaxed) {
            return Poll::Ready(None);
        }
        let now = Instant::now();
        if this.timer.is_none() || (!this.waiting && this.window_over(now)) {
            // the first poll, or the window ended while the handler was not waiting: start over
            this.restart(now);
        }
        loop {
            match this.inner.poll_next_unpin(cx) {
                Poll::Ready(Some(Ok(chunk))) => {
                    if this.window_over(Instant::now()) {
                        // the window ended while the handler waited (a window that reaches
                        // `min_bytes` restarts at once, so this one fell short)
                        return Poll::Ready(Some(Err(this.cut_off())));
                    }
                    this.waiting = false;
                    this.got += chunk.len() as u64;
                    if this.got >= this.rate.min_bytes {
                        this.restart(Instant::now());
                    }
                    return Poll::Ready(Some(Ok(chunk)));
                }
                Poll::Ready(other) => {
                    this.waiting = false;
                    return Poll::Ready(other);
                }
                Poll::Pending => {}
            }
            let Some(timer) = this.timer.as_mut() else {
                this.waiting = true;
                return Poll::Pending;
            };
            if timer.as_mut().poll(cx).is_pending() {
                this.waiting = true;
                return Poll::Pending;
            }
            // the window ended while the handler waited for data that did not come
            if this.got < this.rate.min_bytes {
                return Poll::Ready(Some(Err(this.cut_off())));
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
        waiting: false,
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

#[cfg(test)]
mod tests {
    use super::*;
    use futures_util::poll;
    use tokio::sync::mpsc;

    const WINDOW: Duration = Duration::from_secs(8);

    /// A rate-limited body fed through a channel, on paused time.
    fn limited() -> (mpsc::Sender<Result<Bytes, std::io::Error>>, RateLimited) {
        let (tx, rx) = mpsc::channel(8);
        let body = Body::from_stream(tokio_stream::wrappers::ReceiverStream::new(rx));
        let limited = RateLimited {
            inner: body.into_data_stream(),
            rate: BodyRate {
                min_bytes: 1024,
                window: WINDOW,
            },
            got: 0,
            timer: None,
            too_slow: Arc::new(AtomicBool::new(false)),
            waiting: false,
        };
        (tx, limited)
    }

    #[tokio::test(start_paused = true)]
    async fn a_byte_that_beats_the_late_wake_up_does_not_save_a_slow_window() {
        let (tx, mut body) = limited();
        assert!(poll!(body.next()).is_pending(), "the handler waits");
        tokio::time::advance(WINDOW + Duration::from_millis(50)).await;
        // the timer has fired, but before the task runs a byte arrives
        tx.send(Ok(Bytes::from_static(b"x"))).await.unwrap();
        let got = body.next().await;
        assert!(matches!(got, Some(Err(_))), "{got:?}");
        assert!(body.too_slow.load(Ordering::Relaxed));
        assert!(body.next().await.is_none(), "the body ends once cut off");
    }

    #[tokio::test(start_paused = true)]
    async fn a_window_that_ends_while_the_handler_is_busy_starts_over() {
        let (tx, mut body) = limited();
        tx.send(Ok(Bytes::from_static(b"x"))).await.unwrap();
        assert!(matches!(body.next().await, Some(Ok(_))));
        // the handler is elsewhere (writing to disk) past the window's end
        tokio::time::advance(WINDOW * 2).await;
        tx.send(Ok(Bytes::from_static(b"y"))).await.unwrap();
        assert!(matches!(body.next().await, Some(Ok(_))));
        // the new window runs from that poll: waiting through all of it fails
        let t0 = Instant::now();
        assert!(matches!(body.next().await, Some(Err(_))));
        assert_eq!(Instant::now() - t0, WINDOW);
    }

    #[tokio::test(start_paused = true)]
    async fn a_body_at_the_minimum_rate_is_never_cut_off() {
        let (tx, mut body) = limited();
        let chunk = Bytes::from(vec![0u8; 1024]);
        for _ in 0..10 {
            tx.send(Ok(chunk.clone())).await.unwrap();
            assert!(matches!(body.next().await, Some(Ok(_))));
            tokio::time::sleep(WINDOW - Duration::from_millis(1)).await;
        }
        drop(tx);
        assert!(body.next().await.is_none());
        assert!(!body.too_slow.load(Ordering::Relaxed));
    }
}
