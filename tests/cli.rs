//! The command line, run as a user would, each test in a fresh temporary folder.

use crate::util::{data, root, Ran, Sandbox};

#[test]
fn validate_accepts_the_committed_scenes() {
    let dir = Sandbox::new();
    let files: Vec<String> = (1..=10)
        .map(|k| {
            root()
                .join(format!("assets/scenes/paper-{k:02}.json"))
                .display()
                .to_string()
        })
        .collect();
    let args: Vec<&str> = std::iter::once("scenes")
        .chain(std::iter::once("validate"))
        .chain(files.iter().map(String::as_str))
        .collect();
    let out = dir.ok(&args);
    assert_eq!(
        out.stdout
            .lines()
            .filter(|l| l.ends_with("(18 bricks, 17 noise)"))
            .count(),
        10
    );
}

#[test]
fn validate_reports_every_bad_file_and_exits_1() {
    let dir = Sandbox::new();
    let good = root().join("assets/scenes/paper-01.json");
    let a = data("bad/outside.json");
    let b = data("bad/syntax.json");
    let out = dir.fails(
        &[
            "scenes",
            "validate",
            a.to_str().unwrap(),
            good.to_str().unwrap(),
            b.to_str().unwrap(),
            "missing.json",
        ],
        1,
    );
    let (stdout, stderr) = (&out.stdout, &out.stderr);
    assert!(stderr.contains("outside.json: `bricks[1]`"), "{stderr}");
    assert!(
        stderr.contains("syntax.json: line 5, column 33"),
        "{stderr}"
    );
    assert!(stderr.contains("missing.json"), "{stderr}");
    assert!(
        stderr.contains("3 of 4 scene files are invalid"),
        "{stderr}"
    );
    assert!(stdout.contains("paper-01.json: ok"), "{stdout}");
}

#[test]
fn scenes_write_regenerates_the_committed_files_and_refuses_to_overwrite() {
    let dir = Sandbox::new();
    dir.ok(&["scenes", "write", "gen"]);
    for k in 1..=10 {
        let name = format!("paper-{k:02}.json");
        let ours = std::fs::read(dir.join("gen").join(&name)).unwrap();
        let committed = std::fs::read(root().join("assets/scenes").join(&name)).unwrap();
        assert_eq!(ours, committed, "{name}");
    }
    let again = dir.fails(&["scenes", "write", "gen"], 2);
    assert!(again.stderr.contains("--force"), "{}", again.said());
}

#[test]
fn random_scene_is_valid_and_seeded() {
    let dir = Sandbox::new();
    let args = [
        "scenes",
        "random",
        "--seed",
        "5",
        "--bricks",
        "30",
        "--pattern",
        "clusters",
    ];
    let (a, b) = (dir.ok(&args), dir.ok(&args));
    assert_eq!(a.stdout, b.stdout);
    let bad = dir.fails(&["scenes", "random", "--bricks", "41"], 2);
    assert!(bad.stderr.contains("2 to 40"), "{}", bad.said());
}

#[test]
fn bench_physics_prints_json_figures() {
    let out = Sandbox::new().ok(&["bench", "physics", "--json", "--runs", "1"]);
    let v = out.json();
    for key in ["real_time_factor", "steps_per_s", "wall_s"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {}", out.stdout);
    }
    assert!(
        (v["sim_time_s"].as_f64().unwrap() - 7.2).abs() < 0.01,
        "{}",
        out.stdout
    );
}

/// `bench profile` accounts for an episode's wall time: the buckets and what no timer covers
/// add up to the total, and every phase of a push stepped the world.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn bench_profile_accounts_for_the_episodes_time() {
    let v = Sandbox::new()
        .ok(&["bench", "--json", "profile", "--planner", "paper"])
        .json();
    let row = &v["planners"][0];
    assert_eq!(
        (row["planner"].as_str(), row["episodes"].as_u64()),
        (Some("paper"), Some(10))
    );
    let f = |k: &str| row[k].as_f64().unwrap();
    let physics = &row["physics"];
    let phases: f64 = physics["phase_wall_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .sum();
    let parts = phases
        + physics["settle_wall_s"].as_f64().unwrap()
        + f("perception_s")
        + f("planning_s")
        + f("views_and_quality_s")
        + f("other_s");
    assert!((parts - f("total_s")).abs() < 1e-9, "{row}");
    assert!(
        f("other_s") >= 0.0 && f("other_s") < 0.5 * f("total_s"),
        "{row}"
    );
    // Every phase takes time; the approach and return through clear air are glided, not
    // stepped, so only the sweep is sure to be stepped.
    for wall_s in physics["phase_wall_s"].as_array().unwrap() {
        assert!(wall_s.as_f64().unwrap() > 0.0, "{row}");
    }
    assert!(physics["phase_steps"][2].as_u64().unwrap() > 0, "{row}");
    assert!(row["pushes"].as_u64().unwrap() >= 10, "{row}");
    // The paper's rule simulates nothing of its own.
    assert!(row["planner_simulations"].is_null(), "{row}");
}

