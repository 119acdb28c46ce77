//! The content-addressed material bytes: `objects/ab/cdef…` under the data directory, named by
//! the sha256 of their content and written through a temporary file, fsync and rename so a crash
//! never leaves a half-written object under a real name.
//!
//! Uploads arrive through an [`ObjectTemp`] (a temporary file the caller validates) that is
//! renamed into place, so the bytes are written once and never held whole while they arrive.
//!
//! Owns: files under `objects/` and `tmp/`. Must not touch: the database.

use super::StoreError;
use std::io::Write;
use std::path::{Path, PathBuf};
use tokio::io::{AsyncReadExt, AsyncSeekExt, AsyncWriteExt};

/// The object directory of one data directory.
#[derive(Debug, Clone)]
pub(crate) struct Objects {
    root: PathBuf,
    tmp: PathBuf,
}

/// Whether `sha` is a lowercase hex sha256 (64 characters): the only names this store writes or
/// reads, so a path built from it can never leave the object directory.
pub fn is_sha256_hex(sha: &str) -> bool {
    sha.len() == 64
        && sha
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// `sha` as an object's name, or the [`StoreError::BadId`] that says why it is none.
pub(crate) fn check_name(sha: &str) -> Result<(), StoreError> {
    if is_sha256_hex(sha) {
        Ok(())
    } else {
        Err(StoreError::BadId(format!(
            "'{sha}' is not a sha256 (64 lowercase hex digits)"
        )))
    }
}

impl Objects {
    /// Create `objects/` and `tmp/` under `data_dir` and clear temporaries a crash left behind.
    pub(crate) fn open(data_dir: &Path) -> Result<Self, StoreError> {
        let root = data_dir.join("objects");
        let tmp = data_dir.join("tmp");
        std::fs::create_dir_all(&root)?;
        std::fs::create_dir_all(&tmp)?;
        for entry in std::fs::read_dir(&tmp)? {
            let entry = entry?;
            // A temporary is never referenced by the database: removing it loses nothing.
            let _ = std::fs::remove_file(entry.path());
        }
        Ok(Self { root, tmp })
    }

    /// The path of the object named `sha`.
    pub(crate) fn path(&self, sha: &str) -> Result<PathBuf, StoreError> {
        check_name(sha)?;
        Ok(self.root.join(&sha[..2]).join(&sha[2..]))
    }

    /// Write `bytes` as the object `sha` (the caller computed the hash): temp file, fsync,
    /// rename, fsync of the directory. An existing object of the right size is kept as is.
    pub(crate) fn put_blocking(&self, sha: &str, bytes: &[u8]) -> Result<(), StoreError> {
        let path = self.path(sha)?;
        if let Ok(meta) = std::fs::metadata(&path)
            && meta.len() == bytes.len() as u64
        {
            return Ok(());
        }
        let dir = path
            .parent()
            .ok_or_else(|| StoreError::BadId(sha.to_string()))?;
        std::fs::create_dir_all(dir)?;
        let mut tmp = tempfile::NamedTempFile::new_in(&self.tmp)?;
        tmp.write_all(bytes)?;
        tmp.as_file().sync_all()?;
        tmp.persist(&path).map_err(|e| StoreError::Io(e.error))?;
        std::fs::File::open(dir)?.sync_all()?;
        Ok(())
    }

    /// A new empty temporary file under `tmp/`, for bytes that arrive in pieces (an upload);
    /// it is deleted when dropped unless [`Objects::persist_blocking`] names it.
    pub(crate) fn temp_blocking(&self) -> Result<ObjectTemp, StoreError> {
        let (file, path) = tempfile::NamedTempFile::new_in(&self.tmp)?.into_parts();
        Ok(ObjectTemp {
            file: tokio::fs::File::from_std(file),
            path,
            len: 0,
        })
    }

    /// Make the temporary `file` (written through `path`) the object `sha`: fsync, rename,
    /// fsync of the directory. An existing object of the right size is kept and the temporary
    /// is deleted.
    pub(crate) fn persist_blocking(
        &self,
        sha: &str,
        file: std::fs::File,
        path: tempfile::TempPath,
    ) -> Result<(), StoreError> {
        let dst = self.path(sha)?;
        let len = file.metadata()?.len();
        if let Ok(meta) = std::fs::metadata(&dst)
            && meta.len() == len
        {
            return Ok(());
        }
        let dir = dst
            .parent()
            .ok_or_else(|| StoreError::BadId(sha.to_string()))?;
        std::fs::create_dir_all(dir)?;
        file.sync_all()?;
        drop(file);
        path.persist(&dst).map_err(|e| StoreError::Io(e.error))?;
        std::fs::File::open(dir)?.sync_all()?;
        Ok(())
    }

    /// Remove the object `sha` if present.
    pub(crate) fn remove_blocking(&self, sha: &str) -> Result<(), StoreError> {
        match std::fs::remove_file(self.path(sha)?) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(e.into()),
        }
    }
}

/// Bytes on their way to becoming an object: a temporary file under `tmp/` written piece by
/// piece, so an upload is never held in memory while it arrives. Dropping it deletes the file.
#[derive(Debug)]
pub struct ObjectTemp {
    file: tokio::fs::File,
    path: tempfile::TempPath,
    len: u64,
}

impl ObjectTemp {
    /// Append `bytes`.
    pub async fn write(&mut self, bytes: &[u8]) -> Result<(), StoreError> {
        self.file.write_all(bytes).await?;
        self.len += bytes.len() as u64;
        Ok(())
    }

    /// Bytes written so far.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether nothing was written yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Everything written, read back from the file.
    pub async fn read_back(&mut self) -> Result<Vec<u8>, StoreError> {
        self.file.flush().await?;
        self.file.seek(std::io::SeekFrom::Start(0)).await?;
        let mut out = Vec::with_capacity(usize::try_from(self.len).unwrap_or(0));
        self.file.read_to_end(&mut out).await?;
        Ok(out)
    }

    /// The file and its name, for [`Objects::persist_blocking`].
    pub(crate) async fn into_parts(
        mut self,
    ) -> Result<(std::fs::File, tempfile::TempPath), StoreError> {
        self.file.flush().await?;
        Ok((self.file.into_std().await, self.path))
    }
}
