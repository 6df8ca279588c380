//! The lookahead's decision: the candidates simulated first, the best the proxy predicts
//! to help (single pushes, two-push plans, a second chance), and the pushes made when
//! nothing is predicted to help; giving up, saying why.

use glam::Vec2;

use super::candidates::{Aim, Candidate};
use super::geometry::{Estimate, InterestBelief};
use super::proxy::{self, Prediction, Runs};
use super::{similar, LookaheadPlanner, Scored};
use crate::physics::Push;
use crate::planner::{border_options, push_out, PlannedPush};
use crate::robot::Youbot;
use crate::scene::{Scene, PUSH_HEIGHT_M};
use crate::vision::Perception;

impl LookaheadPlanner {
    /// The push to make with the noise seen as `estimates` (see the module's doc); `None`
    /// when the planner gives up (why in `self.gave_up`).
    pub(super) fn choose(
        &mut self,
        perception: &Perception,
        estimates: &[Estimate],
    ) -> Option<PlannedPush> {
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

    /// Whether a prediction leaves no brick out of the gripper's reach: one left there costs
    /// `out_of_reach_cost`, more than a push's other gains can make up (2 to spare).
    fn keeps_bricks_in_reach(&self, p: &Prediction) -> bool {
        p.gain > 2.0 - self.tuning.out_of_reach_cost
    }

    /// Whether the proxy sees `push` keep no brick in reach pushed out of it and the
    /// object of interest in place as perceived; if `robust`, in the worst case too (the
    /// estimates shifted to either side across the push and turned either way, whatever
    /// the push gains) and at the finer step that confirms a choice ([`Runs::confirms`]);
    /// else, at the finer step, at least in the workspace ([`Runs::keeps_interest_in`]).
    /// What a push made with no prediction that it helps must keep.
    fn kept_in_place(&self, runs: &Runs, scene: &Scene, push: &Push, robust: bool) -> bool {
        let keeps = |s: &Scene| {
            runs.simulate(s, push)
                .is_some_and(|(p, _)| self.keeps_bricks_in_reach(&p))
        };
        if !keeps(scene) {
            return false;
        }
        if !robust {
            return runs.keeps_interest_in(scene, push);
        }
        let kept_in_worst_case = !self.worst_case
            || proxy::perturbations(&self.tuning, push)
                .iter()
                .all(|&(by, turn)| keeps(&proxy::perturb_noise(scene, by, turn)));
        kept_in_worst_case && runs.confirms(scene, push)
    }

    /// A push when nothing is predicted to help (the caller records it among the
    /// fallbacks, not to be made again): a brick out of reach handed to the experimenter,
    /// else the safe push that reaches most bricks if the proxy sees it keep the object of
    /// interest in place in its worst case and at the finer step, and push no brick out of
    /// reach; else a brick near a border straight out over it in the naive rule's order
    /// that the proxy sees keep the object of interest in place, in its worst case and at
    /// the finer step too (up to the tuning's `simulated_last_resort`); else the safe push
    /// that reaches most bricks if the finer step keeps the object of interest in the
    /// workspace; else the nearest-edge brick straight out if that is safe; `None` when
    /// none of them is left.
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
        // sees it keep the object of interest in place and no brick in reach pushed out of
        // it, in the worst case too (`robust`) or, with no such push left after the last
        // resort below, as perceived.
        let kept_in_reach = |robust: bool| {
            let c = pools
                .outs
                .iter()
                .chain(&pools.repositions)
                .copied()
                .find(|c| {
                    !made_before(&c.push) && self.kept_in_place(runs, scene, &c.push, robust)
                })?;
            let judged = if robust {
                "no push predicted to help"
            } else {
                "no push predicted to help nor kept safe in the worst case: as perceived"
            };
            Some(PlannedPush {
                push: c.push,
                target_m: c.target.to_array(),
                reason: format!("{}; {judged}", c.reason),
            })
        };
        if let Some(planned) = kept_in_reach(true) {
            return Some(planned);
        }
        // Else, as the naive rule does, a brick near a border straight out over it: the
        // bricks in order of their distance to a border (each of the four), the first push
        // that keeps clear of the object of interest, the arm carries out whole and the
        // proxy sees keep the object of interest in place and no brick out of reach; this
        // peels a cluster from its far side, where no candidate opens it.
        let mut straight_out: Vec<(f32, Vec2, Vec2)> = estimates
            .iter()
            .flat_map(|e| border_options(perception, e.at).map(|(d, dir)| (d, e.at, dir)))
            .collect();
        straight_out.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut simulated = 0;
        for &(_, target, dir) in &straight_out {
            if simulated == self.tuning.simulated_last_resort {
                break;
            }
            let push = push_out(&self.config, perception, target, dir);
            if made_before(&push)
                || !self
                    .checks()
                    .is_safe_by(&push, interest, self.tuning.interest_margin_m)
                || !runs.executable(robot, &push)
            {
                continue;
            }
            simulated += 1;
            // Kept in place as perceived and in the worst case (the estimates shifted and
            // turned), as the candidates are, and at the finer step.
            let keeps = runs
                .simulate(scene, &push)
                .and_then(|(nominal, _)| self.worst_case(runs, scene, &push, nominal, None))
                .is_some_and(|worst| self.keeps_bricks_in_reach(&worst))
                && runs.confirms(scene, &push);
            if keeps {
                return Some(PlannedPush {
                    push,
                    target_m: target.to_array(),
                    reason:
                        "no push predicted to help: a brick near a border straight out over it, \
                             the proxy seeing the object of interest kept"
                            .into(),
                });
            }
        }
        if let Some(planned) = kept_in_reach(false) {
            return Some(planned);
        }
        // Else the nearest-edge brick straight out, if that is safe; never a sweep past the
        // object of interest.
        let (_, target, dir) = straight_out.first().copied()?;
        let push = push_out(&self.config, perception, target, dir);
        (self
            .checks()
            .is_safe_by(&push, interest, self.tuning.interest_margin_m)
            && !made_before(&push))
        .then(|| PlannedPush {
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
