//! Real writers killed with SIGKILL at many instants of their runs, then run again: the
//! result equals an uninterrupted run's, every temporary file gone.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::dataset::assert_same_tree;
use crate::gpu::shared_adapter;
use crate::util::{isolate, text};

/// Starts `isolate args` in `dir` and kills it (SIGKILL) `after` later, or lets it finish
/// if it is done before; whether it was killed.
fn kill_after(dir: &Path, args: &[&str], after: Duration) -> bool {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_isolate"))
        .current_dir(dir)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while t0.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    child.wait().unwrap();
    true
}

/// Runs `isolate args` in `dir`, which must succeed; how long it took.
fn timed(dir: &Path, args: &[&str]) -> Duration {
    let t0 = Instant::now();
    let o = isolate(dir, args);
    assert!(o.status.success(), "{args:?}: {:?}", text(&o));
    t0.elapsed()
}

/// Every file and folder name under `dir`, relative, sorted.
fn names_under(dir: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            out.push(p.strip_prefix(root).unwrap().display().to_string());
            if p.is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Real writers (dataset, export, merge, run --out) killed with SIGKILL at 50 instants
/// spread over their runs, each then run again: the dataset resumes, export and merge are
/// written again, a run is replaced with --force; every temporary file a killed writer
/// left (the output list's own included) is recognised and removed, and the result equals
/// an uninterrupted run byte for byte (a run's files, which hold wall times, by name).
#[test]
fn writers_killed_at_fifty_instants_recover_byte_for_byte() {
    if shared_adapter().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let gen = |out: &str, shard: Option<&str>| -> Vec<String> {
        let mut a: Vec<String> = [
            "dataset",
            "--scenes",
            "2",
            "--seed",
            "3",
            "--size",
            "32",
            "--planner",
            "paper",
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec();
        if let Some(s) = shard {
            a.extend(["--shard".to_string(), s.to_string()]);
        }
        a
    };
    // The uninterrupted runs, and how long each took.
    let whole = gen("whole", None);
    let t_dataset = timed(dir, &whole.iter().map(String::as_str).collect::<Vec<_>>());
    for (k, s) in ["0/2", "1/2"].iter().enumerate() {
        let a = gen(&format!("s{k}"), Some(s));
        timed(dir, &a.iter().map(String::as_str).collect::<Vec<_>>());
    }
    let export = |out: &str| -> Vec<String> {
        ["dataset", "export", "whole", "--out", out]
            .map(String::from)
            .to_vec()
    };
    let merge = |out: &str| -> Vec<String> {
        ["dataset", "merge", "s0", "s1", "--out", out]
            .map(String::from)
            .to_vec()
    };
    let o = isolate(
        dir,
        &[
            "scenes", "random", "--seed", "5", "--bricks", "5", "--out", "s.json",
        ],
    );
    assert!(o.status.success(), "{:?}", text(&o));
    let run = |out: &str| -> Vec<String> {
        [
            "run",
            "--planner",
            "paper",
            "--scene",
            "s.json",
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let t_export = timed(
        dir,
        &export("e-whole")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let t_merge = timed(
        dir,
        &merge("m-whole")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let t_run = timed(
        dir,
        &run("r-whole")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_same_tree(&dir.join("m-whole"), &dir.join("whole"));

    // Instants from a fixed sequence (a 64-bit LCG), spread over 0-110 % of a run.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut fraction = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 1.1
    };
    let mut killed = 0;
    type Make<'a> = Box<dyn Fn(&str) -> Vec<String> + 'a>;
    let writers: [(&str, usize, Duration, Make<'_>, bool); 4] = [
        (
            "dataset",
            20,
            t_dataset,
            Box::new(|o: &str| gen(o, None)),
            false,
        ),
        ("export", 10, t_export, Box::new(export), true),
        ("merge", 10, t_merge, Box::new(merge), false),
        ("run", 10, t_run, Box::new(run), true),
    ];
    for (what, count, took, make, force_again) in &writers {
        for i in 0..*count {
            let out = format!("{what}-{i}");
            let owned = make(&out);
            let args: Vec<&str> = owned.iter().map(String::as_str).collect();
            let at = took.mul_f64(fraction());
            killed += usize::from(kill_after(dir, &args, at));
            let mut again = args.clone();
            if *force_again {
                again.push("--force");
            }
            let o = isolate(dir, &again);
            assert!(
                o.status.success(),
                "{what} killed after {at:?}, run again ({}): {:?}",
                again.join(" "),
                text(&o)
            );
            let reference = match *what {
                "dataset" | "merge" => dir.join("whole"),
                "export" => dir.join("e-whole"),
                _ => dir.join("r-whole"),
            };
            if *what == "run" {
                assert_eq!(
                    names_under(&reference),
                    names_under(&dir.join(&out)),
                    "{what} {i}"
                );
            } else {
                assert_same_tree(&reference, &dir.join(&out));
            }
        }
    }
    // Most instants fall inside the runs (a few after their end, on purpose).
    assert!(
        killed >= 30,
        "only {killed} of 50 writers were killed before they finished"
    );
}
