//! Output that can be trusted: one writer per folder, checksummed resume, nothing written
//! through symlinks or over a user's files, `run`'s output checked before the work and
//! kept as it goes.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::util::{isolate, text};

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn wait_for(path: &Path, limit: Duration) -> bool {
    let t0 = Instant::now();
    while !path.exists() {
        if t0.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    true
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_second_dataset_writer_on_one_folder_is_refused_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "dataset", "--scenes", "40", "--seed", "3", "--size", "32", "--out", "d",
    ];
    let mut first = crate::util::command(dir.path(), &args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(wait_for(
        &dir.path().join("d").join(".isolate.lock"),
        Duration::from_secs(60)
    ));
    let second = isolate(dir.path(), &args);
    let running = first.try_wait().unwrap().is_none();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(running, "the first run ended before the second started");
    let (_, stderr) = text(&second);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("being written by another isolate process")
            && stderr.contains(&format!("pid {}", first.id())),
        "{stderr}"
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn resume_redoes_a_sample_that_fails_its_checksums() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "dataset",
        "--scenes",
        "3",
        "--seed",
        "5",
        "--size",
        "32",
        "--planner",
        "paper",
        "--out",
        "d",
    ];
    assert!(isolate(dir.path(), &args).status.success());
    let samples = dir.path().join("d/samples");
    let read = |k: &str, f: &str| std::fs::read(samples.join(k).join(f)).unwrap();
    let good_png = read("000000", "initial-top.png");
    let good_frag = read("000001", "annotations.json");
    // One sample loses a file, another has a byte changed; the third is intact.
    std::fs::remove_file(samples.join("000001/annotations.json")).unwrap();
    let mut png = good_png.clone();
    let last = png.len() - 1;
    png[last] ^= 1;
    std::fs::write(samples.join("000000/initial-top.png"), &png).unwrap();
    let again = isolate(dir.path(), &args);
    let (stdout, stderr) = text(&again);
    assert!(again.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("(1 resumed)"), "{stdout}");
    assert!(
        stderr.contains("sample 000000 failed its checksums (initial-top.png: checksum differs)")
            && stderr.contains("sample 000001 failed its checksums"),
        "{stderr}"
    );
    assert_eq!(read("000000", "initial-top.png"), good_png);
    assert_eq!(read("000001", "annotations.json"), good_frag);
}

#[test]
fn scenes_write_refuses_a_users_folder_and_a_symlink_and_force_keeps_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let users = dir.path().join("users");
    std::fs::create_dir(&users).unwrap();
    std::fs::write(users.join("notes.txt"), b"mine").unwrap();
    let refused = isolate(dir.path(), &["scenes", "write", "users"]);
    let (_, stderr) = text(&refused);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("did not write (notes.txt)") && stderr.contains("they are kept"),
        "{stderr}"
    );
    assert_eq!(names(&users), ["notes.txt"]);
    std::os::unix::fs::symlink(&users, dir.path().join("link")).unwrap();
    let linked = isolate(dir.path(), &["scenes", "write", "link"]);
    assert_eq!(linked.status.code(), Some(2));
    assert!(
        text(&linked).1.contains("is a symbolic link"),
        "{:?}",
        text(&linked)
    );
    assert_eq!(names(&users), ["notes.txt"]);
    let forced = isolate(dir.path(), &["scenes", "write", "users", "--force"]);
    assert!(forced.status.success(), "{:?}", text(&forced));
    assert_eq!(names(&users).len(), 1 + 10 + 1, "{:?}", names(&users));
    // --force again replaces what isolate wrote, and only that.
    let again = isolate(dir.path(), &["scenes", "write", "users", "--force"]);
    assert!(again.status.success(), "{:?}", text(&again));
    assert_eq!(std::fs::read(users.join("notes.txt")).unwrap(), b"mine");
    // A user's file under a name the command writes is never overwritten.
    std::fs::create_dir(dir.path().join("taken")).unwrap();
    std::fs::write(dir.path().join("taken/paper-03.json"), b"mine").unwrap();
    let taken = isolate(dir.path(), &["scenes", "write", "taken", "--force"]);
    assert_eq!(taken.status.code(), Some(2));
    assert!(
        text(&taken).1.contains("would have to overwrite"),
        "{:?}",
        text(&taken)
    );
    assert_eq!(names(&dir.path().join("taken")), ["paper-03.json"]);
}

