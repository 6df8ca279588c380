use super::geometry::distance_to_segment;
use super::*;
use crate::physics::Push;
use crate::planner::executable;
use crate::planner::tests::{perception, square_outline};
use crate::scene::PUSH_HEIGHT_M;

/// A lookahead planner with no confirmation at the finer step.
fn unconfirmed() -> LookaheadPlanner {
    LookaheadPlanner::new(PlannerConfig::default()).with_tuning(LookaheadConfig {
        confirmation_dt_s: None,
        ..LookaheadConfig::default()
    })
}

fn visible_at(at: Vec2) -> InterestBelief {
    InterestBelief {
        at,
        yaw_deg: 0.0,
        visible: true,
        top_height_m: 0.019,
        footprints: vec![square_outline(at.x, at.y)
            .into_iter()
            .map(Vec2::from)
            .collect()],
    }
}

#[test]
fn never_sweeps_through_the_object_of_interest_and_the_arm_can_do_it() {
    // A brick right beside the interest on its row: an x sweep would hit the interest;
    // lookahead must pick a safe push the arm can carry out whole.
    let p = perception((0.0, 0.0), &[(0.045, 0.0), (-0.1, 0.05)]);
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let plan = planner.plan(&p).unwrap();
    assert!(
        planner.checks().is_safe_by(
            &plan.push,
            &visible_at(Vec2::ZERO),
            LookaheadConfig::default().interest_margin_m
        ),
        "{plan:?}"
    );
    assert!(executable(&p.robot, &plan.push), "{plan:?}");
}

/// The failure the disc test caused: a brick touching the object of interest side by side
/// (34 mm centre to centre, a 2 mm gap). The old test kept the push line 47.6 mm from the
/// interest's centre (corridor 13 + half diagonal 22.6 + 12 mm), so no push across the
/// line between them survived; with the footprints as they are, a push across it through
/// the brick clears the interest by 5 mm and is safe.
#[test]
fn a_push_across_a_touching_neighbour_is_generated_and_safe_where_the_disc_refused_it() {
    let p = perception((0.0, 0.0), &[(0.034, 0.0)]);
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let interest = visible_at(Vec2::ZERO);
    let all = candidates::candidates(&planner.config, &planner.tuning, &p, &interest, &estimates);
    let across: Vec<&Candidate> = all
        .iter()
        .filter(|c| {
            c.reason == "across the line to the object of interest"
                && c.aim == Aim::Out
                && c.push.start_in_world.x > 0.034 - 1e-4
        })
        .collect();
    assert!(!across.is_empty(), "no push across the line was generated");
    let checks = planner.checks();
    let safe: Vec<&&Candidate> = across
        .iter()
        .filter(|c| {
            checks.is_safe_by(&c.push, &interest, c.margin_m) && !checks.grazes(&c.push, &estimates)
        })
        .collect();
    assert!(!safe.is_empty(), "none of {} is safe", across.len());
    // Some of them the disc test of before refused: the line within 47.6 mm of the
    // interest's centre.
    let disc_refused = safe
        .iter()
        .filter(|c| {
            distance_to_segment(Vec2::ZERO, c.push.start_in_world, c.push.end_in_world)
                < 0.013 + 0.0226 + 0.012
        })
        .count();
    assert!(
        disc_refused > 0,
        "every safe push would have passed the disc test"
    );
    for c in &safe {
        assert!(
            checks.clearance_m(&c.push, &interest) > LookaheadConfig::default().interest_margin_m
        );
    }
    // And the planner takes one of the pushes that clear it (whatever its kind).
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let plan = planner.plan(&p).expect("a push for the touching brick");
    assert!(
        planner.checks().is_safe_by(
            &plan.push,
            &interest,
            LookaheadConfig::default().reposition_margin_m
        ),
        "{plan:?}"
    );
}

