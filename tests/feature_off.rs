//! A build without the `rerun` feature (the default build) refuses recordings, saying how
//! to get them, before any work and without writing anything. `cargo test --test
//! feature_off` (no features) runs these tests; in a build with the feature this crate is
//! empty. scripts/test.sh runs it beside the tests with the feature when
//! `ISOLATE_FEATURE_OFF_TESTS=require` (it builds about sixty dependencies again) and says
//! that it skipped it otherwise.
#![cfg(not(feature = "rerun"))]

use std::path::Path;
use std::process::Output;

use isolate::record::{RecordError, RrdWriter};

fn isolate(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_isolate"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run isolate")
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read the test folder")
        .map(|e| {
            e.expect("read the test folder")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

#[test]
fn the_library_says_it_makes_no_recordings() {
    assert!(!RrdWriter::available());
    let Err(err) = RrdWriter::new() else {
        panic!("a build without rerun made a recording writer");
    };
    assert!(matches!(err, RecordError::NotBuilt), "{err:?}");
    assert!(err.to_string().contains("--features rerun"), "{err}");
}

#[test]
fn run_and_dataset_refuse_rerun_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    for (what, args) in [
        (
            "run",
            &["run", "--planner", "paper", "--rerun", "r.rrd"][..],
        ),
        (
            "run --out",
            &[
                "run",
                "--planner",
                "paper",
                "--out",
                "o",
                "--rerun",
                "o/r.rrd",
            ][..],
        ),
        (
            "dataset",
            &["dataset", "--scenes", "1", "--out", "d", "--rerun"][..],
        ),
    ] {
        let out = isolate(dir.path(), args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
        assert!(
            stderr.contains("built without rerun recordings")
                && stderr.contains("--features rerun"),
            "{what}: {stderr}"
        );
        assert!(
            out.stdout.is_empty(),
            "{what}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert_eq!(entries(dir.path()), Vec::<String>::new(), "{what} wrote");
    }
}
