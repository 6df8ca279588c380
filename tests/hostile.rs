//! The readers and writers tried as a hostile user would: export onto its own source,
//! devices, FIFOs and symlinks in samples, a killed export, an export during an extension,
//! shards of another version, floats written again, exact split counts; outputs that would
//! replace a device, a FIFO or the command's own files, planted locks and output lists,
//! counts beyond their range, paths in a dataset's files that lead outside it, scenes a run
//! skipped.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::dataset::tree;
use crate::util::{isolate, text};

fn make(dir: &Path, out: &str, extra: &[&str]) {
    let mut args = vec![
        "dataset",
        "--scenes",
        "4",
        "--seed",
        "3",
        "--size",
        "32",
        "--planner",
        "paper",
        "--out",
        out,
    ];
    args.extend(extra);
    let o = isolate(dir, &args);
    assert!(o.status.success(), "{:?}", text(&o));
}

fn copy(from: &Path, to: &Path) {
    let o = std::process::Command::new("cp")
        .arg("-a")
        .arg(from)
        .arg(to)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
}

/// Runs isolate and expects a refusal (exit 2) within `within`, naming `needle`.
fn refused(dir: &Path, args: &[&str], needle: &str, within: Duration) -> String {
    let t0 = Instant::now();
    let o = isolate(dir, args);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stdout}{stderr}");
    assert!(stderr.contains(needle), "{args:?}: {stderr}");
    assert!(t0.elapsed() < within, "{args:?} took {:?}", t0.elapsed());
    stderr
}

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// The records of every tar shard under `dir`: (name, bytes).
fn records(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (rel, bytes) in tree(dir) {
        if !rel.ends_with(".tar") {
            continue;
        }
        let mut a = tar::Archive::new(&bytes[..]);
        for e in a.entries().unwrap() {
            let mut e = e.unwrap();
            let name = e.path().unwrap().to_string_lossy().into_owned();
            let mut b = Vec::new();
            std::io::Read::read_to_end(&mut e, &mut b).unwrap();
            out.push((name, b));
        }
    }
    out
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn export_never_destroys_its_source_and_keeps_every_float() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    make(dir, "d", &["--split", "0.5,0.25,0.25"]);
    let before = tree(&dir.join("d"));
    std::os::unix::fs::symlink(dir.join("d"), dir.join("link")).unwrap();
    let quick = Duration::from_secs(30);
    for out in ["d", "link", "d/../d", "./d/", "d/inside"] {
        refused(
            dir,
            &["dataset", "export", "d", "--out", out, "--force"],
            "the dataset being exported",
            quick,
        );
        refused(
            dir,
            &["dataset", "merge", "d", "--out", out, "--force"],
            "a shard being merged",
            quick,
        );
    }
    assert!(before == tree(&dir.join("d")), "the source changed");

    // Exact split counts: 4 samples at 0.5/0.25/0.25 are 2/1/1.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("d/manifest.json")).unwrap()).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    for s in manifest["samples"].as_array().unwrap() {
        *counts
            .entry(s["split"].as_str().unwrap().to_string())
            .or_insert(0) += 1;
    }
    assert_eq!(
        counts,
        [("test", 1), ("train", 2), ("val", 1)]
            .map(|(k, v)| (k.to_string(), v))
            .into_iter()
            .collect()
    );

    // Every record's JSON carries the sample's annotations byte for byte (floats included).
    let o = isolate(dir, &["dataset", "export", "d", "--out", "w"]);
    assert!(o.status.success(), "{:?}", text(&o));
    let mut checked = 0;
    for (name, bytes) in records(&dir.join("w")) {
        let Some(key) = name.strip_suffix(".json") else {
            continue;
        };
        let sample = key.split('-').next().unwrap();
        let source =
            std::fs::read_to_string(dir.join("d/samples").join(sample).join("annotations.json"))
                .unwrap();
        let record: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        for ann in record["annotations"].as_array().unwrap() {
            let text = serde_json::to_string(ann).unwrap();
            assert!(
                source.contains(&text),
                "{name}: {text} is not in the sample's file"
            );
            checked += 1;
        }
    }
    assert!(checked > 10, "{checked} annotations checked");
    // The sample's file, read and written again, is the same bytes.
    let frag = std::fs::read(dir.join("d/samples/000000/annotations.json")).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&frag).unwrap();
    let mut again = serde_json::to_vec(&v).unwrap();
    again.push(b'\n');
    assert!(
        again == frag || again[..again.len() - 1] == frag[..],
        "annotations.json changes when written again"
    );

    // A killed export's temporary file is removed by the next run; --min-visible-px leaves
    // slivers out and says how many.
    // (A split export writes its shards in train/, val/, test/; the top-level case of an
    // unsplit export is the unit test of fsutil::OutputDir.)
    std::fs::write(dir.join("w/train/.shard-000000.tar.Zk3x9Q.tmp"), b"partial").unwrap();
    let o = isolate(
        dir,
        &[
            "dataset",
            "export",
            "d",
            "--out",
            "w",
            "--force",
            "--min-visible-px",
            "40",
        ],
    );
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}{stderr}");
    assert!(!dir.join("w/train/.shard-000000.tar.Zk3x9Q.tmp").exists());
    assert!(stdout.contains("visible pixels left out"), "{stdout}");
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("w/index.json")).unwrap()).unwrap();
    assert_eq!(index["min_visible_px"], 40);
    assert!(index["dataset_shard"].is_null());
    for (name, bytes) in records(&dir.join("w")) {
        if name.ends_with(".json") {
            let record: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            for ann in record["annotations"].as_array().unwrap() {
                assert!(ann["area"].as_f64().is_none_or(|a| a >= 40.0), "{ann}");
            }
        }
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn devices_fifos_symlinks_locks_and_other_versions_are_refused_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    make(dir, "d", &[]);
    let quick = Duration::from_secs(30);
    let victim = "samples/000001/scene.json";

    // A sample file symlinked to /dev/zero, or a FIFO: export and merge refuse it at once;
    // a resume writes the sample again.
    copy(&dir.join("d"), &dir.join("zero"));
    std::fs::remove_file(dir.join("zero").join(victim)).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero").join(victim)).unwrap();
    copy(&dir.join("d"), &dir.join("fifo"));
    std::fs::remove_file(dir.join("fifo").join(victim)).unwrap();
    mkfifo(&dir.join("fifo").join(victim));
    for (src, why) in [("zero", "symbolic link"), ("fifo", "FIFO")] {
        refused(
            dir,
            &["dataset", "export", src, "--out", &format!("{src}-w")],
            why,
            quick,
        );
        refused(
            dir,
            &["dataset", "merge", src, "--out", &format!("{src}-m")],
            why,
            quick,
        );
        assert!(!dir.join(format!("{src}-w")).exists());
        let o = isolate(
            dir,
            &[
                "dataset",
                "--scenes",
                "4",
                "--seed",
                "3",
                "--size",
                "32",
                "--planner",
                "paper",
                "--out",
                src,
            ],
        );
        let (stdout, stderr) = text(&o);
        assert!(o.status.success(), "{stdout}{stderr}");
        assert!(stderr.contains("written again"), "{stdout}{stderr}");
        assert!(std::fs::symlink_metadata(dir.join(src).join(victim))
            .unwrap()
            .is_file());
    }

    // compare reads no device and no FIFO.
    mkfifo(&dir.join("r.json"));
    refused(
        dir,
        &["compare", "/dev/zero", "/dev/zero"],
        "not a regular file",
        quick,
    );
    refused(dir, &["compare", "r.json", "r.json"], "FIFO", quick);

    // An export while another process writes the dataset is refused, naming it.
    {
        let writer = isolate::fsutil::OutputDir::open(
            &dir.join("d"),
            "dataset",
            isolate::fsutil::Policy::Resume,
            false,
        )
        .unwrap();
        refused(
            dir,
            &["dataset", "export", "d", "--out", "during"],
            &format!("pid {}", std::process::id()),
            quick,
        );
        drop(writer);
    }
    assert!(!dir.join("during").exists());

    // Shards of another format or version are not merged.
    for (file, from, to, needle) in [
        (
            "manifest.json",
            "\"version\": \"",
            "\"version\": \"0.0.1-",
            "version",
        ),
        (
            "arguments.json",
            "isolate-dataset/2",
            "isolate-dataset/1",
            "isolate-dataset/1",
        ),
        (
            "manifest.json",
            "isolate-dataset/2",
            "isolate-dataset-foo/7",
            "isolate-dataset-foo/7",
        ),
    ] {
        let other = dir.join("other");
        let _ = std::fs::remove_dir_all(&other);
        copy(&dir.join("d"), &other);
        let p = other.join(file);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains(from), "{file}");
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
        refused(
            dir,
            &["dataset", "merge", "other", "--out", "m"],
            needle,
            quick,
        );
        assert!(!dir.join("m").exists());
    }

    // A shard's export says it is one shard.
    make(dir, "s1", &["--shard", "1/2"]);
    let o = isolate(dir, &["dataset", "export", "s1", "--out", "s1-w"]);
    assert!(o.status.success(), "{:?}", text(&o));
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("s1-w/index.json")).unwrap()).unwrap();
    assert_eq!(
        index["dataset_shard"],
        serde_json::json!({"index": 1, "count": 2})
    );
    assert_eq!(index["samples"], 2);
}