#[test]
fn cost_to_go_tells_one_push_from_two_and_from_out_of_reach() {
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let p = perception((0.0, 0.0), &[]);
    let (robot, ws) = (p.robot, p.workspace);
    let at = |x: f32, y: f32| planner.cost_to_go(&robot, &ws, Vec2::new(x, y), Vec2::ZERO);
    // In front of the object of interest: straight towards the robot.
    assert_eq!(at(0.05, -0.04), 1.0);
    // Off to the side beyond the middle, within reach but less than 2 cm from its edge:
    // as good as out of it.
    assert!(p.robot.reachable([0.12, 0.04], PUSH_HEIGHT_M));
    assert_eq!(at(0.12, 0.04), LookaheadConfig::default().out_of_reach_cost);
    // Right behind the object of interest: the push out would start on top of it.
    assert_eq!(at(0.0, 0.042), 2.0);
    // A far corner of the workspace.
    assert_eq!(
        at(ws.x_m[1] as f32 - 0.02, ws.y_m[1] as f32 - 0.02),
        LookaheadConfig::default().out_of_reach_cost
    );
}

#[test]
fn clear_workspace_plans_nothing() {
    let p = perception((0.0, 0.0), &[]);
    assert!(LookaheadPlanner::new(PlannerConfig::default())
        .plan(&p)
        .is_none());
}

/// A brick right behind the object of interest (between it and the far edge of the
/// reach): a push out over the far border would start on the object of interest, and the
/// side borders at its depth lie beyond the reach, so no single push takes it out;
/// sliding it aside first and then out towards the robot does.
#[test]
fn a_two_push_plan_beats_every_single_push_in_a_constructed_case() {
    let p = perception((0.0, 0.0), &[(0.0, 0.036)]);
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let interest = visible_at(Vec2::ZERO);
    let scene = planner.proxy_scene(&p, &interest, &estimates);
    let runs = Runs::new(&planner, p.workspace);
    let safe = planner.safe_candidates(&p, &interest, &estimates);
    let executable_ones: Vec<&Candidate> = safe
        .iter()
        .filter(|c| executable(&p.robot, &c.push))
        .take(40)
        .collect();
    assert!(!executable_ones.is_empty());
    // No single push is predicted to take the brick out.
    let singles: Vec<Prediction> = executable_ones
        .iter()
        .filter_map(|c| runs.simulate(&scene, &c.push).map(|(p, _)| p))
        .collect();
    assert!(
        singles.iter().all(|s| s.removed == 0),
        "a single push takes it out: the case is not what it says ({} simulated)",
        singles.len()
    );
    let best_single = singles
        .iter()
        .map(|p| score_of(p, planner.tuning.empty_penalty_s))
        .fold(f32::NEG_INFINITY, f32::max);
    let firsts: Vec<&Candidate> = executable_ones
        .iter()
        .copied()
        .filter(|c| c.aim == Aim::Reposition)
        .collect();
    let (score, _, plan) = planner
        .best_plan(&p, &interest, &runs, &scene, &firsts)
        .expect("a two-push plan that takes the brick out");
    assert!(plan.removed >= 1);
    assert!(score > best_single, "{score} <= {best_single}");
}

/// The object of interest hidden at the bottom of a stack of three, unseen from the top:
/// the planner believes it under that stack (and under every other stack until it shows)
/// and makes no push at the table through any of them.
#[test]
fn a_hidden_interest_under_a_stack_is_not_hit() {
    let mut p = perception((0.0, 0.0), &[(0.05, 0.0), (-0.06, -0.03), (0.0, 0.08)]);
    p.interest = None;
    for r in &mut p.noise {
        if r.centroid_m == [0.05, 0.0] {
            r.bricks[0].levels = 3;
            r.bricks[0].top_height_m = 0.057;
        }
    }
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let belief = planner.belief(&p, &estimates);
    assert!(!belief.visible);
    assert!(
        belief.at.distance(Vec2::new(0.05, 0.0)) < 1e-6,
        "{:?}",
        belief.at
    );
    for _ in 0..3 {
        let Some(plan) = planner.plan(&p) else { break };
        let push = plan.push;
        let near =
            distance_to_segment(Vec2::new(0.05, 0.0), push.start_in_world, push.end_in_world);
        assert!(
            push.height_m > 0.019 || near > 0.013 + 0.0226,
            "a push at the table through the stack: {plan:?}"
        );
        // The next perception: as if nothing moved (the planner must not repeat itself
        // into the stack either).
    }
}

