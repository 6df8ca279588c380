//! The scene format, the committed paper configurations and what each claims.

use isolate::physics::{PhysicsConfig, World};
use isolate::scene::generate::{self, paper_config, PAPER_SEED};
use isolate::scene::{Role, Scene, SceneError, SceneProblem};

use crate::util::{data, root};

fn problems(file: &str) -> (String, Vec<SceneProblem>) {
    let path = data(&format!("bad/{file}"));
    match Scene::load(&path) {
        Err(e @ SceneError::Invalid { .. }) => {
            let msg = e.to_string();
            let SceneError::Invalid { problems, .. } = e else {
                unreachable!()
            };
            assert!(msg.contains(file), "message must name the file: {msg}");
            (msg, problems)
        }
        other => panic!("{file}: expected invalid, got {other:?}"),
    }
}

macro_rules! bad_file {
    ($name:ident, $file:literal, $pat:pat $(if $guard:expr)?, $needle:literal) => {
        #[test]
        fn $name() {
            let (msg, problems) = problems($file);
            assert!(
                problems.iter().any(|p| matches!(p, $pat $(if $guard)?)),
                "{}: {problems:?}",
                $file
            );
            assert!(msg.contains($needle), "{}: {msg:?} lacks {:?}", $file, $needle);
        }
    };
}

bad_file!(
    syntax_error_names_line_and_column,
    "syntax.json",
    SceneProblem::Syntax {
        line: 5,
        column: 33,
        ..
    },
    "line 5, column 33"
);
bad_file!(wrong_type, "wrong-type.json",
    SceneProblem::WrongType { key, .. } if key == "bricks[1].x", "`bricks[1].x`");
bad_file!(unknown_key, "unknown-key.json",
    SceneProblem::UnknownKey { key } if key == "bricks[1].colr", "`bricks[1].colr`");
bad_file!(
    no_interest,
    "no-interest.json",
    SceneProblem::InterestCount { count: 0, .. },
    "`bricks`"
);
bad_file!(
    two_interest,
    "two-interest.json",
    SceneProblem::InterestCount { count: 2, .. },
    "bricks[1]"
);
bad_file!(off_the_table, "outside.json",
    SceneProblem::OutsideTable { key, .. } if key == "bricks[1]", "`bricks[1]`");
bad_file!(
    non_finite,
    "non-finite.json",
    SceneProblem::OutOfRange { line: 1, .. },
    "line 1, column"
);
bad_file!(size_not_positive, "size-not-positive.json",
    SceneProblem::NotPositive { key, .. } if key == "brick.size[1]", "`brick.size[1]`");
bad_file!(mass_not_positive, "mass-not-positive.json",
    SceneProblem::NotPositive { key, .. } if key == "brick.mass", "`brick.mass`");
bad_file!(workspace_min_not_below_max, "workspace-empty.json",
    SceneProblem::EmptyRange { key, .. } if key == "workspace.x", "`workspace.x`");
bad_file!(level_negative, "level-negative.json",
    SceneProblem::Level { key, .. } if key == "bricks[1].level", "`bricks[1].level`");
bad_file!(level_fractional, "level-fractional.json",
    SceneProblem::Level { key, .. } if key == "bricks[1].level", "`bricks[1].level`");
bad_file!(colour_out_of_range, "colour-range.json",
    SceneProblem::Colour { key, .. } if key == "bricks[1].colour[1]", "`bricks[1].colour[1]`");
bad_file!(
    wrong_format,
    "format-wrong.json",
    SceneProblem::Format { .. },
    "`format`"
);
bad_file!(
    bad_name,
    "name-bad.json",
    SceneProblem::Name { .. },
    "`name`"
);
bad_file!(missing_key, "missing-key.json",
    SceneProblem::Missing { key } if key == "bricks", "`bricks`");
bad_file!(bad_role, "role-bad.json",
    SceneProblem::Role { key, .. } if key == "bricks[1].role", "`bricks[1].role`");

#[test]
fn non_finite_number_in_code_built_scene_is_caught() {
    let mut s = paper_config(1, PAPER_SEED).unwrap();
    s.bricks[3].yaw_deg = f64::NAN;
    let problems = s.validate().unwrap_err();
    assert!(problems
        .iter()
        .any(|p| matches!(p, SceneProblem::NonFinite { key } if key == "bricks[3].yaw")));
}

