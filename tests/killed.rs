//! Real writers killed with SIGKILL at many instants of their runs, then run again: the
//! result equals an uninterrupted run's, every temporary file gone.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::dataset::assert_same_tree;
use crate::util::{isolate, text};

/// Starts `isolate ARGS` (`args` split at spaces) in `dir` and kills it (SIGKILL) `after`
/// later, or lets it finish if it is done before; whether it was killed.
fn kill_after(dir: &Path, args: &str, after: Duration) -> bool {
    let mut child = crate::util::command(dir, &args.split(' ').collect::<Vec<_>>())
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

/// Runs `isolate ARGS` (`args` split at spaces) in `dir`, which must succeed; how long it
/// took.
fn timed(dir: &Path, args: &str) -> Duration {
    let t0 = Instant::now();
    let o = isolate(dir, &args.split(' ').collect::<Vec<_>>());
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
/// spread over their runs (each killed before it finished), each then run again: the dataset resumes, export and merge are
/// written again, a run is replaced with --force; every temporary file a killed writer
/// left (the output list's own included) is recognised and removed, and the result equals
/// an uninterrupted run byte for byte (a run's files, which hold wall times, by name).
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn writers_killed_at_fifty_instants_recover_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let dataset = |out: &str| {
        let a = "dataset --scenes 2 --seed 3 --size 32 --planner paper --out";
        format!("{a} {out}")
    };
    let o = isolate(
        dir,
        &[
            "scenes", "random", "--seed", "5", "--bricks", "5", "--out", "s.json",
        ],
    );
    assert!(o.status.success(), "{:?}", text(&o));
    for k in 0..2 {
        timed(dir, &format!("{} --shard {k}/2", dataset(&format!("s{k}"))));
    }
    // Each writer: its command for an output folder, the reference its output must equal,
    // whether a second run needs --force, and how many kills.
    type Command = Box<dyn Fn(&str) -> String>;
    let writers: [(&str, Command, &str, bool, usize); 4] = [
        ("dataset", Box::new(dataset), "whole", false, 20),
        (
            "export",
            Box::new(|o: &str| format!("dataset export whole --out {o}")),
            "e-whole",
            true,
            10,
        ),
        (
            "merge",
            Box::new(|o: &str| format!("dataset merge s0 s1 --out {o}")),
            "whole",
            false,
            10,
        ),
        (
            "run",
            Box::new(|o: &str| format!("run --planner paper --scene s.json --out {o}")),
            "r-whole",
            true,
            10,
        ),
    ];
    // The uninterrupted runs (the dataset's first: export reads it), and how long each took.
    let took: Vec<Duration> = writers
        .iter()
        .map(|(what, command, _, _, _)| {
            let reference = match *what {
                "dataset" => "whole",
                "export" => "e-whole",
                "merge" => "m-whole",
                _ => "r-whole",
            };
            timed(dir, &command(reference))
        })
        .collect();
    assert_same_tree(&dir.join("m-whole"), &dir.join("whole"));

    // Instants from a fixed sequence (a 64-bit LCG), spread over a run's measured time.
    // A run this time may be faster than the measured one (the other tests load the
    // machine unevenly): one that finished before its instant is removed and started again
    // with half the instant, down to a kill at once, so that every one of the 50 is killed.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut fraction = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for ((what, command, reference, force_again, count), took) in writers.iter().zip(&took) {
        for i in 0..*count {
            let out = format!("{what}-{i}");
            let args = command(&out);
            let mut at = took.mul_f64(fraction());
            for halving in 0.. {
                if halving == 6 {
                    at = Duration::ZERO;
                }
                if kill_after(dir, &args, at) {
                    break;
                }
                match std::fs::remove_dir_all(dir.join(&out)) {
                    Err(e) if e.kind() != std::io::ErrorKind::NotFound => panic!("{out}: {e}"),
                    _ => {}
                }
                at /= 2;
            }
            let again = if *force_again {
                format!("{args} --force")
            } else {
                args
            };
            let o = isolate(dir, &again.split(' ').collect::<Vec<_>>());
            assert!(
                o.status.success(),
                "{what} killed after {at:?}, run again ({again}): {:?}",
                text(&o)
            );
            let (reference, out) = (dir.join(reference), dir.join(&out));
            if *what == "run" {
                assert_eq!(names_under(&reference), names_under(&out), "{what} {i}");
            } else {
                assert_same_tree(&reference, &out);
            }
        }
    }
}