/// The shared bench flags go before or after the benchmark's name, and one a benchmark
/// has no use for is refused by name before any work.
#[test]
fn bench_flags_are_shared_and_refused_where_they_do_not_apply() {
    let dir = Sandbox::new();
    let v = dir
        .ok(&["bench", "--json", "--runs", "2", "physics"])
        .json();
    assert_eq!(
        (v["bench"].as_str(), v["runs"].as_u64()),
        (Some("physics"), Some(2))
    );
    for (args, said) in [
        (
            &["bench", "physics", "--adapter", "software"][..],
            "--adapter does not apply to bench physics",
        ),
        (
            &["bench", "planners", "--suite", "none", "--runs", "3"][..],
            "--runs does not apply to bench planners",
        ),
        (&["bench", "--runs", "0", "render"][..], "0 is not in 1.."),
    ] {
        let out = dir.fails(args, 2);
        assert!(out.stderr.contains(said), "{}", out.said());
        assert!(out.stdout.is_empty(), "{}", out.said());
    }
}

#[test]
fn a_missing_scene_file_is_named_with_its_cause_once() {
    let out = Sandbox::new().fails(&["bench", "render", "--scene", "no-such-scene.json"], 2);
    let stderr = &out.stderr;
    assert!(stderr.contains("no-such-scene.json"), "{stderr}");
    assert_eq!(stderr.matches("os error 2").count(), 1, "{stderr}");
}

#[test]
fn robot_prints_the_reach_and_workspace_and_draws_them() {
    let dir = Sandbox::new();
    let stdout = dir.ok(&["robot"]).stdout;
    for needle in [
        "arm_joint_1",
        "arm_joint_5",
        "effective workspace: x_border_min",
        "corners out of the gripper's reach: far left, far right",
    ] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
    let v = dir.ok(&["robot", "--json", "--out", "r"]).json();
    let ws = &v["effective_workspace"];
    let (x0, x1) = (
        ws["x_border_min"].as_f64().unwrap(),
        ws["x_border_max"].as_f64().unwrap(),
    );
    let (y0, y1) = (
        ws["y_border_min"].as_f64().unwrap(),
        ws["y_border_max"].as_f64().unwrap(),
    );
    // The paper's setup: centred on the robot's (0, 0), wider than deep.
    assert!((x0 + x1).abs() < 1e-3 && (y0 + y1).abs() < 1e-3, "{ws}");
    assert!(x1 - x0 > 2.0 * (y1 - y0), "{ws}");
    assert_eq!(v["joints"].as_array().unwrap().len(), 5);
    assert_eq!(v["parts"].as_array().unwrap().len(), 10);
    let reach = v["reach_from_joint_1_m"].as_array().unwrap();
    assert!(reach[0].as_f64().unwrap() < reach[1].as_f64().unwrap());
    let png = image::open(dir.join("r/reach.png")).unwrap();
    assert!(png.width() >= 800 && png.height() >= 800);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r/robot.json")).unwrap()).unwrap();
    assert_eq!(json, v);
    let again = dir.fails(&["robot", "--out", "r"], 2);
    assert!(again.stderr.contains("--force"), "{}", again.said());
}

#[test]
fn validate_says_which_bricks_start_outside_the_effective_workspace() {
    let dir = Sandbox::new();
    // On the table, beyond the arm's reach: legal, out of the scene from the start.
    let path = dir.write(
        "far.json",
        r#"{"format": "isolate-scene/1", "name": "far", "bricks": [{"role": "interest", "x": 0, "y": 0}, {"role": "noise", "x": 0.0, "y": 0.2}]}"#,
    );
    let out = dir.ok(&["scenes", "validate", path.to_str().unwrap()]);
    assert!(
        out.stdout
            .contains("1 of them outside the effective workspace"),
        "{}",
        out.said()
    );
}