/// Nothing isolate writes replaces a node that is not a regular file, with or without
/// --force: a FIFO, a folder, a symlink to a device; an output that would overwrite the
/// command's own files or read them back is refused. (A symlink to /dev/null stands in for
/// /dev/null itself, which a broken build run as root would replace.)
#[test]
fn outputs_never_replace_devices_fifos_or_their_own_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let quick = Duration::from_secs(30);
    mkfifo(&dir.join("fifo"));
    std::fs::create_dir(dir.join("folder")).unwrap();
    std::os::unix::fs::symlink("/dev/null", dir.join("to-null")).unwrap();
    for (target, what) in [
        ("fifo", "a FIFO, not a regular file"),
        ("folder", "a folder, not a regular file"),
        ("to-null", "a symbolic link to a character device"),
    ] {
        for force in [false, true] {
            let mut args = vec!["robot", "--urdf", target];
            let mut random = vec!["scenes", "random", "--out", target];
            if force {
                args.push("--force");
                random.push("--force");
            }
            refused(dir, &args, what, quick);
            refused(dir, &random, what, quick);
        }
    }
    let fifo = std::fs::symlink_metadata(dir.join("fifo")).unwrap();
    assert!(std::os::unix::fs::FileTypeExt::is_fifo(&fifo.file_type()));
    assert!(std::fs::symlink_metadata(dir.join("to-null"))
        .unwrap()
        .is_symlink());
    std::fs::create_dir(dir.join("rd")).unwrap();
    for urdf in ["rd/robot.json", "rd/.isolate-output.json", "rd/x.urdf"] {
        refused(
            dir,
            &["robot", "--out", "rd", "--urdf", urdf, "--force"],
            "is inside --out rd",
            quick,
        );
    }
    assert_eq!(std::fs::read_dir(dir.join("rd")).unwrap().count(), 0);
}