#[test]
fn committed_paper_files_equal_the_generator() {
    for kind in 1..=10u8 {
        let path = root()
            .join("assets/scenes")
            .join(generate::paper_file_name(kind));
        let committed = std::fs::read_to_string(&path).unwrap();
        let generated = paper_config(kind, PAPER_SEED).unwrap().to_json_string();
        assert_eq!(
            committed,
            generated,
            "{} differs from the generator: run `isolate scenes write assets/scenes --force`",
            path.display()
        );
        let loaded = Scene::load(&path).unwrap();
        assert_eq!(loaded, paper_config(kind, PAPER_SEED).unwrap());
    }
}

fn noise(scene: &Scene) -> impl Iterator<Item = &isolate::scene::Brick> {
    scene.bricks.iter().filter(|b| b.role == Role::Noise)
}

#[test]
fn every_paper_config_has_18_bricks_and_interest_at_centre() {
    for kind in 1..=10u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        assert_eq!(s.bricks.len(), 18);
        assert_eq!(s.noise_count(), 17);
        let i = &s.bricks[s.interest_index().unwrap()];
        assert_eq!((i.x_m, i.y_m, i.level), (0.0, 0.0, 0));
    }
}

#[test]
fn configs_1_to_3_are_radial_with_stacks_of_two() {
    for kind in 1..=3u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        let r: Vec<f64> = noise(&s).map(|b| b.x_m.hypot(b.y_m)).collect();
        // Density (bricks per square metre) in the inner disc against the outer ring.
        let inner = r.iter().filter(|&&r| r < 0.07).count() as f64
            / (std::f64::consts::PI * 0.07f64.powi(2));
        let outer = r.iter().filter(|&&r| (0.07..0.14).contains(&r)).count() as f64
            / (std::f64::consts::PI * (0.14f64.powi(2) - 0.07f64.powi(2)));
        assert!(
            inner > 2.0 * outer,
            "config {kind}: inner {inner:.0}/m2, outer {outer:.0}/m2"
        );
        let max_level = s.bricks.iter().map(|b| b.level).max().unwrap();
        assert_eq!(max_level, 1, "config {kind}: stacks of up to 2");
    }
}

#[test]
fn configs_4_to_9_lean_the_way_they_claim() {
    for kind in 4..=9u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        let (pos, neg) = match kind {
            4 | 5 => (
                noise(&s).filter(|b| b.x_m > 0.0).count(),
                noise(&s).filter(|b| b.x_m < 0.0).count(),
            ),
            6 | 7 => (
                noise(&s).filter(|b| b.x_m < 0.0).count(),
                noise(&s).filter(|b| b.x_m > 0.0).count(),
            ),
            _ => (
                noise(&s).filter(|b| b.y_m < 0.0).count(),
                noise(&s).filter(|b| b.y_m > 0.0).count(),
            ),
        };
        assert!(
            pos >= 2 * neg,
            "config {kind}: {pos} on the claimed side, {neg} opposite"
        );
    }
}

#[test]
fn config_10_piles_stacks_of_three_over_the_interest() {
    let s = paper_config(10, PAPER_SEED).unwrap();
    let on_interest = noise(&s).filter(|b| b.x_m.hypot(b.y_m) < 0.005).count();
    assert_eq!(
        on_interest, 2,
        "the object of interest is the bottom of a stack of 3"
    );
    assert_eq!(s.bricks.iter().map(|b| b.level).max(), Some(2));
    assert!(
        noise(&s).all(|b| b.x_m.hypot(b.y_m) < 0.09),
        "concentrated in the middle"
    );
    // After settling, a brick rests on the object of interest.
    let (world, _) = World::settled(&s, PhysicsConfig::default());
    let snap = world.snapshot();
    let i = snap.brick(s.interest_index().unwrap()).unwrap();
    let resting_on = snap.bricks.iter().filter(|b| {
        b.role == Role::Noise
            && (b.p_in_world.z - i.p_in_world.z - 0.019).abs() < 0.002
            && (b.p_in_world.truncate() - i.p_in_world.truncate()).length() < 0.008
    });
    assert_eq!(resting_on.count(), 1);
    assert_eq!(
        snap.levels().iter().filter(|&&l| l == 2).count(),
        6,
        "six stacks of three stay up"
    );
}

