//! The dataset generator: shards, merge, resume after kill -9, refusal, COCO in pycocotools.

use std::collections::BTreeMap;
use std::path::Path;

use crate::util::{isolate, root, text};

/// Every file under `dir`, by relative path.
pub(crate) fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// The same files with the same bytes, but for the list of what the program wrote, which
/// names the command that wrote it (`dataset` or `dataset merge`).
pub(crate) fn assert_same_tree(a: &Path, b: &Path) {
    let (mut ta, mut tb) = (tree(a), tree(b));
    let (la, lb) = (
        ta.remove(".isolate-output.json"),
        tb.remove(".isolate-output.json"),
    );
    assert!(la.is_some() && lb.is_some());
    let ka: Vec<&String> = ta.keys().collect();
    let kb: Vec<&String> = tb.keys().collect();
    assert_eq!(ka, kb, "file lists differ");
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs");
    }
}

const ARGS: [&str; 6] = ["dataset", "--scenes", "6", "--seed", "11", "--size"];

fn dataset(dir: &Path, out: &str, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<&str> = ARGS.to_vec();
    args.extend(["64", "--planner", "paper", "--out", out]);
    args.extend(extra);
    isolate(dir, &args)
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn three_shards_merged_equal_one_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dataset(dir.path(), "whole", &[]);
    assert!(whole.status.success(), "{:?}", text(&whole));
    for k in 0..3 {
        let shard = format!("{k}/3");
        let out = dataset(dir.path(), &format!("shard{k}"), &["--shard", &shard]);
        assert!(out.status.success(), "{:?}", text(&out));
    }
    let merged = isolate(
        dir.path(),
        &[
            "dataset", "merge", "shard0", "shard1", "shard2", "--out", "merged",
        ],
    );
    assert!(merged.status.success(), "{:?}", text(&merged));
    assert_same_tree(&dir.path().join("whole"), &dir.path().join("merged"));
    // A restarted merge job finds its own complete output and succeeds without writing.
    let before = tree(&dir.path().join("merged"));
    let again = isolate(
        dir.path(),
        &[
            "dataset", "merge", "shard0", "shard1", "shard2", "--out", "merged",
        ],
    );
    let (stdout, stderr) = text(&again);
    assert!(again.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("already holds"), "{stdout}");
    assert!(before == tree(&dir.path().join("merged")));
    // A corrupt shard sample stops the merge, named.
    std::fs::write(dir.path().join("shard1/samples/000001/scene.json"), b"{}").unwrap();
    let corrupt = isolate(
        dir.path(),
        &[
            "dataset", "merge", "shard0", "shard1", "shard2", "--out", "merged2",
        ],
    );
    let (_, stderr) = text(&corrupt);
    assert_eq!(corrupt.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("000001 fails its checksums"), "{stderr}");
    let missing = isolate(
        dir.path(),
        &["dataset", "merge", "shard0", "shard2", "--out", "partial"],
    );
    assert_eq!(missing.status.code(), Some(2));
    assert!(
        text(&missing).1.contains("in no shard"),
        "{:?}",
        text(&missing)
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_run_killed_midway_and_resumed_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dataset(dir.path(), "whole", &[]);
    assert!(whole.status.success(), "{:?}", text(&whole));
    let mut args: Vec<&str> = ARGS.to_vec();
    args.extend(["64", "--planner", "paper", "--out", "killed"]);
    let mut child = crate::util::command(dir.path(), &args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = dir.path().join("killed/samples/000000");
    let t0 = std::time::Instant::now();
    while !first.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !dir.path().join("killed/manifest.json").exists(),
        "killed before the end"
    );
    let resumed = dataset(dir.path(), "killed", &[]);
    let (stdout, stderr) = text(&resumed);
    assert!(resumed.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("resumed"), "{stdout}");
    // A stale temporary folder from the kill would differ: none may remain.
    assert_same_tree(&dir.path().join("whole"), &dir.path().join("killed"));
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn another_dataset_in_out_is_refused_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    assert!(dataset(dir.path(), "d", &[]).status.success());
    let other = isolate(
        dir.path(),
        &[
            "dataset", "--scenes", "2", "--seed", "12", "--size", "64", "--out", "d",
        ],
    );
    let (_, stderr) = text(&other);
    assert_eq!(other.status.code(), Some(2));
    assert!(
        stderr.contains("other arguments") && stderr.contains("--force"),
        "{stderr}"
    );
    let forced = isolate(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "2",
            "--seed",
            "12",
            "--size",
            "64",
            "--planner",
            "paper",
            "--out",
            "d",
            "--force",
        ],
    );
    assert!(forced.status.success(), "{:?}", text(&forced));
    assert_eq!(
        std::fs::read_dir(dir.path().join("d/samples"))
            .unwrap()
            .count(),
        2
    );
    std::fs::write(dir.path().join("file"), b"x").unwrap();
    let bad = isolate(
        dir.path(),
        &["dataset", "--scenes", "1", "--out", "file/sub"],
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad).1.contains("file/sub"), "{:?}", text(&bad));
}

