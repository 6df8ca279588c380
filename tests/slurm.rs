//! The SLURM job array of `examples/deploy`, run for real on the single-node cluster that
//! `scripts/test.sh` starts (`scripts/slurm-cluster.sh`; `SLURM_CONF` names it): the shard
//! tasks, one cancelled half-way and resubmitted, and the merge that depends on them.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::dataset::assert_same_tree;
use crate::util::{isolate, root, text};

/// The running cluster's configuration (`SLURM_CONF`); the test fails without one that
/// answers (`scripts/slurm-cluster.sh start DIR` starts one; scripts/test.sh does).
fn cluster() -> PathBuf {
    let conf = std::env::var_os("SLURM_CONF").map(PathBuf::from).unwrap_or_else(|| {
        panic!("no SLURM_CONF: start a cluster with scripts/slurm-cluster.sh start DIR (scripts/test.sh does), or build the tests with ISOLATE_SLURM_TESTS=skip")
    });
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .env("SLURM_CONF", &conf)
        .output();
    match up {
        Ok(o) if o.status.success() && !o.stdout.is_empty() => conf,
        other => panic!(
            "the cluster of {} does not answer: {other:?}",
            conf.display()
        ),
    }
}

fn slurm(conf: &Path, dir: &Path, program: &str, args: &[&str]) -> std::process::Output {
    Command::new(program)
        .args(args)
        .current_dir(dir)
        .env("SLURM_CONF", conf)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"))
}

/// The job ids `slurm-submit.sh` printed: (array, merge).
fn submit(conf: &Path, dir: &Path, out: &Path, array: Option<&str>) -> (String, String) {
    let mut cmd = Command::new(root().join("examples/deploy/slurm-submit.sh"));
    cmd.current_dir(dir)
        .env("SLURM_CONF", conf)
        .env("SCENES", "12")
        .env("SEED", "5")
        .env("SHARDS", "3")
        .env("OUT", out)
        .env("ISOLATE", env!("CARGO_BIN_EXE_isolate"))
        .env("ADAPTER", "software")
        .env("DATASET_ARGS", "--size 64 --planner paper")
        // Two tasks at once on the two CPUs of the test machine.
        .env("SBATCH_OPTS", "--cpus-per-task=1 --mem=1G")
        .env("MERGE_POLL_S", "1");
    if let Some(a) = array {
        cmd.env("ARRAY", a);
    }
    let o = cmd.output().expect("slurm-submit.sh");
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}{stderr}");
    let id = |prefix: &str| {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|l| {
                l.split_whitespace()
                    .nth(if prefix == "shards: " { 2 } else { 1 })
            })
            .unwrap_or_else(|| panic!("no {prefix}job id in {stdout:?}"))
            .to_string()
    };
    (id("shards: "), id("merge: "))
}