#[test]
fn save_then_load_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    for kind in [1u8, 10] {
        let s = paper_config(kind, 7).unwrap();
        let p = dir.path().join("s.json");
        s.save(&p).unwrap();
        assert_eq!(Scene::load(&p).unwrap(), s);
    }
}

bad_file!(
    table_twice,
    "table-twice.json",
    SceneProblem::TableTwice,
    "`workspace`"
);
bad_file!(
    robot_on_the_table,
    "robot-on-table.json",
    SceneProblem::RobotOnTable { .. },
    "`robot.base`"
);
bad_file!(
    table_out_of_reach,
    "table-out-of-reach.json",
    SceneProblem::TableOutOfReach { .. },
    "no part of the table"
);

#[test]
fn a_scene_without_robot_or_table_is_the_papers_setup() {
    use isolate::robot::Placement;
    use isolate::scene::Rect;
    let text = r#"{"format": "isolate-scene/1", "name": "a", "bricks": [{"role": "interest", "x": 0, "y": 0}]}"#;
    let s = Scene::from_json_str(text, std::path::Path::new("a.json")).unwrap();
    assert_eq!(s.robot, Placement::PAPER);
    assert_eq!(s.table, Rect::table_in_front_of(&Placement::PAPER));
    let ws = s.effective_workspace().unwrap();
    assert!(ws.centre_m()[0].abs() < 1e-6 && ws.centre_m()[1].abs() < 1e-4);
    // The table is larger than the effective workspace, on every side but the robot's.
    assert!(s.table.x_m[0] < ws.x_m[0] - 0.1 && s.table.x_m[1] > ws.x_m[1] + 0.1);
    assert!(s.table.y_m[1] > ws.y_m[1] + 0.1);
    assert_eq!(s.table.y_m[0], ws.y_m[0]);
}

#[test]
fn the_former_workspace_key_is_read_as_the_table_with_the_robot_at_its_near_edge() {
    // A file written before the robot: its workspace was the table top.
    let text = r#"{"format": "isolate-scene/1", "name": "old", "workspace": {"x": [-0.15, 0.15], "y": [-0.15, 0.15]}, "bricks": [{"role": "interest", "x": 0, "y": 0}, {"role": "noise", "x": 0.05, "y": 0.12}]}"#;
    let s = Scene::from_json_str(text, std::path::Path::new("old.json")).unwrap();
    assert_eq!(s.table.x_m, [-0.15, 0.15]);
    // Centred on the table's near edge, the gap in front of it.
    let [bx, by] = s.robot.base_in_world_m;
    assert_eq!(bx, 0.0);
    let front = by + 0.5 * isolate::robot::BASE_SIZE_M[0];
    assert!(
        (front + isolate::scene::TABLE_GAP_M - (-0.15)).abs() < 1e-9,
        "{by}"
    );
    // The arm reaches part of that table: the far brick is on it but out of the workspace.
    let ws = s.effective_workspace().unwrap();
    assert_eq!(ws.y_m[0], -0.15);
    assert_eq!(s.outside_workspace(), vec![1]);
    // Written again, the key is the table's.
    let again = s.to_json_string();
    assert!(again.contains("\"table\"") && !again.contains("\"workspace\""));
    assert_eq!(
        Scene::from_json_str(&again, std::path::Path::new("x.json")).unwrap(),
        s
    );
}

#[test]
fn a_robot_given_without_a_table_gets_the_default_table_in_front_of_it() {
    let text = r#"{"format": "isolate-scene/1", "name": "moved", "robot": {"base": [0.1, -0.5]}, "bricks": [{"role": "interest", "x": 0.1, "y": -0.09}]}"#;
    let s = Scene::from_json_str(text, std::path::Path::new("m.json")).unwrap();
    assert_eq!(s.robot.base_in_world_m, [0.1, -0.5]);
    assert_eq!(s.table, isolate::scene::Rect::table_in_front_of(&s.robot));
    let ws = s.effective_workspace().unwrap();
    assert!((ws.centre_m()[0] - 0.1).abs() < 1e-6);
}

bad_file!(
    duplicate_key,
    "duplicate-key.json",
    SceneProblem::DuplicateKey { line: 2, .. },
    "duplicate key `x`"
);
bad_file!(
    not_utf8,
    "not-utf8.json",
    SceneProblem::InvalidUtf8 {
        line: 2,
        column: 14,
        ..
    },
    "not UTF-8"
);
bad_file!(bricks_one_metre_tall_heavy_and_spun, "huge-bricks.json",
    SceneProblem::OutOfLimits { key, .. } if key == "brick.size[2]", "0.015 to 0.1 m");
