//! Reading the rest of a request body that a handler answered without reading to its end (a
//! body past a size limit, a body refused before it was read), so that the client reads the
//! answer instead of a connection reset.
//!
//! Why: a server that closes a connection with unread bytes in its socket makes the kernel send
//! a reset, which can reach the client before it has read the response; and a response that
//! does not say `Connection: close` lets the client reuse a connection the server is about to
//! close. So, after the handler answered, up to [`DRAIN_MAX_BYTES`] more of the body is read
//! and discarded for at most [`DRAIN_TIMEOUT`]: a body that ends within those bounds leaves the
//! connection clean and reusable; otherwise (a huge or stalled body) the response goes out with
//! `Connection: close` and the server closes, so no client can hold the server with a body.
//!
//! Owns: the request body's end. Must not touch: what handlers answer.

use axum::body::{Body, BodyDataStream, Bytes, HttpBody};
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::Response;
use futures_util::{Stream, StreamExt};
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

/// How much of an unread body is read (and discarded) after the handler answered.
pub(crate) const DRAIN_MAX_BYTES: usize = 8 * 1024 * 1024;
/// How long the server waits for the rest of an unread body after the handler answered.
pub(crate) const DRAIN_TIMEOUT: Duration = Duration::from_secs(2);

/// The request body, shared between the handler (which reads it through [`Tracked`]) and the
/// middleware (which drains what the handler left).
struct Shared {
    stream: Mutex<Option<BodyDataStream>>,
    /// The body was read to its end, or failed (nothing more can be read either way).
    done: AtomicBool,
    /// The handler asked for the body at least once (with `Expect: 100-continue`, that is what
    /// makes the server tell the client to send it).
    polled: AtomicBool,
}

/// The body as the handler sees it.
struct Tracked(Arc<Shared>);

impl Stream for Tracked {
    type Item = Result<Bytes, axum::Error>;

    fn poll_next(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        let shared = &self.0;
        shared.polled.store(true, Ordering::Relaxed);
        let Ok(mut guard) = shared.stream.lock() else {
            shared.done.store(true, Ordering::Relaxed);
            return Poll::Ready(None);
        };
        let Some(stream) = guard.as_mut() else {
            return Poll::Ready(None);
        };
        let next = stream.poll_next_unpin(cx);
        if matches!(next, Poll::Ready(None) | Poll::Ready(Some(Err(_)))) {
            shared.done.store(true, Ordering::Relaxed);
        }
        next
    }
}

/// Middleware: hand the handler a tracked body; after it answered, drain what it left unread
/// (see the module doc), and say `Connection: close` when the body could not be finished.
pub(crate) async fn drain_unread_body(req: Request, next: Next) -> Response {
    let (parts, body) = req.into_parts();
    let expects_continue = parts
        .headers
        .get(header::EXPECT)
        .is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"100-continue"));
    if body.is_end_stream() {
        // no body (GETs, Content-Length: 0): nothing to track
        return next.run(Request::from_parts(parts, body)).await;
    }
    let shared = Arc::new(Shared {
        stream: Mutex::new(Some(body.into_data_stream())),
        done: AtomicBool::new(false),
        polled: AtomicBool::new(false),
    });
    let req = Request::from_parts(parts, Body::from_stream(Tracked(shared.clone())));
    let mut resp = next.run(req).await;
    if shared.done.load(Ordering::Relaxed) {
        return resp;
    }
    let stream = shared.stream.lock().ok().and_then(|mut g| g.take());
    // A client that stopped sending (408) will not send the rest, and one that waits for
    // `100 Continue` before sending must not be told to send a body that was refused unread
    // (asking for the body is what sends the 100): do not wait for either.
    let refused_unsent = expects_continue && !shared.polled.load(Ordering::Relaxed);
    let finished = match stream {
        Some(mut s) if resp.status() != StatusCode::REQUEST_TIMEOUT && !refused_unsent => {
            drain(&mut s).await
        }
        _ => false,
    };
    if !finished {
        resp.headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
    }
    resp
}

/// Read and discard the rest of `stream`, up to [`DRAIN_MAX_BYTES`] and for at most
/// [`DRAIN_TIMEOUT`]; true when it ended within those bounds.
async fn drain(stream: &mut BodyDataStream) -> bool {
    let mut left = DRAIN_MAX_BYTES;
    let to_end = async {
        while let Some(chunk) = stream.next().await {
            match chunk {
                Ok(c) if c.len() <= left => left -= c.len(),
                _ => return false,
            }
        }
        true
    };
    tokio::time::timeout(DRAIN_TIMEOUT, to_end)
        .await
        .unwrap_or(false)
}
