//! The lookahead planner (ours). It removes the paper's trade-off between speed and
//! accuracy by looking before it pushes:
//!
//! 1. candidates: for every brick estimate, pushes straight out along +-x and +-y (also
//!    shifted sideways) and radially away from the object of interest (the paper's own
//!    future work: "take into consideration the object of interest location ... before
//!    deciding a manipulation action"), shorter pushes that bring a brick where a straight
//!    push can take it out, raised pushes over the bottom of a stack, the reachable part of
//!    full-width sweeps through every region, and angled lines through pairs of nearby
//!    estimates;
//! 2. safety: a candidate whose swept corridor (the closed fingers' width plus a margin of
//!    12 mm, 8 mm for the short pushes that move one brick) comes near the object of
//!    interest is discarded, unless the gripper passes over it, and so is one whose fingers
//!    would graze a brick (overlap it by under 12 mm): turned aside, it goes where no
//!    prediction said, out of reach perhaps;
//! 3. a quick geometric count of the bricks in each corridor orders them, and only those
//!    the arm can carry out whole ([`super::executable`]) go on;
//! 4. the best are simulated in a proxy rapier world rebuilt from perception (one brick per
//!    estimate, the arm's links in it), and the push that most lowers the *cost to go* per
//!    robot second without moving the object of interest more than 4 mm wins, judged by its
//!    worst case when the estimates are shifted 3 mm to either side across it (a finger
//!    that catches a brick by a few millimetres may miss it, or turn it aside). The cost to
//!    go of a noise brick still in the workspace is 1 where one straight push can carry it
//!    out, 2 where it is within reach but needs a push to get there first, and 10 where it
//!    is out of the gripper's reach (a lost object to come); a brick removed costs nothing.
//!    The proxy counts a brick out only 8 mm past the border, so a brick it leaves just
//!    past costs as if inside, and a brick within 2 cm of the edge of the reach as out of it;
//! 5. with nothing predicted to help, a brick out of reach is left to the experimenter (a
//!    push aimed at it, which the arm refuses: the paper's lost object, removed by hand), or
//!    the safe push that reaches most bricks (never the same one twice); with no safe push
//!    at all, it gives up rather than sweep past the object of interest.

use glam::Vec2;

use super::{
    behind_m, executable, interest_location, nearest_border, push_out, to_border_m, to_border_of,
    PlannedPush, Planner, PlannerConfig,
};
use crate::metrics::RobotTime;
use crate::physics::{PhysicsConfig, Push, World};
use crate::robot::Youbot;
use crate::scene::{Brick, BrickSpec, Rect, Role, Scene, PUSH_HEIGHT_M};
use crate::vision::Perception;

/// How many pushes that carry bricks out are simulated per decision.
pub const SIMULATED_CANDIDATES: usize = 6;
/// How many repositioning pushes are simulated when no push carrying bricks out helps.
pub const SIMULATED_REPOSITIONING: usize = 4;
/// Most candidates checked for executability per decision (each check plans the arm's
/// motion).
pub const EXECUTABILITY_CHECKS: usize = 60;
/// Clearance kept between the swept corridor and the object of interest, metres.
pub const INTEREST_MARGIN_M: f32 = 0.012;
/// The same for the short pushes that bring one brick to where a push can take it out: at
/// most 8 cm, with nothing but the brick ahead.
pub const REPOSITION_MARGIN_M: f32 = 0.008;
/// A predicted move of the object of interest larger than this disqualifies a push, metres.
pub const INTEREST_MOVE_LIMIT_M: f32 = 0.004;
/// Cost to go of a noise brick out of the gripper's reach.
pub const OUT_OF_REACH_COST: f32 = 10.0;
/// The proxy counts a brick out of the workspace only once its centre is this far past the
/// border, metres: a brick it sees just past may in truth stop just short (out of reach,
/// perhaps, for good).
pub const PROXY_BORDER_MARGIN_M: f64 = 0.008;
/// A brick the proxy leaves within this of the edge of the reach counts as out of it,
/// metres: for the same reason, and because a brick there can be pushed only outwards.
pub const PROXY_REACH_MARGIN_M: f64 = 0.02;
/// How many more candidates are simulated, of either aim, when the first ones predict
/// nothing that helps.
pub const SIMULATED_SECOND_CHANCE: usize = 10;
/// How many of the best are simulated again with every estimate shifted across the push,
/// to choose by the worst case.
pub const ROBUST_CHECKS: usize = 3;
/// How far the estimates are shifted for that, metres: about a perception error.
pub const ROBUST_SHIFT_M: f32 = 0.003;
/// A finger that overlaps a brick by less than this grazes it, metres: it may turn it aside
/// as easily as push it (and, turned aside, perhaps out of reach).
pub const GRAZE_OVERLAP_M: f32 = 0.012;

