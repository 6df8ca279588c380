//! The lookahead planner (ours). It removes the paper's trade-off between speed and
//! accuracy by looking before it pushes:
//!
//! 1. belief: the object of interest where the top view shows it, its outline and yaw
//!    from its pixels; when it shows only a sliver or nothing (under a stack), it is
//!    believed at the bottom of the stack nearest where it was last seen (or the sliver),
//!    and every stack of two or more is a place it may hide until it is seen again;
//! 2. candidates: for every brick estimate, pushes straight out along +-x and +-y, radially
//!    away from the object of interest and, for bricks within 8 cm of it, across the line
//!    between them (both ways) and at 16 more angles that do not point at it, each shifted
//!    sideways every 4 mm over +-20 mm; shorter pushes (4, 8, 12 cm) that bring a brick
//!    where a straight push can take it out; raised pushes over the bottom of a stack; the
//!    reachable part of full-width sweeps through every region; angled lines through pairs
//!    of nearby estimates;
//! 3. safety, from oriented footprints rather than discs: a candidate whose fingers'
//!    corridor (their width, grown by half their length at either end) comes within
//!    `interest_margin_m` of the object of interest's outline (within
//!    `reposition_margin_m` for pushes of at most `short_push_max_m`) is dropped,
//!    unless the gripper passes over it; so is one whose fingers would graze a brick
//!    (overlap its oriented footprint by under 12 mm: turned aside, it goes where no
//!    prediction said);
//! 4. a quick geometric count of the bricks in each corridor orders them, and only those
//!    the arm can carry out whole ([`super::executable`]) go on, near-duplicates dropped;
//! 5. the best are simulated in a proxy rapier world rebuilt from perception (one brick per
//!    estimate at its estimated yaw, the arm's links in it; each scene's world is settled
//!    once per decision and each push in it simulated once, a pool's pushes in parallel,
//!    which predicts exactly what one simulation after another would), and the push that most lowers
//!    the *cost to go* per robot second wins, provided the object of interest moves less
//!    than 4 mm (3 mm when the push moves a brick that touches it: no chain reactions),
//!    a push predicted to remove nothing charged `empty_penalty_s` more (an empty
//!    manipulation to come);
//!    the best few are judged by their worst case over the estimates shifted 3 mm to
//!    either side across the push and turned 8 degrees either way (the proxy does not
//!    step the arm's travel above the bricks to and from the push, nor its lowering and
//!    lift through clear air). The cost to go of a
//!    noise brick still in the workspace is 1 where one straight push can carry it out, 2
//!    where it is within reach but needs a push to get there first, and 30 where it is out
//!    of the gripper's reach (a lost object to come); a brick removed costs nothing. The
//!    proxy counts a brick out only 8 mm past the border, and a brick within 2 cm of the
//!    edge of the reach as out of it;
//! 6. plans of two pushes: when no single push is predicted to take a brick out, the best
//!    repositioning pushes are followed, in the proxy world they leave, by the best pushes
//!    out from there, and a two-push plan whose total drop in the cost to go per robot
//!    second beats every single push wins (its first push is made; the second is planned
//!    anew from the next perception). A beam of `plan_beam` first pushes and
//!    `plan_second` second ones: greedy with one step of lookahead, cheap enough to run
//!    every push, where a tree search would cost seconds a push on two cores;
//! 7. with nothing predicted to help, a brick out of reach is left to the experimenter (a
//!    push aimed at it, which the arm attempts to the edge of its reach: the paper's lost
//!    object, removed by hand), or the safe push that reaches most bricks (never the same
//!    one twice); with no safe push at all it gives up rather than sweep past the object of
//!    interest, and says which bricks remain and why ([`Planner::gave_up_reason`]);
//! 8. after three pushes in a row that left as many bricks in view as they found, none of
//!    their approaches is taken again until a brick goes (`empty.rs`): another brick or
//!    another side, else giving up, never a run to the episode's cap.