#[test]
fn giving_up_says_which_bricks_remain_and_why() {
    // One brick touching the interest, one far out of reach, no safe candidate left.
    let p = perception((0.0, 0.0), &[(0.034, 0.0), (0.5, 0.0)]);
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let text = planner.explain_giving_up(&p, &visible_at(Vec2::ZERO), &estimates, &[]);
    assert!(text.starts_with("2 noise bricks seen: "), "{text}");
    assert!(
        text.contains("brick at (0.500, 0.000): out of the gripper's reach"),
        "{text}"
    );
    assert!(
        text.contains("brick at (0.034, 0.000): every safe push through it grazes a brick"),
        "{text}"
    );
}

/// The simulations of one decision, memoised and in parallel, predict exactly what a
/// world built and settled afresh for every push predicts, in the pool's order; a scene's
/// world is settled once however many of its pushes are simulated, and a push asked
/// again is not simulated again.
#[test]
fn parallel_memoised_simulations_predict_what_fresh_ones_do() {
    let p = perception((0.0, 0.0), &[(0.07, 0.0), (-0.06, 0.05), (0.02, -0.08)]);
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let interest = visible_at(Vec2::ZERO);
    let scene = planner.proxy_scene(&p, &interest, &estimates);
    let pushes: Vec<Push> = planner
        .safe_candidates(&p, &interest, &estimates)
        .iter()
        .filter(|c| executable(&p.robot, &c.push))
        .take(6)
        .map(|c| c.push)
        .collect();
    assert!(pushes.len() >= 3, "{} pushes", pushes.len());
    let fresh: Vec<Option<Simulated>> = pushes
        .iter()
        // A fresh decision's simulations for each: the world built, settled and the push
        // planned anew.
        .map(|push| Runs::new(&planner, p.workspace).simulate(&scene, push))
        .collect();
    assert!(fresh.iter().any(Option::is_some));
    let before = planner.simulation_profile().unwrap();
    let runs = Runs::new(&planner, p.workspace);
    assert_eq!(runs.simulate_each(&scene, &pushes), fresh);
    let after_pool = planner.simulation_profile().unwrap();
    assert_eq!(after_pool.worlds - before.worlds, 1);
    assert_eq!(after_pool.pushes - before.pushes, pushes.len());
    assert_eq!(runs.simulate(&scene, &pushes[1]), fresh[1]);
    assert_eq!(planner.simulation_profile().unwrap(), after_pool);
}

/// Issue 31's run to the cap: a scene whose pushes never remove a brick (here the same
/// perception, over and over). After three pushes in a row that removed nothing no push
/// takes the approach of one of them, and the planner ends by giving up with its reason
/// instead of pushing until the episode's cap.
#[test]
fn pushes_that_remove_nothing_are_not_repeated_and_the_planner_gives_up_saying_why() {
    let p = perception((0.0, 0.0), &[(0.045, 0.0), (-0.1, 0.05)]);
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let mut made: Vec<Push> = Vec::new();
    let mut gave_up = None;
    for _ in 0..60 {
        let Some(plan) = planner.plan(&p) else {
            gave_up = planner.gave_up_reason();
            break;
        };
        if made.len() >= empty::EMPTY_RUN_LIMIT {
            let repeated = made.iter().find(|m| empty::same_approach(m, &plan.push));
            assert!(
                repeated.is_none(),
                "push {} repeats {repeated:?} after {} empty pushes: {plan:?}",
                made.len() + 1,
                made.len()
            );
        }
        made.push(plan.push);
    }
    // Without the rule the planner makes the same push every time.
    assert!(made.len() > empty::EMPTY_RUN_LIMIT, "{made:?}");
    let why = gave_up.unwrap_or_else(|| panic!("still pushing after {} pushes", made.len()));
    assert!(why.contains("in a row removed nothing"), "{why}");
    eprintln!("gave up after {} pushes: {why}", made.len());
}