/// The lookahead planner.
pub struct LookaheadPlanner {
    config: PlannerConfig,
    time: RobotTime,
    proxy_physics: PhysicsConfig,
    last_interest: Option<Vec2>,
    /// Pushes made as a fallback (with no prediction that they help), not to be made again:
    /// a fallback repeated is an oscillation.
    fallbacks: Vec<Push>,
}

/// A brick estimate as the lookahead uses it.
#[derive(Clone, Copy, Debug)]
struct Estimate {
    at: Vec2,
    levels: u32,
}

/// What the planner believes of the object of interest.
#[derive(Clone, Copy, Debug)]
struct InterestBelief {
    at: Vec2,
    /// Seen in this perception (else hidden, believed under whatever is at `at`).
    visible: bool,
    /// Height of its top above the table, metres.
    top_height_m: f32,
}

/// What a candidate is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Aim {
    /// Carry bricks out over a border.
    Out,
    /// Move bricks to where a straight push can carry them out.
    Reposition,
}

struct Candidate {
    push: Push,
    target: Vec2,
    reason: &'static str,
    aim: Aim,
    /// Margin its corridor keeps from the object of interest.
    margin_m: f32,
    geometric_hits: usize,
}

/// What the proxy predicted of a push.
struct Prediction {
    /// Drop in the cost to go.
    gain: f32,
    /// Noise bricks carried out.
    removed: usize,
    /// Robot seconds of the push.
    time_s: f32,
}

impl LookaheadPlanner {
    /// A lookahead planner.
    pub fn new(config: PlannerConfig) -> Self {
        Self {
            config,
            time: RobotTime::default(),
            // The proxy only ranks pushes: a coarser step is enough and half as dear (1/120 s
            // predicted no better on the paper's configurations).
            proxy_physics: PhysicsConfig {
                dt_s: 1.0 / 60.0,
                settle_cap_s: 1.5,
                ..PhysicsConfig::default()
            },
            last_interest: None,
            fallbacks: Vec::new(),
        }
    }

    fn corridor_half_width(&self) -> f32 {
        0.5 * self.config.pusher_width_m
    }

    /// Whether `push` keeps clear of the object of interest: its swept corridor passes
    /// beside it, [`INTEREST_MARGIN_M`] to spare, or the gripper passes over it.
    fn is_safe(&self, push: &Push, interest: &InterestBelief) -> bool {
        self.is_safe_by(push, interest, INTEREST_MARGIN_M)
    }

    /// [`Self::is_safe`] with another margin.
    fn is_safe_by(&self, push: &Push, interest: &InterestBelief, margin_m: f32) -> bool {
        if push.height_m > interest.top_height_m + 0.002 {
            return true;
        }
        let clearance = self.corridor_half_width()
            + 0.5 * self.config.brick_m * std::f32::consts::SQRT_2
            + margin_m;
        distance_to_segment(interest.at, push.start_in_world, push.end_in_world) > clearance
    }