mod candidates;
mod empty;
mod explain;
mod geometry;
mod proxy;
mod tuning;

use glam::Vec2;

use super::{
    interest_location, nearest_border, push_out, PlannedPush, Planner, PlannerConfig,
    SimulationProfile,
};
use crate::metrics::RobotTime;
use crate::physics::{FreeMotion, PhysicsConfig, Push};
use crate::robot::Youbot;
use crate::scene::{Scene, PUSH_HEIGHT_M};
use crate::vision::Perception;
use candidates::{Aim, Candidate, Checks};
use geometry::{disc, Estimate, InterestBelief};
use proxy::{Prediction, Runs, Simulated};
pub use tuning::LookaheadConfig;

pub use geometry::distance_to_segment;

/// The lookahead planner.
pub struct LookaheadPlanner {
    config: PlannerConfig,
    tuning: LookaheadConfig,
    time: RobotTime,
    proxy_physics: PhysicsConfig,
    last_interest: Option<Vec2>,
    /// Pushes made as a fallback (with no prediction that they help), not to be made again:
    /// a fallback repeated is an oscillation.
    fallbacks: Vec<Push>,
    /// Why the last plan made no push.
    gave_up: Option<String>,
    /// The pushes in a row that removed nothing.
    empty_run: empty::EmptyRun,
    /// Whether the best few are judged by their worst case (`false` only in a test that
    /// shows what the worst case refuses).
    worst_case: bool,
    /// Where the proxy simulations' time went (added to from `&self`, perhaps from
    /// several threads).
    simulations: std::sync::Mutex<SimulationProfile>,
}

/// A scored choice: the score (drop in the cost to go per robot second), the candidate and
/// what the proxy predicted of it.
type Scored<'c> = (f32, &'c Candidate, Prediction);

/// Whether two candidates are nearly the same push: both ends within 1 cm, the same
/// height.
fn similar(a: &Candidate, b: &Candidate) -> bool {
    a.push.height_m == b.push.height_m
        && a.push.start_in_world.distance(b.push.start_in_world) < 0.01
        && a.push.end_in_world.distance(b.push.end_in_world) < 0.01
}

/// The score of a prediction: the drop in the cost to go per robot second, a push that
/// removes nothing charged `empty_penalty_s` more.
fn score_of(p: &Prediction, empty_penalty_s: f32) -> f32 {
    let penalty = if p.removed == 0 { empty_penalty_s } else { 0.0 };
    p.gain / (p.time_s + penalty)
}

impl LookaheadPlanner {
    /// A lookahead planner for the default robot time and physics.
    pub fn new(config: PlannerConfig) -> Self {
        Self::with_setup(&crate::planner::PlannerSetup {
            config: &config,
            time: &RobotTime::default(),
            physics: &PhysicsConfig::default(),
        })
    }

    /// A lookahead planner that costs its pushes with the setup's robot time and simulates
    /// them in the setup's physics, made coarser for the proxy.
    pub fn with_setup(setup: &crate::planner::PlannerSetup<'_>) -> Self {
        Self {
            config: setup.config.clone(),
            tuning: LookaheadConfig::default(),
            time: *setup.time,
            // The proxy only ranks pushes: a coarser step is enough and half as dear (1/120 s
            // predicted no better on the paper's configurations), and the arm's travel
            // above the bricks to and from the push, and its lowering and lift through
            // clear air, are not stepped.
            proxy_physics: PhysicsConfig {
                dt_s: 1.0 / 60.0,
                settle_cap_s: 1.5,
                free_motion: FreeMotion::Put,
                ..setup.physics.clone()
            },
            last_interest: None,
            fallbacks: Vec::new(),
            gave_up: None,
            empty_run: empty::EmptyRun::default(),
            worst_case: true,
            simulations: std::sync::Mutex::default(),
        }
    }

