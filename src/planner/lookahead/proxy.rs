//! The lookahead's proxy world: a rapier scene rebuilt from perception (one brick per
//! estimate and stack level, at its estimated yaw, the object of interest at index 0, the
//! arm in it), the simulation of a push there, and the cost to go it scores by.

use std::sync::{Arc, Mutex};

use glam::Vec2;

use super::geometry::{Estimate, InterestBelief};
use super::LookaheadPlanner;
use crate::physics::{PhysicsConfig, PlannedMotion, Push, World};
use crate::planner::{behind_m, executability, to_border_of};
use crate::robot::motion::{PushMotion, PushRefusal, PushSettings};
use crate::robot::Youbot;
use crate::scene::{Brick, BrickSpec, Rect, Role, Scene, PUSH_HEIGHT_M};
use crate::vision::Perception;

/// What the proxy predicted of a push.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Prediction {
    /// Drop in the cost to go.
    pub(crate) gain: f32,
    /// Noise bricks carried out.
    pub removed: usize,
    /// Robot seconds of the push.
    pub time_s: f32,
}

/// A prediction and the scene the push leaves.
pub(super) type Simulated = (Prediction, Scene);

/// The proxy simulations of one decision: each scene's world is built and settled once,
/// each push in a scene simulated once (the physics is deterministic, and a
/// [`World::duplicate`] of a settled world steps as that world would, so a repeated
/// simulation would predict the same), and the pushes of a pool are simulated in parallel
/// (their predictions in the pool's order, the same as one after another).
pub(super) struct Runs<'p> {
    planner: &'p LookaheadPlanner,
    ws: Rect,
    /// The physics its worlds step with: the planner's proxy physics, or the finer step
    /// that confirms a choice.
    physics: PhysicsConfig,
    /// The same simulations at the tuning's `confirmation_dt_s` (made when first asked).
    finer: std::sync::OnceLock<Box<Runs<'p>>>,
    /// Each scene's settled world and its cost to go there.
    settled: Mutex<Vec<(Scene, World, f32)>>,
    /// Each push's arm motion, its steps prepared (`None`: the arm cannot make it): the
    /// same in every proxy world of a decision, whose arms all stand at home.
    plans: Mutex<Vec<(Push, Option<Arc<PlannedMotion>>)>>,
    /// Each noise brick's cost to go by its and the object of interest's exact positions
    /// (a brick a push left where it was costs what it cost before).
    costs: Costs,
    done: Mutex<Vec<(Scene, Push, Option<Simulated>)>>,
    /// Each push's arm motion from home with the default settings, planned when its
    /// executability was checked (see [`Runs::executable`]): a proxy world's arm stands
    /// there, so its plan takes the motion from here.
    from_home: Mutex<Vec<(Push, Result<PushMotion, PushRefusal>)>>,
}

/// Costs to go by the bits of a noise brick's position and the object of interest's.
pub(super) type Costs = Mutex<std::collections::HashMap<[u32; 4], f32>>;

impl<'p> Runs<'p> {
    /// The simulations of one decision in the effective workspace `ws`.
    pub(crate) fn new(planner: &'p LookaheadPlanner, ws: Rect) -> Self {
        Self::with_physics(planner, ws, planner.proxy_physics.clone())
    }

    fn with_physics(planner: &'p LookaheadPlanner, ws: Rect, physics: PhysicsConfig) -> Self {
        Self {
            planner,
            ws,
            physics,
            finer: std::sync::OnceLock::new(),
            settled: Mutex::default(),
            plans: Mutex::default(),
            costs: Mutex::default(),
            done: Mutex::default(),
            from_home: Mutex::default(),
        }
    }

    /// [`crate::planner::executable`], its motion kept for the push's simulations.
    pub(crate) fn executable(&self, robot: &Youbot, push: &Push) -> bool {
        let (whole, motion) = executability(robot, push);
        if let Some(motion) = motion {
            lock(&self.from_home).push((*push, motion));
        }
        whole
    }