    /// Whether `push` grazes a brick: the brick lies ahead of the start and the fingers
    /// overlap it by less than [`GRAZE_OVERLAP_M`], so that it may turn and slide off as
    /// easily as go where the push goes.
    fn grazes(&self, push: &Push, estimates: &[Estimate]) -> bool {
        let half = self.corridor_half_width() + 0.5 * self.config.brick_m;
        estimates.iter().any(|e| {
            let d = push.end_in_world - push.start_in_world;
            let t = (e.at - push.start_in_world).dot(d) / d.length_squared();
            let off = distance_to_segment(e.at, push.start_in_world, push.end_in_world);
            t > 0.0 && off < half && off > half - GRAZE_OVERLAP_M
        })
    }

    /// Bricks (stack levels above the push height) inside the corridor ahead of the start.
    fn hits(&self, push: &Push, estimates: &[Estimate]) -> usize {
        let reach = self.corridor_half_width() + 0.5 * self.config.brick_m;
        let sz = 0.019;
        estimates
            .iter()
            .filter(|e| {
                let d = push.end_in_world - push.start_in_world;
                let t = (e.at - push.start_in_world).dot(d) / d.length_squared();
                t > 0.0 && distance_to_segment(e.at, push.start_in_world, push.end_in_world) < reach
            })
            .map(|e| {
                let below = ((push.height_m / sz).floor() as u32).min(e.levels);
                (e.levels - below) as usize
            })
            .sum()
    }

