//! The lookahead planner (ours). It removes the paper's trade-off between speed and
//! accuracy by looking before it pushes:
//!
//! 1. candidates: for every brick estimate, pushes straight out along +-x and +-y and
//!    radially away from the object of interest (the paper's own future work: "take into
//!    consideration the object of interest location ... before deciding a manipulation
//!    action"); full-width sweeps along both axes, both ways, through every region; and
//!    angled lines through pairs of nearby estimates;
//! 2. safety: a candidate whose swept corridor (pusher width plus a margin) comes near the
//!    object of interest is discarded;
//! 3. a quick geometric count of the bricks in each corridor keeps the most promising;
//! 4. those are simulated in a proxy rapier world rebuilt from perception (one brick per
//!    estimate), and the push that removes the most noise per robot second without moving
//!    the object of interest wins.

use glam::Vec2;

use super::{
    interest_location, nearest_border, paper_rule, push_out, PlannedPush, Planner, PlannerConfig,
    PlannerKind,
};
use crate::metrics::RobotTimeModel;
use crate::physics::{PhysicsConfig, Push, World};
use crate::scene::{Brick, BrickSpec, Role, Scene};
use crate::vision::Perception;

/// How many candidates are simulated per decision.
pub const SIMULATED_CANDIDATES: usize = 6;
/// Clearance kept between the swept corridor and the object of interest, metres.
pub const INTEREST_MARGIN_M: f32 = 0.012;
/// A predicted move of the object of interest larger than this disqualifies a push, metres.
pub const INTEREST_MOVE_LIMIT_M: f32 = 0.004;

/// The lookahead planner.
pub struct LookaheadPlanner {
    config: PlannerConfig,
    time_model: RobotTimeModel,
    proxy_physics: PhysicsConfig,
    last_interest: Option<Vec2>,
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

struct Candidate {
    push: Push,
    target: Vec2,
    reason: &'static str,
    geometric_hits: usize,
}

impl LookaheadPlanner {
    /// A lookahead planner.
    pub fn new(config: PlannerConfig) -> Self {
        Self {
            config,
            time_model: RobotTimeModel::default(),
            // The proxy only ranks pushes: a coarser step is enough and four times cheaper.
            proxy_physics: PhysicsConfig {
                dt_s: 1.0 / 60.0,
                settle_cap_s: 1.5,
                ..PhysicsConfig::default()
            },
            last_interest: None,
        }
    }

    fn corridor_half_width(&self) -> f32 {
        0.5 * self.config.pusher_width_m
    }

    /// Whether `push` keeps clear of the object of interest: its swept corridor passes
    /// beside it, or the pusher passes over it.
    fn is_safe(&self, push: &Push, interest: &InterestBelief) -> bool {
        if push.height_m > interest.top_height_m + 0.002 {
            return true;
        }
        let clearance = self.corridor_half_width()
            + 0.5 * self.config.brick_m * std::f32::consts::SQRT_2
            + INTEREST_MARGIN_M;
        distance_to_segment(interest.at, push.start_in_world, push.end_in_world) > clearance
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
        let mut add = |push: Push, target: Vec2, reason: &'static str| {
            out.push(Candidate {
                push,
                target,
                reason,
                geometric_hits: 0,
            });
        };
        let sz = 0.019;
        for est in estimates {
            let e = est.at;
            for dir in [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y] {
                add(
                    push_out(c, perception, e, dir),
                    e,
                    "straight out through a brick",
                );
                // Shifted sideways: the pusher's edge catches a brick that lies beside the
                // object of interest while its corridor passes clear of it.
                let side = Vec2::new(-dir.y, dir.x);
                for shift in [-0.03, -0.02, -0.012, 0.012, 0.02, 0.03] {
                    let p = push_out(c, perception, e + side * shift, dir);
                    add(
                        p,
                        e,
                        "straight out, shifted to clear the object of interest",
                    );
                }
            }
            let away = e - interest.at;
            if away.length() > 1e-3 {
                add(
                    push_out_along(c, perception, e, away.normalize()),
                    e,
                    "radially away from the object of interest",
                );
            }
            // Raised pushes take the top of a stack and leave what is below.
            for keep in 1..est.levels {
                let h = keep as f32 * sz + 0.003;
                for dir in [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y] {
                    add(
                        push_out(c, perception, e, dir).at_height(h),
                        e,
                        "raised, over the bottom of a stack",
                    );
                }
            }
        }
        let ws = perception.workspace;
        let back = 0.5 * c.pusher_length_m;
        for r in &perception.noise {
            let p = Vec2::from(r.centroid_m);
            let (x0, x1) = (ws.x_m[0] as f32 - back, ws.x_m[1] as f32 + back);
            let (y0, y1) = (ws.y_m[0] as f32 - back, ws.y_m[1] as f32 + back);
            let o = c.overshoot_m;
            for (s, e) in [
                (Vec2::new(x0, p.y), Vec2::new(x1 + o, p.y)),
                (Vec2::new(x1, p.y), Vec2::new(x0 - o, p.y)),
                (Vec2::new(p.x, y0), Vec2::new(p.x, y1 + o)),
                (Vec2::new(p.x, y1), Vec2::new(p.x, y0 - o)),
            ] {
                add(
                    Push::new(s, e).with_speed(c.push_speed_m_per_s),
                    p,
                    "full sweep through a region",
                );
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
                );
                add(
                    push_out_along(c, perception, b, -dir),
                    b,
                    "angled through two bricks",
                );
            }
        }
        out
    }

    /// Simulates `push` in a proxy world built from perception: (noise removed, object of
    /// interest kept in place).
    fn simulate(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
        push: &Push,
    ) -> (usize, bool) {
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
        let scene = Scene {
            name: "proxy".into(),
            workspace: perception.workspace,
            brick: BrickSpec::default(),
            bricks,
        };
        let (mut world, _) = World::settled(&scene, self.proxy_physics.clone());
        let before = world.snapshot().brick(0).map(|b| b.p_in_world);
        let Ok(outcome) = world.execute(push) else {
            return (0, false);
        };
        let removed = outcome
            .left
            .iter()
            .filter(|l| l.role == Role::Noise)
            .count();
        let after = world.snapshot().brick(0).map(|b| b.p_in_world);
        let kept = match (before, after) {
            (Some(a), Some(b)) => a.truncate().distance(b.truncate()) < INTEREST_MOVE_LIMIT_M,
            _ => false,
        };
        (removed, kept)
    }
}

