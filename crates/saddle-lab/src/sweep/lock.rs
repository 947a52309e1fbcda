//! One writer per output folder: an exclusive advisory lock on `DIR/.saddle-lock`.
//!
//! Two `saddle` processes writing into one folder would interleave their journals, tables
//! and logs; the second is refused instead, with the first one's pid and command line (the
//! lock file's contents). The lock is `flock(2)` on unix and `LockFileEx` on Windows: the
//! operating system drops it when its holder ends, however it ends (SIGKILL, a node that
//! reboots on a local disk), so a killed writer never blocks the `--resume` after it. The
//! file stays in the folder between writers (removing it would let a waiting process lock a
//! file that is no longer the folder's); its contents only name the last holder.

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use fs4::{FileExt, TryLockError};

/// The lock file's name in the folder it guards.
pub const LOCK_FILE: &str = ".saddle-lock";

/// Longest holder description kept in the lock file (a command line can be long).
const MAX_HOLDER: usize = 400;

/// Why a folder could not be claimed.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the folder's lock.
    #[error("another saddle process is writing into {} ({holder})", dir.display())]
    Held {
        /// The folder.
        dir: PathBuf,
        /// What the holder wrote into the lock file: its pid and command line.
        holder: String,
    },
    /// The folder or its lock file could not be created or opened.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The error.
        #[source]
        source: io::Error,
    },
}

/// The exclusive right to write into a folder, held until this value is dropped.
#[derive(Debug)]
pub struct FolderLock {
    /// The open lock file; closing it releases the lock.
    _file: File,
    /// Why the folder could not be locked, on a file system without advisory locks (some
    /// network file systems): the writer goes on unguarded rather than not at all.
    unsupported: Option<io::Error>,
}

impl FolderLock {
    /// Creates `dir` if needed and takes its lock without waiting; `holder` (a pid and
    /// command line) is written into the lock file for the message another writer gets.
    pub fn acquire(dir: &Path, holder: &str) -> Result<FolderLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LockError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_err(&path))?;
        // The trait's method by name: `File` has an inherent `try_lock` only from Rust 1.89.
        match FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                let text = text.trim();
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: if text.is_empty() {
                        "it has not written its pid yet".into()
                    } else {
                        text.to_string()
                    },
                });
            }
            Err(TryLockError::Error(e)) => {
                return Ok(FolderLock {
                    _file: file,
                    unsupported: Some(e),
                })
            }
        }
        let mut text: String = holder.chars().take(MAX_HOLDER).collect();
        text.push('\n');
        file.set_len(0)
            .and_then(|_| file.write_all(text.as_bytes()))
            .map_err(io_err(&path))?;
        Ok(FolderLock {
            _file: file,
            unsupported: None,
        })
    }

    /// Why the folder is not locked although this value exists (the file system has no
    /// advisory locks), for a warning; `None` when it is.
    pub fn unsupported(&self) -> Option<&io::Error> {
        self.unsupported.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("saddle-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// flock conflicts between two open files even in one process, so one test process can
    /// play both writers.
    #[test]
    fn a_second_writer_is_refused_naming_the_holder_until_the_first_ends() {
        let d = tmp("two");
        let first = FolderLock::acquire(&d.join("out"), "pid 1: saddle sweep a.toml").unwrap();
        assert!(first.unsupported().is_none());
        match FolderLock::acquire(&d.join("out"), "pid 2: saddle run b.toml") {
            Err(LockError::Held { dir, holder }) => {
                assert_eq!(dir, d.join("out"));
                assert_eq!(holder, "pid 1: saddle sweep a.toml");
            }
            other => panic!("expected Held, got {other:?}"),
        }
        drop(first);
        let second = FolderLock::acquire(&d.join("out"), "pid 2: saddle run b.toml").unwrap();
        // The file names the holder, not the one before (which wrote a longer line).
        assert_eq!(
            std::fs::read_to_string(d.join("out").join(LOCK_FILE)).unwrap(),
            "pid 2: saddle run b.toml\n"
        );
        drop(second);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_folder_that_cannot_be_created_is_an_io_error_naming_it() {
        let d = tmp("file");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("plain"), b"x").unwrap();
        match FolderLock::acquire(&d.join("plain/out"), "pid 3") {
            Err(e @ LockError::Io { .. }) => assert!(e.to_string().contains("plain"), "{e}"),
            other => panic!("expected Io, got {other:?}"),
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_long_holder_is_cut() {
        let d = tmp("long");
        let lock = FolderLock::acquire(&d, &"x".repeat(10_000)).unwrap();
        let text = std::fs::read_to_string(d.join(LOCK_FILE)).unwrap();
        assert_eq!(text.len(), MAX_HOLDER + 1);
        drop(lock);
        let _ = std::fs::remove_dir_all(&d);
    }
}