/// Issue 31's chain reactions: a shell open on one side, 3 mm from the object of interest.
/// The push the planner would make as perceived, without its worst case, carries a brick
/// into the object of interest once the estimates are 2 mm off (in one of eight
/// directions; about the perception's measured 90th percentile, docs/cameras-and-vision.md).
/// With its worst case the planner refuses it and makes no push so fragile.
#[test]
fn a_push_that_a_two_millimetre_error_turns_into_a_chain_reaction_is_refused() {
    let g = 0.035; // centre to centre: a 3 mm gap
    let shell = [(0.0, g), (g, g), (-g, g), (g, 0.0), (-g, 0.0)];
    let p = perception((0.0, 0.0), &shell);
    // Whether the noise 2 mm off, in one of eight directions, makes the proxy see the object
    // of interest move under `push`.
    let fragile = |push: &Push| {
        let mut planner = LookaheadPlanner::new(PlannerConfig::default());
        let estimates = geometry::estimates(&p);
        let interest = planner.belief(&p, &estimates);
        let scene = planner.proxy_scene(&p, &interest, &estimates);
        let runs = Runs::new(&planner, p.workspace);
        assert!(
            runs.simulate(&scene, push).is_some(),
            "refused as perceived: {push:?}"
        );
        (0..8).any(|k| {
            let towards = Vec2::from_angle(k as f32 * std::f32::consts::FRAC_PI_4);
            let shifted = proxy::perturb_noise(&scene, towards * 0.002, 0.0);
            runs.simulate(&shifted, push).is_none()
        })
    };
    // As perceived: no worst case, and no confirmation at the finer step.
    let mut nominal = unconfirmed();
    nominal.worst_case = false;
    let as_perceived = nominal.plan(&p).expect("a push as perceived");
    assert!(
        fragile(&as_perceived.push),
        "the push made as perceived is not fragile, so the test tests nothing: {as_perceived:?}"
    );
    let plan = LookaheadPlanner::new(PlannerConfig::default()).plan(&p);
    if let Some(plan) = plan {
        assert_ne!(plan.push, as_perceived.push);
        assert!(
            !fragile(&plan.push),
            "made a push a 2 mm error turns into a chain reaction: {plan:?}"
        );
    }
}

/// A 2x4 the perception fitted (lying along x) is one rigid brick of its footprint in the
/// proxy, stays one through a simulated push, and every push along its long side starts
/// far enough behind it that the gripper comes down clear of its end.
#[test]
fn a_two_by_four_is_one_rigid_brick_in_the_proxy_and_pushes_start_clear_of_its_end() {
    let mut p = perception((0.0, 0.0), &[(0.1, 0.0)]);
    p.noise[0].bricks[0].size_m = [0.0636, 0.0318];
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    let interest = visible_at(Vec2::ZERO);
    let scene = planner.proxy_scene(&p, &interest, &estimates);
    assert_eq!(scene.bricks.len(), 2, "{:?}", scene.bricks);
    assert_eq!(
        scene.bricks[1].size_m,
        Some([0.0636f32 as f64, 0.0318f32 as f64, 0.019])
    );
    let world = planner.settled_proxy(&scene, &p.workspace, &planner.proxy_physics);
    assert_eq!(world.brick_count(), 2);
    // Settled, it is still where it was put and lies along x.
    let after = proxy::estimates_of(&proxy::scene_after(&scene, &world));
    assert_eq!(after.len(), 1);
    assert!(
        after[0].at.distance(Vec2::new(0.1, 0.0)) < 0.002,
        "{after:?}"
    );
    assert!((after[0].size_m.x - 0.0636).abs() < 1e-3, "{after:?}");
    let c = &planner.config;
    let along_x: Vec<Candidate> =
        candidates::candidates(c, &LookaheadConfig::default(), &p, &interest, &estimates)
            .into_iter()
            .filter(|k| {
                k.reason == "straight out through a brick" && k.push.direction().y.abs() < 1e-3
            })
            .collect();
    assert!(!along_x.is_empty());
    for k in &along_x {
        // The gripper's fingers end half their length ahead of its centre: clear of the
        // brick's end (31.8 mm from its centre) by the 6 mm of air a 2x2 gets.
        let behind = (k.push.start_in_world.x - 0.1).abs();
        assert!(
            behind - 0.5 * c.pusher_length_m >= 0.0318 + 0.006,
            "{k:?} starts {behind} m behind the centre"
        );
    }
}

