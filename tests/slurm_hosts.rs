//! The SLURM job array on a cluster of three hosts that loses one mid-array
//! (`scripts/slurm-netns-cluster.sh`: network namespaces with addresses of their own, a
//! slurmctld and three slurmd on one shared folder): SLURM marks the lost node down,
//! requeues its shard on another, the shard resumes, and the merged dataset equals an
//! unsharded run byte for byte.
//!
//! Needs root and network namespaces: built with `ISOLATE_NETNS_TESTS=require`, it runs
//! and fails without them (`scripts/test.sh` sets it where `ip netns add` works); unset or
//! `skip`, it is ignored (`tests/gate.rs`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::dataset::assert_same_tree;
use crate::slurm::{samples_in, UNSHARDED};
use crate::util::{isolate, root, text};

/// Whether namespaces can be made here (root, `ip netns`).
fn namespaces_work() -> bool {
    let name = format!("isolate-probe-{}", std::process::id());
    let made = Command::new("ip")
        .args(["netns", "add", &name])
        .output()
        .is_ok_and(|o| o.status.success());
    if made {
        let _ = Command::new("ip").args(["netns", "del", &name]).output();
    }
    made
}

/// The cluster, stopped (every process killed, every namespace removed) when dropped.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn script() -> PathBuf {
        root().join("scripts/slurm-netns-cluster.sh")
    }

    fn start(dir: &Path, nodes: usize) -> Cluster {
        let o = Command::new(Self::script())
            .args([
                "start".as_ref(),
                dir.as_os_str(),
                nodes.to_string().as_ref(),
            ])
            .output()
            .unwrap();
        let cluster = Cluster {
            dir: dir.to_path_buf(),
        };
        assert!(
            o.status.success(),
            "the cluster did not start: {:?}",
            text(&o)
        );
        cluster
    }

    /// `program args` where the controller is, with the cluster's SLURM_CONF, in `cwd`.
    fn ctl(&self, cwd: &Path, envs: &[(&str, &str)], program: &str, args: &[&str]) -> Output {
        let mut cmd = Command::new(Self::script());
        cmd.arg("ctl").arg(&self.dir).arg("env");
        for (k, v) in envs {
            cmd.arg(format!("{k}={v}"));
        }
        cmd.arg(program).args(args).current_dir(cwd);
        cmd.output().unwrap()
    }

    fn lose(&self, node: usize) {
        let o = Command::new(Self::script())
            .arg("lose")
            .arg(&self.dir)
            .arg(node.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "{:?}", text(&o));
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(Self::script())
            .arg("stop")
            .arg(&self.dir)
            .output();
    }
}

fn squeue(c: &Cluster, cwd: &Path, job: &str, format: &str) -> Option<String> {
    let o = c.ctl(cwd, &[], "squeue", &["-h", "-j", job, "-o", format]);
    let s = String::from_utf8_lossy(&o.stdout).trim().to_string();
    (!s.is_empty()).then_some(s)
}