/// The WebDataset export, read with the `webdataset` package, holds every image of the
/// COCO files with the same bytes and records; the same dataset exports to the same bytes.
#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_webdataset),
    ignore = "needs the GPU and webdataset"
)]
fn a_webdataset_export_round_trips_through_the_webdataset_package() {
    let python = crate::gate::python_with("webdataset", "ISOLATE_WEBDATASET");
    let dir = tempfile::tempdir().unwrap();
    let made = isolate(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "4",
            "--seed",
            "2",
            "--size",
            "32",
            "--planner",
            "paper",
            "--split",
            "0.5,0.25,0.25",
            "--out",
            "d",
        ],
    );
    assert!(made.status.success(), "{:?}", text(&made));
    for out in ["w1", "w2"] {
        let exported = isolate(
            dir.path(),
            &[
                "dataset",
                "export",
                "d",
                "--format",
                "webdataset",
                "--shard-size",
                "7",
                "--out",
                out,
            ],
        );
        assert!(exported.status.success(), "{:?}", text(&exported));
    }
    let check = std::process::Command::new(&python)
        .arg(root().join("tests/wds_check.py"))
        .arg(dir.path().join("d"))
        .arg(dir.path().join("w1"))
        .output()
        .unwrap();
    let (stdout, stderr) = text(&check);
    assert!(check.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("ok:"), "{stdout}");
    assert_same_tree(&dir.path().join("w1"), &dir.path().join("w2"));
    // An unfinished dataset is refused, with nothing written.
    std::fs::remove_file(dir.path().join("d/manifest.json")).unwrap();
    let unfinished = isolate(dir.path(), &["dataset", "export", "d", "--out", "w3"]);
    assert_eq!(unfinished.status.code(), Some(2));
    assert!(
        text(&unfinished).1.contains("not finished"),
        "{:?}",
        text(&unfinished)
    );
    assert!(!dir.path().join("w3").exists());
}