    /// `push` simulated in `scene`'s proxy world (see [`LookaheadPlanner::simulate_in`]).
    pub(crate) fn simulate(&self, scene: &Scene, push: &Push) -> Option<Simulated> {
        let known = lock(&self.done)
            .iter()
            .find(|(s, p, _)| p == push && s == scene)
            .map(|(_, _, r)| r.clone());
        if let Some(result) = known {
            return result;
        }
        let (world, before) = self.settled_copy(scene);
        let result = self.plan(&world, push).and_then(|planned| {
            self.planner
                .simulate_in(scene, world, &planned, before, self)
        });
        lock(&self.done).push((scene.clone(), *push, result.clone()));
        result
    }

    /// Whether `push` keeps the object of interest in place (as [`Runs::simulate`] judges)
    /// when simulated again at the tuning's finer `confirmation_dt_s`: the coarse step of
    /// the ranking misses chain reactions through touching bricks that a finer one sees
    /// (the brick pushed into its neighbour at 1/60 s stops where at 1/120 s it shoves it
    /// on). Always true with no finer step configured.
    pub(crate) fn confirms(&self, scene: &Scene, push: &Push) -> bool {
        self.finer()
            .is_none_or(|finer| finer.simulate(scene, push).is_some())
    }

    /// Whether `push`, simulated at the finer `confirmation_dt_s` (the step of
    /// [`Runs::confirms`]), leaves the object of interest in the workspace, however far it
    /// moves it there: the least a push made with no prediction must keep, before the
    /// planner gives up. Always true with no finer step configured.
    pub(crate) fn keeps_interest_in(&self, scene: &Scene, push: &Push) -> bool {
        let Some(finer) = self.finer() else {
            return true;
        };
        let (mut world, _) = finer.settled_copy(scene);
        let Some(planned) = finer.plan(&world, push) else {
            return false;
        };
        world.execute_planned(&planned).is_ok() && world.is_in_scene(0)
    }

    /// The same simulations at the tuning's `confirmation_dt_s`, if it names one.
    fn finer(&self) -> Option<&Runs<'p>> {
        let dt_s = self.planner.tuning.confirmation_dt_s?;
        Some(self.finer.get_or_init(|| {
            let physics = PhysicsConfig {
                dt_s,
                ..self.physics.clone()
            };
            Box::new(Runs::with_physics(self.planner, self.ws, physics))
        }))
    }

    /// Each of `pushes` simulated in `scene`'s proxy world, in parallel; the results in
    /// their order.
    pub(crate) fn simulate_each(&self, scene: &Scene, pushes: &[Push]) -> Vec<Option<Simulated>> {
        use rayon::prelude::*;
        if pushes.len() > 1 {
            // Settled first, so that the parallel simulations share one settled world.
            self.settle(scene);
        }
        pushes
            .par_iter()
            .map(|push| self.simulate(scene, push))
            .collect()
    }

    /// Where `scene`'s settled proxy world is kept (settled now if it was not; the list only
    /// grows, so the index stays valid).
    fn settle(&self, scene: &Scene) -> usize {
        if let Some(i) = lock(&self.settled).iter().position(|(s, _, _)| s == scene) {
            return i;
        }
        // Settled outside the lock, so that other scenes' simulations go on meanwhile.
        let world = self.planner.settled_proxy(scene, &self.ws, &self.physics);
        let cost = self.planner.cost_to_go_of(&world, &self.ws, &self.costs);
        let mut settled = lock(&self.settled);
        settled.push((scene.clone(), world, cost));
        settled.len() - 1
    }

    /// A copy of `scene`'s settled proxy world to push in, and its cost to go.
    fn settled_copy(&self, scene: &Scene) -> (World, f32) {
        let settled = self.settle(scene);
        let settled = &lock(&self.settled)[settled];
        (settled.1.duplicate(), settled.2)
    }

    /// `push`'s arm motion planned in `world`, its steps prepared; `None` when the arm
    /// refuses it (planned once a decision: every proxy world's arm starts at home).
    fn plan(&self, world: &World, push: &Push) -> Option<Arc<PlannedMotion>> {
        let known = lock(&self.plans)
            .iter()
            .find(|(p, _)| p == push)
            .map(|(_, r)| r.clone());
        if let Some(plan) = known {
            return plan;
        }
        // Planned already when its executability was checked, if the world's arm stands
        // where, and moves as, that plan assumed.
        let at_home = world.arm_pose() == world.robot().home_pose()
            && world.config().push == PushSettings::default();
        let known = at_home
            .then(|| {
                lock(&self.from_home)
                    .iter()
                    .find(|(p, _)| p == push)
                    .map(|(_, m)| m.clone())
            })
            .flatten();
        let plan = world
            .plan_motion_given(push, known)
            .ok()
            .filter(|p| p.refused().is_none())
            .map(|mut p| {
                // Its steps' arm poses once, for every proxy world it is simulated in.
                world.prepare_steps(&mut p);
                Arc::new(p)
            });
        lock(&self.plans).push((*push, plan.clone()));
        plan
    }
}

