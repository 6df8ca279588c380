//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path under `tests/data`.
pub fn data(rel: &str) -> PathBuf {
    root().join("tests/data").join(rel)
}

/// Runs the `isolate` binary in `dir` with `args`.
pub fn isolate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_isolate"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run isolate")
}

/// Runs the `isolate` binary in `dir` with `args`, which must succeed.
pub fn isolate_ok(dir: &Path, args: &[&str]) -> Output {
    let out = isolate(dir, args);
    assert!(out.status.success(), "isolate {args:?}: {:?}", text(&out));
    out
}

/// What a checker script (`tests/*_check.py`) said: it must have succeeded, and the last
/// line of its standard output is one JSON value; with that output, for messages.
pub fn checker_json(out: &Output) -> (serde_json::Value, String) {
    let (stdout, stderr) = text(out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let last = stdout.lines().last().unwrap_or_default();
    let v = serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    (v, stdout)
}

/// Stdout and stderr as text, for assertion messages.
pub fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