bad_file!(a_table_of_a_hundred_metres, "table-too-large.json",
    SceneProblem::OutOfLimits { key, .. } if key == "table.x", "(its side)");
bad_file!(bricks_too_small_for_the_top_camera_of_a_wide_shallow_table, "too-few-pixels.json",
    SceneProblem::TooFewPixels { px, .. } if *px < 4.0, "at least 4 are needed");

#[test]
fn every_limit_of_a_degenerate_scene_is_named() {
    let (msg, problems) = problems("huge-bricks.json");
    for key in ["brick.size[2]", "brick.mass", "bricks[0].yaw"] {
        assert!(
            problems
                .iter()
                .any(|p| matches!(p, SceneProblem::OutOfLimits { key: k, .. } if k == key)),
            "{key}: {msg}"
        );
    }
    let too_small = r#"{"format": "isolate-scene/1", "name": "s", "brick": {"size": [1e-6, 0.032, 0.019], "mass": 5e-324}, "bricks": [{"role": "interest", "x": 0, "y": 0}]}"#;
    let e = Scene::from_json_str(too_small, std::path::Path::new("s.json")).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("`brick.size[0]`") && text.contains("`brick.mass`"),
        "{text}"
    );
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let s = Scene::load(&data("bom.json")).unwrap();
    assert_eq!(s.name, "bom");
}

#[test]
fn a_brick_with_a_type_error_hides_none_of_the_others_problems() {
    let (msg, problems) = problems("type-error-and-more.json");
    assert!(problems
        .iter()
        .any(|p| matches!(p, SceneProblem::WrongType { key, .. } if key == "bricks[1].x")));
    // Brick 2 is off the table, and is still said to be, under its own index.
    assert!(
        problems
            .iter()
            .any(|p| matches!(p, SceneProblem::OutsideTable { key, .. } if key == "bricks[2]")),
        "{msg}"
    );
    // The interest rule is not judged on what could not be read.
    assert!(!problems
        .iter()
        .any(|p| matches!(p, SceneProblem::InterestCount { .. })));
}

#[test]
fn long_values_and_long_lists_of_problems_are_cut() {
    let long_name = "n".repeat(100_000);
    let text = format!(
        r#"{{"format": "isolate-scene/1", "name": "{long_name}", "bricks": [{}]}}"#,
        (0..200)
            .map(|i| format!(r#"{{"role": "noise", "x": {}, "y": 0}}"#, 1.0 + i as f64))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let e = Scene::from_json_str(&text, std::path::Path::new("long.json")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.len() < 4_000, "{} bytes of message", msg.len());
    assert!(msg.contains("(100000 characters)"), "{msg}");
    assert!(msg.contains("more problems"), "{msg}");
}

#[test]
fn only_regular_files_of_bounded_size_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let e = Scene::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("not a regular file (a folder)"), "{e}");
    let fifo = dir.path().join("fifo.json");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        // Would block forever if opened for reading.
        let e = Scene::load(&fifo).unwrap_err().to_string();
        assert!(e.contains("a FIFO"), "{e}");
    }
    let e = Scene::load(std::path::Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("a character device"), "{e}");
    let big = dir.path().join("big.json");
    std::fs::write(
        &big,
        vec![b' '; (isolate::scene::MAX_FILE_BYTES + 1) as usize],
    )
    .unwrap();
    let e = Scene::load(&big).unwrap_err().to_string();
    assert!(e.contains("more than a scene file may hold"), "{e}");
}

#[test]
fn distractors_of_other_sizes_load_round_trip_and_keep_to_the_limits() {
    let text = r#"{"format": "isolate-scene/1", "name": "d", "bricks": [
        {"role": "interest", "x": 0, "y": 0},
        {"role": "distractor", "x": 0.1, "y": 0.02, "size": [0.0636, 0.0318, 0.0192], "colour": [0.8, 0.1, 0.08]}]}"#;
    let s = Scene::from_json_str(text, std::path::Path::new("d.json")).unwrap();
    assert_eq!(s.bricks[1].role, isolate::scene::Role::Distractor);
    assert_eq!(s.bricks[1].size_m, Some([0.0636, 0.0318, 0.0192]));
    assert_eq!(s.noise_count(), 0);
    let again = Scene::from_json_str(&s.to_json_string(), std::path::Path::new("d.json")).unwrap();
    assert_eq!(again, s);
    let big = text.replace("0.0636", "0.2");
    let e = Scene::from_json_str(&big, std::path::Path::new("d.json")).unwrap_err();
    assert!(
        e.to_string()
            .contains("bricks[1].size[0]`: 0.2 is outside the limits 0.015 to 0.1 m"),
        "{e}"
    );
}