/// The lock's contents (a simulation that panicked leaves them as they were).
pub(super) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The brick centre distance under which the proxy takes a noise brick to touch the object
/// of interest, metres: side by side within 8 mm, or stacked on it.
const TOUCHING_M: f32 = 0.040;

impl LookaheadPlanner {
    /// The proxy scene rebuilt from perception: the object of interest (index 0) and one
    /// brick per estimate and stack level, with the robot where the perception says.
    pub(super) fn proxy_scene(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
    ) -> Scene {
        // The object of interest, on the table (or on top of its stack when seen there);
        // hidden, it is the bottom of whatever stands where it is believed.
        let sz = self.config.brick_height_m;
        let interest_level = if interest.visible {
            ((interest.top_height_m / sz).round() as u32).max(1) - 1
        } else {
            0
        };
        let mut bricks = vec![Brick {
            level: interest_level,
            yaw_deg: interest.yaw_deg as f64,
            ..Brick::new(Role::Interest, interest.at.x as f64, interest.at.y as f64)
        }];
        for e in estimates {
            let over_hidden_interest = !interest.visible && e.at.distance(interest.at) < 0.012;
            let first = u32::from(over_hidden_interest);
            // A longer brick (a 2x4) as one rigid brick of its footprint.
            let standard = BrickSpec::default().size_m;
            let size_m = (e.size_m.max_element() > self.config.brick_m + 0.001)
                .then(|| [e.size_m.x as f64, e.size_m.y as f64, standard[2]]);
            for level in first..e.levels.max(1) {
                bricks.push(Brick {
                    level,
                    yaw_deg: e.yaw_deg as f64,
                    size_m,
                    ..Brick::new(Role::Noise, e.at.x as f64, e.at.y as f64)
                });
            }
        }
        let placement = perception.robot.placement();
        Scene {
            name: "proxy".into(),
            table: Rect::table_in_front_of(&placement),
            robot: placement,
            brick: BrickSpec::default(),
            bricks,
        }
    }

    /// The proxy world of `scene`, settled: what every simulation of a push in it starts
    /// from (built once and [`World::duplicate`]d for each of many pushes in one scene).
    #[inline(never)] // scripts/instructions.py names it
    pub(super) fn settled_proxy(&self, scene: &Scene, ws: &Rect, physics: &PhysicsConfig) -> World {
        let mut world = World::new(scene, physics.clone());
        let m = self.tuning.proxy_border_margin_m;
        world.set_workspace(Rect {
            x_m: [ws.x_m[0] - m, ws.x_m[1] + m],
            y_m: [ws.y_m[0] - m, ws.y_m[1] + m],
        });
        world.settle();
        let settled = world.profile();
        self.note_simulation(|p| {
            p.worlds += 1;
            p.world_settle_wall_s += settled.settle_wall_s;
            p.world_settle_steps += settled.settle_steps;
        });
        world
    }

    /// The cost to go of the noise in `world` (see [`LookaheadPlanner::cost_to_go`]); 0
    /// with the object of interest out of the world.
    /// The costs of bricks at positions seen before in `costs` are taken from there (the
    /// cost is a function of the two positions alone within a decision).
    pub(super) fn cost_to_go_of(&self, world: &World, ws: &Rect, costs: &Costs) -> f32 {
        let robot = *world.robot();
        let Some(interest) = world.brick_position(0).map(|p| p.truncate()) else {
            return 0.0;
        };
        (1..world.brick_count())
            .filter_map(|i| world.brick_position(i).map(|p| p.truncate()))
            .map(|p| {
                let key = [p.x, p.y, interest.x, interest.y].map(f32::to_bits);
                if let Some(cost) = lock(costs).get(&key) {
                    return *cost;
                }
                let cost = self.cost_to_go(&robot, ws, p, interest);
                lock(costs).insert(key, cost);
                cost
            })
            .sum()
    }

