//! Stability, pushing and determinism of the rapier world.

use glam::Vec2;
use isolate::physics::{PhysicsConfig, Push, World};
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::{Brick, Role, Scene};

/// A scene in the paper's setup: the robot at (0, -0.398), the effective workspace about
/// x +-0.228, y +-0.092 m.
pub(crate) fn scene(bricks: Vec<Brick>) -> Scene {
    Scene::new("t", bricks)
}

pub(crate) fn at(role: Role, x: f64, y: f64, level: u32) -> Brick {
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

/// The arm's plane points at world angle `deg` (from +x towards +y) when joint 1 is at
/// `260 - deg` degrees: the base faces +y, and joint 1 turns about -z from its 170 degree
/// origin.
fn joint_1_for(deg: f64) -> f64 {
    (260.0 - deg).to_radians()
}

#[test]
fn a_link_sweeping_across_a_brick_moves_it_and_the_contact_names_the_link() {
    use isolate::robot::{JointAngles, Part};
    // A stack of three 0.188 m from joint 1's axis, 80 degrees round from +x.
    let robot = isolate::robot::Youbot::new(isolate::robot::Placement::PAPER);
    let [jx, jy] = robot.joint1_axis_in_world();
    let a = 80f64.to_radians();
    let (sx, sy) = (jx + 0.188 * a.cos(), jy + 0.188 * a.sin());
    let mut bricks = vec![at(Role::Interest, -0.15, 0.05, 0)];
    for level in 0..3 {
        bricks.push(at(Role::Noise, sx, sy, level));
    }
    let mut w = settled(&scene(bricks));
    let top_before = w.brick_position(3).unwrap();
    // Link 2 laid forward, link 3 hanging straight down from the elbow (its box reaches to
    // 4 cm above the table, into the top brick), link 4 forward again: the gripper is far
    // out at 8 cm, beyond the stack.
    let pose = |plane_deg: f64| {
        JointAngles([
            joint_1_for(plane_deg),
            155f64.to_radians(),
            (-56f64).to_radians(),
            12.5f64.to_radians(),
            167.5f64.to_radians(),
        ])
    };
    let aside = w.move_joints(pose(110.0));
    assert!(aside.contacts.is_empty(), "{aside:?}");
    let sweep = w.move_joints(pose(50.0));
    let parts: Vec<Part> = sweep.contacts.iter().map(|c| c.part).collect();
    assert!(
        parts
            .iter()
            .any(|p| matches!(p, Part::ArmLink(3) | Part::ArmLink(4))),
        "{sweep:?}"
    );
    assert!(parts.iter().all(|p| !p.is_gripper()), "{parts:?}");
    assert!(sweep.contacts.iter().any(|c| c.brick == 3));
    assert!(
        sweep
            .contacts
            .iter()
            .all(|c| c.part.name().starts_with("arm_link_")),
        "{sweep:?}"
    );
    w.settle();
    let moved = w
        .brick_position(3)
        .map_or(f32::INFINITY, |p| p.distance(top_before));
    assert!(moved > 0.005, "the top brick moved {moved} m");
}

#[test]
fn the_time_of_a_known_push_agrees_with_the_joint_speed_arithmetic() {
    use glam::DVec3;
    let mut w = settled(&scene(vec![at(Role::Interest, -0.15, 0.05, 0)]));
    let robot = *w.robot();
    let home = robot.home_pose();
    assert_eq!(w.arm_pose(), home);
    let (start, end) = (Vec2::new(-0.05, -0.02), Vec2::new(0.05, -0.02));
    let out = w.execute(&Push::new(start, end)).unwrap();
    let m = out.motion.expect("carried out");
    assert!(!m.cut_by_reach && out.refused.is_none());
    // By hand: joint space from home to the pose above the start at 0.08 m (and back from
    // above the end): every joint in proportion, paced by the one that moves most, on a
    // trapezoid of pi/2 rad/s and 2 rad/s^2; vertical lines of 78 mm and the sweep of
    // 0.1 m at 0.05 m/s with 0.5 m/s^2 ramps (v / a more than distance / v).
    let (w_max, a_max) = (std::f64::consts::FRAC_PI_2, 2.0);
    let trapezoid = |d: f64| {
        if d >= w_max * w_max / a_max {
            d / w_max + w_max / a_max
        } else {
            2.0 * (d / a_max).sqrt()
        }
    };
    // The pose above the end is the one the arm reaches following the lines: the solution
    // nearest the pose above the start.
    let above = |p: Vec2, near| {
        robot
            .ik_push(DVec3::new(p.x as f64, p.y as f64, 0.08), 0.0, Some(near))
            .unwrap()
    };
    let above_start = above(start, &home);
    let approach = trapezoid(above_start.max_abs_diff(&home));
    let back = trapezoid(above(end, &above_start).max_abs_diff(&home));
    let line = |d: f64| d / 0.05 + 0.05 / 0.5;
    let expected = [approach, line(0.078), line(0.1), line(0.078), back];
    for (k, (got, want)) in m.phase_s.iter().zip(expected).enumerate() {
        assert!(
            (got - want).abs() < 2e-3,
            "phase {k}: {got} s, by hand {want} s"
        );
    }
    assert!((m.duration_s - expected.iter().sum::<f64>()).abs() < 1e-2);
    // The arm is home again, and the world's clock ran at least as long as the motion.
    assert_eq!(w.arm_pose(), home);
    assert!(out.sim_time_s as f64 >= m.duration_s);
}

#[test]
fn a_push_beyond_the_reach_is_cut_and_one_wholly_outside_it_refused() {
    let mut w = settled(&scene(vec![at(Role::Interest, -0.15, 0.05, 0)]));
    let ws = w.workspace();
    // Along x near the far border, border to border: only the middle is reachable.
    let y = ws.y_m[1] as f32 - 0.015;
    let far = Push::new(
        Vec2::new(ws.x_m[0] as f32, y),
        Vec2::new(ws.x_m[1] as f32, y),
    );
    let out = w.execute(&far).unwrap();
    let m = out.motion.expect("cut, not refused");
    assert!(m.cut_by_reach);
    assert!(m.swept_from_m[0] > ws.x_m[0] as f32 + 0.05, "{m:?}");
    assert!(m.swept_to_m[0] < ws.x_m[1] as f32 - 0.05, "{m:?}");
    // Nowhere near the arm: refused, with the reason, and nothing moved.
    let steps = w.steps();
    let nowhere = Push::new(Vec2::new(0.3, 0.4), Vec2::new(0.32, 0.4));
    let out = w.execute(&nowhere).unwrap();
    assert!(out.motion.is_none());
    let reason = out.refused.unwrap();
    assert!(reason.contains("within the arm's reach"), "{reason}");
    assert!(out.contacts.is_empty());
    assert_eq!(w.arm_pose(), w.robot().home_pose());
    // Only the settling after it: no motion was stepped.
    assert!(w.steps() - steps < 60, "{} steps", w.steps() - steps);
}

/// A duplicated world steps on exactly as the original does (the lookahead simulates every
/// candidate push in a duplicate of one settled proxy world): the same outcome and the same
/// poses, bit for bit, after the same push, on several scenes and pushes.
#[test]
fn a_duplicated_world_steps_on_exactly_as_the_original() {
    for kind in [1, 4, 7] {
        let original = settled(&paper_config(kind, PAPER_SEED).unwrap());
        for (from, to) in [
            (Vec2::new(-0.15, 0.0), Vec2::new(0.1, 0.0)),
            (Vec2::new(0.0, -0.07), Vec2::new(0.02, 0.08)),
        ] {
            let mut a = original.duplicate();
            let mut b = original.duplicate();
            let push = Push::new(from, to);
            let oa = a.execute(&push).unwrap();
            let ob = b.execute(&push).unwrap();
            assert_eq!(format!("{oa:?}"), format!("{ob:?}"), "paper-{kind:02}");
            assert_eq!(a.snapshot(), b.snapshot(), "paper-{kind:02}");
            // And as the world it was copied from.
            let mut c = settled(&paper_config(kind, PAPER_SEED).unwrap());
            let oc = c.execute(&push).unwrap();
            assert_eq!(format!("{oa:?}"), format!("{oc:?}"), "paper-{kind:02}");
            assert_eq!(a.snapshot(), c.snapshot(), "paper-{kind:02}");
        }
    }
}

/// A trace keeps a step per step of the push's clock (settling included; a step glided
/// through clear air as one stepped), the arm's
/// phases in order then the settling, the moving bricks' poses ending where the snapshot
/// has them, and does not change what the push does.
#[test]
fn a_trace_keeps_every_step_of_a_push_and_changes_nothing() {
    let scene = paper_config(1, PAPER_SEED).unwrap();
    let push = Push::new(Vec2::new(-0.15, 0.0), Vec2::new(0.1, 0.0));
    let mut plain = settled(&scene);
    let mut traced = settled(&scene);
    traced.start_trace();
    let a = plain.execute(&push).unwrap();
    let b = traced.execute(&push).unwrap();
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(plain.snapshot(), traced.snapshot());
    let trace = traced.take_trace();
    let dt_s = PhysicsConfig::default().dt_s;
    assert_eq!(trace.len(), (b.sim_time_s / dt_s).round() as usize);
    assert!(trace.len() as u64 > b.steps, "the approach glided");
    assert!(traced.take_trace().is_empty(), "taken once");
    let phases: Vec<_> = trace.iter().map(|s| s.phase).collect();
    let mut seen = phases.clone();
    seen.dedup();
    let settle_from = seen.iter().position(|p| p.is_none()).unwrap();
    assert!(seen[settle_from..].iter().all(|p| p.is_none()), "{seen:?}");
    assert!(settle_from >= 3, "{seen:?}");
    assert!(trace.windows(2).all(|w| w[0].time_s < w[1].time_s));
    // Every brick's last kept pose is the snapshot's (or it left the scene).
    let mut last = std::collections::BTreeMap::new();
    for step in &trace {
        for &(i, p, q) in &step.moved_bricks {
            last.insert(i, (p, q));
        }
        for i in &step.gone_bricks {
            last.remove(i);
        }
    }
    for brick in traced.snapshot().bricks {
        if let Some((p, q)) = last.get(&brick.index) {
            assert_eq!((*p, *q), (brick.p_in_world, brick.world_from_brick));
        }
    }
    assert!(
        !a.touched.is_empty() && !last.is_empty(),
        "the push moved bricks"
    );
    assert!(
        plain.take_trace().is_empty(),
        "no trace without start_trace"
    );
}

/// The premise of `scripts/variants.py`: a scene whose bricks are listed in another order is
/// the same scene. rapier builds its bodies in that order and its rounding follows, so the
/// settled poses are not bit for bit the same, but every brick settles where it settles in
/// the scene as listed: its corners within a quarter of a millimetre (0.07 mm at most on
/// the paper's ten when this was written). What a push then does may differ far more
/// (through paper-04's middle one order carried out six bricks and the other three): that
/// is the noise the variants measure.
#[test]
fn a_scene_listing_its_bricks_in_another_order_settles_the_same() {
    let mut differed = false;
    for kind in 1..=10u8 {
        let listed = paper_config(kind, PAPER_SEED).unwrap();
        // Reversed: brick i of `reordered` is brick n - 1 - i of `listed`.
        let n = listed.bricks.len();
        let mut reordered = listed.clone();
        reordered.bricks.reverse();
        let (sa, sb) = (settled(&listed).snapshot(), settled(&reordered).snapshot());
        assert_eq!(sa.bricks.len(), sb.bricks.len(), "paper-{kind:02}");
        for p in &sa.bricks {
            let q = sb
                .bricks
                .iter()
                .find(|q| q.index == n - 1 - p.index)
                .unwrap_or_else(|| panic!("paper-{kind:02}: brick {} gone", p.index));
            // The farthest a corner of the brick lies from the same corner in the other.
            let corner_in_brick = glam::Vec3::new(0.016, 0.016, 0.0095);
            let apart_mm = [1.0f32, -1.0]
                .into_iter()
                .flat_map(|sx| [1.0f32, -1.0].map(|sy| glam::Vec3::new(sx, sy, 1.0)))
                .map(|sign| {
                    let c_in_brick = corner_in_brick * sign;
                    let c_in_world_p = p.p_in_world + p.world_from_brick * c_in_brick;
                    let c_in_world_q = q.p_in_world + q.world_from_brick * c_in_brick;
                    c_in_world_p.distance(c_in_world_q) * 1e3
                })
                .fold(0.0f32, f32::max);
            assert!(
                apart_mm < 0.25,
                "paper-{kind:02} brick {}: its corners {apart_mm} mm apart",
                p.index
            );
            differed |= p.p_in_world != q.p_in_world;
        }
    }
    // Otherwise the order would not vary the rounding, and the variants would be copies.
    assert!(differed, "no settled pose differed in any bit");
}

/// `PhysicsConfig::time_until_sleep_s` is how long a brick rests before it sleeps: a brick
/// dropped onto the table sleeps that much sooner with a shorter time (the lookahead's
/// proxy world uses a quarter of a second, the real world rapier's half).
#[test]
fn a_shorter_time_until_sleep_puts_a_resting_brick_to_sleep_that_much_sooner() {
    let s = scene(vec![at(Role::Interest, 0.0, 0.0, 1)]);
    let settle = |time_until_sleep_s: f32| {
        let config = PhysicsConfig {
            time_until_sleep_s,
            ..PhysicsConfig::default()
        };
        let (_, report) = World::settled(&s, config);
        assert!(report.all_asleep, "{report:?}");
        report.sim_time_s
    };
    let (default_s, sooner_s) = (
        settle(PhysicsConfig::default().time_until_sleep_s),
        settle(0.25),
    );
    assert_eq!(PhysicsConfig::default().time_until_sleep_s, 0.5);
    let earlier_s = default_s - sooner_s;
    assert!(
        (earlier_s - 0.25).abs() < 0.02,
        "asleep after {default_s} s with 0.5, {sooner_s} s with 0.25"
    );
}
