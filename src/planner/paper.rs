//! The paper's rule (its section 3, Fig. 1-3): the outermost noise region is the target,
//! swept border to border along y or x by where it lies against the object of interest.

use glam::Vec2;

use super::{centroid, interest_location, PlannedPush, Planner, PlannerConfig};
use crate::physics::Push;
use crate::vision::Perception;

/// The paper's rule.
pub(crate) struct PaperPlanner {
    config: PlannerConfig,
    last_interest: Option<Vec2>,
}

impl PaperPlanner {
    /// A paper planner.
    pub(crate) fn new(config: PlannerConfig) -> Self {
        Self {
            config,
            last_interest: None,
        }
    }
}

/// The push the paper's rule makes for a region at `target` given the interest at `interest`.
///
/// "Y Coordinate of the Detected Noise object centroid is within -+ 0.05 units from the
/// centroid of the object of interest: ... manipulator positions itself parallel to the
/// noise object centroid along the y axis with the initial coordinate at y_border-min and
/// final coordinate at y_border-max"; otherwise the same along x. We read "parallel to the
/// noise object centroid" as: the sweep line passes through the centroid (x = x_region for
/// a y push). It runs from border to border of the effective workspace, as the paper says;
/// the arm cuts it to its reachable part.
pub(crate) fn paper_rule(
    config: &PlannerConfig,
    perception: &Perception,
    target: Vec2,
    interest: Vec2,
) -> PlannedPush {
    let ws = perception.workspace;
    let (start, end, reason) = if (target.y - interest.y).abs() <= config.y_band_m {
        (
            Vec2::new(target.x, ws.y_m[0] as f32),
            Vec2::new(target.x, ws.y_m[1] as f32),
            "outermost region level with the object of interest: sweep along y".to_string(),
        )
    } else {
        (
            Vec2::new(ws.x_m[0] as f32, target.y),
            Vec2::new(ws.x_m[1] as f32, target.y),
            "outermost region off the object of interest's row: sweep along x".to_string(),
        )
    };
    PlannedPush {
        push: Push::new(start, end).with_speed(config.push_speed_m_per_s),
        target_m: target.to_array(),
        reason,
    }
}

impl Planner for PaperPlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        let interest = interest_location(perception, &mut self.last_interest);
        // "outermost object is designated as a target" (Fig. 1 c): farthest from the object
        // of interest; ties (equal distance) go to the larger region, then the first found.
        let target = perception.noise.iter().max_by(|a, b| {
            centroid(a)
                .distance(interest)
                .total_cmp(&centroid(b).distance(interest))
                .then(a.area_px.cmp(&b.area_px))
        })?;
        Some(paper_rule(
            &self.config,
            perception,
            centroid(target),
            interest,
        ))
    }
}
