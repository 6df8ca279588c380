//! Stability, pushing and determinism of the rapier world.

use glam::Vec2;
use isolate::physics::{PhysicsConfig, Push, World};
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::{Brick, Role, Scene};

/// A scene in the paper's setup: the robot at (0, -0.398), the effective workspace about
/// x +-0.228, y +-0.092 m.
fn scene(bricks: Vec<Brick>) -> Scene {
    Scene::new("t", bricks)
}

fn at(role: Role, x: f64, y: f64, level: u32) -> Brick {
    Brick {
        level,
        ..Brick::new(role, x, y)
    }
}

fn settled(s: &Scene) -> World {
    let (w, report) = World::settled(s, PhysicsConfig::default());
    assert!(report.all_asleep, "{} did not settle: {report:?}", s.name);
    w
}

#[test]
fn settled_paper_scenes_drift_less_than_a_tenth_of_a_millimetre_in_two_seconds() {
    for kind in 1..=10u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        let mut w = settled(&s);
        let before = w.snapshot();
        assert!(w.wait(2.0).is_empty());
        let after = w.snapshot();
        assert_eq!(before.bricks.len(), after.bricks.len());
        for (a, b) in before.bricks.iter().zip(&after.bricks) {
            let drift_mm = a.p_in_world.distance(b.p_in_world) * 1e3;
            assert!(
                drift_mm < 0.1,
                "paper-{kind:02} brick {}: drift {drift_mm} mm",
                a.index
            );
        }
    }
}

#[test]
fn a_stack_of_three_stays_up() {
    let s = scene(vec![
        at(Role::Interest, 0.0, 0.0, 0),
        at(Role::Noise, 0.001, 0.0, 1),
        at(Role::Noise, 0.0, 0.001, 2),
    ]);
    let mut w = settled(&s);
    w.wait(2.0);
    let snap = w.snapshot();
    let top = snap.brick(2).unwrap();
    assert!(
        (top.p_in_world.z - 2.5 * 0.019).abs() < 0.001,
        "top at z {}",
        top.p_in_world.z
    );
    assert!(top.p_in_world.truncate().length() < 0.003);
}

#[test]
fn a_dropped_brick_does_not_tunnel_through_the_table() {
    // Level 12 starts it about 0.24 m up: it lands at about 2 m/s.
    let s = scene(vec![at(Role::Interest, 0.0, 0.0, 12)]);
    let w = settled(&s);
    let b = w.snapshot().brick(0).copied().unwrap();
    assert!(
        (b.p_in_world.z - 0.0095).abs() < 0.001,
        "rests at z {}",
        b.p_in_world.z
    );
}

#[test]
fn a_fast_pusher_does_not_tunnel_through_a_brick() {
    let s = scene(vec![
        at(Role::Interest, 0.0, 0.07, 0),
        at(Role::Noise, 0.0, 0.0, 0),
    ]);
    let mut w = settled(&s);
    // At 1 m/s, faster than the arm's joints allow a push (the benchmark sweep does not
    // slow for them): the fingers move 8 mm a step, a quarter of the brick.
    let push = Push::new(Vec2::new(-0.2, 0.0), Vec2::new(0.21, 0.0)).with_speed(1.0);
    let out = w.sweep(&push).unwrap();
    assert_eq!(out.touched, vec![1]);
    assert_eq!(
        out.left.iter().map(|l| l.brick).collect::<Vec<_>>(),
        vec![1]
    );
}

#[test]
fn overlapping_placements_are_resolved_by_settling() {
    let s = scene(vec![
        at(Role::Interest, 0.0, 0.0, 0),
        at(Role::Noise, 0.01, 0.0, 0),
    ]);
    let w = settled(&s);
    let snap = w.snapshot();
    let (a, b) = (snap.brick(0).unwrap(), snap.brick(1).unwrap());
    let apart = (a.p_in_world.x - b.p_in_world.x).abs() > 0.0315
        || (a.p_in_world.y - b.p_in_world.y).abs() > 0.0315
        || (a.p_in_world.z - b.p_in_world.z).abs() > 0.0185;
    assert!(
        apart,
        "still overlapping: {:?} {:?}",
        a.p_in_world, b.p_in_world
    );
}

/// A row of noise bricks on y = 0, two bricks 0.05 m beside it, the interest out of the way.
fn row_scene() -> Scene {
    let mut bricks = vec![at(Role::Interest, -0.15, 0.06, 0)];
    for x in [-0.08, -0.02, 0.04, 0.1] {
        bricks.push(at(Role::Noise, x, 0.0, 0));
    }
    bricks.push(at(Role::Noise, 0.0, 0.05, 0));
    bricks.push(at(Role::Noise, 0.07, -0.05, 0));
    scene(bricks)
}