/// The state of a job (or array task) while the cluster still lists it.
fn state(conf: &Path, dir: &Path, job: &str) -> Option<String> {
    let o = slurm(conf, dir, "squeue", &["-h", "-j", job, "-o", "%T"]);
    let s = String::from_utf8_lossy(&o.stdout).trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn wait_gone(conf: &Path, dir: &Path, job: &str, within: Duration) {
    let t0 = Instant::now();
    while let Some(s) = state(conf, dir, job) {
        assert!(
            t0.elapsed() < within,
            "job {job} still {s} after {within:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The unsharded run the SLURM array's merged dataset must equal (the array's settings:
/// SCENES=12, SEED=5, DATASET_ARGS="--size 64 --planner paper"), into `whole`.
pub(crate) const UNSHARDED: [&str; 13] = [
    "dataset",
    "--scenes",
    "12",
    "--seed",
    "5",
    "--size",
    "64",
    "--planner",
    "paper",
    "--adapter",
    "software",
    "--out",
    "whole",
];

/// The sample folders a shard holds (finished samples).
pub(crate) fn samples_in(shard: &Path) -> usize {
    std::fs::read_dir(shard.join("samples")).map_or(0, |d| {
        d.filter_map(Result::ok)
            .filter(|e| {
                let n = e.file_name();
                let n = n.to_string_lossy();
                n.len() == 6 && n.bytes().all(|b| b.is_ascii_digit())
            })
            .count()
    })
}

#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_slurm),
    ignore = "needs the GPU and a SLURM cluster"
)]
fn the_slurm_array_with_a_task_cancelled_and_resubmitted_merges_to_one_unsharded_run() {
    let conf = cluster();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("slurm");
    let whole = isolate(dir.path(), &UNSHARDED);
    assert!(whole.status.success(), "{:?}", text(&whole));

    let (array, merge) = submit(&conf, dir.path(), &out, None);
    // Task 2 is held (two CPUs run tasks 0 and 1 first): an original shard still to come
    // when the resubmitted merge is ready.
    let held = format!("{array}_2");
    let h = slurm(&conf, dir.path(), "scontrol", &["hold", &held]);
    assert!(h.status.success(), "{:?}", text(&h));
    // Cancel task 1 half-way: once it has written a sample, before its last.
    let task = format!("{array}_1");
    let shard1 = out.join("shard-1");
    let t0 = Instant::now();
    loop {
        let running = state(&conf, dir.path(), &task).is_some_and(|s| s == "RUNNING");
        if running && (1..4).contains(&samples_in(&shard1)) {
            let c = slurm(&conf, dir.path(), "scancel", &[&task]);
            assert!(c.status.success(), "{:?}", text(&c));
            break;
        }
        assert!(
            state(&conf, dir.path(), &task).is_some() || samples_in(&shard1) < 4,
            "task 1 finished before it could be cancelled half-way"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "task 1 never ran");
        std::thread::sleep(Duration::from_millis(20));
    }
    for t in ["0", "1"] {
        wait_gone(
            &conf,
            dir.path(),
            &format!("{array}_{t}"),
            Duration::from_secs(300),
        );
    }
    // The merge depended on every shard: with one cancelled it never runs (SLURM cancels it
    // once the held task has finished too; see the end).
    assert!(
        !out.join("merged").exists(),
        "the merge ran without shard 1"
    );
    let done = samples_in(&shard1);
    assert!(
        (1..4).contains(&done),
        "shard 1 was cut with {done} of 4 samples"
    );

    // Resubmitted, the task resumes (its finished samples kept) and a new merge follows.
    let (array2, merge2) = submit(&conf, dir.path(), &out, Some("1"));
    wait_gone(&conf, dir.path(), &array2, Duration::from_secs(300));
    // Shard 2 still held: the new merge waits for it instead of failing early.
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        state(&conf, dir.path(), &merge2).is_some(),
        "the resubmitted merge ended before shard 2 ran: {:?}",
        std::fs::read_to_string(
            dir.path()
                .join(format!("isolate-dataset-merge-{merge2}.log"))
        )
    );
    assert!(!out.join("merged").exists(), "merged without shard 2");
    let r = slurm(&conf, dir.path(), "scontrol", &["release", &held]);
    assert!(r.status.success(), "{:?}", text(&r));
    wait_gone(&conf, dir.path(), &array, Duration::from_secs(300));
    wait_gone(&conf, dir.path(), &merge2, Duration::from_secs(120));
    wait_gone(&conf, dir.path(), &merge, Duration::from_secs(60));
    assert!(
        !dir.path()
            .join(format!("isolate-dataset-merge-{merge}.log"))
            .exists(),
        "the first merge ran although shard 1 was cancelled"
    );
    let log = std::fs::read_to_string(dir.path().join(format!("isolate-dataset-{array2}-1.log")))
        .unwrap_or_default();
    assert!(
        log.contains(&format!("({done} resumed)")),
        "the resubmitted task resumed: {log}"
    );
    assert!(
        out.join("merged/manifest.json").exists(),
        "merge log: {:?}",
        std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect::<Vec<_>>()
    );
    assert_same_tree(&out.join("merged"), &dir.path().join("whole"));
}

/// The scripts check every number before any arithmetic: an injected command never runs,
/// and nothing is submitted.
#[test]
fn slurm_settings_that_hide_commands_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let marker = dir.path().join("ran");
    let injected = format!("PWD[$(touch {})0]", marker.display());
    for (script, var) in [
        ("slurm-submit.sh", "SHARDS"),
        ("slurm-submit.sh", "ARRAY"),
        ("slurm-array.sh", "SHARDS"),
        ("slurm-array.sh", "SCENES"),
        ("slurm-array.sh", "SLURM_ARRAY_TASK_ID"),
    ] {
        let o = Command::new(root().join("examples/deploy").join(script))
            .current_dir(dir.path())
            // No sbatch reachable: a refusal must come first.
            .env("PATH", "/usr/bin:/bin")
            .env("SLURM_CONF", "/nonexistent")
            .env("SLURM_ARRAY_TASK_ID", "0")
            .env(var, &injected)
            .output()
            .unwrap();
        let (_, stderr) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{script} {var}: {stderr}");
        assert!(
            stderr.contains("is not a whole number") || stderr.contains("ARRAY="),
            "{stderr}"
        );
        assert!(!marker.exists(), "{script} ran the command in {var}");
    }
    let o = Command::new(root().join("examples/deploy/slurm-submit.sh"))
        .current_dir(dir.path())
        .env("SHARDS", "3")
        .env("ARRAY", "1,5")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("from 0 to 2"), "{:?}", text(&o));
}

