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

/// The `isolate` binary as a command in `dir` with `args`, to add to (environment, more
/// arguments, pipes) before it is run: the one place the tests make one.
pub fn command<S: AsRef<std::ffi::OsStr>>(dir: &Path, args: &[S]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_isolate"));
    cmd.current_dir(dir).args(args);
    cmd
}

/// Runs the `isolate` binary in `dir` with `args`.
pub fn isolate(dir: &Path, args: &[&str]) -> Output {
    command(dir, args).output().expect("run isolate")
}

/// Runs the `isolate` binary in `dir` with `args`, which must succeed.
pub fn isolate_ok(dir: &Path, args: &[&str]) -> Output {
    let out = isolate(dir, args);
    assert!(out.status.success(), "isolate {args:?}: {:?}", text(&out));
    out
}

/// A fresh temporary folder that CLI tests run `isolate` in (as ripgrep's tests/util.rs
/// `Dir`): write what a command needs into it, run the command there, check what it did.
pub struct Sandbox {
    dir: tempfile::TempDir,
}

impl Sandbox {
    /// An empty folder, removed when the sandbox is dropped.
    pub fn new() -> Sandbox {
        Sandbox {
            dir: tempfile::tempdir().expect("a temporary folder"),
        }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// `rel` under the folder.
    pub fn join(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// Writes `contents` to `rel` under the folder (its folders made), and returns its path.
    pub fn write(&self, rel: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("make the folders");
        }
        std::fs::write(&path, contents).expect("write the file");
        path
    }

    /// `isolate args` as a command in the folder (see [`command`]).
    pub fn command<S: AsRef<std::ffi::OsStr>>(&self, args: &[S]) -> Command {
        command(self.path(), args)
    }

    /// Runs `isolate args` in the folder, whatever its exit status.
    pub fn run<S: AsRef<std::ffi::OsStr>>(&self, args: &[S]) -> Ran {
        Ran::of(&mut self.command(args))
    }

    /// Runs `isolate args` in the folder; it must succeed.
    pub fn ok<S: AsRef<std::ffi::OsStr>>(&self, args: &[S]) -> Ran {
        let ran = self.run(args);
        assert!(ran.status.success(), "{}", ran.said());
        ran
    }

    /// Runs `isolate args` in the folder; it must exit with `code` (1: it found the
    /// problem it was asked to look for, 2: an error).
    pub fn fails<S: AsRef<std::ffi::OsStr>>(&self, args: &[S], code: i32) -> Ran {
        let ran = self.run(args);
        assert_eq!(ran.status.code(), Some(code), "{}", ran.said());
        ran
    }
}

/// What a command did: its exit status and its output as text.
pub struct Ran {
    /// The command line, for messages.
    pub line: String,
    /// How it ended.
    pub status: std::process::ExitStatus,
    /// Its standard output.
    pub stdout: String,
    /// Its standard error.
    pub stderr: String,
}

impl Ran {
    /// Runs `cmd` to its end, its output collected.
    pub fn of(cmd: &mut Command) -> Ran {
        let line = std::iter::once(cmd.get_program())
            .chain(cmd.get_args())
            .map(|a| a.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(" ");
        let out = cmd.output().expect("run isolate");
        let (stdout, stderr) = text(&out);
        Ran {
            line,
            status: out.status,
            stdout,
            stderr,
        }
    }

    /// The command, how it ended and what it printed: the message of a failed assertion.
    pub fn said(&self) -> String {
        format!(
            "{}: {}\n--- stdout\n{}\n--- stderr\n{}",
            self.line, self.status, self.stdout, self.stderr
        )
    }

    /// Standard output as one JSON value.
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("stdout is not one JSON value ({e}): {}", self.said()))
    }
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