/// The suite: the same seeds give the same files; every scene validates, with every brick
/// inside the effective workspace of its own robot and table; every family is there in
/// both tiers, each as it says.
#[test]
fn the_scene_suite_is_deterministic_valid_and_holds_every_family() {
    use isolate::scene::suite::{family_of, suite, Family, Tier};
    for tier in Tier::ALL {
        let a = suite(tier, 1_000_000, 27).unwrap();
        let b = suite(tier, 1_000_000, 27).unwrap();
        assert_eq!(a, b, "{tier:?}");
        // A scene is the same whatever the suite's count.
        assert_eq!(suite(tier, 1_000_009, 1).unwrap()[0], a[9]);
        let mut seen = std::collections::BTreeSet::new();
        for s in &a {
            s.validate().unwrap_or_else(|p| panic!("{}: {p:?}", s.name));
            assert!(s.outside_workspace().is_empty(), "{}", s.name);
            let (t, family) = family_of(&s.name).unwrap();
            assert_eq!(t, tier);
            seen.insert(family);
            let interest = &s.bricks[s.interest_index().unwrap()];
            let ws = s.effective_workspace().unwrap();
            let noise = s.bricks.iter().filter(|b| b.role == Role::Noise).count();
            match family {
                Family::Tower => assert!(
                    s.bricks.iter().any(|b| b.level >= 1
                        && (b.x_m - interest.x_m).hypot(b.y_m - interest.y_m) < 0.005),
                    "{}: nothing stacked on the object of interest",
                    s.name
                ),
                Family::Dense if tier == Tier::Hard => {
                    assert!(noise >= 19, "{}: {noise} noise", s.name)
                }
                Family::MixedSizes => assert!(
                    s.bricks
                        .iter()
                        .any(|b| b.role == Role::Noise && b.size_m.is_some()),
                    "{}",
                    s.name
                ),
                Family::Tinted => assert!(
                    s.bricks.iter().all(|b| b.colour.is_some())
                        && s.bricks.iter().any(|b| b.role == Role::Distractor),
                    "{}",
                    s.name
                ),
                Family::RobotMoved => assert_ne!(
                    s.robot.base_in_world_m[0], 0.0,
                    "{}: the robot was not moved",
                    s.name
                ),
                Family::FarEdge => assert!(
                    interest.y_m > ws.centre_m()[1],
                    "{}: the object of interest is not in the far half",
                    s.name
                ),
                // A shell brick at a corner of the object of interest stands up to
                // (32 + 10) mm x sqrt 2 = 59 mm from its centre.
                Family::ShellBorder | Family::ShellCorner => assert!(
                    s.bricks
                        .iter()
                        .filter(|b| b.role == Role::Noise
                            && (b.x_m - interest.x_m).hypot(b.y_m - interest.y_m) < 0.06)
                        .count()
                        >= 2,
                    "{}: no shell",
                    s.name
                ),
                _ => {}
            }
        }
        assert_eq!(seen.len(), Family::ALL.len(), "{tier:?}: {seen:?}");
    }
}

#[test]
fn scenes_suite_writes_files_that_run_reads_as_a_folder() {
    use crate::util::{isolate, text};
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(
        dir.path(),
        &[
            "scenes", "suite", "--tier", "hard", "--seed", "7", "--count", "3", "--out", "s",
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stdout.contains("wrote 3 hard scenes (seeds 7..=9)"),
        "{stdout}"
    );
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("s"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "hard-dense-7.json",
            "hard-shell-border-8.json",
            "hard-shell-corner-9.json"
        ]
    );
    let files: Vec<String> = names
        .iter()
        .map(|n| dir.path().join("s").join(n).to_string_lossy().into_owned())
        .collect();
    let mut args = vec!["scenes", "validate"];
    args.extend(files.iter().map(String::as_str));
    let out = isolate(dir.path(), &args);
    assert!(out.status.success(), "{:?}", text(&out));
    // Bad counts are refused, naming the range.
    let out = isolate(
        dir.path(),
        &[
            "scenes", "suite", "--tier", "hard", "--seed", "7", "--count", "0", "--out", "t",
        ],
    );
    let (_, stderr) = text(&out);
    assert!(!out.status.success());
    assert!(stderr.contains("1 to 10000 scenes"), "{stderr}");
    assert!(!dir.path().join("t").exists(), "nothing half-written");
}

