//! Push planners. A planner sees only [`Perception`] (what the top camera showed, segmented,
//! the effective workspace, and the robot's own kinematic model): no type in this module can
//! reach the physics world, so a planner cannot read true poses by mistake.
//!
//! The paper's rule plans as the paper does, border to border, and the arm cuts what it
//! cannot reach; the naive and lookahead planners consider only pushes the arm can carry out
//! whole ([`executable`]).

pub mod lookahead;
mod naive;
mod paper;

pub use naive::NaivePlanner;
pub(crate) use paper::PaperPlanner;

use glam::Vec2;

use crate::physics::Push;
use crate::robot::motion::{PushMotion, PushRefusal, PushSettings};
use crate::robot::{Youbot, FINGER_SIZE_M, FINGER_Y_M};
use crate::vision::{Perception, Region};

/// Which planner.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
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
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            PlannerKind::Paper => "paper",
            PlannerKind::Naive => "naive",
            PlannerKind::Lookahead => "lookahead",
        }
    }

    /// A fresh planner of this kind (the lookahead's cost model and proxy follow the
    /// setup's robot time and physics).
    pub fn build(self, setup: &PlannerSetup<'_>) -> Box<dyn Planner> {
        match self {
            PlannerKind::Paper => Box::new(PaperPlanner::new(setup.config.clone())),
            PlannerKind::Naive => Box::new(NaivePlanner::new(setup.config.clone())),
            PlannerKind::Lookahead => Box::new(lookahead::LookaheadPlanner::with_setup(setup)),
        }
    }
}

impl AsRef<str> for PlannerKind {
    fn as_ref(&self) -> &str {
        self.as_str()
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
    pub(crate) y_band_m: f32,
    /// How far past a border the naive and lookahead planners carry a brick's centre,
    /// metres (it is out of the scene once its centre is past).
    pub past_border_m: f32,
    /// Pusher width across the push: the closed fingers, metres.
    pub(crate) pusher_width_m: f32,
    /// Pusher length along the push: a finger's width, metres.
    pub(crate) pusher_length_m: f32,
    /// Brick width, metres.
    pub(crate) brick_m: f32,
    /// Brick height (a stack level) without the studs, metres.
    pub(crate) brick_height_m: f32,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            push_speed_m_per_s: crate::physics::DEFAULT_PUSH_SPEED_M_PER_S,
            y_band_m: 0.05,
            past_border_m: 0.01,
            pusher_width_m: (2.0 * FINGER_Y_M + FINGER_SIZE_M[1]) as f32,
            pusher_length_m: FINGER_SIZE_M[0] as f32,
            brick_m: crate::scene::DEFAULT_BRICK_SIZE_M[0] as f32,
            brick_height_m: crate::scene::DEFAULT_BRICK_SIZE_M[2] as f32,
        }
    }
}

/// Whether the arm can carry out `push` whole: every point of its line within the reach
/// at its height, the gripper able to come down onto its start and go up from its end.
pub fn executable(robot: &Youbot, push: &Push) -> bool {
    executability(robot, push).0
}

/// Whether the arm can carry out `push` whole ([`executable`]), with the motion from home
/// (the default settings) that says so; no motion when the gripper does not reach both
/// ends of the line ([`Youbot::line_ends_reachable`]): the reach then cuts it (or refuses
/// it), and it is not planned.
pub(crate) fn executability(
    robot: &Youbot,
    push: &Push,
) -> (bool, Option<Result<PushMotion, PushRefusal>>) {
    let (a, b) = (push.start_in_world.as_dvec2(), push.end_in_world.as_dvec2());
    if !robot.line_ends_reachable(a.to_array(), b.to_array(), push.height_m as f64) {
        return (false, None);
    }
    let motion = robot.plan_push(
        robot.home_pose(),
        a,
        b,
        push.height_m as f64,
        push.speed_m_per_s as f64,
        &PushSettings::default(),
    );
    (motion.as_ref().is_ok_and(|m| !m.cut_by_reach), Some(motion))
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

/// A push planner. `plan` returns `None` when it sees the workspace clear of noise (or, with
/// noise in sight, when it has no push it will risk: the episode then stops, given up).
///
/// Anyone's planner implements this and runs through [`PlannerSpec::custom`] with the same
/// episodes, metrics and reports as the built-in three (`examples/custom_planner.rs`). A
/// planner is made fresh for each episode, so it may keep what it saw in earlier steps.
pub trait Planner: Send {
    /// The next push, or `None` when perception shows no noise or the planner gives up.
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush>;

    /// Why the last [`Planner::plan`] made no push although noise was in sight (which
    /// bricks remain and why each cannot be taken), for the episode's report; `None` when
    /// the planner does not say.
    fn gave_up_reason(&self) -> Option<String> {
        None
    }

    /// Where the planner's own simulations spent their time since it was made (the
    /// lookahead's proxy worlds), for `isolate bench profile`; `None` for a planner that
    /// simulates nothing.
    fn simulation_profile(&self) -> Option<SimulationProfile> {
        None
    }
}

/// Where a planner's own simulations spent their wall time (a figure, not a result).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SimulationProfile {
    /// Worlds built and settled.
    pub worlds: usize,
    /// Wall seconds settling them.
    pub world_settle_wall_s: f64,
    /// Steps settling them.
    pub world_settle_steps: u64,
    /// Pushes simulated in them.
    pub pushes: usize,
    /// The simulated pushes' physics by phase and the settling after each.
    pub push_physics: crate::physics::PhysicsProfile,
    /// Of those pushes, how many each robot part touched a brick in, in
    /// [`crate::robot::PARTS`] order.
    pub(crate) pushes_touched_by_part: [usize; crate::robot::PARTS.len()],
}

