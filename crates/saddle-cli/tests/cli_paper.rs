//! `saddle paper` argument and output errors exit with code 2 and say why.

use std::process::Command;

fn saddle(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(args)
        .output()
        .expect("run saddle")
}

#[test]
fn unwritable_out_is_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("saddle_cli_paper_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plain_file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("out");
    let o = saddle(&["paper", "--out", out.to_str().unwrap(), "--duration", "1"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not writable") && err.contains("plain_file"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_duration_is_exit_code_2() {
    let o = saddle(&["paper", "--duration=-3"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--duration"));
}