#[test]
fn a_planner_keeps_the_margin_its_tuning_says() {
    // The brick beside the interest of the test above, alone: the default tuning's push
    // passes within 2 cm of the interest; a tuning that asks for 2 cm keeps it.
    let p = perception((0.0, 0.0), &[(0.045, 0.0)]);
    let interest = visible_at(Vec2::ZERO);
    let mut default = LookaheadPlanner::new(PlannerConfig::default());
    let nominal = default.plan(&p).expect("the default tuning pushes");
    let wide_m = 0.02;
    assert!(
        default.checks().clearance_m(&nominal.push, &interest) < wide_m,
        "the case does not tell the tunings apart: {nominal:?}"
    );
    let mut wide = LookaheadPlanner::new(PlannerConfig::default()).with_tuning(LookaheadConfig {
        interest_margin_m: wide_m,
        reposition_margin_m: wide_m,
        ..LookaheadConfig::default()
    });
    assert_eq!(wide.tuning().interest_margin_m, wide_m);
    // A push along the brick's far edge takes it out and keeps the 2 cm.
    let plan = wide.plan(&p).expect("the wide tuning pushes too");
    assert!(
        wide.checks().clearance_m(&plan.push, &interest) >= wide_m,
        "{plan:?}"
    );
}

/// A block of touching bricks around the object of interest (a 3 x 3 grid, 2 mm apart,
/// and one more brick out from the middle of each side): no candidate opens it, so without its last resort the planner gives
/// up; with it, it takes a brick near a border straight out over it, a push that keeps
/// clear of the object of interest and that the proxy sees leave it in place.
#[test]
fn a_block_no_candidate_opens_is_peeled_from_outside_before_the_planner_gives_up() {
    let g = 0.034; // centre to centre: a 2 mm gap
    let mut block = Vec::new();
    for i in -1i32..=1 {
        for j in -1i32..=1 {
            if (i, j) != (0, 0) {
                block.push((i as f32 * g, j as f32 * g));
            }
        }
    }
    block.extend([
        (2.0 * g, 0.0),
        (-2.0 * g, 0.0),
        (0.0, 2.0 * g),
        (0.0, -2.0 * g),
    ]);
    let p = perception((0.0, 0.0), &block);
    let mut without =
        LookaheadPlanner::new(PlannerConfig::default()).with_tuning(LookaheadConfig {
            simulated_last_resort: 0,
            ..LookaheadConfig::default()
        });
    let plan = without.plan(&p);
    assert!(
        plan.is_none(),
        "a candidate opens the block, so the test tests nothing: {plan:?}"
    );
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let plan = planner.plan(&p).expect("a last-resort push");
    assert!(plan.reason.contains("straight out over it"), "{plan:?}");
    let interest = visible_at(Vec2::ZERO);
    assert!(planner
        .checks()
        .is_safe_by(&plan.push, &interest, planner.tuning.interest_margin_m));
    let estimates = geometry::estimates(&p);
    let belief = planner.belief(&p, &estimates);
    let scene = planner.proxy_scene(&p, &belief, &estimates);
    let runs = Runs::new(&planner, p.workspace);
    assert!(
        runs.simulate(&scene, &plan.push).is_some(),
        "the proxy sees the object of interest move: {plan:?}"
    );
}