/// `slurm-submit.sh` checks every setting the tasks check before it submits anything (no
/// sbatch is reachable here: a refusal must come first), and a shard task never becomes a
/// merge through an exported `MERGE=1`.
#[test]
fn slurm_submit_checks_every_setting_before_submitting_and_tasks_refuse_an_inherited_merge() {
    let dir = tempfile::tempdir().unwrap();
    for (var, value, says) in [
        ("SCENES", "0", "SCENES=0: from 1 to 1000000"),
        ("SCENES", "2000000", "SCENES=2000000: from 1 to 1000000"),
        ("SEED", "-1", "SEED=-1 is not a whole number"),
        ("MERGE_POLL_S", "0", "MERGE_POLL_S=0: from 1 to 3600"),
        ("MERGE_WAIT_S", "x", "MERGE_WAIT_S=x is not a whole number"),
        ("ADAPTER", "vulkan", "ADAPTER=vulkan: auto, gpu or software"),
        (
            "SHARDS",
            "20",
            "SHARDS=20: more shards than the SCENES=10 samples",
        ),
    ] {
        let o = Command::new(root().join("examples/deploy/slurm-submit.sh"))
            .current_dir(dir.path())
            .env("PATH", "/usr/bin:/bin")
            .env("SLURM_CONF", "/nonexistent")
            .env("SCENES", "10")
            .env("SHARDS", "2")
            .env(var, value)
            .output()
            .unwrap();
        let (_, stderr) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{var}={value}: {stderr}");
        assert!(stderr.contains(says), "{var}={value}: {stderr}");
        assert!(stderr.contains("nothing was submitted"), "{stderr}");
    }
    let o = Command::new(root().join("examples/deploy/slurm-array.sh"))
        .current_dir(dir.path())
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("MERGE", "1")
        .env("ISOLATE", "/nonexistent/isolate")
        .output()
        .unwrap();
    let (_, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("MERGE=1 in task 1 of a job array"),
        "{stderr}"
    );
    let submit = std::fs::read_to_string(root().join("examples/deploy/slurm-submit.sh")).unwrap();
    assert!(
        submit.contains("--array=\"$ARRAY\" --export=ALL,MERGE=0"),
        "the shard tasks are submitted with MERGE=0"
    );
}

/// The test cluster refuses a folder its slurm.conf cannot express, before writing anything.
#[test]
fn the_test_cluster_refuses_a_folder_slurm_conf_cannot_hold() {
    let tmp = tempfile::tempdir().unwrap();
    let spaced = tmp.path().join("DIR WITH SPACE");
    let o = Command::new(root().join("scripts/slurm-cluster.sh"))
        .arg("start")
        .arg(&spaced)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(
        text(&o).1.contains("slurm.conf cannot hold"),
        "{:?}",
        text(&o)
    );
    assert!(!spaced.exists());
}

/// The test cluster's daemons (auth/none) listen on 127.0.0.1 only.
#[test]
#[cfg_attr(isolate_skip_slurm, ignore = "needs a SLURM cluster")]
fn the_test_clusters_daemons_listen_on_localhost_only() {
    let conf = cluster();
    let text = std::fs::read_to_string(&conf).unwrap();
    let ports: Vec<u16> = text
        .lines()
        .filter_map(|l| {
            l.strip_prefix("SlurmctldPort=")
                .or_else(|| l.strip_prefix("SlurmdPort="))
        })
        .map(|p| p.trim().parse().unwrap())
        .collect();
    assert_eq!(ports.len(), 2, "{text}");
    let tcp = std::fs::read_to_string("/proc/net/tcp").unwrap();
    for port in ports {
        let listening: Vec<&str> = tcp
            .lines()
            .skip(1)
            .filter_map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                (f.get(3) == Some(&"0A") && f[1].ends_with(&format!(":{port:04X}"))).then_some(f[1])
            })
            .collect();
        assert!(!listening.is_empty(), "nothing listens on {port}");
        assert!(
            listening.iter().all(|a| a.starts_with("0100007F:")),
            "port {port} listens on {listening:?}"
        );
    }
}