    /// This planner with `tuning` instead of the default (the one every published figure
    /// was measured with).
    pub fn with_tuning(self, tuning: LookaheadConfig) -> Self {
        Self { tuning, ..self }
    }

    /// The tuning in use.
    pub fn tuning(&self) -> &LookaheadConfig {
        &self.tuning
    }

    /// Adds to the proxy simulations' profile.
    fn note_simulation(&self, note: impl FnOnce(&mut SimulationProfile)) {
        note(&mut proxy::lock(&self.simulations));
    }

    fn checks(&self) -> Checks<'_> {
        Checks {
            config: &self.config,
            tuning: &self.tuning,
        }
    }

    /// What the planner believes of the object of interest in `perception`.
    fn belief(&mut self, perception: &Perception, estimates: &[Estimate]) -> InterestBelief {
        let half_diagonal = 0.5 * self.config.brick_m * std::f32::consts::SQRT_2;
        let stacks: Vec<Vec2> = estimates
            .iter()
            .filter(|e| e.levels >= 2)
            .map(|e| e.at)
            .collect();
        let nearest_stack = |p: Vec2, within: f32| {
            stacks
                .iter()
                .copied()
                .filter(|s| s.distance(p) < within)
                .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
        };
        let seen = perception.interest.as_ref();
        let whole = seen
            .filter(|r| r.area_px as f32 >= self.tuning.sliver_share * perception.brick_area_px);
        if let Some(r) = whole {
            let at = Vec2::from(r.centroid_m);
            self.last_interest = Some(at);
            let outline: Vec<Vec2> = r.outline_m.iter().map(|p| Vec2::from(*p)).collect();
            return InterestBelief {
                at,
                yaw_deg: crate::vision::footprint_yaw_deg(&r.outline_m),
                visible: true,
                top_height_m: r.top_height_m.max(self.config.brick_height_m),
                footprints: if outline.len() >= 3 {
                    vec![outline]
                } else {
                    vec![disc(at, half_diagonal)]
                },
            };
        }
        // Hidden, or a sliver: under the stack nearest the sliver or where it was last seen.
        let hint = seen
            .map(|r| Vec2::from(r.centroid_m))
            .or(self.last_interest);
        let at = match hint {
            Some(h) => nearest_stack(h, 0.04).unwrap_or(h),
            None => {
                let fallback = interest_location(perception, &mut None);
                nearest_stack(fallback, f32::INFINITY).unwrap_or(fallback)
            }
        };
        // Remembered: the belief survives the sliver going out of sight.
        self.last_interest = Some(at);
        // Every stack may hide it until it is seen again (with a hint, every stack near
        // it); where it was seen last (or the sliver) most of all.
        let mut places = vec![at];
        places.extend(
            stacks
                .iter()
                .copied()
                .filter(|s| s.distance(at) > 1e-4 && (hint.is_none() || s.distance(at) < 0.06)),
        );
        InterestBelief {
            at,
            yaw_deg: 0.0,
            visible: false,
            top_height_m: self.config.brick_height_m,
            footprints: places.iter().map(|p| disc(*p, half_diagonal)).collect(),
        }
    }

    /// The candidate of `pool` whose predicted drop in the cost to go per robot second is
    /// largest (and positive), judged for the best few by the worst of the nominal scene
    /// and the scene perturbed across the push.
    fn best_of<'c>(
        &self,
        runs: &Runs,
        scene: &Scene,
        pool: &[&'c Candidate],
    ) -> Option<Scored<'c>> {
        let pushes: Vec<Push> = pool.iter().map(|c| c.push).collect();
        let mut scored: Vec<Scored<'c>> = pool
            .iter()
            .zip(runs.simulate_each(scene, &pushes))
            .filter_map(|(c, simulated)| {
                let (p, _) = simulated?;
                (p.gain > 0.0).then(|| (score_of(&p, self.tuning.empty_penalty_s), *c, p))
            })
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut best: Option<Scored<'c>> = None;
        for (nominal_score, c, nominal) in scored.into_iter().take(self.tuning.robust_checks) {
            // A worst case is never better than its nominal: once the best worst case beats
            // the next nominal score, no later one can win.
            if best.as_ref().is_some_and(|(s, _, _)| *s >= nominal_score) {
                break;
            }
            let to_beat = best.as_ref().map(|(s, _, _)| *s);
            let Some(worst) = self.worst_case(runs, scene, c, nominal, to_beat) else {
                continue;
            };
            let score = score_of(&worst, self.tuning.empty_penalty_s);
            if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
                best = Some((score, c, worst));
            }
        }
        best
    }

    /// The worst of `nominal` and the predictions with the estimates shifted to either side
    /// across the push and turned either way; `None` when one of them is not positive, or
    /// when the worst cannot score above `to_beat` (the best worst case so far): then the
    /// perturbations not yet simulated are not (they could only lower it further).
    fn worst_case(
        &self,
        runs: &Runs,
        scene: &Scene,
        c: &Candidate,
        nominal: Prediction,
        to_beat: Option<f32>,
    ) -> Option<Prediction> {
        use rayon::prelude::*;
        let side = c.push.direction().perp();
        let perturbations = [
            (-1.0, 0.0),
            (1.0, 0.0),
            (0.0, self.tuning.robust_turn_deg),
            (0.0, -self.tuning.robust_turn_deg),
        ];
        // With nothing to beat, all four at once; else two at a time, stopping as soon as
        // the candidate cannot win (its score is at most its lowest gain per robot second).
        let batch = if to_beat.is_some() {
            2
        } else {
            perturbations.len()
        };
        let mut worst = nominal;
        if !self.worst_case {
            return Some(worst);
        }
        for chunk in perturbations.chunks(batch) {
            let perturbed: Vec<Option<Simulated>> = chunk
                .par_iter()
                .map(|&(sign, turn)| {
                    let perturbed = proxy::perturb_noise(
                        scene,
                        side * (sign * self.tuning.robust_shift_m),
                        turn,
                    );
                    runs.simulate(&perturbed, &c.push)
                })
                .collect();
            for simulated in perturbed {
                let (p, _) = simulated?;
                if p.gain < worst.gain {
                    worst = p;
                }
            }
            if worst.gain <= 0.0 {
                return None;
            }
            if to_beat.is_some_and(|s| worst.gain / worst.time_s <= s) {
                return None;
            }
        }
        Some(worst)
    }

    /// Candidates for `estimates` that keep clear of the object of interest, do not graze,
    /// and reach a brick, most promising first.
    fn safe_candidates(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
    ) -> Vec<Candidate> {
        let checks = self.checks();
        let mut out: Vec<Candidate> =
            candidates::candidates(&self.config, &self.tuning, perception, interest, estimates)
                .into_iter()
                .filter(|c| {
                    checks.is_safe_by(&c.push, interest, c.margin_m)
                        && !checks.grazes(&c.push, estimates)
                })
                .collect();
        for c in &mut out {
            c.geometric_hits = checks.hits(&c.push, estimates);
        }
        out.retain(|c| c.geometric_hits > 0);
        let time = |p: &Push| self.time.estimate_s(p);
        out.sort_by(|a, b| {
            let sa = a.geometric_hits as f32 / time(&a.push);
            let sb = b.geometric_hits as f32 / time(&b.push);
            sb.total_cmp(&sa)
        });
        out
    }

    /// The two-push plan (a repositioning push, then one out from where it leaves the
    /// bricks) whose total drop in the cost to go per robot second is largest, if it takes
    /// a brick out.
    fn best_plan<'c>(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        runs: &Runs,
        scene: &Scene,
        firsts: &[&'c Candidate],
    ) -> Option<Scored<'c>> {
        let robot = &perception.robot;
        let mut best: Option<Scored<'c>> = None;
        let mut followed = 0;
        for first in firsts {
            if followed == self.tuning.plan_beam {
                break;
            }
            let Some((p1, after)) = runs.simulate(scene, &first.push) else {
                continue;
            };
            followed += 1;
            // A first push that brings no brick nearer a push out is not worth following.
            if p1.gain <= 0.0 {
                continue;
            }
            let estimates = proxy::estimates_of(&after);
            let moved_interest = Vec2::new(after.bricks[0].x_m as f32, after.bricks[0].y_m as f32);
            let belief = InterestBelief {
                at: moved_interest,
                footprints: interest
                    .footprints
                    .iter()
                    .map(|poly| {
                        let by = moved_interest - interest.at;
                        poly.iter().map(|p| *p + by).collect()
                    })
                    .collect(),
                ..interest.clone()
            };
            let mut seconds: Vec<Candidate> = Vec::new();
            for c in self.safe_candidates(perception, &belief, &estimates) {
                if seconds.len() == self.tuning.plan_second {
                    break;
                }
                if c.aim == Aim::Out
                    && !seconds.iter().any(|s| similar(s, &c))
                    && runs.executable(robot, &c.push)
                {
                    seconds.push(c);
                }
            }
            let pushes: Vec<Push> = seconds.iter().map(|c| c.push).collect();
            for simulated in runs.simulate_each(&after, &pushes) {
                let Some((p2, _)) = simulated else {
                    continue;
                };
                let gain = p1.gain + p2.gain;
                let time_s = p1.time_s + p2.time_s;
                if p1.removed + p2.removed == 0 || gain <= 0.0 {
                    continue;
                }
                // The first push removing nothing is an empty manipulation.
                let penalty = if p1.removed == 0 {
                    self.tuning.empty_penalty_s
                } else {
                    0.0
                };
                let score = gain / (time_s + penalty);
                if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
                    best = Some((
                        score,
                        *first,
                        Prediction {
                            gain,
                            removed: p1.removed + p2.removed,
                            time_s,
                        },
                    ));
                }
            }
        }
        // The first push must itself be safe with the estimates shifted across it (its
        // nominal simulation passed above).
        let (score, c, p) = best?;
        let side = c.push.direction().perp();
        for sign in [-1.0, 1.0] {
            let perturbed =
                proxy::perturb_noise(scene, side * (sign * self.tuning.robust_shift_m), 0.0);
            runs.simulate(&perturbed, &c.push)?;
        }
        Some((score, c, p))
    }
}