impl SimulationProfile {
    /// Adds another profile's figures to these.
    pub fn add(&mut self, other: &SimulationProfile) {
        self.worlds += other.worlds;
        self.world_settle_wall_s += other.world_settle_wall_s;
        self.world_settle_steps += other.world_settle_steps;
        self.pushes += other.pushes;
        self.push_physics.add(&other.push_physics);
        for (mine, theirs) in self
            .pushes_touched_by_part
            .iter_mut()
            .zip(other.pushes_touched_by_part)
        {
            *mine += theirs;
        }
    }

    /// All the wall seconds the simulations' physics took.
    pub fn wall_s(&self) -> f64 {
        self.world_settle_wall_s + self.push_physics.wall_s()
    }
}

/// What a planner is made with for an episode: the planners' parameters, and the
/// episode's robot time and physics ([`crate::episode::EpisodeConfig::planner_setup`]), so
/// that a planner that predicts (the lookahead) costs its pushes and simulates them as the
/// episode will.
#[derive(Clone, Copy, Debug)]
pub struct PlannerSetup<'a> {
    /// Push speed, pusher and brick sizes, the bands.
    pub config: &'a PlannerConfig,
    /// The robot time of a push (its motion plus the perception allowance).
    pub time: &'a crate::metrics::RobotTime,
    /// The physics of the world the pushes are carried out in.
    pub physics: &'a crate::physics::PhysicsConfig,
}