/// A push that starts behind `target` and carries it along `dir` past the border.
fn push_out_along(
    config: &PlannerConfig,
    perception: &Perception,
    target: Vec2,
    dir: Vec2,
) -> Push {
    let ws = perception.workspace;
    let behind =
        0.5 * config.brick_m * std::f32::consts::SQRT_2 + 0.5 * config.pusher_length_m + 0.006;
    // Distance along dir from target to the border rectangle.
    let mut t_exit = f32::INFINITY;
    for (lo, hi, p, d) in [
        (ws.x_m[0] as f32, ws.x_m[1] as f32, target.x, dir.x),
        (ws.y_m[0] as f32, ws.y_m[1] as f32, target.y, dir.y),
    ] {
        if d > 1e-6 {
            t_exit = t_exit.min((hi - p) / d);
        } else if d < -1e-6 {
            t_exit = t_exit.min((lo - p) / d);
        }
    }
    let t_exit = if t_exit.is_finite() {
        t_exit.max(0.0)
    } else {
        0.0
    };
    Push::new(
        target - dir * behind,
        target + dir * (t_exit + config.overshoot_m),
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
    fn kind(&self) -> PlannerKind {
        PlannerKind::Lookahead
    }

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
            .filter(|c| self.is_safe(&c.push, interest))
            .collect();
        for c in &mut candidates {
            c.geometric_hits = self.hits(&c.push, &estimates);
        }
        candidates.retain(|c| c.geometric_hits > 0);
        let time = |p: &Push| self.time_model.push_time_s(p);
        candidates.sort_by(|a, b| {
            let sa = a.geometric_hits as f32 / time(&a.push);
            let sb = b.geometric_hits as f32 / time(&b.push);
            sb.total_cmp(&sa)
        });
        let mut best: Option<(f32, &Candidate, usize)> = None;
        for c in candidates.iter().take(SIMULATED_CANDIDATES) {
            let (removed, kept) = self.simulate(perception, interest, &estimates, &c.push);
            if !kept || removed == 0 {
                continue;
            }
            let score = removed as f32 / time(&c.push);
            if best.is_none_or(|(s, _, _)| score > s) {
                best = Some((score, c, removed));
            }
        }
        if let Some((_, c, removed)) = best {
            return Some(PlannedPush {
                push: c.push,
                target_m: c.target.to_array(),
                reason: format!("{}; proxy predicts {removed} removed", c.reason),
            });
        }
        // Nothing predicted to remove a brick safely: the safe candidate that reaches most
        // bricks, else the nearest-edge brick straight out, else the paper's rule.
        if let Some(c) = candidates.first() {
            return Some(PlannedPush {
                push: c.push,
                target_m: c.target.to_array(),
                reason: format!("{}; no push predicted to clear a brick", c.reason),
            });
        }
        let target = estimates.iter().map(|e| e.at).min_by(|a, b| {
            nearest_border(perception, *a)
                .0
                .total_cmp(&nearest_border(perception, *b).0)
        })?;
        let (_, dir) = nearest_border(perception, target);
        let push = push_out(&self.config, perception, target, dir);
        if self.is_safe(&push, interest) {
            return Some(PlannedPush {
                push,
                target_m: target.to_array(),
                reason: "no safe candidate reached a brick: nearest-edge brick straight out".into(),
            });
        }
        let mut p = paper_rule(&self.config, perception, target, interest.at);
        p.reason = format!("fallback to the paper's rule: {}", p.reason);
        Some(p)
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
    fn never_sweeps_through_the_object_of_interest() {
        // A brick right beside the interest on its row: the paper sweeps along y through
        // x = 0.05 (clear), but an x sweep would hit it; lookahead must pick a safe push.
        let p = perception((0.0, 0.0), &[(0.045, 0.0), (-0.1, 0.1)]);
        let mut planner = LookaheadPlanner::new(PlannerConfig::default());
        let plan = planner.plan(&p).unwrap();
        let belief = InterestBelief {
            at: Vec2::ZERO,
            visible: true,
            top_height_m: 0.019,
        };
        assert!(planner.is_safe(&plan.push, &belief), "{plan:?}");
    }

    #[test]
    fn clear_workspace_plans_nothing() {
        let p = perception((0.0, 0.0), &[]);
        assert!(LookaheadPlanner::new(PlannerConfig::default())
            .plan(&p)
            .is_none());
    }
}
