//! The data directory's lock: one `serve` process per data directory in the SQLite mode. An
//! exclusive `flock(2)` on `facetfit.lock` (through `std::fs::File::try_lock`), taken before the
//! migrations and the start-up recovery and held for the process's life; the kernel releases it
//! when the process ends, however it ends. The file records the holder's PID and listen address,
//! so a second process can name the one it would collide with.

use super::StoreError;
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Name of the lock file in the data directory.
pub const LOCK_FILE: &str = "facetfit.lock";

/// The held lock of a data directory; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct DataDirLock {
    _file: File,
    path: PathBuf,
}

impl DataDirLock {
    /// Take the lock of `data_dir` (created if needed) for a process listening on `listen`, or
    /// fail with [`StoreError::InUse`] naming the holder when another process has it.
    pub fn acquire(data_dir: &Path, listen: &str) -> Result<Self, StoreError> {
        std::fs::create_dir_all(data_dir)?;
        let path = data_dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(StoreError::InUse {
                    data_dir: data_dir.display().to_string(),
                    holder: read_holder(&mut file),
                });
            }
            Err(TryLockError::Error(e)) => return Err(e.into()),
        }
        file.set_len(0)?;
        file.seek(SeekFrom::Start(0))?;
        writeln!(file, "pid={}\nlisten={listen}", std::process::id())?;
        file.sync_all()?;
        Ok(Self { _file: file, path })
    }

    /// The lock file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The holder's record, as `PID 123, listening on 127.0.0.1:8080`. A holder that has just taken
/// the lock may not have written its record yet, so an empty file is read again for up to 2 s.
fn read_holder(file: &mut File) -> String {
    let deadline = Instant::now() + Duration::from_secs(2);
    loop {
        let mut text = String::new();
        let read = file
            .seek(SeekFrom::Start(0))
            .and_then(|_| file.read_to_string(&mut text));
        let field = |key: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
                .map(str::trim)
                .filter(|v| !v.is_empty())
                .map(str::to_string)
        };
        if let (Ok(_), Some(pid), Some(listen)) = (read, field("pid"), field("listen")) {
            return format!("PID {pid}, listening on {listen}");
        }
        if Instant::now() >= deadline {
            return "a process that has not recorded its PID and address".to_string();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_names_the_holder_and_the_lock_is_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let first = DataDirLock::acquire(dir.path(), "127.0.0.1:1234").unwrap();
        assert!(first.path().ends_with(LOCK_FILE));
        let err = DataDirLock::acquire(dir.path(), "127.0.0.1:5678").unwrap_err();
        let msg = err.to_string();
        let pid = std::process::id().to_string();
        assert!(msg.contains(&format!("PID {pid}")), "{msg}");
        assert!(msg.contains("127.0.0.1:1234"), "{msg}");
        assert!(msg.contains(&dir.path().display().to_string()), "{msg}");
        drop(first);
        let again = DataDirLock::acquire(dir.path(), "127.0.0.1:5678").unwrap();
        drop(again);
    }
}