impl Planner for LookaheadPlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        self.gave_up = None;
        if perception.noise.is_empty() {
            return None;
        }
        let estimates = geometry::estimates(perception);
        let seen = empty::bricks_seen(&estimates);
        self.empty_run.observe(seen);
        let planned = self.choose(perception, &estimates);
        if let Some(p) = &planned {
            self.empty_run.made(p.push, seen);
        }
        planned
    }

    fn gave_up_reason(&self) -> Option<String> {
        self.gave_up.clone()
    }

    fn simulation_profile(&self) -> Option<SimulationProfile> {
        Some(*proxy::lock(&self.simulations))
    }
}

impl LookaheadPlanner {
    /// The push to make with the noise seen as `estimates` (see the module's doc); `None`
    /// when the planner gives up (why in `self.gave_up`).
    fn choose(&mut self, perception: &Perception, estimates: &[Estimate]) -> Option<PlannedPush> {
        let interest = self.belief(perception, estimates);
        let interest = &interest;
        let mut candidates = self.safe_candidates(perception, interest, estimates);
        // After pushes in a row that removed nothing, another brick or another side.
        candidates.retain(|c| !self.empty_run.repeats(&c.push));
        let runs = Runs::new(self, perception.workspace);
        let pools = self.pools(&runs, &perception.robot, &candidates);
        let scene = self.proxy_scene(perception, interest, estimates);
        let best = self.best_predicted(perception, interest, &runs, &scene, &candidates, &pools);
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
        let fallback = self.fallback(perception, interest, estimates, &runs, &scene, &pools);
        drop(runs);
        if let Some(planned) = fallback {
            self.fallbacks.push(planned.push);
            return Some(planned);
        }
        let why = self.explain_giving_up(perception, interest, estimates, &candidates);
        self.gave_up = Some(if self.empty_run.is_long() {
            format!(
                "{} pushes in a row removed nothing and no other approach is left: {why}",
                self.empty_run.len()
            )
        } else {
            why
        });
        None
    }