#[test]
fn a_closed_stdout_ends_quietly_by_sigpipe() {
    use std::os::unix::process::ExitStatusExt;
    let dir = Sandbox::new();
    // Over 64 KiB of output (a pipe's buffer), so the writes must meet the closed pipe.
    let scene = root().join("assets/scenes/paper-01.json");
    let files: Vec<&str> = std::iter::repeat_n(scene.to_str().unwrap(), 2000).collect();
    let mut child = dir
        .command(&["scenes", "validate"])
        .args(&files)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.signal(), Some(13), "{:?} {stderr}", out.status);
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn scenes_sharing_a_name_are_refused_before_running() {
    let dir = Sandbox::new();
    let scene = std::fs::read_to_string(root().join("assets/scenes/paper-01.json")).unwrap();
    dir.write("s/a.json", &scene);
    dir.write("s/b.json", &scene);
    let out = dir.fails(&["run", "--scene", "s", "--out", "o"], 2);
    assert!(
        out.stderr.contains("more than one scene is named paper-01"),
        "{}",
        out.said()
    );
    assert!(out.stdout.is_empty() && !dir.join("o").exists());
}

#[test]
fn wgpu_environment_values_are_parsed_as_wgpu_names_them() {
    let dir = Sandbox::new();
    let run = |var: &str, value: &str| Ran::of(dir.command(&["doctor"]).env(var, value));
    for (var, value, says) in [
        (
            "WGPU_BACKEND",
            "bogus",
            "vulkan (vk), dx12 (d3d12), metal (mtl), webgpu or noop",
        ),
        ("WGPU_BACKEND", "vulkan,bogus", "vulkan (vk)"),
        ("WGPU_POWER_PREF", "bogus", "low, high or none"),
        ("WGPU_BACKEND", "gl", "R32Float"),
        ("WGPU_BACKEND", "vulkan,gles", "OpenGL backend"),
    ] {
        let out = run(var, value);
        let stderr = &out.stderr;
        assert_eq!(out.status.code(), Some(2), "{var}={value}: {}", out.said());
        assert!(
            stderr.contains(&format!("{var}={value:?}")) && stderr.contains(says),
            "{var}={value}: {stderr}"
        );
        assert!(
            !stderr.contains("apt-get install mesa-vulkan-drivers`"),
            "{stderr}"
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn adapter_advice_matches_what_was_asked_for() {
    let out = Sandbox::new().run(&["doctor", "--adapter", "gpu", "--json"]);
    let (v, stderr) = (out.json(), &out.stderr);
    assert_eq!(v["format"], "isolate-doctor/1");
    let only_software = v["adapters"]
        .as_array()
        .unwrap()
        .iter()
        .all(|a| a["device_type"] == "Cpu");
    if only_software {
        // lavapipe alone: the advice is about a GPU driver, not about installing lavapipe.
        assert_eq!(out.status.code(), Some(2));
        assert_eq!(v["verdict"], "fail");
        assert!(
            stderr.contains("only a software adapter is here")
                && !stderr.contains("software Vulkan driver (Mesa lavapipe) comes with"),
            "{stderr}"
        );
    }
}

#[test]
fn random_scene_written_to_a_file_says_where_the_object_is() {
    let out = Sandbox::new().ok(&["scenes", "random", "--seed", "2", "--out", "r.json"]);
    let stderr = &out.stderr;
    assert!(stderr.contains("the object of interest at ("), "{stderr}");
    assert!(!stderr.contains("Some("), "{stderr}");
}

#[test]
fn every_json_the_program_prints_names_its_format_and_version() {
    let dir = Sandbox::new();
    let scene = root().join("assets/scenes/paper-01.json");
    let scene = scene.to_str().unwrap();
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["robot", "--json"], "isolate-robot/1"),
        (
            vec!["bench", "physics", "--json", "--runs", "1"],
            "isolate-bench/1",
        ),
    ];
    if cfg!(not(isolate_skip_gpu)) {
        cases.extend([
            (
                vec!["perceive", "--scene", scene, "--json"],
                "isolate-perception/1",
            ),
            (
                vec!["doctor", "--json", "--adapter", "software"],
                "isolate-doctor/1",
            ),
            (
                vec!["bench", "render", "--json", "--runs", "1", "--frames", "2"],
                "isolate-bench/1",
            ),
            (
                vec!["run", "--scene", scene, "--planner", "paper", "--json"],
                "isolate-run/1",
            ),
        ]);
    }
    for (args, format) in cases {
        let v = dir.ok(&args).json();
        assert_eq!(v["format"], format, "{args:?}");
        assert_eq!(
            v.as_object().unwrap().keys().next().map(String::as_str),
            Some("format"),
            "{args:?}: format comes first"
        );
    }
}
