//! The scheduling priority of the fit pool's threads. A fit keeps every core busy for minutes;
//! at the same priority as the async runtime's workers, the kernel's scheduler queues an HTTP
//! request behind a full time slice of a fit thread, and GETs wait tens of milliseconds. Run at a
//! higher niceness, the fit threads still use every core while the API is idle, but a runtime
//! worker that wakes up for a request preempts them at once.
//!
//! Linux only: there a niceness belongs to a thread (`setpriority(PRIO_PROCESS, tid)`), so the
//! rest of the process keeps its priority. Elsewhere the setting is reported as unsupported and
//! the fits run at the process's priority.
//!
//! Owns: the niceness of the calling thread. Must not touch: anything else.

/// Why the niceness of a fit thread was left as it was.
#[derive(Debug, thiserror::Error)]
pub enum PriorityError {
    /// The kernel refused (a container without the permission, a seccomp filter, …).
    #[error("the kernel refused to change the thread's niceness: {0}")]
    Os(#[from] std::io::Error),
    /// Per-thread niceness exists only on Linux.
    #[error("per-thread niceness is only supported on Linux")]
    Unsupported,
}

/// The highest niceness (the lowest priority) the kernel knows.
pub const MAX_NICE: i32 = 19;

/// Add `increment` (as `nice(1)` does, so a server started under `nice` keeps its relative
/// order) to the niceness of the calling thread only, at most [`MAX_NICE`]; returns the
/// niceness the thread then has. An increment of 0 changes nothing and cannot fail.
pub fn lower_current_thread(increment: i32) -> Result<i32, PriorityError> {
    imp::lower_current_thread(increment)
}

/// The niceness of the calling thread.
pub fn current_thread_nice() -> Result<i32, PriorityError> {
    imp::current_thread_nice()
}

#[cfg(target_os = "linux")]
mod imp {
    use super::{MAX_NICE, PriorityError};
    use rustix::process::{getpriority_process, setpriority_process};
    use rustix::thread::gettid;

    pub(super) fn current_thread_nice() -> Result<i32, PriorityError> {
        Ok(getpriority_process(Some(gettid())).map_err(std::io::Error::from)?)
    }

    pub(super) fn lower_current_thread(increment: i32) -> Result<i32, PriorityError> {
        let tid = gettid();
        let now = getpriority_process(Some(tid)).map_err(std::io::Error::from)?;
        if increment <= 0 {
            return Ok(now);
        }
        let target = now.saturating_add(increment).min(MAX_NICE);
        if target != now {
            setpriority_process(Some(tid), target).map_err(std::io::Error::from)?;
        }
        Ok(target)
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use super::PriorityError;

    pub(super) fn current_thread_nice() -> Result<i32, PriorityError> {
        Err(PriorityError::Unsupported)
    }

    pub(super) fn lower_current_thread(increment: i32) -> Result<i32, PriorityError> {
        if increment <= 0 {
            Ok(0)
        } else {
            Err(PriorityError::Unsupported)
        }
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The niceness of thread `tid` of this process as the kernel reports it in
    /// `/proc/self/task/<tid>/stat` (field 19), independently of `getpriority`.
    fn proc_nice(tid: i32) -> i32 {
        let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).unwrap();
        // the command name (field 2) is in parentheses and may hold spaces: skip past it
        let rest = &stat[stat.rfind(')').unwrap() + 2..];
        rest.split_whitespace().nth(16).unwrap().parse().unwrap()
    }

    #[test]
    fn lowering_changes_only_the_calling_thread() {
        let main_tid = rustix::thread::gettid().as_raw_nonzero().get();
        let main_before = proc_nice(main_tid);
        let (tid, before, after, reported) = std::thread::spawn(|| {
            let tid = rustix::thread::gettid().as_raw_nonzero().get();
            let before = proc_nice(tid);
            let reported = lower_current_thread(3).unwrap();
            (tid, before, proc_nice(tid), reported)
        })
        .join()
        .unwrap();
        assert_eq!(after, (before + 3).min(MAX_NICE), "thread {tid}");
        assert_eq!(reported, after);
        assert_eq!(proc_nice(main_tid), main_before, "the caller's thread only");
        // an increment of 0 is a no-op, and the increment saturates at 19
        let (zero, big) = std::thread::spawn(|| {
            let tid = rustix::thread::gettid().as_raw_nonzero().get();
            let before = proc_nice(tid);
            let zero = (lower_current_thread(0).unwrap(), proc_nice(tid), before);
            let big = (lower_current_thread(100).unwrap(), proc_nice(tid));
            (zero, big)
        })
        .join()
        .unwrap();
        assert_eq!(zero.0, zero.2);
        assert_eq!(zero.1, zero.2);
        assert_eq!(big, (MAX_NICE, MAX_NICE));
    }
}
