//! `saddle pretrain`'s argument checks: each bad value exits 2 with a message naming the
//! flag, before any training, and writes no file; and its long help.

use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_flags_exit_2_naming_the_flag_and_write_nothing() {
    let d = tmp("pretrain");
    let out = d.join("critic.json");
    let widths11 = "1,1,5,inf,inf,inf,1,1,3,inf,inf";
    for (args, flag) in [
        (vec!["--h1", "0"], "--h1"),
        (vec!["--stages", "0"], "--stages"),
        (vec!["--kinematic-points", "5"], "--kinematic-points"),
        (
            vec!["--kinematic-widths", "1,1,5,inf,inf,inf,-1,1,3,inf,inf,inf"],
            "--kinematic-widths[6]",
        ),
        (vec!["--kinematic-widths", widths11], "--kinematic-widths"),
        (vec!["--kinematic-gate", "0"], "--kinematic-gate"),
        (vec!["--kinematic-gate", "nan"], "--kinematic-gate"),
        (vec!["--position-cost", "1,1"], "--position-cost"),
        (vec!["--position-cost", "1,-1,5"], "--position-cost[1]"),
        (vec!["--position-cost", "1,1,nan"], "--position-cost[2]"),
        (
            vec!["--unactuated-value", "--kinematic-points", "0"],
            "--unactuated-value",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_saddle"))
            .arg("pretrain")
            .args(&args)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{args:?} wrote a file");
    }
}

/// `saddle pretrain --help` says which settings reproduce each shipped file (the settings
/// themselves are checked against the library's recipes by the command's unit test).
#[test]
fn long_help_names_the_shipped_files_recipes() {
    let o = Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(["pretrain", "--help"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let help = String::from_utf8(o.stdout).unwrap();
    for want in [
        "The defaults reproduce crates/saddle-lab/data/critic_default.json",
        "--position-cost 0.5,0.5,2.5 --unactuated-value --kinematic-points 2000 reproduces \
         crates/saddle-lab/data/critic_huber.json",
    ] {
        assert!(help.contains(want), "{want}: {help}");
    }
}
