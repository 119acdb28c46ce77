//! The job queue (claim with a lease, heartbeat, bounded retries, cancel, recovery after a crash)
//! and the worker pool that runs fits on rayon, off the async runtime.
//!
//! Owns: job state transitions. Must not touch: HTTP.