    fn candidates(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
    ) -> Vec<Candidate> {
        let c = &self.config;
        let mut out = Vec::new();
        let short = "short, to where a straight push reaches it";
        let mut add = |push: Push, target: Vec2, reason: &'static str, aim: Aim| {
            out.push(Candidate {
                push,
                target,
                reason,
                aim,
                margin_m: if reason == short {
                    REPOSITION_MARGIN_M
                } else {
                    INTEREST_MARGIN_M
                },
                geometric_hits: 0,
            });
        };
        let sz = 0.019;
        let axes = [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y];
        for est in estimates {
            let e = est.at;
            for dir in axes {
                add(
                    push_out(c, perception, e, dir),
                    e,
                    "straight out through a brick",
                    Aim::Out,
                );
                // Shifted sideways: the fingers' edge catches a brick that lies beside the
                // object of interest while their corridor passes clear of it.
                let side = Vec2::new(-dir.y, dir.x);
                for shift in [-0.02, -0.012, 0.012, 0.02] {
                    let p = push_out(c, perception, e + side * shift, dir);
                    add(
                        p,
                        e,
                        "straight out, shifted to clear the object of interest",
                        Aim::Out,
                    );
                }
                // Shorter: to where a straight push can take it out (towards the robot,
                // or towards the centre line, where the reach is deepest), also shifted.
                for travel in [0.04, 0.08, 0.12] {
                    for shift in [0.0, -0.02, -0.012, 0.012, 0.02] {
                        let at = e + side * shift;
                        let start = at - dir * behind_m(c);
                        let end = at + dir * travel;
                        add(
                            Push::new(start, end).with_speed(c.push_speed_m_per_s),
                            e,
                            short,
                            Aim::Reposition,
                        );
                    }
                }
            }
            let away = e - interest.at;
            if away.length() > 1e-3 {
                add(
                    push_out_along(c, perception, e, away.normalize()),
                    e,
                    "radially away from the object of interest",
                    Aim::Out,
                );
            }
            // Raised pushes take the top of a stack and leave what is below.
            for keep in 1..est.levels {
                let h = keep as f32 * sz + 0.003;
                for dir in axes {
                    add(
                        push_out(c, perception, e, dir).at_height(h),
                        e,
                        "raised, over the bottom of a stack",
                        Aim::Out,
                    );
                }
            }
        }
        let ws = perception.workspace;
        let robot = &perception.robot;
        for r in &perception.noise {
            let p = Vec2::from(r.centroid_m);
            let (x0, x1) = (ws.x_m[0] as f32, ws.x_m[1] as f32);
            let (y0, y1) = (ws.y_m[0] as f32, ws.y_m[1] as f32);
            for (s, e) in [
                (Vec2::new(x0, p.y), Vec2::new(x1, p.y)),
                (Vec2::new(x1, p.y), Vec2::new(x0, p.y)),
                (Vec2::new(p.x, y0), Vec2::new(p.x, y1)),
                (Vec2::new(p.x, y1), Vec2::new(p.x, y0)),
            ] {
                // The part of the full-width sweep the arm reaches.
                let Some([t0, t1]) = robot.reachable_part(
                    s.as_dvec2().to_array(),
                    e.as_dvec2().to_array(),
                    PUSH_HEIGHT_M,
                ) else {
                    continue;
                };
                let (a, b) = (s.lerp(e, t0 as f32), s.lerp(e, t1 as f32));
                if a.distance(b) > 0.05 {
                    add(
                        Push::new(a, b).with_speed(c.push_speed_m_per_s),
                        p,
                        "sweep through a region, as far as the arm reaches",
                        Aim::Reposition,
                    );
                }
            }
        }
        for (i, a) in estimates.iter().enumerate() {
            for b in &estimates[i + 1..] {
                let (a, b) = (a.at, b.at);
                let d = b - a;
                if d.length() < 1e-3 || d.length() > 0.1 {
                    continue;
                }
                let dir = d.normalize();
                add(
                    push_out_along(c, perception, a, dir),
                    a,
                    "angled through two bricks",
                    Aim::Out,
                );
                add(
                    push_out_along(c, perception, b, -dir),
                    b,
                    "angled through two bricks",
                    Aim::Out,
                );
            }
        }
        out
    }

    /// The proxy scene rebuilt from perception: the object of interest (index 0) and one
    /// brick per estimate and stack level, with the robot where the perception says.
    fn proxy_scene(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
    ) -> Scene {
        // The object of interest, on the table (or on top of its stack when seen there);
        // hidden, it is the bottom of whatever stands where it was last seen.
        let sz = 0.019;
        let interest_level = if interest.visible {
            ((interest.top_height_m / sz).round() as u32).max(1) - 1
        } else {
            0
        };
        let mut bricks = vec![Brick {
            level: interest_level,
            ..Brick::new(Role::Interest, interest.at.x as f64, interest.at.y as f64)
        }];
        for e in estimates {
            let over_hidden_interest = !interest.visible && e.at.distance(interest.at) < 0.012;
            let first = u32::from(over_hidden_interest);
            for level in first..e.levels.max(1) {
                bricks.push(Brick {
                    level,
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

    /// Simulates `push` in a proxy world: the drop in the cost to go, the noise carried out
    /// and the robot time; `None` when the object of interest moved (or the push failed).
    fn simulate(&self, scene: &Scene, push: &Push, ws: &Rect) -> Option<Prediction> {
        let mut world = World::new(scene, self.proxy_physics.clone());
        let m = PROXY_BORDER_MARGIN_M;
        world.set_workspace(Rect {
            x_m: [ws.x_m[0] - m, ws.x_m[1] + m],
            y_m: [ws.y_m[0] - m, ws.y_m[1] + m],
        });
        world.settle();
        let robot = *world.robot();
        let noise = |w: &World| -> Vec<Vec2> {
            (1..w.brick_count())
                .filter_map(|i| w.brick_position(i).map(|p| p.truncate()))
                .collect()
        };
        let interest_before = world.brick_position(0)?.truncate();
        let before: f32 = noise(&world)
            .iter()
            .map(|p| self.cost_to_go(&robot, ws, *p, interest_before))
            .sum();
        let outcome = world.execute(push).ok()?;
        outcome.motion.as_ref()?;
        let interest_after = world.brick_position(0)?.truncate();
        if interest_before.distance(interest_after) >= INTEREST_MOVE_LIMIT_M {
            return None;
        }
        let after: f32 = noise(&world)
            .iter()
            .map(|p| self.cost_to_go(&robot, ws, *p, interest_after))
            .sum();
        Some(Prediction {
            gain: before - after,
            removed: outcome
                .left
                .iter()
                .filter(|l| l.role == Role::Noise)
                .count(),
            time_s: self.time.push_s(&outcome),
        })
    }

    /// The candidate of `pool` whose predicted drop in the cost to go per robot second is
    /// largest (and positive), judged for the best few by the worst of the nominal scene
    /// and the scene shifted to either side across the push.
    fn best_of<'c>(
        &self,
        scene: &Scene,
        ws: &Rect,
        pool: &[&'c Candidate],
    ) -> Option<(f32, &'c Candidate, Prediction)> {
        let mut scored: Vec<(f32, &'c Candidate, Prediction)> = pool
            .iter()
            .filter_map(|c| {
                let p = self.simulate(scene, &c.push, ws)?;
                (p.gain > 0.0).then(|| (p.gain / p.time_s, *c, p))
            })
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut best: Option<(f32, &'c Candidate, Prediction)> = None;
        for (_, c, nominal) in scored.into_iter().take(ROBUST_CHECKS) {
            let side = {
                let d = c.push.direction();
                Vec2::new(-d.y, d.x)
            };
            let mut worst = nominal;
            for sign in [-1.0, 1.0] {
                let shifted = shift_noise(scene, side * (sign * ROBUST_SHIFT_M));
                match self.simulate(&shifted, &c.push, ws) {
                    Some(p) if p.gain < worst.gain => worst = p,
                    Some(_) => {}
                    None => {
                        worst.gain = f32::NEG_INFINITY;
                        break;
                    }
                }
            }
            if worst.gain <= 0.0 {
                continue;
            }
            let score = worst.gain / worst.time_s;
            if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
                best = Some((score, c, worst));
            }
        }
        best
    }

    /// The cost to go of a noise brick at `p` with the object of interest at `interest`
    /// (see the module's doc): within [`PROXY_REACH_MARGIN_M`] of the reach's edge counts
    /// as out of it, and a straight push out counts only if it is safe.
    fn cost_to_go(&self, robot: &Youbot, ws: &Rect, p: Vec2, interest: Vec2) -> f32 {
        let [jx, jy] = robot.joint1_axis_in_world();
        let outwards = (p - Vec2::new(jx as f32, jy as f32)).normalize_or_zero();
        let margin = p + outwards * PROXY_REACH_MARGIN_M as f32;
        if !robot.reachable(p.as_dvec2().to_array(), PUSH_HEIGHT_M)
            || !robot.reachable(margin.as_dvec2().to_array(), PUSH_HEIGHT_M)
        {
            return OUT_OF_REACH_COST;
        }
        let c = &self.config;
        let belief = InterestBelief {
            at: interest,
            visible: true,
            top_height_m: 0.019,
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
                self.is_safe(&push, &belief) && line_reachable(robot, start, end)
            });
        if one_push {
            1.0
        } else {
            2.0
        }
    }
}

/// The proxy scene with every noise brick moved by `by` (the object of interest, brick 0,
/// stays).
fn shift_noise(scene: &Scene, by: Vec2) -> Scene {
    let mut s = scene.clone();
    for b in s.bricks.iter_mut().skip(1) {
        b.x_m += by.x as f64;
        b.y_m += by.y as f64;
    }
    s
}

/// Whether the gripper reaches every point of `start`-`end` at push height (checked every
/// 5 mm).
fn line_reachable(robot: &Youbot, start: Vec2, end: Vec2) -> bool {
    let n = ((start.distance(end) / 0.005).ceil() as usize).max(1);
    (0..=n).all(|k| {
        let p = start.lerp(end, k as f32 / n as f32);
        robot.reachable(p.as_dvec2().to_array(), PUSH_HEIGHT_M)
    })
}

/// A push that starts behind `target` and carries it along `dir` until its centre is past
/// the border.
fn push_out_along(
    config: &PlannerConfig,
    perception: &Perception,
    target: Vec2,
    dir: Vec2,
) -> Push {
    let ahead = 0.5 * config.pusher_length_m + 0.5 * config.brick_m;
    let travel = to_border_m(perception, target, dir) + config.past_border_m - ahead;
    Push::new(
        target - dir * behind_m(config),
        target + dir * travel.max(0.01 - behind_m(config)),
    )
    .with_speed(config.push_speed_m_per_s)
}

/// Distance from `p` to the segment `a`-`b`.
pub fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 < 1e-12 {
        return p.distance(a);
    }
    let t = ((p - a).dot(d) / len2).clamp(0.0, 1.0);
    p.distance(a + d * t)
}

impl Planner for LookaheadPlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        if perception.noise.is_empty() {
            return None;
        }
        let at = interest_location(perception, &mut self.last_interest);
        let interest = InterestBelief {
            at,
            visible: perception.interest.is_some(),
            top_height_m: perception
                .interest
                .as_ref()
                .map_or(self.config.brick_m * 0.6, |r| r.top_height_m.max(0.019)),
        };
        let estimates: Vec<Estimate> = perception
            .noise
            .iter()
            .flat_map(|r| {
                r.bricks.iter().map(|b| Estimate {
                    at: Vec2::from(b.centroid_m),
                    levels: b.levels.max(1),
                })
            })
            .collect();
        let interest = &interest;
        let mut candidates: Vec<Candidate> = self
            .candidates(perception, interest, &estimates)
            .into_iter()
            .filter(|c| {
                self.is_safe_by(&c.push, interest, c.margin_m) && !self.grazes(&c.push, &estimates)
            })
            .collect();
        for c in &mut candidates {
            c.geometric_hits = self.hits(&c.push, &estimates);
        }
        candidates.retain(|c| c.geometric_hits > 0);
        let time = |p: &Push| self.time.estimate_s(p);
        candidates.sort_by(|a, b| {
            let sa = a.geometric_hits as f32 / time(&a.push);
            let sb = b.geometric_hits as f32 / time(&b.push);
            sb.total_cmp(&sa)
        });
        // The most promising the arm can carry out whole, of each aim.
        let robot = &perception.robot;
        let mut checked = 0;
        let mut outs: Vec<&Candidate> = Vec::new();
        let mut repositions: Vec<&Candidate> = Vec::new();
        for c in &candidates {
            if checked == EXECUTABILITY_CHECKS
                || (outs.len() == SIMULATED_CANDIDATES
                    && repositions.len() == SIMULATED_REPOSITIONING)
            {
                break;
            }
            let pool = match c.aim {
                Aim::Out if outs.len() < SIMULATED_CANDIDATES => &mut outs,
                Aim::Reposition if repositions.len() < SIMULATED_REPOSITIONING => &mut repositions,
                _ => continue,
            };
            checked += 1;
            if executable(robot, &c.push) {
                pool.push(c);
            }
        }
        let scene = self.proxy_scene(perception, interest, &estimates);
        let ws = perception.workspace;
        // Pushes that carry bricks out first; repositioning only when none of them helps as
        // much as taking one brick out.
        let mut best = match self.best_of(&scene, &ws, &outs) {
            Some(b) if b.2.gain >= 1.0 => Some(b),
            from_outs => {
                let from_repositions = self.best_of(&scene, &ws, &repositions);
                match (from_outs, from_repositions) {
                    (Some(a), Some(b)) => Some(if a.0 >= b.0 { a } else { b }),
                    (a, b) => a.or(b),
                }
            }
        };
        if best.is_none() {
            // A second chance: more of the safe candidates, of either aim, before any
            // push without a prediction.
            let tried: Vec<*const Candidate> = outs
                .iter()
                .chain(&repositions)
                .map(|c| *c as *const Candidate)
                .collect();
            let mut more: Vec<&Candidate> = Vec::new();
            for c in &candidates {
                if more.len() == SIMULATED_SECOND_CHANCE
                    || checked >= EXECUTABILITY_CHECKS + SIMULATED_SECOND_CHANCE * 3
                {
                    break;
                }
                if tried.contains(&(c as *const Candidate)) {
                    continue;
                }
                checked += 1;
                if executable(robot, &c.push) {
                    more.push(c);
                }
            }
            best = self.best_of(&scene, &ws, &more);
        }
        if let Some((_, c, p)) = best {
            return Some(PlannedPush {
                push: c.push,
                target_m: c.target.to_array(),
                reason: format!(
                    "{}; proxy predicts {} removed, cost to go down {}",
                    c.reason, p.removed, p.gain
                ),
            });
        }
        // Nothing predicted to help. A brick out of reach goes to the experimenter: a push
        // aimed at it, outwards from joint 1, which the arm refuses (no part of it within
        // reach), and so the paper's lost object, removed by hand.
        let [jx, jy] = robot.joint1_axis_in_world();
        let j1 = Vec2::new(jx as f32, jy as f32);
        if let Some(e) = estimates
            .iter()
            .find(|e| !robot.reachable(e.at.as_dvec2().to_array(), PUSH_HEIGHT_M))
        {
            let out = (e.at - j1).normalize_or_zero();
            return Some(PlannedPush {
                push: Push::new(e.at, e.at + out * 0.05).with_speed(self.config.push_speed_m_per_s),
                target_m: e.at.to_array(),
                reason: "out of the gripper's reach: the experimenter takes it out by hand".into(),
            });
        }
        // Else the safe push the arm can carry out that reaches most bricks, if the proxy
        // does not see it push a brick out of reach.
        for c in outs.iter().chain(&repositions) {
            let made_before = self.fallbacks.iter().any(|f| {
                f.start_in_world.distance(c.push.start_in_world) < 0.01
                    && f.end_in_world.distance(c.push.end_in_world) < 0.01
            });
            if made_before {
                continue;
            }
            let keeps_in_reach = self
                .simulate(&scene, &c.push, &ws)
                .is_some_and(|p| p.gain > 2.0 - OUT_OF_REACH_COST);
            if keeps_in_reach {
                self.fallbacks.push(c.push);
                return Some(PlannedPush {
                    push: c.push,
                    target_m: c.target.to_array(),
                    reason: format!("{}; no push predicted to help", c.reason),
                });
            }
        }
        // Else the nearest-edge brick straight out, if that is safe; never a sweep past the
        // object of interest.
        let target = estimates.iter().map(|e| e.at).min_by(|a, b| {
            nearest_border(perception, *a)
                .0
                .total_cmp(&nearest_border(perception, *b).0)
        })?;
        let (_, dir) = nearest_border(perception, target);
        let push = push_out(&self.config, perception, target, dir);
        self.is_safe(&push, interest).then(|| PlannedPush {
            push,
            target_m: target.to_array(),
            reason:
                "no safe candidate the arm can carry out whole: nearest-edge brick straight out"
                    .into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::tests::perception;

    #[test]
    fn segment_distance() {
        let d = distance_to_segment(
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(1.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-6);
        let d = distance_to_segment(
            Vec2::new(3.0, 0.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(1.0, 0.0),
        );
        assert!((d - 2.0).abs() < 1e-6);
    }

    #[test]
    fn never_sweeps_through_the_object_of_interest_and_the_arm_can_do_it() {
        // A brick right beside the interest on its row: an x sweep would hit the interest;
        // lookahead must pick a safe push the arm can carry out whole.
        let p = perception((0.0, 0.0), &[(0.045, 0.0), (-0.1, 0.05)]);
        let mut planner = LookaheadPlanner::new(PlannerConfig::default());
        let plan = planner.plan(&p).unwrap();
        let belief = InterestBelief {
            at: Vec2::ZERO,
            visible: true,
            top_height_m: 0.019,
        };
        assert!(planner.is_safe(&plan.push, &belief), "{plan:?}");
        assert!(executable(&p.robot, &plan.push), "{plan:?}");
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
        assert_eq!(at(0.12, 0.04), OUT_OF_REACH_COST);
        // Right behind the object of interest: the push out would start on top of it.
        assert_eq!(at(0.0, 0.042), 2.0);
        // A far corner of the workspace.
        assert_eq!(
            at(ws.x_m[1] as f32 - 0.02, ws.y_m[1] as f32 - 0.02),
            OUT_OF_REACH_COST
        );
    }

    #[test]
    fn clear_workspace_plans_nothing() {
        let p = perception((0.0, 0.0), &[]);
        assert!(LookaheadPlanner::new(PlannerConfig::default())
            .plan(&p)
            .is_none());
    }
}