#[test]
fn render_and_perceive_refuse_a_non_empty_out() {
    let dir = tempfile::tempdir().unwrap();
    let users = dir.path().join("users");
    std::fs::create_dir(&users).unwrap();
    std::fs::write(users.join("notes.txt"), b"mine").unwrap();
    let scene = crate::util::root().join("assets/scenes/paper-01.json");
    let scene = scene.to_str().unwrap();
    for args in [
        vec!["render", "--scene", scene, "--out", "users"],
        vec!["perceive", "--scene", scene, "--out", "users"],
    ] {
        let out = isolate(dir.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {:?}", text(&out));
        assert!(text(&out).1.contains("did not write"), "{:?}", text(&out));
        assert_eq!(names(&users), ["notes.txt"], "{args:?}");
    }
}

#[test]
fn dataset_force_in_a_folder_that_is_not_a_dataset_removes_nothing_of_the_users() {
    let dir = tempfile::tempdir().unwrap();
    let users = dir.path().join("users");
    std::fs::create_dir_all(users.join("samples")).unwrap();
    std::fs::write(users.join("samples/photo.png"), b"mine").unwrap();
    std::fs::write(users.join("annotations.json"), b"{}").unwrap();
    let args = ["dataset", "--scenes", "1", "--size", "32", "--out", "users"];
    // Refused, the first time already, with what is in the way, not with --force (which
    // would not help).
    let plain = isolate(dir.path(), &args);
    let (_, stderr) = text(&plain);
    assert_eq!(plain.status.code(), Some(2));
    assert!(
        stderr.contains("would have to overwrite") && !stderr.contains("pass --force"),
        "{stderr}"
    );
    let forced = isolate(dir.path(), &[&args[..], &["--force"]].concat());
    let (_, stderr) = text(&forced);
    assert_eq!(forced.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("holds samples, annotations.json, which this program did not write")
            && stderr.contains("never replaces"),
        "{stderr}"
    );
    assert_eq!(names(&users), ["annotations.json", "samples"]);
    assert_eq!(
        std::fs::read(users.join("samples/photo.png")).unwrap(),
        b"mine"
    );
}

#[test]
fn run_out_is_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a-file"), b"x").unwrap();
    std::os::unix::fs::symlink("/nonexistent/target", dir.path().join("dangling")).unwrap();
    for (out, says) in [
        ("a-file", "exists and is not a folder"),
        ("dangling", "is a symbolic link"),
    ] {
        let run = isolate(dir.path(), &["run", "--planner", "paper", "--out", out]);
        let (stdout, stderr) = text(&run);
        assert_eq!(run.status.code(), Some(2), "{out}: {stderr}");
        assert!(stderr.contains(says), "{out}: {stderr}");
        assert!(stdout.is_empty(), "{out}: {stdout}");
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn run_keeps_each_finished_episode_when_it_is_killed() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = crate::util::command(dir.path(), &["run", "--planner", "all", "--out", "o"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lines = dir.path().join("o/results.jsonl");
    let t0 = Instant::now();
    let mut text_now = String::new();
    while t0.elapsed() < Duration::from_secs(120) {
        text_now = std::fs::read_to_string(&lines).unwrap_or_default();
        if text_now.lines().count() >= 2 {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let kept = std::fs::read_to_string(&lines).unwrap();
    assert!(kept.lines().count() >= 2, "{text_now}");
    assert!(
        !dir.path().join("o/results.json").exists(),
        "killed before the end"
    );
    // Every complete line is one episode's row; a cut last line is the only one allowed.
    let complete: Vec<&str> = kept
        .split_inclusive('\n')
        .filter(|l| l.ends_with('\n'))
        .collect();
    for line in complete {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["format"], "isolate-run/1");
        assert!(v["scene"].as_str().unwrap().starts_with("paper-"), "{v}");
        assert!(v["success_pct"].is_number(), "{v}");
        let gif = format!(
            "o/episodes/{}-{}.gif",
            v["scene"].as_str().unwrap(),
            v["planner"].as_str().unwrap()
        );
        assert!(dir.path().join(gif).exists());
    }
}

/// Every number in `v` is finite and not -0.0 (serde_json writes NaN and infinities as
/// null, so a null where a number belongs is caught by the callers' field checks).
pub(crate) fn assert_clean_numbers(v: &serde_json::Value, at: &str) {
    match v {
        serde_json::Value::Number(n) => {
            let f = n.as_f64().unwrap();
            assert!(f.is_finite(), "{at}: {f}");
            assert!(!(f == 0.0 && f.is_sign_negative()), "{at}: -0.0");
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                assert_clean_numbers(x, &format!("{at}[{i}]"));
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                assert_clean_numbers(x, &format!("{at}.{k}"));
            }
        }
        _ => {}
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_pile_of_bricks_runs_with_a_warning_and_clean_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let pile = crate::util::data("pile.json");
    let out = isolate(
        dir.path(),
        &[
            "run",
            "--scene",
            pile.to_str().unwrap(),
            "--planner",
            "paper",
            "--json",
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("warning: pile: settling threw"), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], "isolate-run/1");
    let warnings = v["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w["scene"] == "pile"
                && w["warning"].as_str().unwrap().contains("settling threw")),
        "{warnings:?}"
    );
    assert!(!v["episodes"][0]["warnings"].as_array().unwrap().is_empty());
    assert_clean_numbers(&v, "run");
    for key in [
        "failure_pct",
        "success_pct",
        "robot_time_s",
        "manipulations_per_object",
    ] {
        assert!(
            v["summary"][0][key].is_number(),
            "{key}: {}",
            v["summary"][0]
        );
    }
}
