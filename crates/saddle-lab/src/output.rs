//! Output folders and files.
//!
//! A folder is checked writable before any run flies, so that a long run never ends in an
//! output it cannot write. Every table, manifest and report is written through
//! [`write_atomic`] (or [`AtomicFile`] for a streamed writer): the bytes go to a temporary
//! file in the same folder, which is flushed to disk and then renamed over the target. A
//! rename within one file system is atomic, so a reader (or a sweep resumed after a crash or
//! a full disk) sees either the previous complete file or the new complete file, never a
//! half-written one.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Creates `path` (and its parents) and writes and removes a probe file in it.
pub fn ensure_writable_dir(path: &Path) -> io::Result<()> {
    std::fs::create_dir_all(path)?;
    let probe = path.join(".saddle-write-probe");
    std::fs::write(&probe, b"")?;
    std::fs::remove_file(&probe)
}

/// The marker in the names of [`AtomicFile`]'s temporary files: `.<name>.saddle-tmp-<pid>-<n>`
/// beside the target, so that [`remove_stale_temporaries`] can find the ones a killed
/// process left.
pub const TEMP_MARKER: &str = ".saddle-tmp-";

/// Tells temporary files of concurrent writers in one process apart.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name beside its target; [`AtomicFile::commit`]
/// flushes it to disk and renames it over the target. Dropped without a commit (an error
/// on the way), it removes the temporary file and leaves the target as it was.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<io::BufWriter<File>>,
    temp: PathBuf,
    target: PathBuf,
}

impl AtomicFile {
    /// Starts writing `target`; its folder must exist.
    pub fn create(target: &Path) -> io::Result<AtomicFile> {
        let name = target
            .file_name()
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?;
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp = target.with_file_name(format!(
            ".{}{TEMP_MARKER}{}-{n}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)?;
        Ok(AtomicFile {
            file: Some(io::BufWriter::new(file)),
            temp,
            target: target.to_path_buf(),
        })
    }

    /// The file that [`AtomicFile::commit`] replaces.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes the bytes to disk, renames the temporary file over the target and flushes the
    /// folder entry (on Unix), so the new file survives a crash right after.
    pub fn commit(mut self) -> io::Result<()> {
        let file = self.file.take().expect("the file is there until commit");
        let file = file.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&self.temp, &self.target)?;
        sync_parent(&self.target);
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file
            .as_mut()
            .expect("the file is there until commit")
            .write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file
            .as_mut()
            .expect("the file is there until commit")
            .flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `bytes` to `path` atomically (see the module docs): a reader sees the old file or
/// the new one, never part of it; on an error the old file is kept and no temporary file is
/// left.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// Removes the temporary files that a process killed inside [`write_atomic`] left in `dir`
/// (names holding [`TEMP_MARKER`]); a missing folder has none.
pub fn remove_stale_temporaries(dir: &Path) -> io::Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.') && name.contains(TEMP_MARKER) {
            std::fs::remove_file(entry.path())?;
        }
    }
    Ok(())
}

/// Flushes a folder's entries to disk, so a rename in it is durable. Best effort: a
/// platform or file system that cannot is not an error (the rename itself has happened).
fn sync_parent(path: &Path) {
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("saddle_output_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_folder_under_a_file_is_not_writable() {
        let dir = tmp("writable");
        let file = dir.join("plain");
        std::fs::write(&file, b"x").unwrap();
        assert!(ensure_writable_dir(&file.join("out")).is_err());
        assert!(ensure_writable_dir(&dir.join("fine/deeper")).is_ok());
        // The probe is gone.
        assert_eq!(
            std::fs::read_dir(dir.join("fine/deeper")).unwrap().count(),
            0
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn atomic_writes_replace_the_file_and_leave_no_temporary() {
        let dir = tmp("atomic");
        let p = dir.join("results.csv");
        write_atomic(&p, b"first\n").unwrap();
        write_atomic(&p, b"second\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second\n");
        assert_eq!(names(&dir), vec!["results.csv"]);
        // The streamed variant, committed and abandoned.
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"third\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second\n", "not before commit");
        f.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"third\n");
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"never seen").unwrap();
        drop(f);
        assert_eq!(std::fs::read(&p).unwrap(), b"third\n");
        assert_eq!(names(&dir), vec!["results.csv"]);
        // A folder that does not exist is an error and creates nothing.
        assert!(write_atomic(&dir.join("no/such.csv"), b"x").is_err());
        assert_eq!(names(&dir), vec!["results.csv"]);
        // A killed writer's temporary is found and removed.
        std::fs::write(dir.join(format!(".results.csv{TEMP_MARKER}1-0")), b"cut").unwrap();
        std::fs::write(dir.join("user.txt"), b"kept").unwrap();
        remove_stale_temporaries(&dir).unwrap();
        assert_eq!(names(&dir), vec!["results.csv", "user.txt"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_reader_never_sees_a_partial_file() {
        let dir = tmp("reader");
        let p = dir.join("summary.json");
        // Large enough that a plain write would be seen half done.
        let a = vec![b'a'; 1 << 20];
        let b = vec![b'b'; 1 << 20];
        write_atomic(&p, &a).unwrap();
        let stop = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|s| {
            let reader = s.spawn(|| {
                let mut reads = 0;
                while !stop.load(Ordering::Relaxed) {
                    let got = std::fs::read(&p).unwrap();
                    assert_eq!(got.len(), a.len(), "a partial file was visible");
                    assert!(got == a || got == b, "a mixed file was visible");
                    reads += 1;
                }
                reads
            });
            for i in 0..40 {
                write_atomic(&p, if i % 2 == 0 { &b } else { &a }).unwrap();
            }
            stop.store(true, Ordering::Relaxed);
            assert!(reader.join().unwrap() > 0);
        });
        assert_eq!(names(&dir), vec!["summary.json"]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
