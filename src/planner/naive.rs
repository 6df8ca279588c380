//! The naive baseline: one object at a time, the noise brick nearest a border pushed
//! straight out over it.

use glam::Vec2;

use super::{border_options, executable, push_out, PlannedPush, Planner, PlannerConfig};
use crate::vision::Perception;

/// One object at a time, like the sorting methods the paper compares against.
pub struct NaivePlanner {
    config: PlannerConfig,
}

impl NaivePlanner {
    /// A naive planner.
    pub fn new(config: PlannerConfig) -> Self {
        Self { config }
    }
}

impl Planner for NaivePlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        // One object at a time: the noise brick estimate nearest a border it can be pushed
        // straight over (per-brick estimates, borders by distance).
        let mut options: Vec<(f32, Vec2, Vec2)> = perception
            .noise
            .iter()
            .flat_map(|r| r.bricks.iter().map(|b| Vec2::from(b.centroid_m)))
            .flat_map(|p| border_options(perception, p).map(|(d, dir)| (d, p, dir)))
            .collect();
        options.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (target, dir, reason) = options
            .iter()
            .find(|(_, p, dir)| {
                executable(
                    &perception.robot,
                    &push_out(&self.config, perception, *p, *dir),
                )
            })
            .map(|&(_, p, dir)| (p, dir, "noise brick nearest a border, straight out over it"))
            .or_else(|| {
                // None the arm can carry out whole: the nearest, cut to the reach.
                options.first().map(|&(_, p, dir)| {
                    (
                        p,
                        dir,
                        "noise brick nearest a border, straight out (beyond the reach)",
                    )
                })
            })?;
        Some(PlannedPush {
            push: push_out(&self.config, perception, target, dir),
            target_m: target.to_array(),
            reason: reason.to_string(),
        })
    }
}
