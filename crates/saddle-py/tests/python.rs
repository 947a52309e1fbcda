//! The Python tests (`tests/python`, pytest) against the extension module this `cargo test`
//! built, so the workspace's one test command covers the package too.
//!
//! The module is the cdylib (`lib_saddle.so` beside this test's binary), which the test has
//! cargo build for its own profile first, staged with the package's Python sources under `target/python/stage-<profile>/saddle`. The
//! tests' packages (`requirements-test.txt`, pinned) are installed from the package index into
//! the virtual environment `target/python/venv` by `python3 -m venv` and pip, once per
//! version of that file. The interpreter is `$PYO3_PYTHON`, else `python3`.
//!
//! With `SADDLE_SKIP_PYTHON=1` the test says it skipped and passes (a machine with no Python
//! or no package index); otherwise a missing interpreter or a failed install fails it, as a
//! failing pytest does. The outcome line is also kept in `target/tmp/python-tests.txt`, which
//! `.ci/run` prints.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn record(line: &str) {
    eprintln!("{line}");
    let _ = fs::write(
        Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-tests.txt"),
        format!("{line}\n"),
    );
}

/// The profile folder this test runs from (`target/debug`, `target/release`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    // target/<profile>/deps/python-<hash>
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps")
        .to_path_buf()
}

/// The extension module, built for this test's profile by the cargo running the test
/// (`cargo test` builds no cdylib for an integration test, so it would be missing or stale).
fn extension_module() -> PathBuf {
    let dir = profile_dir();
    let profile = match dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") => "dev".to_string(),
        Some(other) => other.to_string(),
        None => panic!("no profile folder above {}", dir.display()),
    };
    let target = dir.parent().expect("target folder");
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    run(
        Command::new(env!("CARGO"))
            .args(["build", "--quiet", "-p", "saddle-py", "--profile", &profile])
            .arg("--manifest-path")
            .arg(&manifest)
            .env("CARGO_TARGET_DIR", target),
        "building the extension module",
    );
    let name = if cfg!(target_os = "windows") {
        "_saddle.dll"
    } else if cfg!(target_os = "macos") {
        "lib_saddle.dylib"
    } else {
        "lib_saddle.so"
    };
    let so = dir.join(name);
    assert!(
        so.is_file(),
        "{} is missing after cargo built it",
        so.display()
    );
    so
}

fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).expect("create stage folder");
    for entry in fs::read_dir(from).expect("read package sources") {
        let entry = entry.expect("package entry");
        let path = entry.path();
        let name = entry.file_name();
        if path.is_dir() {
            if name != "__pycache__" {
                copy_tree(&path, &to.join(&name));
            }
        } else {
            fs::copy(&path, to.join(&name)).expect("copy package source");
        }
    }
}

/// The test environment, created or brought up to date with `requirements-test.txt`.
fn venv(target: &Path, crate_dir: &Path) -> PathBuf {
    let venv = target.join("python").join("venv");
    let reqs = crate_dir.join("requirements-test.txt");
    let wanted = fs::read_to_string(&reqs).expect("read requirements-test.txt");
    let stamp = venv.join("saddle-requirements.txt");
    let python = if cfg!(windows) {
        venv.join("Scripts").join("python.exe")
    } else {
        venv.join("bin").join("python")
    };
    if fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) && python.is_file() {
        return python;
    }
    let interpreter = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    run(
        Command::new(&interpreter)
            .args(["-m", "venv", "--clear"])
            .arg(&venv),
        "creating the test virtual environment",
    );
    run(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "--no-cache-dir",
                "-r",
            ])
            .arg(&reqs),
        "installing requirements-test.txt from the package index",
    );
    fs::write(&stamp, &wanted).expect("write the environment's stamp");
    python
}

#[test]
fn python_package_tests_pass() {
    if std::env::var("SADDLE_SKIP_PYTHON").as_deref() == Ok("1") {
        record("Python tests SKIPPED: SADDLE_SKIP_PYTHON=1");
        return;
    }
    let start = Instant::now();
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let profile = profile_dir();
    let target = profile.parent().expect("target folder").to_path_buf();
    let profile_name = profile.file_name().expect("profile name").to_string_lossy();
    let so = extension_module();
    let python = venv(&target, crate_dir);

    let stage = target.join("python").join(format!("stage-{profile_name}"));
    let _ = fs::remove_dir_all(&stage);
    let package = stage.join("saddle");
    copy_tree(&crate_dir.join("python").join("saddle"), &package);
    let module = if cfg!(windows) {
        "_saddle.pyd"
    } else {
        "_saddle.abi3.so"
    };
    fs::copy(&so, package.join(module)).expect("stage the extension module");

    let out = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "tests/python",
        ])
        .current_dir(crate_dir)
        .env("PYTHONPATH", &stage)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env_remove("SADDLE_SCENARIOS")
        .output()
        .expect("run pytest");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let secs = start.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "pytest failed ({}, {secs:.1} s):\n{stdout}\n{stderr}",
        out.status
    );
    let summary = stdout.lines().last().unwrap_or("").trim().to_string();
    record(&format!("Python tests passed in {secs:.1} s: {summary}"));
}
