//! Push planners. A planner sees only [`Perception`] (what the top camera showed, segmented)
//! and the workspace it holds: no type in this module can reach the physics world, so a
//! planner cannot read true poses by mistake.

pub mod lookahead;

use glam::Vec2;

use crate::physics::Push;
use crate::vision::{Perception, Region};

/// Which planner.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// The paper's rule (its section 3, Fig. 1-3).
    Paper,
    /// One object at a time, straight over the nearest border.
    Naive,
    /// Ours: candidate pushes scored by simulation in a proxy world built from perception.
    Lookahead,
}

impl PlannerKind {
    /// All planners, in report order.
    pub const ALL: [PlannerKind; 3] = [
        PlannerKind::Paper,
        PlannerKind::Naive,
        PlannerKind::Lookahead,
    ];

    /// Name on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            PlannerKind::Paper => "paper",
            PlannerKind::Naive => "naive",
            PlannerKind::Lookahead => "lookahead",
        }
    }

    /// A fresh planner of this kind.
    pub fn build(self, config: &PlannerConfig) -> Box<dyn Planner> {
        match self {
            PlannerKind::Paper => Box::new(PaperPlanner::new(config.clone())),
            PlannerKind::Naive => Box::new(NaivePlanner::new(config.clone())),
            PlannerKind::Lookahead => Box::new(lookahead::LookaheadPlanner::new(config.clone())),
        }
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Parameters shared by the planners.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlannerConfig {
    /// Sweep speed of every push, metres per second.
    pub push_speed_m_per_s: f32,
    /// The paper's alignment band: a region whose centroid y is within this of the object
    /// of interest's y is pushed along y ("within -+ 0.05 units"), metres.
    pub y_band_m: f32,
    /// How far past the border a push ends, so that what it pushes falls off, metres.
    pub overshoot_m: f32,
    /// Pusher width (across the push) and length (along it), metres.
    pub pusher_width_m: f32,
    /// Pusher length along the push, metres.
    pub pusher_length_m: f32,
    /// Brick width, metres.
    pub brick_m: f32,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            push_speed_m_per_s: crate::physics::DEFAULT_PUSH_SPEED_M_PER_S,
            y_band_m: 0.05,
            overshoot_m: 0.045,
            pusher_width_m: 0.05,
            pusher_length_m: 0.02,
            brick_m: 0.032,
        }
    }
}

/// A push with what it was planned for.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlannedPush {
    /// The push.
    pub push: Push,
    /// The point the push was sent for (a region or brick estimate), world frame, metres.
    pub target_m: [f32; 2],
    /// Why, in a few words.
    pub reason: String,
}

/// A push planner. `plan` returns `None` when it sees the workspace clear of noise.
pub trait Planner: Send {
    /// Which planner this is.
    fn kind(&self) -> PlannerKind;
    /// The next push, or `None` when perception shows no noise.
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush>;
}

/// Where the planner believes the object of interest is: seen now, else last seen, else
/// the workspace centre (paper-10 starts with it hidden under a stack).
fn interest_location(perception: &Perception, last_seen: &mut Option<Vec2>) -> Vec2 {
    if let Some(i) = &perception.interest {
        *last_seen = Some(Vec2::from(i.centroid_m));
    }
    last_seen.unwrap_or_else(|| {
        let [cx, cy] = perception.workspace.centre_m();
        Vec2::new(cx as f32, cy as f32)
    })
}

fn centroid(r: &Region) -> Vec2 {
    Vec2::from(r.centroid_m)
}

/// The paper's rule.
pub struct PaperPlanner {
    config: PlannerConfig,
    last_interest: Option<Vec2>,
}