/// pycocotools loads the annotations and agrees on every mask area. Built with
/// `ISOLATE_PYCOCOTOOLS=require` (CI), it fails without pycocotools; otherwise it is ignored.
#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_pycocotools),
    ignore = "needs the GPU and pycocotools"
)]
fn annotations_load_in_pycocotools_with_the_same_mask_areas() {
    let python = crate::gate::python_with("pycocotools", "ISOLATE_PYCOCOTOOLS");
    let dir = tempfile::tempdir().unwrap();
    let check = |dataset: &str, file: &str| {
        let check = std::process::Command::new(&python)
            .arg(root().join("tests/coco_check.py"))
            .arg(dir.path().join(dataset))
            .arg(file)
            .output()
            .unwrap();
        let (stdout, stderr) = text(&check);
        assert!(check.status.success(), "{dataset}/{file}: {stdout}{stderr}");
        assert!(stdout.contains("ok:"), "{stdout}");
        stdout
    };
    // Every state, uncompressed RLE, one annotations.json.
    let out = isolate(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "3",
            "--seed",
            "5",
            "--every-step",
            "--planner",
            "paper",
            "--out",
            "d",
        ],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    let stdout = check("d", "annotations.json");
    assert!(stdout.contains("AP bbox 1.0 segm 1.0"), "{stdout}");
    // Compressed RLE and a split: each split file on its own.
    let out = isolate(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "6",
            "--seed",
            "6",
            "--planner",
            "paper",
            "--size",
            "64",
            "--rle",
            "compressed",
            "--split",
            "0.5,0.25,0.25",
            "--amodal",
            "--distractors",
            "4",
            "--out",
            "s",
        ],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    assert!(!dir.path().join("s/annotations.json").exists());
    let mut amodal = 0;
    for split in ["train", "val", "test"] {
        let stdout = check("s", &format!("annotations/{split}.json"));
        let n = stdout
            .split(" with amodal masks")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|n| n.parse::<usize>().ok());
        amodal += n.unwrap_or(0);
    }
    assert!(amodal > 0, "no amodal masks checked");
    let distractors: usize = ["train", "val", "test"]
        .iter()
        .map(|split| {
            let text =
                std::fs::read_to_string(dir.path().join(format!("s/annotations/{split}.json")))
                    .unwrap();
            text.matches("\"category_id\":4,").count()
        })
        .sum();
    assert!(distractors > 0, "no distractor annotations");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn bench_dataset_reports_the_merge_peak_against_the_steady_state() {
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(
        dir.path(),
        &[
            "bench",
            "dataset",
            "--samples",
            "2",
            "--planner",
            "paper",
            "--json",
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], "isolate-bench/1");
    assert_eq!(v["bench"], "dataset");
    assert!(v["annotations_bytes"].as_u64().unwrap() > 0, "{v}");
    assert!(v["rss_kb_before_merge"].as_u64().unwrap() > 0, "{v}");
    if let Some(ratio) = v["merge_peak_over_steady"].as_f64() {
        assert!((0.5..10.0).contains(&ratio), "{v}");
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_larger_scenes_adds_samples_and_a_smaller_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str, n: &str| {
        isolate(
            dir.path(),
            &[
                "dataset",
                "--scenes",
                n,
                "--seed",
                "9",
                "--size",
                "32",
                "--planner",
                "paper",
                "--out",
                out,
            ],
        )
    };
    assert!(run("grown", "3").status.success());
    let grown = run("grown", "5");
    let (stdout, stderr) = text(&grown);
    assert!(grown.status.success(), "{stderr}");
    assert!(stdout.contains("5 samples (3 resumed)"), "{stdout}");
    assert!(run("fresh", "5").status.success());
    // The same samples and annotations as a dataset made at 5 at once.
    let (a, b) = (
        tree(&dir.path().join("grown")),
        tree(&dir.path().join("fresh")),
    );
    for (k, v) in &b {
        if k.starts_with("samples/") || k == "annotations.json" {
            assert!(a.get(k) == Some(v), "{k} differs");
        }
    }
    let manifest: serde_json::Value = serde_json::from_slice(&a["manifest.json"]).unwrap();
    assert_eq!(manifest["extended_from"], serde_json::json!([3]));
    let card = String::from_utf8_lossy(&a["README.md"]).into_owned();
    assert!(card.contains("Extended from 3 samples"), "{card}");
    let smaller = run("grown", "4");
    let (_, stderr) = text(&smaller);
    assert_eq!(smaller.status.code(), Some(2));
    assert!(stderr.contains("would leave some out"), "{stderr}");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_split_is_the_same_whatever_the_sharding() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str, shard: Option<&str>| {
        let mut args = vec![
            "dataset",
            "--scenes",
            "8",
            "--seed",
            "4",
            "--size",
            "32",
            "--planner",
            "paper",
            "--states",
            "initial,final",
            "--split",
            "0.5,0.25,0.25",
            "--out",
            out,
        ];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let o = isolate(dir.path(), &args);
        assert!(o.status.success(), "{:?}", text(&o));
    };
    run("whole", None);
    run("a", Some("0/2"));
    run("b", Some("1/2"));
    let merged = isolate(dir.path(), &["dataset", "merge", "a", "b", "--out", "m"]);
    assert!(merged.status.success(), "{:?}", text(&merged));
    assert_same_tree(&dir.path().join("whole"), &dir.path().join("m"));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("whole/manifest.json")).unwrap())
            .unwrap();
    let splits: Vec<&str> = manifest["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["split"].as_str().unwrap())
        .collect();
    assert_eq!(splits.len(), 8);
    assert!(splits.contains(&"train"), "{splits:?}");
    // A shard's manifest gives its samples the splits the whole dataset gives them.
    let shard: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("b/manifest.json")).unwrap())
            .unwrap();
    for s in shard["samples"].as_array().unwrap() {
        let k = s["index"].as_u64().unwrap() as usize;
        assert_eq!(s["split"].as_str().unwrap(), splits[k]);
    }
}

/// A sample's image quality is that of its own annotated views: `episode.json`'s quality
/// before and after is the quality each image record of the first and last states carries
/// (the sample's cameras, not the default rig), and each camera's visibility is the object
/// of interest's visible fraction in that image's annotations (its visible pixels over its
/// amodal mask's).
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_samples_quality_is_that_of_its_annotated_views() {
    let dir = tempfile::tempdir().unwrap();
    let out = dataset(dir.path(), "d", &["--states", "initial,pushes,final"]);
    assert!(out.status.success(), "{:?}", text(&out));
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
    };
    let mut checked = 0;
    for k in 0..6 {
        let sample = dir.path().join("d/samples").join(format!("{k:06}"));
        let episode = read(&sample.join("episode.json"));
        let coco = read(&sample.join("annotations.json"));
        let images = coco["images"].as_array().unwrap();
        let states: Vec<&str> = images
            .iter()
            .map(|i| i["state"].as_str().unwrap())
            .collect();
        for (key, state) in [
            ("quality_before", "initial"),
            ("quality_after", states[states.len() - 1]),
        ] {
            let views: Vec<&serde_json::Value> =
                images.iter().filter(|i| i["state"] == state).collect();
            let cameras = episode[key]["cameras"].as_array().unwrap();
            assert_eq!(cameras.len(), views.len(), "sample {k} {key}");
            for (camera, image) in cameras.iter().zip(&views) {
                assert_eq!(*camera, image["quality"], "sample {k} {key}");
                let interest = coco["annotations"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|a| a["image_id"] == image["id"] && a["category_id"] == 1);
                if let Some(a) = interest {
                    let fraction = a["visible_fraction"].as_f64().unwrap();
                    let visibility = camera["visibility"].as_f64().unwrap();
                    assert!(
                        (fraction - visibility).abs() < 1e-5,
                        "sample {k} {key}: {fraction} against {visibility}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 24, "{checked} views checked");
}