#[test]
fn a_sweep_removes_exactly_the_bricks_in_its_corridor() {
    let mut w = settled(&row_scene());
    let out = w
        .execute(&Push::new(Vec2::new(-0.12, 0.0), Vec2::new(0.21, 0.0)))
        .unwrap();
    let mut left: Vec<usize> = out.left.iter().map(|l| l.brick).collect();
    left.sort_unstable();
    assert_eq!(left, vec![1, 2, 3, 4], "{out:?}");
    assert!(w.is_in_scene(0) && w.is_in_scene(5) && w.is_in_scene(6));
    // The gripper met the first brick of the row itself; it never reached those beside.
    assert!(out.touched.contains(&1), "{out:?}");
    assert!(out.touched.iter().all(|i| (1..=4).contains(i)), "{out:?}");
    assert!(out.gripper_touched(Role::Noise), "{out:?}");
    assert!(out.sim_time_s > 0.33 / 0.05, "{out:?}");
}

#[test]
fn a_brick_beside_the_corridor_is_not_touched_and_stays_put() {
    let s = scene(vec![
        at(Role::Interest, -0.15, 0.06, 0),
        at(Role::Noise, 0.0, 0.05, 0),
    ]);
    let mut w = settled(&s);
    let before = w.snapshot().brick(1).copied().unwrap();
    let out = w
        .execute(&Push::new(Vec2::new(-0.12, 0.0), Vec2::new(0.2, 0.0)))
        .unwrap();
    assert!(out.touched.is_empty() && out.left.is_empty(), "{out:?}");
    let after = w.snapshot().brick(1).copied().unwrap();
    assert!(before.p_in_world.distance(after.p_in_world) < 1e-4);
}

#[test]
fn pushing_a_stack_of_two_moves_both() {
    let s = scene(vec![
        at(Role::Interest, -0.15, 0.06, 0),
        at(Role::Noise, 0.0, 0.0, 0),
        at(Role::Noise, 0.0, 0.0, 1),
    ]);
    let mut w = settled(&s);
    // Stop short of the border so both stay in the workspace to be measured.
    let out = w
        .execute(&Push::new(Vec2::new(-0.12, 0.0), Vec2::new(0.05, 0.0)))
        .unwrap();
    assert!(
        out.touched.contains(&1) && out.touched.contains(&2),
        "{out:?}"
    );
    let snap = w.snapshot();
    for i in [1, 2] {
        let b = snap.brick(i).unwrap();
        assert!(b.p_in_world.x > 0.05, "brick {i} at {:?}", b.p_in_world);
    }
}

#[test]
fn the_same_scene_and_pushes_give_bit_identical_poses() {
    let run = || {
        let s = paper_config(3, PAPER_SEED).unwrap();
        let mut w = settled(&s);
        let mut outcomes = Vec::new();
        for y in [0.0f32, 0.04, -0.05] {
            outcomes.push(
                w.execute(&Push::new(Vec2::new(-0.2, y), Vec2::new(0.2, y)))
                    .unwrap(),
            );
        }
        (w.snapshot(), outcomes)
    };
    let (a, oa) = run();
    let (b, ob) = run();
    assert_eq!(oa, ob);
    assert_eq!(a.bricks.len(), b.bricks.len());
    for (p, q) in a.bricks.iter().zip(&b.bricks) {
        assert_eq!(
            p.p_in_world.to_array().map(f32::to_bits),
            q.p_in_world.to_array().map(f32::to_bits)
        );
        assert_eq!(
            p.world_from_brick.to_array().map(f32::to_bits),
            q.world_from_brick.to_array().map(f32::to_bits)
        );
    }
}

#[test]
fn removing_a_brick_by_hand_lets_what_was_on_it_fall() {
    let s = scene(vec![
        at(Role::Interest, 0.05, 0.05, 0),
        at(Role::Noise, 0.0, 0.0, 0),
        at(Role::Noise, 0.0, 0.0, 1),
    ]);
    let mut w = settled(&s);
    assert!(w.remove_brick(1).unwrap());
    assert!(!w.remove_brick(1).unwrap());
    assert!(w.remove_brick(9).is_err());
    w.settle();
    let top = w.snapshot().brick(2).copied().unwrap();
    assert!(
        (top.p_in_world.z - 0.0095).abs() < 0.001,
        "z {}",
        top.p_in_world.z
    );
}

#[test]
fn a_raised_push_takes_the_top_brick_and_leaves_the_bottom_one() {
    let s = scene(vec![
        at(Role::Interest, 0.0, 0.0, 0),
        at(Role::Noise, 0.0, 0.0, 1),
    ]);
    let mut w = settled(&s);
    let push = Push::new(Vec2::new(-0.12, 0.0), Vec2::new(0.215, 0.0)).at_height(0.019 + 0.003);
    let out = w.execute(&push).unwrap();
    assert_eq!(
        out.left.iter().map(|l| l.brick).collect::<Vec<_>>(),
        vec![1],
        "{out:?}"
    );
    assert_eq!(out.touched, vec![1]);
    let bottom = w.snapshot().brick(0).copied().unwrap();
    assert!(
        bottom.p_in_world.truncate().length() < 0.002,
        "{:?}",
        bottom.p_in_world
    );
}
