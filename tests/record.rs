//! rerun recordings (`--rerun`, the `rerun` feature), read back with the `rerun-sdk` Python
//! package (`tests/rrd_check.py`): the entity tree, a frame per physics step in every push,
//! a recording id per episode, the same content for the same episode, and a dataset
//! sample's segmentation images equal to its ID PNGs. The refusals of bad `--rerun` paths
//! are checked in every build.

#[cfg(feature = "rerun")]
use std::path::Path;

#[cfg(feature = "rerun")]
use crate::util::root;
use crate::util::{isolate, text};

/// `tests/rrd_check.py` on `file` (extra arguments after it), its JSON.
#[cfg(feature = "rerun")]
fn read_back(python: &str, file: &Path, extra: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(python)
        .arg(root().join("tests/rrd_check.py"))
        .arg(file)
        .args(extra)
        .output()
        .expect("run the rerun-sdk checker");
    crate::util::checker_json(&out).0
}

#[cfg(feature = "rerun")]
fn paper_01() -> String {
    root()
        .join("assets/scenes/paper-01.json")
        .to_string_lossy()
        .into_owned()
}

/// `isolate run --out r --rerun r/run.rrd` on paper-01 with the paper's planner: one
/// recording `paper-01/paper` holding the world, the robot's URDF tree, the four cameras'
/// images and pinholes, the regions, the pushes, the planner's log and the metrics; every
/// push a frame per physics step for the arm and the bricks; and a second run elsewhere
/// records the same content (apart from row ids and wall-clock times).
#[cfg(feature = "rerun")]
#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_rerun),
    ignore = "needs the GPU and rerun-sdk"
)]
fn a_run_recording_plays_every_push_back_step_by_step_and_is_deterministic() {
    let python = crate::gate::python_with("rerun", "ISOLATE_RERUN");
    let dir = tempfile::tempdir().unwrap();
    let scene = paper_01();
    let args = |out: &[&'static str]| -> Vec<String> {
        let mut a: Vec<String> = ["run", "--planner", "paper", "--scene", &scene, "--json"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(out.iter().map(|s| s.to_string()));
        a
    };
    let first = args(&["--out", "r", "--rerun", "r/run.rrd"]);
    let out = isolate(
        dir.path(),
        &first.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(out.status.success(), "{:?}", text(&out));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pushes = run["episodes"][0]["pushes"].as_array().unwrap().len();
    assert!(pushes > 0, "paper-01 takes pushes");
    // The recording is one of the run's files: a later --force run replaces it.
    let manifest = std::fs::read_to_string(dir.path().join("r/.isolate-output.json")).unwrap();
    assert!(manifest.contains("\"run.rrd\""), "{manifest}");
    std::fs::create_dir(dir.path().join("elsewhere")).unwrap();
    let second = args(&["--rerun", "elsewhere/again.rrd"]);
    let again = isolate(
        dir.path(),
        &second.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(again.status.success(), "{:?}", text(&again));

    let a = read_back(&python, &dir.path().join("r/run.rrd"), &[]);
    let b = read_back(&python, &dir.path().join("elsewhere/again.rrd"), &[]);
    let recordings = a["recordings"].as_array().unwrap();
    assert_eq!(recordings.len(), 1);
    let rec = &recordings[0];
    assert_eq!(rec["id"], "paper-01/paper");
    assert_eq!(rec["application_id"], "isolate");
    assert_eq!(
        rec["digest"], b["recordings"][0]["digest"],
        "the same episode records the same content"
    );
    let entities: Vec<&str> = rec["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    let arm = "/world/robot/base_link/arm_link_0/arm_link_1";
    for wanted in [
        "/world",
        "/world/table",
        "/world/bricks/00",
        arm,
        "/world/robot/base_link/arm_link_0/arm_link_1/arm_link_2/arm_link_3/arm_link_4/arm_link_5/gripper_palm_link/gripper_finger_link_l/shape",
        "/world/cameras/top",
        "/world/cameras/top/colour",
        "/world/cameras/top/ids",
        "/world/cameras/top/depth",
        "/world/cameras/eval-3/ids",
        "/world/cameras/top/regions",
        "/world/push/planned",
        "/world/push/swept",
        "/log/planner",
        "/metrics/noise_left",
        "/metrics/success_pct",
        "/urdf",
        "/__properties",
    ] {
        assert!(entities.contains(&wanted), "{wanted} missing from {entities:?}");
    }
    let rows = &rec["rows"];
    // A frame per physics step: the rows of push k span its simulated time at the
    // physics rate, plus the state after it.
    let dt_ns = isolate::physics::PhysicsConfig::default().dt_s as f64 * 1e9;
    let at = |entity: &str, push: usize| rows[entity][push.to_string()].clone();
    for k in 1..=pushes {
        let (before, now) = (at(arm, k - 1), at(arm, k));
        let span_ns = now["max_ns"].as_f64().unwrap() - before["max_ns"].as_f64().unwrap();
        let steps = (span_ns / dt_ns).round() as u64;
        assert!(steps > 100, "push {k}: {steps} steps");
        assert_eq!(now["rows"].as_u64().unwrap(), steps + 1, "push {k}: {now}");
        assert_eq!(at("/log/planner", k)["rows"], 1, "push {k}");
        assert_eq!(at("/world/push/planned", k)["rows"], 1, "push {k}");
        assert_eq!(at("/world/cameras/top/ids", k)["rows"], 1, "push {k}");
        assert_eq!(at("/metrics/noise_left", k)["rows"], 1, "push {k}");
    }
    assert_eq!(at("/world/cameras/top/ids", 0)["rows"], 1);
    assert!(rows[arm].get((pushes + 1).to_string()).is_none());
}

/// `isolate dataset --rerun`: every sample folder holds `recording.rrd` (in its checksums),
/// and the recording's top segmentation image of the first state is the sample's ID PNG.
#[cfg(feature = "rerun")]
#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_rerun),
    ignore = "needs the GPU and rerun-sdk"
)]
fn a_dataset_samples_recording_shows_its_own_id_images() {
    let python = crate::gate::python_with("rerun", "ISOLATE_RERUN");
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "1",
            "--seed",
            "7",
            "--planner",
            "paper",
            "--out",
            "d",
            "--rerun",
        ],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    let sample = dir.path().join("d/samples/000000");
    let sums = std::fs::read_to_string(sample.join("files.sha256")).unwrap();
    assert!(sums.contains("recording.rrd"), "{sums}");
    let episode: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sample.join("episode.json")).unwrap()).unwrap();
    let scene: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sample.join("scene.json")).unwrap()).unwrap();
    let id = format!(
        "{}/{}",
        scene["name"].as_str().unwrap(),
        episode["planner"].as_str().unwrap()
    );
    let raw = dir.path().join("ids.raw");
    let back = read_back(
        &python,
        &sample.join("recording.rrd"),
        &[
            "--ids",
            &id,
            "/world/cameras/top/ids",
            "0",
            raw.to_str().unwrap(),
        ],
    );
    let rec = &back["recordings"][0];
    assert_eq!(rec["id"], id.as_str());
    let png = image::open(sample.join("initial-top-ids.png"))
        .unwrap()
        .into_luma16();
    assert_eq!(rec["ids"]["width"], png.width());
    let from_png: Vec<u8> = png.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(std::fs::read(&raw).unwrap(), from_png);
}

/// A `--rerun` path that is not an `.rrd`, is in a missing folder, or names a file that
/// exists (without --force) is refused before any work, naming it, and nothing is written.
#[test]
fn bad_rerun_paths_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("taken.rrd"), b"mine").unwrap();
    for (path, says) in [
        ("run.txt", "must end in .rrd"),
        (
            "missing/run.rrd",
            if isolate::record::RrdWriter::available() {
                "does not exist"
            } else {
                "--features rerun"
            },
        ),
        (
            "taken.rrd",
            if isolate::record::RrdWriter::available() {
                "--force"
            } else {
                "--features rerun"
            },
        ),
    ] {
        let out = isolate(dir.path(), &["run", "--planner", "paper", "--rerun", path]);
        assert_eq!(out.status.code(), Some(2), "{path}: {:?}", text(&out));
        let (_, stderr) = text(&out);
        assert!(
            stderr.contains(path) && stderr.contains(says),
            "{path}: {stderr}"
        );
        assert!(
            !stderr.contains("episode"),
            "{path}: refused after work: {stderr}"
        );
    }
    assert_eq!(
        std::fs::read(dir.path().join("taken.rrd")).unwrap(),
        b"mine"
    );
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["taken.rrd"]);
}
