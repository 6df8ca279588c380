//! How the world steps a push: the step length (chosen by convergence), a motion planned
//! once and carried out in many worlds, and the arm's motion through clear air, put in a
//! planner's proxy and glided in the real world (issue 29).

use glam::Vec2;
use isolate::physics::{FreeMotion, PhysicsConfig, Push, World};
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::{Brick, Role, Scene};

use crate::physics::{at, scene};

/// Where each brick ends after `pushes` from `scene` settled with a step of `dt_s` (`None`:
/// out of the scene).
fn poses_after(scene: &Scene, pushes: &[Push], dt_s: f32) -> Vec<Option<glam::Vec3>> {
    let config = PhysicsConfig {
        dt_s,
        ..PhysicsConfig::default()
    };
    let (mut w, _) = World::settled(scene, config);
    for push in pushes {
        w.execute(push).unwrap();
    }
    (0..w.brick_count()).map(|i| w.brick_position(i)).collect()
}

/// The step is chosen by convergence: the same pushes (two sweeps across each of the ten
/// paper configurations) at 1/240, 1/120 and 1/60 s against the finest step. Contact
/// dynamics are chaotic (a contact one step earlier turns a brick another way), so the
/// measure is a share: of the bricks still in the scene at 1/240 s, the share within 5 mm
/// of where they end there, and of all bricks, the share whose in or out agrees. Measured,
/// the arm gliding through clear air (the default since issue 29): 1/120 s (the default)
/// 74.7 % and 92.8 %, 1/60 s 60.4 % and 92.2 % (91 of 180 bricks kept; every segment
/// stepped: 73.4 % and 93.3 %, 58.5 % and 90.6 %, 94 kept): the world keeps 1/120 s, and
/// the test holds it at least 70 % and 90 %, and nearer the finest step than 1/60 s is.
#[test]
fn the_default_step_converges_to_the_finest() {
    let mut within = [0usize; 3];
    let mut same_fate = [0usize; 3];
    let (mut kept, mut total) = (0usize, 0usize);
    for kind in 1..=10u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        let noise: Vec<&Brick> = s.bricks.iter().filter(|b| b.role == Role::Noise).collect();
        // Two sweeps across the workspace through the first two noise bricks, away from
        // the robot's side of the table.
        let pushes: Vec<Push> = noise
            .iter()
            .take(2)
            .map(|b| {
                let y = b.y_m as f32;
                Push::new(Vec2::new(-0.20, y), Vec2::new(0.20, y))
            })
            .collect();
        let runs: Vec<Vec<Option<glam::Vec3>>> = [1.0 / 240.0, 1.0 / 120.0, 1.0 / 60.0]
            .iter()
            .map(|dt| poses_after(&s, &pushes, *dt))
            .collect();
        let finest = &runs[0];
        total += finest.len();
        kept += finest.iter().filter(|p| p.is_some()).count();
        for (k, run) in runs.iter().enumerate() {
            for (a, b) in finest.iter().zip(run) {
                match (a, b) {
                    (Some(a), Some(b)) => {
                        same_fate[k] += 1;
                        if a.truncate().distance(b.truncate()) < 0.005 {
                            within[k] += 1;
                        }
                    }
                    (None, None) => same_fate[k] += 1,
                    _ => {}
                }
            }
        }
    }
    let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
    for (k, dt) in ["1/240", "1/120", "1/60"].iter().enumerate() {
        eprintln!(
            "dt {dt} s: {:.1} % of the bricks kept at 1/240 s within 5 mm, {:.1} % of all in or out alike ({kept} kept of {total})",
            100.0 * share(within[k], kept),
            100.0 * share(same_fate[k], total)
        );
    }
    assert_eq!(within[0], kept);
    assert!(share(within[1], kept) >= 0.7, "{within:?} of {kept}");
    assert!(
        share(same_fate[1], total) >= 0.9,
        "{same_fate:?} of {total}"
    );
    assert!(within[1] > within[2], "{within:?}");
}