#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_netns),
    ignore = "needs the GPU and network namespaces"
)]
fn a_cluster_of_three_hosts_that_loses_one_mid_array_still_delivers_the_dataset() {
    assert!(
        namespaces_work(),
        "`ip netns add` fails here (root and network namespaces are needed): build the tests with ISOLATE_NETNS_TESTS=skip"
    );
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let whole = isolate(dir, &UNSHARDED);
    assert!(whole.status.success(), "{:?}", text(&whole));

    let cluster = Cluster::start(&dir.join("cluster"), 3);
    let out = dir.join("slurm");
    let out_s = out.to_string_lossy().into_owned();
    let bin = env!("CARGO_BIN_EXE_isolate");
    let submit = root().join("examples/deploy/slurm-submit.sh");
    let o = cluster.ctl(
        dir,
        &[
            ("SCENES", "12"),
            ("SEED", "5"),
            ("SHARDS", "3"),
            ("OUT", &out_s),
            ("ISOLATE", bin),
            ("ADAPTER", "software"),
            ("DATASET_ARGS", "--size 64 --planner paper"),
            // A task a host (each has this machine's CPUs), requeued if its host is lost.
            ("SBATCH_OPTS", "--cpus-per-task=2 --mem=1G --requeue"),
            ("MERGE_POLL_S", "1"),
        ],
        &submit.to_string_lossy(),
        &[],
    );
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}{stderr}");
    let array = stdout
        .lines()
        .find_map(|l| l.strip_prefix("shards: job array "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("no array id in {stdout}"))
        .to_string();
    let merge = stdout
        .lines()
        .find_map(|l| l.strip_prefix("merge: job "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("no merge id in {stdout}"))
        .to_string();

    // Lose the host of task 1 once that shard has written a sample, before its last.
    let task = format!("{array}_1");
    let shard1 = out.join("shard-1");
    let t0 = Instant::now();
    let node = loop {
        let running = squeue(&cluster, dir, &task, "%T").is_some_and(|s| s == "RUNNING");
        if running && (1..4).contains(&samples_in(&shard1)) {
            let host = squeue(&cluster, dir, &task, "%N").unwrap_or_default();
            let k: usize = host
                .strip_prefix("node")
                .and_then(|k| k.parse().ok())
                .unwrap_or_else(|| panic!("task 1 runs on {host:?}"));
            cluster.lose(k);
            break k;
        }
        assert!(
            samples_in(&shard1) < 4,
            "task 1 finished before its host could be lost"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "task 1 never ran");
        std::thread::sleep(Duration::from_millis(20));
    };
    let lost_at = Instant::now();
    let cut_at = samples_in(&shard1);

    // SLURM marks the host down, requeues the task on another, and the merge follows.
    let within = Duration::from_secs(600);
    let (mut down_s, mut rerun_s, mut shard_s) = (None, None, None);
    while squeue(&cluster, dir, &merge, "%T").is_some() {
        assert!(
            lost_at.elapsed() < within,
            "the merge is still {:?} {within:?} after node{node} was lost",
            squeue(&cluster, dir, &merge, "%T")
        );
        let now_s = lost_at.elapsed().as_secs_f64();
        if down_s.is_none() {
            let o = cluster.ctl(
                dir,
                &[],
                "sinfo",
                &["-h", "-n", &format!("node{node}"), "-o", "%T"],
            );
            if String::from_utf8_lossy(&o.stdout).contains("down") {
                down_s = Some(now_s);
            }
        } else if rerun_s.is_none() {
            if squeue(&cluster, dir, &task, "%T").is_some_and(|s| s == "RUNNING") {
                rerun_s = Some(now_s);
            }
        } else if shard_s.is_none() && shard1.join("manifest.json").exists() {
            shard_s = Some(now_s);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let recovered_s = lost_at.elapsed().as_secs_f64();
    let job = cluster.ctl(dir, &[], "scontrol", &["show", "job", &task]);
    let job = String::from_utf8_lossy(&job.stdout).into_owned();
    assert!(job.contains("Restarts=1"), "task 1 was not requeued: {job}");
    let nodes = cluster.ctl(dir, &[], "sinfo", &["-h", "-N", "-o", "%N %T"]);
    let nodes = String::from_utf8_lossy(&nodes.stdout).into_owned();
    assert!(
        nodes
            .lines()
            .any(|l| l.starts_with(&format!("node{node} ")) && l.contains("down")),
        "node{node} is not marked down: {nodes}"
    );
    let log = std::fs::read_to_string(dir.join(format!("isolate-dataset-{array}-1.log")))
        .unwrap_or_default();
    assert!(
        log.contains("resumed"),
        "the requeued task did not resume: {log}"
    );
    assert!(
        out.join("merged/manifest.json").exists(),
        "no merged dataset; files: {:?}",
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect::<Vec<_>>()
    );
    assert_same_tree(&out.join("merged"), &dir.join("whole"));
    let at = |t: Option<f64>| t.map_or("-".to_string(), |t| format!("{t:.1} s"));
    eprintln!(
        "three hosts, node{node} lost with {cut_at} of 4 samples of shard 1 written: marked down after {}, task 1 running again after {}, shard 1 complete after {}, the merged dataset after {recovered_s:.1} s",
        at(down_s),
        at(rerun_s),
        at(shard_s)
    );
}
