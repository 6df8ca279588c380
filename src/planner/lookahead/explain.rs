//! Why the lookahead gives up: the bricks still seen, and why none of them can be taken.

use super::candidates::{self, Candidate};
use super::geometry::{Estimate, InterestBelief};
use super::LookaheadPlanner;
use crate::scene::PUSH_HEIGHT_M;
use crate::vision::Perception;

impl LookaheadPlanner {
    /// Why no push: the bricks still seen, and why none of them can be taken.
    pub(super) fn explain_giving_up(
        &self,
        perception: &Perception,
        interest: &InterestBelief,
        estimates: &[Estimate],
        candidates: &[Candidate],
    ) -> String {
        let robot = &perception.robot;
        let checks = self.checks();
        let all =
            candidates::candidates(&self.config, &self.tuning, perception, interest, estimates);
        let mut parts = Vec::new();
        for e in estimates {
            let mine: Vec<&Candidate> = all.iter().filter(|c| c.target == e.at).collect();
            let why = if !robot.reachable(e.at.as_dvec2().to_array(), PUSH_HEIGHT_M) {
                "out of the gripper's reach".to_string()
            } else if mine
                .iter()
                .all(|c| !checks.is_safe_by(&c.push, interest, c.margin_m))
            {
                format!(
                    "every push through it passes within {:.0} mm of the object of interest",
                    1e3 * self.tuning.interest_margin_m
                )
            } else if !candidates.iter().any(|c| c.target == e.at) {
                "every safe push through it grazes a brick".to_string()
            } else {
                "no safe push through it that the arm carries out whole is predicted to lower the cost to go without moving the object of interest".to_string()
            };
            parts.push(format!(
                "brick at ({:.3}, {:.3}){}: {why}",
                e.at.x,
                e.at.y,
                if e.levels > 1 {
                    format!(" ({} high)", e.levels)
                } else {
                    String::new()
                }
            ));
        }
        format!(
            "{} noise bricks seen: {}",
            estimates.len(),
            parts.join("; ")
        )
    }
}