/// `scripts/variants.py`, which judges a change against the physics' own noise: its
/// variants of a suite are the same scenes (the same bricks, the same names) with the bricks
/// listed in another order, it writes nothing over an existing folder, and its verdict
/// compares the builds' means.
#[test]
fn scene_variants_list_the_same_bricks_in_another_order_and_compare_by_the_mean() {
    use crate::util::{isolate_ok, text};
    let python = std::env::var("ISOLATE_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = root().join("scripts/variants.py");
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "scenes", "suite", "--tier", "hard", "--seed", "7", "--count", "3", "--out", "s",
        ],
    );
    let run = |args: &[&str]| {
        std::process::Command::new(&python)
            .arg(&script)
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let out = run(&["write", "--variants", "2", "--out", "v", "s"]);
    assert!(out.status.success(), "{:?}", text(&out));
    let bricks = |scene: &Scene| {
        let mut v: Vec<String> = scene.bricks.iter().map(|b| format!("{b:?}")).collect();
        v.sort();
        v
    };
    let mut reordered = 0;
    for name in ["hard-dense-7", "hard-shell-border-8", "hard-shell-corner-9"] {
        let listed = Scene::load(&dir.path().join(format!("s/{name}.json"))).unwrap();
        for k in [1, 2] {
            let variant = Scene::load(&dir.path().join(format!("v/v{k}/s/{name}.json"))).unwrap();
            assert_eq!(variant.name, listed.name);
            assert_eq!(bricks(&variant), bricks(&listed), "{name}, variant {k}");
            reordered += usize::from(variant.bricks != listed.bricks);
        }
    }
    assert!(
        reordered >= 5,
        "only {reordered} of 6 variants list their bricks in another order"
    );
    // An existing folder is refused, and nothing is left beside it.
    let out = run(&["write", "--variants", "2", "--out", "v", "s"]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("v exists"), "{stderr}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    // Two builds over two variants each: the change isolates one scene more on average
    // but has more accident episodes, so it is not at least as good.
    let bench = |file: &str, isolated: [bool; 2], accidental: [bool; 2]| {
        let episodes: Vec<serde_json::Value> = (0..2)
            .map(|i| {
                serde_json::json!({
                    "scene": format!("hard-dense-{i}"), "planner": "lookahead",
                    "isolated": isolated[i], "accidental": accidental[i],
                    "gave_up_reason": null, "success_pct": 90.0,
                    "manipulations_per_object": 0.5,
                })
            })
            .collect();
        let report = serde_json::json!({"bench": "planners", "episodes": episodes});
        std::fs::write(dir.path().join(file), report.to_string()).unwrap();
    };
    bench("b0.json", [true, false], [false, false]);
    bench("b1.json", [false, false], [false, false]);
    bench("c0.json", [true, true], [false, true]);
    bench("c1.json", [true, false], [false, false]);
    let compare = || {
        let out = run(&[
            "compare",
            "--json",
            "--baseline",
            "b0.json",
            "b1.json",
            "--change",
            "c0.json",
            "c1.json",
        ]);
        assert!(out.status.success(), "{:?}", text(&out));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let report = compare();
    assert_eq!(report["baseline"]["mean"]["isolated"], 0.5);
    assert_eq!(report["change"]["mean"]["isolated"], 1.5);
    assert_eq!(report["change"]["mean"]["accident_episodes"], 0.5);
    assert_eq!(
        report["flipping_in_baseline"],
        serde_json::json!(["hard-dense-0"])
    );
    assert_eq!(report["gained_by_change"], serde_json::json!([]));
    assert_eq!(report["at_least_as_good"], false);
    // Without the accident, it is.
    bench("c0.json", [true, true], [false, false]);
    assert_eq!(compare()["at_least_as_good"], true);
}