    /// Simulates the push `planned` (its arm motion) in `world`,
    /// `scene`'s settled proxy world whose cost to go is `before`, for `runs` (its
    /// workspace, its costs seen so far): the drop in the cost to go, the noise carried out,
    /// the robot time, and the scene it leaves; `None` when the object of interest moved
    /// (more than `interest_move_limit_m`, or `touching_interest_move_limit_m` when the
    /// push moved a brick that touched it), or the push failed.
    pub(super) fn simulate_in(
        &self,
        scene: &Scene,
        mut world: World,
        planned: &PlannedMotion,
        before: f32,
        runs: &Runs,
    ) -> Option<Simulated> {
        let interest_before = world.brick_position(0)?.truncate();
        let touching_before: Vec<(usize, Vec2)> = (1..world.brick_count())
            .filter_map(|i| world.brick_position(i).map(|p| (i, p.truncate())))
            .filter(|(_, p)| p.distance(interest_before) < TOUCHING_M)
            .collect();
        let physics_before = world.profile();
        // A push that moves the object of interest past the larger limit is discarded
        // below whatever else it does: its simulation stops there.
        world.watch_brick(0, self.tuning.interest_move_limit_m);
        let outcome = world.execute_planned(planned);
        let touched_by = outcome.as_ref().map(|o| o.touched_by()).unwrap_or_default();
        self.note_simulation(|p| {
            p.pushes += 1;
            p.push_physics.add(&world.profile().since(&physics_before));
            for part in touched_by {
                if let Some(k) = crate::robot::PARTS.iter().position(|q| *q == part) {
                    p.pushes_touched_by_part[k] += 1;
                }
            }
        });
        let outcome = outcome.ok()?;
        if outcome.refused.is_some() || world.watch_tripped() {
            return None;
        }
        outcome.motion.as_ref()?;
        let time_s = self.time.perception_s + planned.duration_s() as f32;
        let interest_after = world.brick_position(0)?.truncate();
        let moved_a_toucher = touching_before.iter().any(|(i, p)| {
            world
                .brick_position(*i)
                .is_none_or(|q| q.truncate().distance(*p) > 0.002)
        });
        let limit = if moved_a_toucher {
            self.tuning.touching_interest_move_limit_m
        } else {
            self.tuning.interest_move_limit_m
        };
        if interest_before.distance(interest_after) >= limit {
            return None;
        }
        let after = self.cost_to_go_of(&world, &runs.ws, &runs.costs);
        let prediction = Prediction {
            gain: before - after,
            removed: outcome
                .left
                .iter()
                .filter(|l| l.role == Role::Noise)
                .count(),
            time_s,
        };
        Some((prediction, scene_after(scene, &world)))
    }

    /// The cost to go of a noise brick at `p` with the object of interest at `interest`
    /// (see the module's doc): within `proxy_reach_margin_m` of the reach's edge counts
    /// as out of it, and a straight push out counts only if it is safe.
    pub(super) fn cost_to_go(&self, robot: &Youbot, ws: &Rect, p: Vec2, interest: Vec2) -> f32 {
        let [jx, jy] = robot.joint1_axis_in_world();
        let outwards = (p - Vec2::new(jx as f32, jy as f32)).normalize_or_zero();
        let margin = p + outwards * self.tuning.proxy_reach_margin_m as f32;
        if !robot.reachable(p.as_dvec2().to_array(), PUSH_HEIGHT_M)
            || !robot.reachable(margin.as_dvec2().to_array(), PUSH_HEIGHT_M)
        {
            return self.tuning.out_of_reach_cost;
        }
        let c = &self.config;
        // A disc for the object of interest: the cost to go is a rough count of pushes.
        let belief = InterestBelief {
            at: interest,
            yaw_deg: 0.0,
            visible: true,
            top_height_m: c.brick_height_m,
            footprints: vec![super::geometry::disc(
                interest,
                0.5 * c.brick_m * std::f32::consts::SQRT_2,
            )],
        };
        let checks = super::candidates::Checks {
            config: c,
            tuning: &self.tuning,
        };
        let one_push = [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y]
            .into_iter()
            .any(|dir| {
                let travel = to_border_of(ws, p, dir) + c.past_border_m
                    - 0.5 * c.pusher_length_m
                    - 0.5 * c.brick_m;
                let start = p - dir * behind_m(c);
                let end = p + dir * travel.max(0.01 - behind_m(c));
                let push = Push::new(start, end);
                checks.is_safe_by(&push, &belief, self.tuning.interest_margin_m)
                    && line_reachable(robot, start, end)
            });
        if one_push {
            1.0
        } else {
            2.0
        }
    }
}