/// A FIFO, a device or a symlink planted as an output folder's lock or list, or as the lock
/// of a dataset being read, is refused at once, naming it, and left where it is.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn planted_locks_and_output_lists_are_refused_at_once_and_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let quick = Duration::from_secs(30);
    let scene = crate::util::root().join("assets/scenes/paper-01.json");
    let scene = scene.to_string_lossy().into_owned();
    for (name, plant, says) in [
        (
            ".isolate-output.json",
            "fifo",
            "not a regular file (a FIFO)",
        ),
        (
            ".isolate-output.json",
            "zero",
            "a symbolic link (to /dev/zero)",
        ),
        (
            ".isolate.lock",
            "fifo",
            "a FIFO, not the lock file isolate writes",
        ),
    ] {
        let out = dir.join(format!("{plant}{name}"));
        std::fs::create_dir(&out).unwrap();
        let node = out.join(name);
        if plant == "fifo" {
            mkfifo(&node);
        } else {
            std::os::unix::fs::symlink("/dev/zero", &node).unwrap();
        }
        let out_s = out.to_string_lossy().into_owned();
        for args in [
            vec![
                "run",
                "--planner",
                "paper",
                "--scene",
                &scene,
                "--out",
                &out_s,
            ],
            vec!["dataset", "--scenes", "1", "--size", "32", "--out", &out_s],
        ] {
            refused(dir, &args, says, quick);
            assert!(
                std::fs::symlink_metadata(&node).is_ok(),
                "{args:?} removed the planted {name}"
            );
        }
    }
    make(dir, "d", &[]);
    mkfifo(&dir.join("d/.isolate.lock"));
    for _ in 0..2 {
        refused(
            dir,
            &["dataset", "export", "d", "--out", "w"],
            "a FIFO, not the lock file isolate writes",
            quick,
        );
    }
    assert!(std::fs::symlink_metadata(dir.join("d/.isolate.lock")).is_ok());
}

