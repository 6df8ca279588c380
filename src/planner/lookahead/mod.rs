//! The lookahead planner (ours). It removes the paper's trade-off between speed and
//! accuracy by looking before it pushes:
//!
//! 1. belief: the object of interest where the top view shows it, its outline and yaw
//!    from its pixels (seen only in part, under less than 80 % of a brick's top area, the
//!    keep-out around it grows by the width hidden: a brick rests on it, and its hidden
//!    part lies beyond the outline); when it shows only a sliver or nothing (under a
//!    stack), it is believed at the bottom of the stack nearest where it was last seen (or
//!    the sliver), and every stack of two or more is a place it may hide until it is seen
//!    again;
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
//!    either side across the push and turned 8 degrees either way, and the one chosen is
//!    simulated once more at the real world's 1/120 s step (`confirmation_dt_s`), which
//!    sees chain reactions through touching bricks that 1/60 s misses, and refused if
//!    the object of interest moves there (the proxy does not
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
//!    one twice) that keeps the object of interest in place in the worst case and at the
//!    finer step, or a brick near a border straight out over it (the naive rule's order)
//!    that does the same, or, last, the push that reaches most bricks which the finer step
//!    sees leave the object of interest in the workspace; with no safe push at all it
//!    gives up rather than sweep past the object of
//!    interest, and says which bricks remain and why ([`Planner::gave_up_reason`]);
//! 8. after three pushes in a row that left as many bricks in view as they found, none of
//!    their approaches is taken again until a brick goes (`empty.rs`): another brick or
//!    another side, else giving up, never a run to the episode's cap.

mod candidates;
mod choose;
mod empty;
mod explain;
mod geometry;
mod proxy;
mod tuning;

use glam::Vec2;

use super::{interest_location, PlannedPush, Planner, PlannerConfig, SimulationProfile};
use crate::metrics::RobotTime;
use crate::physics::{FreeMotion, PhysicsConfig, Push};
use crate::scene::Scene;
use crate::vision::Perception;
use candidates::{Aim, Candidate, Checks};
use geometry::{disc, Estimate, InterestBelief};
use proxy::{Prediction, Runs, Simulated};
pub use tuning::LookaheadConfig;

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
            // clear air, are not stepped. Its bricks fall asleep after a quarter of a second
            // at rest instead of half, so that fewer awake bricks are stepped (8 % of the
            // `run` workload's instructions; judged over four rounding variants of the test
            // seeds, docs/benchmarks.md).
            proxy_physics: PhysicsConfig {
                dt_s: 1.0 / 60.0,
                settle_cap_s: 1.5,
                free_motion: FreeMotion::Put,
                time_until_sleep_s: 0.25,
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
            let mut footprints = if outline.len() >= 3 {
                vec![outline]
            } else {
                vec![disc(at, half_diagonal)]
            };
            // Partly under a brick that rests on it: the hidden part is not where the
            // outline ends. A disc around what is seen, grown by the width hidden (its
            // centre lies half that width beyond the seen part's).
            let share = r.area_px as f32 / perception.brick_area_px;
            if share < self.tuning.partly_hidden_share {
                let hidden_m = self.config.brick_m * (1.0 - share);
                footprints.push(disc(at, half_diagonal + 0.5 * hidden_m));
            }
            return InterestBelief {
                at,
                yaw_deg: crate::vision::footprint_yaw_deg(&r.outline_m),
                visible: true,
                top_height_m: r.top_height_m.max(self.config.brick_height_m),
                footprints,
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
            let Some(worst) = self.worst_case(runs, scene, &c.push, nominal, to_beat) else {
                continue;
            };
            let score = score_of(&worst, self.tuning.empty_penalty_s);
            // The best so far is confirmed at the finer step before it is kept.
            if best.as_ref().is_none_or(|(s, _, _)| score > *s) && runs.confirms(scene, &c.push) {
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
        push: &Push,
        nominal: Prediction,
        to_beat: Option<f32>,
    ) -> Option<Prediction> {
        use rayon::prelude::*;
        let perturbations = proxy::perturbations(&self.tuning, push);
        let mut worst = nominal;
        if !self.worst_case {
            return Some(worst);
        }
        // Two at a time (in parallel), stopping as soon as one is refused or gains nothing,
        // or the candidate cannot win (its score is at most its lowest gain per robot
        // second): the answer is that of all four at once, and on 202 development scenes
        // 43 % of worst cases have a perturbation refused or gaining nothing.
        for chunk in perturbations.chunks(2) {
            let perturbed: Vec<Option<Simulated>> = chunk
                .par_iter()
                .map(|&(by, turn)| runs.simulate(&proxy::perturb_noise(scene, by, turn), push))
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
        // The first push must itself be safe with the estimates shifted across it (the
        // worst case's first two perturbations; its nominal simulation passed above).
        let (score, c, p) = best?;
        for &(by, turn) in &proxy::perturbations(&self.tuning, &c.push)[..2] {
            runs.simulate(&proxy::perturb_noise(scene, by, turn), &c.push)?;
        }
        runs.confirms(scene, &c.push).then_some((score, c, p))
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

#[cfg(test)]
mod tests;