impl PaperPlanner {
    /// A paper planner.
    pub fn new(config: PlannerConfig) -> Self {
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
/// a y push). The pusher starts just outside the border minimum (its front face on the
/// border) and ends `overshoot_m` past the maximum, so that what it pushes falls off: the
/// paper's figures show the pushed bricks leaving the table.
pub fn paper_rule(
    config: &PlannerConfig,
    perception: &Perception,
    target: Vec2,
    interest: Vec2,
) -> PlannedPush {
    let ws = perception.workspace;
    let back = 0.5 * config.pusher_length_m;
    let (start, end, reason) = if (target.y - interest.y).abs() <= config.y_band_m {
        (
            Vec2::new(target.x, ws.y_m[0] as f32 - back),
            Vec2::new(target.x, ws.y_m[1] as f32 + config.overshoot_m),
            "outermost region level with the object of interest: sweep along y".to_string(),
        )
    } else {
        (
            Vec2::new(ws.x_m[0] as f32 - back, target.y),
            Vec2::new(ws.x_m[1] as f32 + config.overshoot_m, target.y),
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
    fn kind(&self) -> PlannerKind {
        PlannerKind::Paper
    }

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

/// Distance from `p` to the nearest border and the outward unit direction to it.
pub fn nearest_border(perception: &Perception, p: Vec2) -> (f32, Vec2) {
    let ws = perception.workspace;
    let options = [
        (p.x - ws.x_m[0] as f32, Vec2::NEG_X),
        (ws.x_m[1] as f32 - p.x, Vec2::X),
        (p.y - ws.y_m[0] as f32, Vec2::NEG_Y),
        (ws.y_m[1] as f32 - p.y, Vec2::Y),
    ];
    options
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, Vec2::X))
}

/// A push that starts just behind `target` (seen from `dir`) and carries it past the
/// border in direction `dir`.
pub fn push_out(config: &PlannerConfig, perception: &Perception, target: Vec2, dir: Vec2) -> Push {
    let ws = perception.workspace;
    let behind =
        0.5 * config.brick_m * std::f32::consts::SQRT_2 + 0.5 * config.pusher_length_m + 0.006;
    let start = target - dir * behind;
    // Travel until the target's centre is past the border by overshoot.
    let to_border = if dir.x > 0.5 {
        ws.x_m[1] as f32 - target.x
    } else if dir.x < -0.5 {
        target.x - ws.x_m[0] as f32
    } else if dir.y > 0.5 {
        ws.y_m[1] as f32 - target.y
    } else {
        target.y - ws.y_m[0] as f32
    };
    // The pusher's centre ends `overshoot_m` past the border: what it carries falls off.
    let end = target + dir * (to_border.max(0.0) + config.overshoot_m);
    Push::new(start, end).with_speed(config.push_speed_m_per_s)
}

impl Planner for NaivePlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::Naive
    }

    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        // The single noise brick nearest an edge (per-brick estimates, so one object at a time).
        let (target, (_, dir)) = perception
            .noise
            .iter()
            .flat_map(|r| r.bricks.iter().map(|b| Vec2::from(b.centroid_m)))
            .map(|c| (c, nearest_border(perception, c)))
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))?;
        Some(PlannedPush {
            push: push_out(&self.config, perception, target, dir),
            target_m: target.to_array(),
            reason: "noise brick nearest an edge, straight out over it".to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Workspace;
    use crate::vision::{BrickEstimate, Label};

    pub(crate) fn region(label: Label, x: f32, y: f32, bricks: usize) -> Region {
        Region {
            label,
            area_px: 150 * bricks,
            centroid_px: [0.0, 0.0],
            bbox_px: [0, 0, 0, 0],
            centroid_m: [x, y],
            extent_m: [0.032, 0.032],
            bricks_estimate: bricks,
            touches_interest: false,
            top_height_m: 0.019,
            bricks: vec![BrickEstimate {
                centroid_px: [0.0, 0.0],
                centroid_m: [x, y],
                area_px: 150,
                top_height_m: 0.019,
                levels: 1,
            }],
            pixels: vec![],
        }
    }

    pub(crate) fn perception(interest: (f32, f32), noise: &[(f32, f32)]) -> Perception {
        Perception {
            interest: Some(region(Label::Interest, interest.0, interest.1, 1)),
            noise: noise
                .iter()
                .map(|&(x, y)| region(Label::Noise, x, y, 1))
                .collect(),
            workspace: Workspace::default(),
            brick_area_px: 150.0,
        }
    }

    fn axis(p: &PlannedPush) -> char {
        let d = p.push.end_in_world - p.push.start_in_world;
        if d.x.abs() > d.y.abs() {
            assert!(d.x > 0.0, "always from min to max");
            'x'
        } else {
            assert!(d.y > 0.0, "always from min to max");
            'y'
        }
    }

    /// Fig. 1 (a): the cluster's centroid is level with the object of interest: a y push.
    #[test]
    fn fig1a_cluster_level_with_interest_pushes_along_y() {
        let p = perception((0.0, 0.0), &[(0.09, 0.02), (0.04, -0.01)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(axis(&plan), 'y');
        assert_eq!(plan.target_m, [0.09, 0.02]);
        assert_eq!(plan.push.start_in_world.x, 0.09);
        assert!(plan.push.start_in_world.y < -0.15 && plan.push.end_in_world.y > 0.15);
    }

    /// Fig. 1 (b): the cluster's centroid is far from the centre in y: an x push.
    #[test]
    fn fig1b_cluster_far_in_y_pushes_along_x() {
        let p = perception((0.0, 0.0), &[(0.02, 0.1)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(axis(&plan), 'x');
        assert_eq!(plan.push.start_in_world.y, 0.1);
        assert!(plan.push.start_in_world.x < -0.15 && plan.push.end_in_world.x > 0.15);
    }

    /// Fig. 1 (c): the outermost object is the target, and it is off the interest's row.
    #[test]
    fn fig1c_outermost_object_is_targeted_with_an_x_push() {
        let p = perception((0.0, 0.0), &[(0.03, 0.04), (-0.05, -0.12), (0.06, 0.0)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [-0.05, -0.12]);
        assert_eq!(axis(&plan), 'x');
    }

    /// Fig. 1 (d): the outermost cluster is aligned with the interest: a y push.
    #[test]
    fn fig1d_outermost_cluster_aligned_pushes_along_y() {
        let p = perception((0.01, 0.02), &[(0.03, 0.08), (-0.13, 0.05)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [-0.13, 0.05]);
        assert_eq!(axis(&plan), 'y');
        assert_eq!(plan.push.start_in_world.x, -0.13);
    }

    #[test]
    fn the_band_edge_is_inclusive_and_a_clear_workspace_plans_nothing() {
        let p = perception((0.0, 0.0), &[(0.1, 0.05)]);
        assert_eq!(
            axis(
                &PaperPlanner::new(PlannerConfig::default())
                    .plan(&p)
                    .unwrap()
            ),
            'y'
        );
        let p = perception((0.0, 0.0), &[(0.1, 0.0501)]);
        assert_eq!(
            axis(
                &PaperPlanner::new(PlannerConfig::default())
                    .plan(&p)
                    .unwrap()
            ),
            'x'
        );
        assert!(PaperPlanner::new(PlannerConfig::default())
            .plan(&perception((0.0, 0.0), &[]))
            .is_none());
    }

    #[test]
    fn naive_pushes_the_brick_nearest_an_edge_straight_out() {
        let p = perception((0.0, 0.0), &[(0.05, 0.0), (0.0, -0.13)]);
        let plan = NaivePlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [0.0, -0.13]);
        let d = plan.push.end_in_world - plan.push.start_in_world;
        assert!(d.y < 0.0 && d.x.abs() < 1e-6, "out over the -y border");
        assert!(
            plan.push.start_in_world.y > -0.13,
            "starts behind the brick"
        );
        assert!(
            plan.push.end_in_world.y < -0.15 - 0.016,
            "carries it past the border"
        );
    }
}
