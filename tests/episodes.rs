//! Isolation episodes, planners on real scenes, and `isolate run`.

use isolate::episode::{run_episode, EpisodeConfig};
use isolate::planner::PlannerKind;
use isolate::render::Lighting;
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::vision::{Perceiver, Thresholds};

use crate::gpu::gpu;
use crate::util::{data, isolate, root, text};

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn an_episode_is_deterministic() {
    let ctx = gpu();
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
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn lookahead_isolates_every_paper_configuration_and_beats_the_other_planners() {
    let ctx = gpu();
    let mut p = Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    // Per planner: isolated count, mean success %, mean manipulations per object.
    let mut figures = Vec::new();
    for planner in [
        PlannerKind::Lookahead,
        PlannerKind::Paper,
        PlannerKind::Naive,
    ] {
        let (mut isolated, mut success, mut mpo, mut failure) = (0, 0.0, 0.0, 0.0);
        for kind in 1..=10 {
            let scene = paper_config(kind, PAPER_SEED).unwrap();
            let e = run_episode(&ctx, &mut p, &scene, &EpisodeConfig::new(planner)).unwrap();
            if planner == PlannerKind::Lookahead {
                assert!(e.metrics.isolated, "paper-{kind:02}: {:?}", e.metrics);
                assert_eq!(e.metrics.accidental, 0, "paper-{kind:02}");
            }
            // The paper's categories, exclusively: each push in one at most.
            for m in &e.manipulations {
                assert_eq!(m.kind, m.events.kind(), "paper-{kind:02} push {}", m.order);
            }
            let counted =
                e.metrics.empty + e.metrics.lost + e.metrics.accidental + e.metrics.missed;
            assert!(
                counted <= e.metrics.manipulations,
                "paper-{kind:02}: {:?}",
                e.metrics
            );
            isolated += usize::from(e.metrics.isolated);
            success += e.metrics.success_pct / 10.0;
            mpo += e.metrics.manipulations_per_object / 10.0;
            failure += e.metrics.failure_pct / 10.0;
        }
        eprintln!("{planner}: {isolated}/10 isolated, success {success:.1} %, failure {failure:.2} %, {mpo:.3} manipulations per object");
        figures.push((isolated, success, mpo, failure));
    }
    let (ours, others) = (figures[0], &figures[1..]);
    // The bar, with the robot: all ten, success at least 99 %, failure at most
    // 6 % (the categories counted exclusively), at most 0.40 manipulations per object
    // (0.45 until the proxy's simulations stopped at a moved object of interest).
    assert!(ours.1 >= 99.0, "lookahead success {:.2} %", ours.1);
    assert!(ours.3 <= 6.0, "lookahead failure {:.2} %", ours.3);
    assert!(
        ours.2 <= 0.40,
        "lookahead {:.3} manipulations per object",
        ours.2
    );
    for o in others {
        assert!(
            ours.0 >= o.0 && ours.1 >= o.1 && ours.2 <= o.2,
            "{figures:?}"
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn run_prints_the_documented_json_and_writes_the_report() {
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
            "seconds_per_manipulation",
            "missed",
            "wall_time_s",
        ] {
            assert!(!e[key].is_null(), "{key} missing");
        }
    }
    // Each push says which parts touched what, how long the joints moved, and whether the
    // reach cut it.
    let pushes = episodes[0]["pushes"].as_array().unwrap();
    assert!(!pushes.is_empty());
    for p in pushes {
        for key in [
            "touched_by",
            "joint_time_s",
            "cut_by_reach",
            "kind",
            "robot_time_s",
        ] {
            assert!(!p[key].is_null(), "{key} missing: {p}");
        }
        assert!(p["touched_by"].as_array().unwrap().iter().all(|n| {
            let n = n.as_str().unwrap();
            n == "base_link" || n.starts_with("arm_link_") || n.starts_with("gripper_")
        }));
    }
    assert!(pushes
        .iter()
        .any(|p| p["joint_time_s"].as_f64().unwrap() > 3.0));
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
    // Cropped to the workspace's rows: wide and shallow, as the workspace is.
    assert!(
        gif.height() < 384 / 2 && gif.height() > 384 / 4,
        "{}",
        gif.height()
    );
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
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn run_reports_and_skips_a_bad_scene_among_good_ones() {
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
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn bench_episode_runs_the_peer_workload() {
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

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_brick_in_a_corner_out_of_reach_is_a_lost_object_removed_by_hand() {
    use isolate::scene::{Brick, Role, Scene};
    let ctx = gpu();
    // In the effective workspace's far right corner: in the scene, out of the gripper's
    // reach.
    let mut scene = Scene::new(
        "corner",
        vec![
            Brick::new(Role::Interest, 0.0, -0.04),
            Brick::new(Role::Noise, 0.19, 0.06),
        ],
    );
    let ws = scene.effective_workspace().unwrap();
    assert!(ws.contains(0.19, 0.06));
    assert!(!scene.youbot().reachable([0.19, 0.06], 0.002));
    scene.name = "corner".into();
    let mut p = Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    for planner in [PlannerKind::Paper, PlannerKind::Lookahead] {
        let e = run_episode(&ctx, &mut p, &scene, &EpisodeConfig::new(planner)).unwrap();
        let first = &e.manipulations[0];
        assert_eq!(first.kind, "lost", "{planner}: {first:?}");
        assert!(first.events.target_out_of_reach && !first.events.target_touched);
        // Actuated: the arm moved towards it (the paper's "the gripper moves to the noise
        // object however it fails to come in contact") and is charged that motion.
        let motion = first.outcome.motion.as_ref().expect("the arm moves");
        assert!(motion.duration_s > 1.0, "{planner}: {motion:?}");
        let perception_s = isolate::metrics::RobotTime::default().perception_s;
        assert!(
            (first.events.robot_time_s - (perception_s + motion.duration_s as f32)).abs() < 1e-4,
            "{planner}: {first:?}"
        );
        assert!(first.events.attempted);
        assert_eq!(
            e.metrics.empty, 0,
            "{planner}: a lost push is not also empty"
        );
        assert_eq!(first.removed_by_hand, Some(1), "{planner}");
        assert_eq!(e.metrics.lost, 1, "{planner}");
        assert_eq!(e.metrics.manipulations, 1, "{planner}: {:?}", e.metrics);
        assert_eq!(e.metrics.success_pct, 0.0);
        assert!(
            e.metrics.isolated,
            "{planner}: removed by hand, nothing is left"
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn distractors_are_unseen_obstacles_and_outside_the_metrics() {
    use isolate::physics::{PhysicsConfig, World};
    use isolate::scene::{Brick, Role};
    // Three of the shapes distractors are drawn in: a 2x4, a 1x2 and a tall 2x2, metres.
    const SIZES_M: [[f64; 3]; 3] = [
        [0.0636, 0.0318, 0.0192],
        [0.0318, 0.0159, 0.0192],
        [0.0318, 0.0318, 0.0384],
    ];
    let ctx = gpu();
    let mut scene = paper_config(1, PAPER_SEED).unwrap();
    let noise = scene.noise_count();
    for (k, (x, y)) in [(-0.15, 0.05), (0.15, -0.05), (0.1, 0.06)]
        .into_iter()
        .enumerate()
    {
        scene.bricks.push(Brick {
            size_m: Some(SIZES_M[k]),
            yaw_deg: 30.0,
            ..Brick::new(Role::Distractor, x, y)
        });
    }
    scene.validate().unwrap();
    let mut perceiver =
        Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    // The top view shows them, the perception does not: no region holds their pixels.
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let big = snap
        .bricks
        .iter()
        .find(|b| b.role == Role::Distractor)
        .unwrap();
    assert_eq!(big.size_m.unwrap().x, SIZES_M[0][0] as f32);
    let (perception, labels) = perceiver.perceive(&ctx, &snap).unwrap();
    let top = perceiver.top_camera(&snap.workspace_m());
    for b in snap.bricks.iter().filter(|b| b.role == Role::Distractor) {
        let uv = top.project(b.p_in_world).unwrap();
        let label = labels.at(uv.x as u32, uv.y as u32);
        assert_eq!(
            label,
            isolate::vision::Label::Background,
            "distractor {} seen as {label:?}",
            b.index
        );
    }
    assert!(perception.noise_bricks_estimate() <= noise + 1);
    // The metrics count noise alone.
    let result = run_episode(
        &ctx,
        &mut perceiver,
        &scene,
        &EpisodeConfig::new(PlannerKind::Lookahead),
    )
    .unwrap();
    assert_eq!(result.metrics.noise_objects, noise);
}

/// A planner of one's own plugs in as a value: here the naive planner under another name,
/// through `PlannerSpec::custom`, gives the built-in naive planner's episode push for push.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_planner_of_ones_own_runs_through_the_same_episodes_and_report() {
    use isolate::planner::{NaivePlanner, PlannerConfig, PlannerSpec};
    use isolate::report::run_planners;
    let ctx = gpu();
    let scenes = vec![paper_config(3, PAPER_SEED).unwrap()];
    let planners = [
        PlannerSpec::custom("mine", |c: &PlannerConfig| NaivePlanner::new(c.clone())),
        PlannerKind::Naive.into(),
    ];
    let (report, failed) = run_planners(&ctx, &scenes, &planners, |_| {});
    assert!(failed.is_empty(), "{failed:?}");
    assert_eq!(report.rows.len(), 2);
    let row = |name: &str| {
        let r = report.rows.iter().find(|r| r.planner == name).unwrap();
        let mut m = serde_json::to_value(&r.metrics).unwrap();
        m["wall_time_s"] = serde_json::Value::Null;
        (m, r.pushes.get().to_string())
    };
    assert_eq!(row("mine"), row("naive"));
    assert!(report.table().contains("mine (ours)"), "{}", report.table());
    let names: Vec<&str> = report.summary.iter().map(|s| s.planner.as_str()).collect();
    assert_eq!(names, ["mine", "naive"]);
}

/// The environment under the episode loop: the same pushes stepped by hand give the same
/// observations and rewards; the reward counts the noise pushed out; the views are the
/// four cameras; stepping before a reset is an error, not a panic.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_env_steps_deterministically_and_rewards_the_noise_pushed_out() {
    use isolate::episode::{Env, EnvConfig, EpisodeError};
    use isolate::planner::{NaivePlanner, Planner, PlannerConfig};
    let ctx = gpu();
    let scene = paper_config(1, PAPER_SEED).unwrap();
    let mut p = Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let mut env = Env::new(&ctx, &mut p, EnvConfig::default());
    assert!(matches!(env.metrics(), Err(EpisodeError::NotStarted)));
    let mut runs = Vec::new();
    for _ in 0..2 {
        let mut planner = NaivePlanner::new(PlannerConfig::default());
        let obs = env.reset(&scene).unwrap();
        assert_eq!(obs.views.len(), 4);
        assert_eq!(obs.views[0].camera.name, "top");
        assert!(obs.robot.is_some());
        let mut trace = vec![obs.views[0].colour_rgba8.clone()];
        let mut rewards = Vec::new();
        for _ in 0..4 {
            let plan = planner.plan(env.observation().unwrap().perception).unwrap();
            let (obs, out) = env.step(plan).unwrap();
            trace.push(obs.views[2].colour_rgba8.clone());
            let expected = out.noise_removed as f64
                - 0.5 * f64::from(u8::from(out.manipulation.events.touched_interest))
                - 5.0 * f64::from(u8::from(out.manipulation.events.interest_left))
                - 0.01 * f64::from(out.manipulation.events.robot_time_s);
            assert!((out.reward - expected).abs() < 1e-9, "{out:?}");
            assert_eq!(
                out.noise_in_scene,
                env.snapshot().unwrap().count(isolate::scene::Role::Noise)
            );
            rewards.push(out.reward);
        }
        assert!(
            rewards.iter().any(|&r| r > 0.5),
            "some push removes noise: {rewards:?}"
        );
        assert_eq!(env.manipulations().len(), 4);
        runs.push((trace, rewards));
    }
    assert!(
        runs[0] == runs[1],
        "the same pushes give the same observations and rewards"
    );
}

/// `isolate compare` as a CI gate: a run compared with itself passes, the same run made
/// worse (one planner's success and isolated count lowered, another planner dropped) fails
/// with exit 1 naming each regression, a tolerance lets a small loss through, and a file
/// that is not a run is an error (exit 2) naming it.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn compare_gates_a_deliberately_worsened_result() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("assets/scenes/paper-03.json");
    let out = isolate(
        dir.path(),
        &["run", "--json", "--scene", scene.to_str().unwrap()],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    std::fs::write(dir.path().join("base.json"), &out.stdout).unwrap();
    let same = isolate(dir.path(), &["compare", "base.json", "base.json"]);
    assert_eq!(same.status.code(), Some(0), "{:?}", text(&same));
    assert!(text(&same).0.contains("no regression"));

    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let summary = v["summary"].as_array_mut().unwrap();
    summary.retain(|s| s["planner"] != "naive");
    for s in summary.iter_mut() {
        if s["planner"] == "lookahead" {
            s["success_pct"] = serde_json::json!(s["success_pct"].as_f64().unwrap() - 2.0);
        }
    }
    std::fs::write(dir.path().join("worse.json"), v.to_string()).unwrap();
    let worse = isolate(dir.path(), &["compare", "base.json", "worse.json"]);
    assert_eq!(worse.status.code(), Some(1), "{:?}", text(&worse));
    let (table, _) = text(&worse);
    assert!(
        table.lines().any(|l| l.starts_with("lookahead")
            && l.contains("success_pct")
            && l.contains("REGRESSED")),
        "{table}"
    );
    assert!(table.contains("naive: in the baseline, missing"), "{table}");
    assert!(table.contains("2 regressions"), "{table}");

    // The same loss within a tolerance; the missing planner still fails it.
    let tolerant = isolate(
        dir.path(),
        &[
            "compare",
            "base.json",
            "worse.json",
            "--tolerance",
            "success_pct=2.5",
            "--json",
        ],
    );
    assert_eq!(tolerant.status.code(), Some(1));
    let j: serde_json::Value = serde_json::from_slice(&tolerant.stdout).unwrap();
    assert_eq!(j["missing_planners"], serde_json::json!(["naive"]));
    assert!(j["deltas"]
        .as_array()
        .unwrap()
        .iter()
        .all(|d| d["regressed"] == false));

    let bad = isolate(dir.path(), &["compare", "base.json", "Cargo.toml"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad).1.contains("Cargo.toml"), "{:?}", text(&bad));
    let bad_tol = isolate(
        dir.path(),
        &[
            "compare",
            "base.json",
            "base.json",
            "--tolerance",
            "speed=1",
        ],
    );
    assert_eq!(bad_tol.status.code(), Some(2));
    assert!(
        text(&bad_tol).1.contains("no metric \"speed\""),
        "{:?}",
        text(&bad_tol)
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn bench_planners_reports_each_family_with_its_interval() {
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(
        dir.path(),
        &[
            "scenes", "suite", "--tier", "moderate", "--seed", "3", "--count", "2", "--out", "s",
        ],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    let out = isolate(
        dir.path(),
        &[
            "bench",
            "planners",
            "--suite",
            "s",
            "--planner",
            "naive,lookahead",
            "--json",
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["bench"], "planners");
    assert_eq!(v["episodes"].as_array().unwrap().len(), 4);
    let groups = v["groups"].as_array().unwrap();
    let names: Vec<(String, String)> = groups
        .iter()
        .map(|g| {
            (
                g["group"].as_str().unwrap().to_string(),
                g["planner"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    for group in [
        "moderate/dense",
        "moderate/shell-border",
        "moderate/all",
        "all",
    ] {
        for planner in ["naive", "lookahead"] {
            assert!(
                names.contains(&(group.to_string(), planner.to_string())),
                "{group} {planner}: {names:?}"
            );
        }
    }
    for g in groups {
        let (n, k) = (
            g["episodes"].as_u64().unwrap(),
            g["isolated"].as_u64().unwrap(),
        );
        let (lo, hi) = (
            g["isolated_ci_pct"][0].as_f64().unwrap(),
            g["isolated_ci_pct"][1].as_f64().unwrap(),
        );
        let share = 100.0 * k as f64 / n as f64;
        assert!(
            lo <= share && share <= hi && lo >= 0.0 && hi <= 100.0,
            "{g}"
        );
        assert!(g["planning_ms_median"].as_f64().unwrap() >= 0.0, "{g}");
    }
    // The table names every column.
    let out = isolate(
        dir.path(),
        &["bench", "planners", "--suite", "s", "--planner", "naive"],
    );
    let (stdout, _) = text(&out);
    assert!(
        stdout.contains("95% CI %") && stdout.contains("moderate/all"),
        "{stdout}"
    );
    // A folder with no scene is refused.
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    let out = isolate(dir.path(), &["bench", "planners", "--suite", "empty"]);
    assert!(!out.status.success());
    assert!(
        text(&out).1.contains("holds no .json scene files"),
        "{:?}",
        text(&out)
    );
}

/// The lookahead's proxy predicts what the real world does with its pushes: over the ten
/// paper configurations, each push it made on a prediction ("proxy predicts N removed")
/// against the noise the push really carried out. On the development suite (90 scenes,
/// 516 pushes) whether it removes any agreed on 96.7 %, the exact count on 68.4 %, before
/// and after the proxy's simulations were planned once and stopped at a moved object of
/// interest (the same pushes).
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_lookahead_proxy_predicts_what_its_pushes_remove() {
    let ctx = gpu();
    let mut p = Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let (mut predicted, mut any_agrees, mut count_agrees) = (0, 0, 0);
    for kind in 1..=10u8 {
        let scene = paper_config(kind, PAPER_SEED).unwrap();
        let config = EpisodeConfig::new(PlannerKind::Lookahead);
        let e = run_episode(&ctx, &mut p, &scene, &config).unwrap();
        for m in &e.manipulations {
            let Some(n) = m
                .planned
                .reason
                .split("proxy predicts ")
                .nth(1)
                .and_then(|rest| rest.split(' ').next())
                .and_then(|n| n.parse::<usize>().ok())
            else {
                continue;
            };
            predicted += 1;
            let removed = m.events.noise_left;
            any_agrees += usize::from((n > 0) == (removed > 0));
            count_agrees += usize::from(n == removed);
        }
    }
    let share = |k: usize| k as f64 / predicted.max(1) as f64;
    eprintln!(
        "{predicted} predicted pushes: removed any agrees {:.1} %, the count {:.1} %",
        100.0 * share(any_agrees),
        100.0 * share(count_agrees)
    );
    assert!(predicted >= 30, "{predicted} pushes on a prediction");
    assert!(share(any_agrees) >= 0.9, "{any_agrees} of {predicted}");
    assert!(share(count_agrees) >= 0.5, "{count_agrees} of {predicted}");
}
