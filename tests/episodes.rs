//! Isolation episodes, planners on real scenes, and `isolate run`.

use isolate::episode::{run_episode, EpisodeConfig};
use isolate::planner::PlannerKind;
use isolate::render::Lighting;
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::vision::{Perceiver, Thresholds};

use crate::gpu::{gpu, shared_adapter};
use crate::util::{data, isolate, root, text};

#[test]
fn an_episode_is_deterministic() {
    let Some(ctx) = gpu() else { return };
    let scene = paper_config(2, PAPER_SEED).unwrap();
    for planner in PlannerKind::ALL {
        let mut runs = Vec::new();
        for _ in 0..2 {
            let mut p =
                Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
            let e = run_episode(&ctx, &mut p, &scene, &EpisodeConfig::new(planner)).unwrap();
            let mut m = serde_json::to_value(&e.metrics).unwrap();
            m["wall_time_s"] = serde_json::Value::Null;
            runs.push((
                m,
                serde_json::to_string(&e.manipulations).unwrap(),
                e.final_views,
            ));
        }
        assert_eq!(runs[0].0, runs[1].0, "{planner}");
        assert_eq!(runs[0].1, runs[1].1, "{planner}");
        assert_eq!(runs[0].2, runs[1].2, "{planner}: final views");
    }
}

#[test]
fn lookahead_isolates_the_object_of_interest_in_every_paper_configuration() {
    let Some(ctx) = gpu() else { return };
    let mut p = Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let mut paper_mpo = 0.0;
    let mut ours_mpo = 0.0;
    for kind in 1..=10 {
        let scene = paper_config(kind, PAPER_SEED).unwrap();
        let e = run_episode(
            &ctx,
            &mut p,
            &scene,
            &EpisodeConfig::new(PlannerKind::Lookahead),
        )
        .unwrap();
        assert!(e.metrics.isolated, "paper-{kind:02}: {:?}", e.metrics);
        assert_eq!(e.metrics.accidental, 0, "paper-{kind:02}");
        ours_mpo += e.metrics.manipulations_per_object;
        let paper = run_episode(
            &ctx,
            &mut p,
            &scene,
            &EpisodeConfig::new(PlannerKind::Paper),
        )
        .unwrap();
        paper_mpo += paper.metrics.manipulations_per_object;
    }
    assert!(
        ours_mpo <= paper_mpo,
        "lookahead needs {ours_mpo} manipulations per object in all, paper {paper_mpo}"
    );
}

#[test]
fn run_prints_the_documented_json_and_writes_the_report() {
    if shared_adapter().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let s1 = root().join("assets/scenes/paper-01.json");
    let s10 = root().join("assets/scenes/paper-10.json");
    let out = isolate(
        dir.path(),
        &[
            "run",
            "--json",
            "--scene",
            s1.to_str().unwrap(),
            "--scene",
            s10.to_str().unwrap(),
            "--out",
            "rep",
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let episodes = v["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 6);
    for e in episodes {
        for key in [
            "scene",
            "planner",
            "manipulations",
            "empty",
            "lost",
            "accidental",
            "noise_objects",
            "noise_removed",
            "isolated",
            "failure_pct",
            "success_pct",
            "manipulations_per_object",
            "robot_time_s",
            "wall_time_s",
        ] {
            assert!(!e[key].is_null(), "{key} missing");
        }
    }
    let summary = v["summary"].as_array().unwrap();
    assert_eq!(summary.len(), 3);
    for s in summary {
        assert_eq!(s["episodes"], 2);
        assert!(s["isolated_count"].as_u64().unwrap() <= 2);
    }
    for f in [
        "results.json",
        "report.md",
        "failure.png",
        "success.png",
        "time.png",
        "final-views.png",
        "episodes/paper-01-lookahead.gif",
        "episodes/paper-10-paper.gif",
    ] {
        assert!(dir.path().join("rep").join(f).is_file(), "{f}");
    }
    let gif = image::open(dir.path().join("rep/episodes/paper-01-naive.gif")).unwrap();
    assert_eq!(gif.width(), 384);
    let again = isolate(
        dir.path(),
        &["run", "--scene", s1.to_str().unwrap(), "--out", "rep"],
    );
    assert_eq!(
        again.status.code(),
        Some(2),
        "a non-empty --out needs --force"
    );
}

#[test]
fn run_reports_and_skips_a_bad_scene_among_good_ones() {
    if shared_adapter().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let good = root().join("assets/scenes/paper-02.json");
    let bad = data("bad/two-interest.json");
    let out = isolate(
        dir.path(),
        &[
            "run",
            "--planner",
            "paper",
            "--scene",
            good.to_str().unwrap(),
            "--scene",
            bad.to_str().unwrap(),
        ],
    );
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stdout.contains("paper-02"), "{stdout}");
    assert!(
        stderr.contains("skipped:") && stderr.contains("two-interest.json"),
        "{stderr}"
    );
}

#[test]
fn bench_episode_runs_the_peer_workload() {
    if shared_adapter().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(dir.path(), &["bench", "episode", "--json", "--runs", "1"]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["episode_wall_s"].as_f64().unwrap() > 0.0);
    assert!(
        (v["sim_time_s"].as_f64().unwrap() - 57.0).abs() < 0.05,
        "{stdout}"
    );
    assert_eq!(v["pushes"], 10);
}