/// Counts are capped where they are parsed: refused at once, naming the range, with nothing
/// allocated for them and nothing written.
#[test]
fn counts_beyond_their_range_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let quick = Duration::from_secs(30);
    let max = "18446744073709551615";
    let shard = format!("0/{max}");
    for (args, says) in [
        (
            vec!["dataset", "--scenes", "4294967296", "--out", "d"],
            "at most 1000000 samples",
        ),
        (
            vec!["dataset", "--scenes", max, "--shard", &shard, "--out", "d"],
            "at most 100000 shards",
        ),
        (
            vec!["dataset", "--scenes", "3", "--shard", "0/5", "--out", "d"],
            "more shards than the 3 samples",
        ),
        (
            vec!["bench", "physics", "--runs", max],
            "is not in 1..=1000",
        ),
        (
            vec!["bench", "memory", "--episodes", max],
            "is not in 100..=100000",
        ),
        (
            vec!["bench", "dataset", "--samples", max],
            "is not in 1..=100000",
        ),
    ] {
        refused(dir, &args, says, quick);
    }
    assert_eq!(
        std::fs::read_dir(dir).unwrap().count(),
        0,
        "something was written"
    );
}

/// Export reads nothing outside the dataset: an image `state` naming an absolute path (with
/// the sample's checksum line updated to match) and a symlinked `samples` are refused.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn export_reads_nothing_outside_the_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let quick = Duration::from_secs(60);
    make(dir, "d", &[]);
    copy(&dir.join("d"), &dir.join("abs"));
    let sample = dir.join("abs/samples/000000");
    let path = sample.join("annotations.json");
    let mut frag: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    frag["images"][0]["state"] = serde_json::Value::from("/etc/passwd#");
    let bytes = serde_json::to_vec(&frag).unwrap();
    std::fs::write(&path, &bytes).unwrap();
    // The checksum record updated to the new bytes, as a forger would.
    let record = sample.join("files.sha256");
    let hex: String = {
        use sha2::Digest as _;
        sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    };
    let text_before = std::fs::read_to_string(&record).unwrap();
    let updated: String = text_before
        .lines()
        .map(|l| match l.split_once("  ") {
            Some((_, "annotations.json")) => format!("{hex}  annotations.json\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&record, updated).unwrap();
    refused(
        dir,
        &["dataset", "export", "abs", "--out", "abs-w"],
        "must be plain names",
        quick,
    );

    copy(&dir.join("d"), &dir.join("linked"));
    std::fs::rename(dir.join("linked/samples"), dir.join("elsewhere")).unwrap();
    std::os::unix::fs::symlink(dir.join("elsewhere"), dir.join("linked/samples")).unwrap();
    refused(
        dir,
        &["dataset", "export", "linked", "--out", "linked-w"],
        "its `samples` is not the folder isolate writes",
        quick,
    );
    assert!(!dir.join("abs-w").exists() && !dir.join("linked-w").exists());
}

/// A run lists the scene files it skipped in results.json, report.md and report.html, and
/// refuses an --out that is the folder of its scenes.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn skipped_scenes_are_reported_and_a_scene_folder_is_not_an_output() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::create_dir(dir.join("rs")).unwrap();
    let o = isolate(
        dir,
        &[
            "scenes",
            "random",
            "--seed",
            "2",
            "--bricks",
            "4",
            "--out",
            "rs/a.json",
        ],
    );
    assert!(o.status.success(), "{:?}", text(&o));
    std::fs::write(dir.join("rs/b.json"), "{ not a scene").unwrap();
    refused(
        dir,
        &[
            "run",
            "--planner",
            "paper",
            "--scene",
            "rs",
            "--out",
            "rs",
            "--force",
        ],
        "is the folder of the scenes",
        Duration::from_secs(30),
    );
    let o = isolate(
        dir,
        &["run", "--planner", "paper", "--scene", "rs", "--out", "out"],
    );
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/results.json")).unwrap()).unwrap();
    let skipped = results["skipped_scenes"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert!(skipped[0]["file"].as_str().unwrap().ends_with("b.json"));
    for report in ["report.md", "report.html"] {
        let text = std::fs::read_to_string(dir.join("out").join(report)).unwrap();
        assert!(
            text.contains("Skipped scenes") && text.contains("b.json"),
            "{report}"
        );
    }
}
