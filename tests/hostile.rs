//! The dataset's readers and writers tried as a hostile user would: export onto its own
//! source, devices, FIFOs and symlinks in samples, a killed export, an export during an
//! extension, shards of another version, floats written again, exact split counts.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::dataset::tree;
use crate::gpu::shared_adapter;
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
fn export_never_destroys_its_source_and_keeps_every_float() {
    if shared_adapter().is_none() {
        return;
    }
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
fn devices_fifos_symlinks_locks_and_other_versions_are_refused_at_once() {
    if shared_adapter().is_none() {
        return;
    }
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