/// The proxy's lowering and lift through clear air are put, not stepped (issue 29): a
/// world that does not simulate free motion steps neither where every moving part keeps
/// clear of every brick, and ends where the world that steps everything ends; a lowering
/// beside a brick is still stepped.
#[test]
fn a_proxy_puts_the_lowering_and_lift_through_clear_air_and_ends_as_a_stepped_world() {
    let bricks = vec![
        at(Role::Interest, 0.0, -0.06, 0),
        at(Role::Noise, 0.0, 0.05, 0),
        at(Role::Noise, 0.12, -0.02, 0),
    ];
    let proxy = PhysicsConfig {
        free_motion: FreeMotion::Put,
        ..PhysicsConfig::default()
    };
    let stepping = PhysicsConfig {
        free_motion: FreeMotion::Stepped,
        ..PhysicsConfig::default()
    };
    let lower = 1; // Phase::ALL: approach, lower, sweep, lift, return
                   // Clear table under the gripper at both ends: 4 cm behind the brick, and past it.
    let push = Push::new(Vec2::new(-0.06, 0.05), Vec2::new(0.06, 0.05));
    let (mut put, _) = World::settled(&scene(bricks.clone()), proxy.clone());
    let (mut stepped, _) = World::settled(&scene(bricks.clone()), stepping);
    let before = put.profile();
    let out = put.execute(&push).unwrap();
    let steps = put.profile().since(&before).phase_steps;
    stepped.execute(&push).unwrap();
    assert_eq!(steps[lower], 0, "{steps:?}");
    assert!(steps[2] > 0, "the sweep is stepped: {steps:?}");
    assert!(out.touched.contains(&1), "{out:?}");
    for i in 0..3 {
        let (a, b) = (put.brick_position(i), stepped.brick_position(i));
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!(a.distance(b) < 1e-3, "brick {i}: {a} put, {b} stepped");
    }
    // The lift is put only once every brick sleeps, which a pushed brick may not yet: only
    // the lowering's count is certain. A lowering onto a brick's edge is stepped.
    let onto_edge = Push::new(Vec2::new(-0.015, 0.05), Vec2::new(-0.015, 0.2));
    let (mut near, _) = World::settled(&scene(bricks), proxy);
    let before = near.profile();
    near.execute(&onto_edge).unwrap();
    let steps = near.profile().since(&before).phase_steps;
    assert!(steps[lower] > 0, "{steps:?}");
}

/// The real world glides the arm through clear air ([`FreeMotion::Glided`], issue 29): a
/// push whose approach, lowering and return pass over clear table ends as in a world
/// that steps every segment (the same contacts, clock and trace, the bricks where
/// stepping leaves them), in fewer physics steps, none of them in the approach.
#[test]
fn a_world_that_glides_through_clear_air_ends_as_one_that_steps_everything() {
    let bricks = vec![
        at(Role::Interest, 0.0, -0.06, 0),
        at(Role::Noise, 0.0, 0.05, 0),
        at(Role::Noise, 0.12, -0.02, 0),
    ];
    let stepping = PhysicsConfig {
        free_motion: FreeMotion::Stepped,
        ..PhysicsConfig::default()
    };
    let push = Push::new(Vec2::new(-0.06, 0.05), Vec2::new(0.06, 0.05));
    let (mut glided, _) = World::settled(&scene(bricks.clone()), PhysicsConfig::default());
    let (mut stepped, _) = World::settled(&scene(bricks), stepping);
    glided.start_trace();
    stepped.start_trace();
    let before = glided.profile();
    let (a, b) = (
        glided.execute(&push).unwrap(),
        stepped.execute(&push).unwrap(),
    );
    let steps = glided.profile().since(&before).phase_steps;
    assert_eq!(a.contacts, b.contacts);
    assert!(a.touched.contains(&1), "{a:?}");
    assert_eq!(a.sim_time_s, b.sim_time_s);
    assert_eq!(steps[0], 0, "the approach glided: {steps:?}");
    assert!(a.steps < b.steps, "{} >= {}", a.steps, b.steps);
    let (ta, tb) = (glided.take_trace(), stepped.take_trace());
    assert_eq!(ta.len(), tb.len());
    for (a, b) in ta.iter().zip(&tb) {
        assert_eq!((a.time_s, a.phase, a.joints), (b.time_s, b.phase, b.joints));
    }
    for i in 0..3 {
        let (a, b) = (
            glided.brick_position(i).unwrap(),
            stepped.brick_position(i).unwrap(),
        );
        assert!(a.distance(b) < 1e-4, "brick {i}: {a} glided, {b} stepped");
    }
}

