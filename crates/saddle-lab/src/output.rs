//! Output folders: checked writable before any run flies, so that a long run never ends
//! in an output it cannot write.

use std::path::Path;

/// Creates `path` (and its parents) and writes and removes a probe file in it.
pub fn ensure_writable_dir(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(path)?;
    let probe = path.join(".saddle-write-probe");
    std::fs::write(&probe, b"")?;
    std::fs::remove_file(&probe)
}

#[cfg(test)]
mod tests {
    use super::ensure_writable_dir;

    #[test]
    fn a_folder_under_a_file_is_not_writable() {
        let dir = std::env::temp_dir().join(format!("saddle_output_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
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
}
