//! One writer per results directory: an advisory lock (`flock`) on `DIR/.ovi-sweep.lock`,
//! held while a sweep writes there, so a second sweep on the same directory is refused
//! instead of writing every record twice. Advisory locks may not hold on network
//! filesystems; there, keep one shard per directory (the default layout of `ovi sweep slurm`).

use crate::LabError;
use std::fs::{File, TryLockError};
use std::path::{Path, PathBuf};

pub const LOCK_FILE: &str = ".ovi-sweep.lock";

/// The held lock; released when dropped (or when the process ends, however it ends).
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    pub path: PathBuf,
}

impl DirLock {
    /// Takes `dir`'s lock, or says who has it.
    pub fn acquire(dir: &Path) -> Result<DirLock, LabError> {
        let path = dir.join(LOCK_FILE);
        let io = |e| LabError::Io {
            path: path.display().to_string(),
            source: e,
        };
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => Ok(DirLock { _file: file, path }),
            Err(TryLockError::WouldBlock) => Err(LabError::Invalid(format!(
                "{} is in use by another sweep (it holds {}); wait for it to finish, or pass another --out",
                dir.display(),
                path.display()
            ))),
            Err(TryLockError::Error(e)) => Err(io(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_until_the_first_lets_go() {
        let t = tempfile::tempdir().unwrap();
        let first = DirLock::acquire(t.path()).unwrap();
        let e = DirLock::acquire(t.path()).unwrap_err().to_string();
        assert!(e.contains("in use by another sweep"), "{e}");
        drop(first);
        DirLock::acquire(t.path()).unwrap();
    }
}