    /// The most promising candidates the arm can carry out whole, of each aim (in the
    /// candidates' order, up to the tuning's counts), near-duplicates (both ends within 1 cm
    /// of one chosen) left out.
    fn pools<'c>(&self, runs: &Runs, robot: &Youbot, candidates: &'c [Candidate]) -> Pools<'c> {
        let mut pools = Pools {
            outs: Vec::new(),
            repositions: Vec::new(),
            checked: 0,
        };
        for c in candidates {
            if pools.checked == self.tuning.executability_checks
                || (pools.outs.len() == self.tuning.simulated_candidates
                    && pools.repositions.len() == self.tuning.simulated_repositioning)
            {
                break;
            }
            let pool = match c.aim {
                Aim::Out if pools.outs.len() < self.tuning.simulated_candidates => &mut pools.outs,
                Aim::Reposition
                    if pools.repositions.len() < self.tuning.simulated_repositioning =>
                {
                    &mut pools.repositions
                }
                _ => continue,
            };
            if pool.iter().any(|p| similar(p, c)) {
                continue;
            }
            pools.checked += 1;
            if runs.executable(robot, &c.push) {
                pool.push(c);
            }
        }
        pools
    }

    /// The best push the proxy predicts to help: pushes that carry bricks out first,
    /// repositioning only when none of them helps as much as taking one brick out; a plan
    /// of two when no single push takes a brick out; else a second chance with more of the
    /// safe candidates, of either aim.
    fn best_predicted<'c>(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        runs: &Runs,
        scene: &Scene,
        candidates: &'c [Candidate],
        pools: &Pools<'c>,
    ) -> Option<Scored<'c>> {
        let (outs, repositions) = (&pools.outs, &pools.repositions);
        let mut best = match self.best_of(runs, scene, outs) {
            Some(b) if b.2.gain >= 1.0 => Some(b),
            from_outs => {
                let from_repositions = self.best_of(runs, scene, repositions);
                match (from_outs, from_repositions) {
                    (Some(a), Some(b)) => Some(if a.0 >= b.0 { a } else { b }),
                    (a, b) => a.or(b),
                }
            }
        };
        if best.as_ref().is_none_or(|b| b.2.removed == 0) {
            // No single push takes a brick out: a plan of two that does, if it is better.
            let firsts: Vec<&Candidate> = repositions.iter().chain(outs).copied().collect();
            if let Some(plan) = self.best_plan(perception, interest, runs, scene, &firsts) {
                if best.as_ref().is_none_or(|b| plan.0 > b.0) {
                    best = Some(plan);
                }
            }
        }
        if best.is_some() {
            return best;
        }
        // A second chance: more of the safe candidates, of either aim, before any push
        // without a prediction.
        let tried: Vec<*const Candidate> = outs
            .iter()
            .chain(repositions)
            .map(|c| *c as *const Candidate)
            .collect();
        let mut checked = pools.checked;
        let mut more: Vec<&Candidate> = Vec::new();
        for c in candidates {
            if more.len() == self.tuning.simulated_second_chance
                || checked
                    >= self.tuning.executability_checks + self.tuning.simulated_second_chance * 3
            {
                break;
            }
            if tried.contains(&(c as *const Candidate)) || more.iter().any(|m| similar(m, c)) {
                continue;
            }
            checked += 1;
            if runs.executable(&perception.robot, &c.push) {
                more.push(c);
            }
        }
        self.best_of(runs, scene, &more)
    }

    /// A push when nothing is predicted to help (the caller records it among the
    /// fallbacks, not to be made again): a brick out of reach handed to the experimenter,
    /// else the safe push that reaches most bricks if the proxy does not see it push one out
    /// of reach, else the nearest-edge brick straight out if that is safe; `None` when none
    /// of them is left.
    fn fallback(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
        runs: &Runs,
        scene: &Scene,
        pools: &Pools<'_>,
    ) -> Option<PlannedPush> {
        let robot = &perception.robot;
        // A brick out of reach goes to the experimenter: a push aimed at it, outwards from
        // joint 1, which the arm attempts as far as it reaches (the paper's lost object,
        // removed by hand).
        // Not twice for one brick: one the experimenter left is within reach after all.
        let [jx, jy] = robot.joint1_axis_in_world();
        let j1 = Vec2::new(jx as f32, jy as f32);
        let made_before = |push: &Push| {
            self.empty_run.repeats(push)
                || self.fallbacks.iter().any(|f| {
                    f.start_in_world.distance(push.start_in_world) < 0.01
                        && f.end_in_world.distance(push.end_in_world) < 0.01
                })
        };
        let to_experimenter = estimates
            .iter()
            .filter(|e| !robot.reachable(e.at.as_dvec2().to_array(), PUSH_HEIGHT_M))
            .map(|e| {
                let out = (e.at - j1).normalize_or_zero();
                let push =
                    Push::new(e.at, e.at + out * 0.05).with_speed(self.config.push_speed_m_per_s);
                (e.at, push)
            })
            .find(|(_, push)| !made_before(push));
        if let Some((at, push)) = to_experimenter {
            return Some(PlannedPush {
                push,
                target_m: at.to_array(),
                reason: "out of the gripper's reach: the experimenter takes it out by hand".into(),
            });
        }
        // Else the safe push the arm can carry out that reaches most bricks, if the proxy
        // does not see it push a brick out of reach.
        let kept_in_reach = pools
            .outs
            .iter()
            .chain(&pools.repositions)
            .copied()
            .find(|c| {
                !made_before(&c.push)
                    && runs
                        .simulate(scene, &c.push)
                        .is_some_and(|(p, _)| p.gain > 2.0 - self.tuning.out_of_reach_cost)
            });
        if let Some(c) = kept_in_reach {
            return Some(PlannedPush {
                push: c.push,
                target_m: c.target.to_array(),
                reason: format!("{}; no push predicted to help", c.reason),
            });
        }
        // Else the nearest-edge brick straight out, if that is safe; never a sweep past the
        // object of interest.
        let (target, push) = estimates
            .iter()
            .map(|e| e.at)
            .min_by(|a, b| {
                nearest_border(perception, *a)
                    .0
                    .total_cmp(&nearest_border(perception, *b).0)
            })
            .and_then(|target| {
                let (_, dir) = nearest_border(perception, target);
                let push = push_out(&self.config, perception, target, dir);
                (self
                    .checks()
                    .is_safe_by(&push, interest, self.tuning.interest_margin_m)
                    && !made_before(&push))
                .then_some((target, push))
            })?;
        Some(PlannedPush {
            push,
            target_m: target.to_array(),
            reason:
                "no safe candidate the arm can carry out whole: nearest-edge brick straight out"
                    .into(),
        })
    }
}

/// The candidates of a decision that are simulated first: pushes that carry bricks out and
/// repositioning pushes, and how many candidates' executability was checked for them.
struct Pools<'c> {
    outs: Vec<&'c Candidate>,
    repositions: Vec<&'c Candidate>,
    checked: usize,
}

#[cfg(test)]
mod tests;