/// The scene the proxy world holds now: its bricks still in the scene at their poses, the
/// object of interest first (a `None` world index 0 never gets here: the push was refused).
pub(super) fn scene_after(scene: &Scene, world: &World) -> Scene {
    let snapshot = world.snapshot();
    let sz = scene.brick.size_m[2] as f32;
    let bricks = snapshot
        .bricks
        .iter()
        .map(|b| {
            let (yaw, _, _) = b.world_from_brick.to_euler(glam::EulerRot::ZYX);
            let level = ((b.p_in_world.z - 0.5 * sz) / sz).round().max(0.0) as u32;
            Brick {
                level,
                yaw_deg: (yaw.to_degrees() as f64 * 10.0).round() / 10.0,
                size_m: b.size_m.map(|v| v.as_dvec3().to_array()),
                ..Brick::new(b.role, b.p_in_world.x as f64, b.p_in_world.y as f64)
            }
        })
        .collect();
    Scene {
        bricks,
        ..scene.clone()
    }
}

/// The estimates of a proxy scene's noise (for planning a second push in it).
pub(super) fn estimates_of(scene: &Scene) -> Vec<Estimate> {
    let mut out: Vec<Estimate> = Vec::new();
    for b in scene.bricks.iter().filter(|b| b.role == Role::Noise) {
        let at = Vec2::new(b.x_m as f32, b.y_m as f32);
        if let Some(e) = out.iter_mut().find(|e| e.at.distance(at) < 0.01) {
            e.levels += 1;
        } else {
            let size = b.size_m.unwrap_or(scene.brick.size_m);
            out.push(Estimate {
                at,
                levels: 1,
                yaw_deg: b.yaw_deg as f32,
                size_m: Vec2::new(size[0] as f32, size[1] as f32),
                touches_interest: false,
            });
        }
    }
    out
}

/// The worst case's perturbations of the noise for `push`: shifted `robust_shift_m` to
/// either side across it, and turned `robust_turn_deg` either way (see [`perturb_noise`]).
pub(super) fn perturbations(tuning: &super::LookaheadConfig, push: &Push) -> [(Vec2, f64); 4] {
    let side = push.direction().perp() * tuning.robust_shift_m;
    [
        (-side, 0.0),
        (side, 0.0),
        (Vec2::ZERO, tuning.robust_turn_deg),
        (Vec2::ZERO, -tuning.robust_turn_deg),
    ]
}

/// The proxy scene with every noise brick moved by `by` and turned by `turn_deg` (the
/// object of interest, brick 0, stays).
pub(super) fn perturb_noise(scene: &Scene, by: Vec2, turn_deg: f64) -> Scene {
    let mut s = scene.clone();
    for b in s.bricks.iter_mut().skip(1) {
        b.x_m += by.x as f64;
        b.y_m += by.y as f64;
        b.yaw_deg += turn_deg;
    }
    s
}

/// Whether the gripper reaches every point of `start`-`end` at push height (checked every
/// 5 mm).
pub(super) fn line_reachable(robot: &Youbot, start: Vec2, end: Vec2) -> bool {
    let n = ((start.distance(end) / 0.005).ceil() as usize).max(1);
    (0..=n).all(|k| {
        let p = start.lerp(end, k as f32 / n as f32);
        robot.reachable(p.as_dvec2().to_array(), PUSH_HEIGHT_M)
    })
}