/// The bricks of a development scene (hard-rows-504) as they lay before the push that
/// lost its object of interest, those within 6 cm of the push's line: the push carries a
/// row out past a brick that touches the object of interest. At the ranking's 1/60 s step
/// the proxy sees the object stay; at 1/120 s, the real world's, it sees the chain shove
/// it 11 mm, as the real world did (it lost it). The confirmation refuses the push.
#[test]
fn a_chain_reaction_the_coarse_step_misses_is_refused_by_the_finer_confirmation() {
    let bricks: [(f64, f64, f64); 8] = [
        (-0.0170, 0.0124, -0.4),
        (0.0162, 0.0124, -0.9),
        (0.0528, 0.0239, 6.0),
        (0.1012, 0.0243, 68.1),
        (0.1338, 0.0092, 76.8),
        (0.0725, -0.0143, 69.2),
        (0.0083, 0.0555, 67.2),
        (-0.0329, 0.0497, 15.1),
    ];
    let placement = crate::robot::Placement {
        base_in_world_m: [0.0, -0.4083],
        mount_height_m: crate::robot::DEFAULT_MOUNT_HEIGHT_M,
    };
    use crate::scene::{Brick, Role, Scene};
    let mut scene_bricks = vec![Brick {
        yaw_deg: -0.1,
        ..Brick::new(Role::Interest, -0.0213, -0.0205)
    }];
    scene_bricks.extend(bricks.iter().map(|&(x_m, y_m, yaw_deg)| Brick {
        yaw_deg,
        ..Brick::new(Role::Noise, x_m, y_m)
    }));
    let scene = Scene {
        name: "rows-before-the-chain".into(),
        table: crate::scene::Rect::table_in_front_of(&placement),
        robot: placement,
        brick: crate::scene::BrickSpec::default(),
        bricks: scene_bricks,
    };
    let ws = crate::scene::Rect {
        x_m: [-0.2172, 0.2172],
        y_m: [-0.0833, 0.0834],
    };
    let push = Push::new(Vec2::new(-0.0280, 0.0678), Vec2::new(0.2020, -0.0092)).with_speed(0.05);
    let planner = LookaheadPlanner::new(PlannerConfig::default());
    let runs = Runs::new(&planner, ws);
    assert!(
        runs.simulate(&scene, &push).is_some(),
        "the coarse step refuses it already, so the test tests nothing"
    );
    assert!(
        !runs.confirms(&scene, &push),
        "the finer step lets the chain through"
    );
    // With no finer step configured, nothing is refused by it.
    assert!(Runs::new(&unconfirmed(), ws).confirms(&scene, &push));
}

/// An object of interest seen only in part, a brick resting on its far half, is kept clear
/// of where the hidden part may lie: a push that passes clear of the part seen but over the
/// rest is refused; seen whole, the keep-out is its outline alone.
#[test]
fn a_partly_hidden_object_of_interest_is_kept_clear_of_where_its_hidden_part_may_lie() {
    let mut p = perception((0.0, 0.0), &[(0.0, 0.03)]);
    let mut planner = LookaheadPlanner::new(PlannerConfig::default());
    let estimates = geometry::estimates(&p);
    assert_eq!(planner.belief(&p, &estimates).footprints.len(), 1);
    // 19 of its 32 mm seen: the 13 mm towards the brick on it hidden.
    let seen = p.interest.as_mut().expect("an interest region");
    seen.area_px = 89;
    seen.centroid_m = [0.0, -0.0065];
    seen.outline_m = vec![
        [-0.016, -0.016],
        [0.016, -0.016],
        [0.016, 0.003],
        [-0.016, 0.003],
    ];
    let belief = planner.belief(&p, &estimates);
    let outline_only = InterestBelief {
        footprints: belief.footprints[..1].to_vec(),
        ..belief.clone()
    };
    let checks = planner.checks();
    let margin = planner.tuning.interest_margin_m;
    // Along x, the fingers' corridor 2 mm beyond the margin from the part seen: over the
    // hidden part, which reaches y = 0.016.
    let y = 0.003 + 0.5 * planner.config.pusher_width_m + margin + 0.002;
    let push = Push::new(Vec2::new(-0.1, y), Vec2::new(0.1, y));
    assert!(y - 0.5 * planner.config.pusher_width_m < 0.016);
    assert!(checks.is_safe_by(&push, &outline_only, margin));
    assert!(!checks.is_safe_by(&push, &belief, margin));
}