type MakePlanner = dyn Fn(&PlannerSetup<'_>) -> Box<dyn Planner> + Send + Sync;

/// A planner as a value: its name (in reports, files and JSON) and how to make a fresh one
/// for each episode. The built-in planners are [`PlannerKind`]s turned into specs
/// (`PlannerSpec::from(PlannerKind::Paper)`); anyone's own is [`PlannerSpec::custom`].
#[derive(Clone)]
pub struct PlannerSpec {
    name: String,
    make: std::sync::Arc<MakePlanner>,
}

impl PlannerSpec {
    /// A planner of one's own, named `name`, made by `make` for each episode (it gets the
    /// episode's [`PlannerConfig`]: push speed, pusher and brick sizes).
    pub fn custom<P, F>(name: impl Into<String>, make: F) -> PlannerSpec
    where
        P: Planner + 'static,
        F: Fn(&PlannerConfig) -> P + Send + Sync + 'static,
    {
        PlannerSpec {
            name: name.into(),
            make: std::sync::Arc::new(move |setup: &PlannerSetup<'_>| Box::new(make(setup.config))),
        }
    }

    /// A planner whose maker already boxes it (for planners chosen at run time).
    pub fn boxed<F>(name: impl Into<String>, make: F) -> PlannerSpec
    where
        F: Fn(&PlannerConfig) -> Box<dyn Planner> + Send + Sync + 'static,
    {
        PlannerSpec {
            name: name.into(),
            make: std::sync::Arc::new(move |setup: &PlannerSetup<'_>| make(setup.config)),
        }
    }

    /// The name in reports and files.
    pub(crate) fn name(&self) -> &str {
        &self.name
    }

    /// `planners` with a name each of their own: a name given twice (two planners called
    /// `naive`, two lambdas, one's own planner named `lookahead` beside the built-in) is
    /// given a number from its second time on (`naive-2`), so that a run's summary keeps
    /// them apart instead of merging their episodes into one row.
    pub(crate) fn with_unique_names(planners: &[PlannerSpec]) -> Vec<PlannerSpec> {
        let mut taken: std::collections::BTreeSet<String> =
            planners.iter().map(|p| p.name.clone()).collect();
        let mut seen = std::collections::BTreeSet::new();
        planners
            .iter()
            .map(|p| {
                let mut spec = p.clone();
                if !seen.insert(p.name.clone()) {
                    let name = (2..)
                        .map(|n| format!("{}-{n}", p.name))
                        .find(|n| !taken.contains(n))
                        .unwrap_or_default();
                    taken.insert(name.clone());
                    spec.name = name;
                }
                spec
            })
            .collect()
    }

    /// A fresh planner for one episode.
    pub fn build(&self, setup: &PlannerSetup<'_>) -> Box<dyn Planner> {
        (self.make)(setup)
    }
}

impl From<PlannerKind> for PlannerSpec {
    fn from(kind: PlannerKind) -> PlannerSpec {
        PlannerSpec {
            name: kind.as_str().to_string(),
            make: std::sync::Arc::new(move |setup: &PlannerSetup<'_>| kind.build(setup)),
        }
    }
}

impl std::fmt::Debug for PlannerSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlannerSpec")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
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

/// How far `p` is from each border of the effective workspace, and the way out over it.
pub(crate) fn border_options(perception: &Perception, p: Vec2) -> [(f32, Vec2); 4] {
    let ws = perception.workspace;
    [
        (p.x - ws.x_m[0] as f32, Vec2::NEG_X),
        (ws.x_m[1] as f32 - p.x, Vec2::X),
        (p.y - ws.y_m[0] as f32, Vec2::NEG_Y),
        (ws.y_m[1] as f32 - p.y, Vec2::Y),
    ]
}

/// How far behind a brick's centre a push starts: half its diagonal, half the pusher and
/// 6 mm of air.
pub fn behind_m(config: &PlannerConfig) -> f32 {
    0.5 * config.brick_m * std::f32::consts::SQRT_2 + 0.5 * config.pusher_length_m + 0.006
}

/// How far along `dir` from `target` the effective workspace's border is (0 outside it).
pub(crate) fn to_border_m(perception: &Perception, target: Vec2, dir: Vec2) -> f32 {
    to_border_of(&perception.workspace, target, dir)
}

/// How far along `dir` from `p` the border of `rect` is (0 outside it).
pub(crate) fn to_border_of(rect: &crate::scene::Rect, p: Vec2, dir: Vec2) -> f32 {
    let mut t_exit = f32::INFINITY;
    for (lo, hi, v, d) in [
        (rect.x_m[0] as f32, rect.x_m[1] as f32, p.x, dir.x),
        (rect.y_m[0] as f32, rect.y_m[1] as f32, p.y, dir.y),
    ] {
        if d > 1e-6 {
            t_exit = t_exit.min((hi - v) / d);
        } else if d < -1e-6 {
            t_exit = t_exit.min((lo - v) / d);
        }
    }
    if t_exit.is_finite() {
        t_exit.max(0.0)
    } else {
        0.0
    }
}

/// A push that starts just behind `target` (seen from `dir`) and carries it along `dir`
/// until its centre is [`PlannerConfig::past_border_m`] past the border.
pub fn push_out(config: &PlannerConfig, perception: &Perception, target: Vec2, dir: Vec2) -> Push {
    let start = target - dir * behind_m(config);
    // The brick's centre runs half the pusher and half a brick ahead of the pusher's.
    let ahead = 0.5 * config.pusher_length_m + 0.5 * config.brick_m;
    let travel = to_border_m(perception, target, dir) + config.past_border_m - ahead;
    // The end at least 1 cm past the start: for a brick already near its border the
    // gripper stops short of the brick's centre, its front face carrying it over.
    let end = target + dir * travel.max(0.01 - behind_m(config));
    Push::new(start, end).with_speed(config.push_speed_m_per_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Rect, Scene};
    use crate::vision::{BrickEstimate, Label};

    #[test]
    fn planners_given_one_name_twice_get_names_of_their_own() {
        let specs: Vec<PlannerSpec> = [
            PlannerKind::Naive,
            PlannerKind::Naive,
            PlannerKind::Lookahead,
            PlannerKind::Naive,
        ]
        .into_iter()
        .map(PlannerSpec::from)
        .chain([PlannerSpec::boxed("naive-2", |c| {
            Box::new(PaperPlanner::new(c.clone()))
        })])
        .collect();
        let names: Vec<String> = PlannerSpec::with_unique_names(&specs)
            .iter()
            .map(|p| p.name().to_string())
            .collect();
        assert_eq!(
            names,
            ["naive", "naive-3", "lookahead", "naive-4", "naive-2"]
        );
    }

    pub(crate) fn paper_workspace() -> Rect {
        Scene::new("t", Vec::new()).effective_workspace().unwrap()
    }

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
                yaw_deg: 0.0,
                size_m: [0.032, 0.032],
            }],
            pixels: vec![],
            outline_m: square_outline(x, y),
        }
    }

    /// A 2x2 brick's footprint at (x, y), axis-aligned, counter-clockwise.
    pub(crate) fn square_outline(x: f32, y: f32) -> Vec<[f32; 2]> {
        let h = 0.016;
        vec![
            [x - h, y - h],
            [x + h, y - h],
            [x + h, y + h],
            [x - h, y + h],
        ]
    }

    pub(crate) fn perception(interest: (f32, f32), noise: &[(f32, f32)]) -> Perception {
        Perception {
            interest: Some(region(Label::Interest, interest.0, interest.1, 1)),
            noise: noise
                .iter()
                .map(|&(x, y)| region(Label::Noise, x, y, 1))
                .collect(),
            workspace: paper_workspace(),
            table: paper_workspace(),
            robot: Youbot::new(crate::robot::Placement::PAPER),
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
        // Border to border of the effective workspace.
        let ws = paper_workspace();
        assert_eq!(plan.push.start_in_world.y, ws.y_m[0] as f32);
        assert_eq!(plan.push.end_in_world.y, ws.y_m[1] as f32);
    }

    /// Fig. 1 (b): the cluster's centroid is far from the centre in y: an x push.
    #[test]
    fn fig1b_cluster_far_in_y_pushes_along_x() {
        let p = perception((0.0, 0.0), &[(0.02, 0.07)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(axis(&plan), 'x');
        assert_eq!(plan.push.start_in_world.y, 0.07);
        let ws = paper_workspace();
        assert_eq!(plan.push.start_in_world.x, ws.x_m[0] as f32);
        assert_eq!(plan.push.end_in_world.x, ws.x_m[1] as f32);
    }

    /// Fig. 1 (c): the outermost object is the target, and it is off the interest's row.
    #[test]
    fn fig1c_outermost_object_is_targeted_with_an_x_push() {
        let p = perception((0.0, 0.0), &[(0.03, 0.04), (-0.15, -0.07), (0.06, 0.0)]);
        let plan = PaperPlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [-0.15, -0.07]);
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
        let p = perception((0.0, 0.0), &[(0.05, 0.0), (0.0, -0.05)]);
        let plan = NaivePlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [0.0, -0.05]);
        let d = plan.push.end_in_world - plan.push.start_in_world;
        assert!(d.y < 0.0 && d.x.abs() < 1e-6, "out over the -y border");
        assert!(
            plan.push.start_in_world.y > -0.05,
            "starts behind the brick"
        );
        // The pusher's centre ends 16 mm short of the border: the brick's centre, half a
        // finger and half a brick ahead of it, 10 mm past.
        let ws = paper_workspace();
        assert!(
            (plan.push.end_in_world.y - (ws.y_m[0] as f32 + 0.016)).abs() < 1e-5,
            "{plan:?} {ws:?}"
        );
        assert!(executable(&p.robot, &plan.push));
    }

    #[test]
    fn naive_skips_a_brick_the_arm_cannot_push_out_whole() {
        // Off to the side in the far half: within reach, but no straight push out over any
        // border stays within it, so the naive planner takes the other brick, though it is
        // farther from its border.
        let p = perception((-0.1, 0.0), &[(0.16, 0.03), (0.0, -0.02)]);
        assert!(p.robot.reachable([0.16, 0.03], 0.002));
        let plan = NaivePlanner::new(PlannerConfig::default())
            .plan(&p)
            .unwrap();
        assert_eq!(plan.target_m, [0.0, -0.02], "{plan:?}");
        assert!(executable(&p.robot, &plan.push), "{plan:?}");
    }
}