/// Gliding on the ten paper configurations (three pushes each through their first noise
/// bricks): the same arm motions, half the physics steps or fewer, and the bricks' fates
/// as stepping leaves them. Not bit for bit: rapier's broad phase, which the stepped
/// approach walks over every brick, pairs colliders in another order, and contact
/// dynamics are chaotic (one contact a step later turns a brick another way), so the
/// bricks are compared as the step's convergence test compares them. Measured: 16,633
/// physics steps against 38,814; fates alike 95.0 % of 180 bricks, 89.7 % of the 87 kept
/// within 5 mm (closer than 1/120 s is to 1/240 s: 92.8 % and 74.7 %). Held: at most half
/// the steps, at least 90 % and 80 %.
#[test]
fn gliding_keeps_the_clock_and_the_bricks_fates_of_stepping() {
    let stepping = PhysicsConfig {
        free_motion: FreeMotion::Stepped,
        ..PhysicsConfig::default()
    };
    let (mut steps, mut stepped_steps) = (0u64, 0u64);
    let (mut same_fate, mut within, mut kept, mut total) = (0usize, 0usize, 0usize, 0usize);
    for kind in 1..=10u8 {
        let s = paper_config(kind, PAPER_SEED).unwrap();
        let noise: Vec<&Brick> = s.bricks.iter().filter(|b| b.role == Role::Noise).collect();
        let pushes: Vec<Push> = noise
            .iter()
            .take(3)
            .map(|b| {
                let (x, y) = (b.x_m as f32, b.y_m as f32);
                Push::new(Vec2::new(x, y - 0.05), Vec2::new(x, y + 0.15))
            })
            .collect();
        let (mut glided, _) = World::settled(&s, PhysicsConfig::default());
        let (mut stepped, _) = World::settled(&s, stepping.clone());
        for push in &pushes {
            let (a, b) = (
                glided.execute(push).unwrap(),
                stepped.execute(push).unwrap(),
            );
            assert_eq!(a.motion, b.motion, "paper-{kind:02}");
            steps += a.steps;
            stepped_steps += b.steps;
        }
        for i in 0..s.bricks.len() {
            total += 1;
            match (glided.brick_position(i), stepped.brick_position(i)) {
                (Some(a), Some(b)) => {
                    same_fate += 1;
                    kept += 1;
                    if a.truncate().distance(b.truncate()) < 0.005 {
                        within += 1;
                    }
                }
                (None, None) => same_fate += 1,
                (a, b) => eprintln!("paper-{kind:02} brick {i}: {a:?} glided, {b:?} stepped"),
            }
        }
    }
    let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
    eprintln!(
        "{steps} physics steps glided against {stepped_steps} stepped; fates alike {:.1} % of {total}, {:.1} % of {kept} kept within 5 mm",
        100.0 * share(same_fate, total),
        100.0 * share(within, kept)
    );
    assert!(
        2 * steps <= stepped_steps,
        "{steps} against {stepped_steps}"
    );
    assert!(share(same_fate, total) >= 0.9, "{same_fate} of {total}");
    assert!(share(within, kept) >= 0.8, "{within} of {kept}");
}
