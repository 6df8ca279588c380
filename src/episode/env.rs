//! The environment under the episode loop: `reset` a scene, `step` a push, observe.
//!
//! [`Env`] owns one world at a time and plays the experimenter's part (the lost object
//! taken out by hand, as the paper does); whoever drives it (the episode loop with a
//! [`crate::planner::Planner`], the Python package with a policy) sees only the
//! [`Observation`]: the views, the perception of the top view and the robot's joints. The
//! physics is read for the reward, the metrics and the end of the episode, never handed out.
//!
//! Between pushes the arm is at home, out of the top camera's view, when the top image is
//! taken (the paper's "move manipulators to default position", then "obtain picture input").

use std::ops::{Deref, DerefMut};
use std::time::Instant;

use crate::gpu::GpuContext;
use crate::metrics::{episode_metrics, EpisodeMetrics, ManipulationEvents, RobotTime};
use crate::physics::{PhysicsConfig, World};
use crate::planner::{PlannedPush, PlannerConfig};
use crate::render::{View, ViewSet};
use crate::scene::snapshot::{RobotState, Snapshot};
use crate::scene::{Rect, Role, Scene};
use crate::vision::{Perceiver, Perception};

use super::{EpisodeError, LostPolicy, Manipulation};

/// What the reward counts, per push. The reward of a step is
/// `noise_removed * per_noise_removed + interest_moved * interest_moved
/// + interest_lost * interest_lost + robot_time_s * per_robot_second`, with the flags 0 or
///   1: the defaults reward each noise brick pushed out of the effective workspace (+1),
///   penalise touching the object of interest (-0.5) and pushing it off the table (-5), and
///   charge a small cost per robot second (-0.01).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RewardWeights {
    /// Per noise brick that left the effective workspace in this push.
    pub per_noise_removed: f64,
    /// When the push touched the object of interest (moved it, however little).
    pub interest_moved: f64,
    /// When the object of interest left the effective workspace.
    pub interest_lost: f64,
    /// Per robot second the push took (motion plus the perception allowance).
    pub per_robot_second: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            per_noise_removed: 1.0,
            interest_moved: -0.5,
            interest_lost: -5.0,
            per_robot_second: -0.01,
        }
    }
}

/// Parameters of an [`Env`].
#[derive(Clone, Debug)]
pub struct EnvConfig {
    /// The physics.
    pub physics: PhysicsConfig,
    /// After a lost object.
    pub lost_policy: LostPolicy,
    /// The push cap (truncation) is this times the noise bricks at the start.
    pub cap_per_noise: usize,
    /// Robot time: the perception allowance added to each push's motion.
    pub time: RobotTime,
    /// Render the four views (colour, IDs, depth) of every state into the observation; the
    /// perception is there either way (it renders the top view itself).
    pub observe_views: bool,
    /// Keep every push's physics trace in its [`Manipulation::trace`] (for recordings).
    pub record_trace: bool,
    /// The reward.
    pub reward: RewardWeights,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            physics: PhysicsConfig::default(),
            lost_policy: LostPolicy::Remove,
            cap_per_noise: super::DEFAULT_CAP_PER_NOISE,
            time: RobotTime::default(),
            observe_views: true,
            record_trace: false,
            reward: RewardWeights::default(),
        }
    }
}

/// What the driver of an [`Env`] sees of the current state, borrowed from the environment
/// until its next `reset` or `step`.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'e> {
    /// `top`, `eval-1`, `eval-2`, `eval-3` (colour RGBA8, IDs, depth in metres), or empty
    /// without [`EnvConfig::observe_views`].
    pub views: &'e [View],
    /// The top view segmented: the regions the planners see.
    pub perception: &'e Perception,
    /// The robot: its placement and the arm's joints (at home between pushes).
    pub robot: Option<&'e RobotState>,
}

/// What one step did.
#[derive(Clone, Debug)]
pub struct StepOutcome {
    /// The push as planned and as it happened, with the figures the metrics count.
    pub manipulation: Manipulation,
    /// The reward ([`RewardWeights`]).
    pub reward: f64,
    /// The episode is over: the workspace holds no noise and the object of interest is in
    /// it (isolated), or the object of interest has left it (lost).
    pub terminated: bool,
    /// The push cap is reached without the episode being over.
    pub truncated: bool,
    /// Noise bricks that left the effective workspace in this push.
    pub noise_removed: usize,
    /// Noise bricks still in the effective workspace.
    pub noise_in_scene: usize,
}

/// The push of a normalised action `[x0, y0, x1, y1]` (each in -1..1, clamped): start and
/// end on the table, -1 and 1 the effective workspace's borders. Its target (the point it
/// is sent for, which names the brick a lost push is charged to) is where a brick would
/// stand that the push starts just behind: [`crate::planner::behind_m`] along it from the
/// start (the start itself for a push of no length, which the arm carries out as a reach
/// towards its start that sweeps nothing). A number that is not finite is refused.
pub fn action_push(
    workspace: &Rect,
    action: [f32; 4],
    config: &PlannerConfig,
) -> Result<PlannedPush, EpisodeError> {
    if let Some(k) = action.iter().position(|a| !a.is_finite()) {
        return Err(EpisodeError::InvalidAction(format!(
            "action[{k}] is {}: every number of an action must be finite (-1 to 1)",
            action[k]
        )));
    }
    let [cx, cy] = workspace.centre_m();
    let [w, d] = workspace.size_m();
    let at = |ax: f32, ay: f32| {
        glam::Vec2::new(
            (cx + 0.5 * w * f64::from(ax.clamp(-1.0, 1.0))) as f32,
            (cy + 0.5 * d * f64::from(ay.clamp(-1.0, 1.0))) as f32,
        )
    };
    let start = at(action[0], action[1]);
    let end = at(action[2], action[3]);
    let dir = (end - start).normalize_or_zero();
    let target = start + dir * crate::planner::behind_m(config);
    Ok(PlannedPush {
        push: crate::physics::Push::new(start, end).with_speed(config.push_speed_m_per_s),
        target_m: target.to_array(),
        reason: "action".into(),
    })
}

/// One episode's state inside an [`Env`].
struct Episode {
    scene_name: String,
    world: World,
    warnings: Vec<String>,
    interest_index: Option<usize>,
    noise_objects: usize,
    cap: usize,
    manipulations: Vec<Manipulation>,
    removed_by_hand: usize,
    snapshot: Snapshot,
    perception: Perception,
    views: Vec<View>,
    started: Instant,
    /// Wall seconds spent observing (the perception and the observed views).
    observe_wall_s: f64,
}

/// The environment: a GPU context and a perceiver (borrowed or owned: `&GpuContext` and
/// `&mut Perceiver`, or `Arc<GpuContext>` and `Box<Perceiver>`), and the episode under way.
pub struct Env<C, P>
where
    C: Deref<Target = GpuContext>,
    P: DerefMut<Target = Perceiver>,
{
    ctx: C,
    perceiver: P,
    config: EnvConfig,
    episode: Option<Episode>,
}

/// Ground truth a step needs: whether the object of interest is still in the scene and how
/// much noise is.
fn is_over(snapshot: &Snapshot, interest_index: Option<usize>) -> bool {
    let interest_in = interest_index.is_some_and(|i| snapshot.brick(i).is_some());
    !interest_in || snapshot.count(Role::Noise) == 0
}

impl<C, P> Env<C, P>
where
    C: Deref<Target = GpuContext>,
    P: DerefMut<Target = Perceiver>,
{
    /// An environment with no episode yet: call [`Env::reset`].
    pub fn new(ctx: C, perceiver: P, config: EnvConfig) -> Self {
        Self {
            ctx,
            perceiver,
            config,
            episode: None,
        }
    }

    /// Its parameters.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The GPU context.
    pub fn ctx(&self) -> &GpuContext {
        &self.ctx
    }

    /// Starts an episode on `scene`: builds the world, settles it, observes.
    pub fn reset(&mut self, scene: &Scene) -> Result<Observation<'_>, EpisodeError> {
        let started = Instant::now();
        let (mut world, settle) = World::settled(scene, self.config.physics.clone());
        if self.config.record_trace {
            world.start_trace();
        }
        let warnings = settle.warnings(scene);
        let snapshot = world.snapshot();
        let noise_objects = snapshot.count(Role::Noise);
        let t0 = Instant::now();
        let (perception, views) = self.observe(&snapshot)?;
        let observe_wall_s = t0.elapsed().as_secs_f64();
        self.episode = Some(Episode {
            scene_name: scene.name.clone(),
            world,
            warnings,
            interest_index: scene.interest_index(),
            noise_objects,
            cap: self.config.cap_per_noise.saturating_mul(noise_objects),
            manipulations: Vec::new(),
            removed_by_hand: 0,
            snapshot,
            perception,
            views,
            started,
            observe_wall_s,
        });
        self.observation()
    }

    /// The perception and (with [`EnvConfig::observe_views`]) the four views of a state:
    /// one top render either way (the perception segments the four-view set's top view
    /// when there is one).
    fn observe(&mut self, snapshot: &Snapshot) -> Result<(Perception, Vec<View>), EpisodeError> {
        if !self.config.observe_views {
            let (perception, _) = self.perceiver.perceive(&self.ctx, snapshot)?;
            return Ok((perception, Vec::new()));
        }
        let views = self
            .perceiver
            .renderer_mut()
            .render(&self.ctx, snapshot)?
            .views;
        let (perception, _) = match views.first() {
            Some(top) => self.perceiver.perceive_view(top, snapshot)?,
            None => self.perceiver.perceive(&self.ctx, snapshot)?,
        };
        Ok((perception, views))
    }

    fn episode(&self) -> Result<&Episode, EpisodeError> {
        self.episode.as_ref().ok_or(EpisodeError::NotStarted)
    }

    /// The observation of the current state.
    pub fn observation(&self) -> Result<Observation<'_>, EpisodeError> {
        let e = self.episode()?;
        Ok(Observation {
            views: &e.views,
            perception: &e.perception,
            robot: e.snapshot.robot.as_ref(),
        })
    }

    /// Carries out `plan` (its push, and its target: the point it was sent for, which names
    /// the brick a lost push is charged to), then observes. Stepping on after the episode is
    /// over is allowed (the episode loop lets its planner decide when to stop).
    pub fn step(
        &mut self,
        plan: PlannedPush,
    ) -> Result<(Observation<'_>, StepOutcome), EpisodeError> {
        let (time, lost_policy, w) = (
            self.config.time,
            self.config.lost_policy,
            self.config.reward,
        );
        let e = self.episode.as_mut().ok_or(EpisodeError::NotStarted)?;
        // The brick the push was planned for, as the experimenter sees it: the noise brick
        // nearest its target, and whether the gripper could reach it.
        let target = glam::Vec2::from(plan.target_m);
        let target_brick = e
            .snapshot
            .bricks
            .iter()
            .filter(|b| b.role == Role::Noise)
            .min_by(|a, b| {
                a.p_in_world
                    .truncate()
                    .distance(target)
                    .total_cmp(&b.p_in_world.truncate().distance(target))
            })
            .map(|b| (b.index, b.p_in_world));
        let target_out_of_reach = target_brick.is_some_and(|(_, p)| {
            !e.world
                .robot()
                .reachable([p.x as f64, p.y as f64], plan.push.height_m as f64)
        });
        let noise_seen = e.perception.noise.len();
        let outcome = e.world.execute(&plan.push)?;
        let interest_index = e.interest_index;
        let touched_interest = interest_index.is_some_and(|i| outcome.touched.contains(&i));
        let touched_noise = outcome.touched.len() - usize::from(touched_interest);
        let interest_left = outcome.left.iter().any(|l| l.role == Role::Interest);
        let noise_removed = outcome
            .left
            .iter()
            .filter(|l| l.role == Role::Noise)
            .count();
        let events = ManipulationEvents {
            touched_noise,
            gripper_touched_noise: outcome.gripper_touched(Role::Noise),
            touched_interest,
            noise_left: noise_removed,
            interest_left,
            target_out_of_reach,
            target_touched: target_brick.is_some_and(|(i, _)| {
                outcome
                    .contacts
                    .iter()
                    .any(|c| c.brick == i && c.part.is_gripper())
            }),
            target_left: target_brick
                .is_some_and(|(i, _)| outcome.left.iter().any(|l| l.brick == i)),
            attempted: outcome.motion.is_some(),
            robot_time_s: time.push_s(&outcome),
        };
        let mut hand = None;
        if events.is_lost() && lost_policy == LostPolicy::Remove {
            // "the object is removed from the scene manually".
            if let Some((i, _)) = target_brick {
                if e.world.remove_brick(i)? {
                    e.world.settle();
                    e.removed_by_hand += 1;
                    hand = Some(i);
                }
            }
        }
        let reward = noise_removed as f64 * w.per_noise_removed
            + f64::from(u8::from(touched_interest)) * w.interest_moved
            + f64::from(u8::from(interest_left)) * w.interest_lost
            + f64::from(events.robot_time_s) * w.per_robot_second;
        let kind = events.kind();
        let trace = self
            .config
            .record_trace
            .then(|| std::sync::Arc::new(e.world.take_trace()));
        e.manipulations.push(Manipulation {
            order: e.manipulations.len() + 1,
            planned: plan,
            outcome,
            events,
            kind,
            removed_by_hand: hand,
            noise_regions_seen: noise_seen,
            trace,
        });
        let snapshot = e.world.snapshot();
        let terminated = is_over(&snapshot, interest_index);
        let truncated = !terminated && e.manipulations.len() >= e.cap;
        let noise_in_scene = snapshot.count(Role::Noise);
        let manipulation = e.manipulations.last().cloned();
        let t0 = Instant::now();
        let (perception, views) = self.observe(&snapshot)?;
        let e = self.episode.as_mut().ok_or(EpisodeError::NotStarted)?;
        e.observe_wall_s += t0.elapsed().as_secs_f64();
        e.snapshot = snapshot;
        e.perception = perception;
        e.views = views;
        let outcome = StepOutcome {
            manipulation: manipulation.ok_or(EpisodeError::NotStarted)?,
            reward,
            terminated,
            truncated,
            noise_removed,
            noise_in_scene,
        };
        Ok((self.observation()?, outcome))
    }

    /// Whether the episode is over by ground truth, and how: isolated, or the object of
    /// interest lost (what `terminated` says after a step); `None` while it goes on.
    pub(crate) fn is_over(&self) -> Result<Option<super::StopReason>, EpisodeError> {
        let e = self.episode()?;
        let interest_in = e
            .interest_index
            .is_some_and(|i| e.snapshot.brick(i).is_some());
        Ok(if !interest_in {
            Some(super::StopReason::InterestLost)
        } else if e.snapshot.count(Role::Noise) == 0 {
            Some(super::StopReason::Isolated)
        } else {
            None
        })
    }

    /// The pushes so far.
    pub fn manipulations(&self) -> &[Manipulation] {
        self.episode.as_ref().map_or(&[], |e| &e.manipulations)
    }

    /// Whether the push cap is reached.
    pub(crate) fn at_cap(&self) -> bool {
        self.episode
            .as_ref()
            .is_some_and(|e| e.manipulations.len() >= e.cap)
    }

    /// The push cap of this episode.
    pub fn cap(&self) -> usize {
        self.episode.as_ref().map_or(0, |e| e.cap)
    }

    /// The paper's metrics of the episode so far (the wall time since `reset`).
    pub fn metrics(&self) -> Result<EpisodeMetrics, EpisodeError> {
        let e = self.episode()?;
        let events: Vec<ManipulationEvents> =
            e.manipulations.iter().map(|m| m.events.clone()).collect();
        let interest_on_table = e
            .interest_index
            .is_some_and(|i| e.snapshot.brick(i).is_some());
        Ok(episode_metrics(
            &events,
            e.noise_objects,
            e.snapshot.count(Role::Noise),
            e.removed_by_hand,
            interest_on_table,
            e.started.elapsed().as_secs_f64(),
        ))
    }

    /// The four views of the current state (rendered now, whatever
    /// [`EnvConfig::observe_views`] says).
    pub(crate) fn render_views(&mut self) -> Result<ViewSet, EpisodeError> {
        let e = self.episode.as_ref().ok_or(EpisodeError::NotStarted)?;
        Ok(self
            .perceiver
            .renderer_mut()
            .render(&self.ctx, &e.snapshot)?)
    }

    /// The image quality of the object of interest in `views` of the current state.
    pub(crate) fn quality(
        &mut self,
        views: &ViewSet,
    ) -> Result<crate::quality::Quality, EpisodeError> {
        let e = self.episode.as_ref().ok_or(EpisodeError::NotStarted)?;
        Ok(crate::quality::score(
            &self.ctx,
            self.perceiver.renderer_mut(),
            &e.snapshot,
            views,
            e.interest_index.unwrap_or(usize::MAX),
        )?)
    }

    /// Ground truth of the current state, for scoring and datasets: never a planner's input.
    pub fn snapshot(&self) -> Result<&Snapshot, EpisodeError> {
        Ok(&self.episode()?.snapshot)
    }

    /// Where the episode's wall time went so far: the physics by phase, and observing (the
    /// perception of every state and the views observed).
    pub(crate) fn profile(&self) -> Result<(crate::physics::PhysicsProfile, f64), EpisodeError> {
        let e = self.episode()?;
        Ok((e.world.profile(), e.observe_wall_s))
    }

    /// The effective workspace of the episode.
    pub fn workspace(&self) -> Result<Rect, EpisodeError> {
        Ok(self.episode()?.world.workspace())
    }

    /// Simulated seconds of the episode.
    pub(crate) fn sim_time_s(&self) -> Result<f64, EpisodeError> {
        Ok(self.episode()?.world.time_s())
    }

    /// What is suspicious about the scene, found while settling it.
    pub(crate) fn warnings(&self) -> &[String] {
        self.episode.as_ref().map_or(&[], |e| &e.warnings)
    }

    /// The name of the scene under way.
    pub fn scene_name(&self) -> Option<&str> {
        self.episode.as_ref().map(|e| e.scene_name.as_str())
    }

    /// Moves the current observation's views out (to hand them on without a copy); the
    /// observation shows none until the next `reset` or `step`.
    pub fn take_views(&mut self) -> Vec<View> {
        self.episode
            .as_mut()
            .map(|e| std::mem::take(&mut e.views))
            .unwrap_or_default()
    }

    /// Ends the episode, handing back its pushes.
    pub(crate) fn take_manipulations(&mut self) -> Vec<Manipulation> {
        self.episode
            .as_mut()
            .map(|e| std::mem::take(&mut e.manipulations))
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_map_onto_the_effective_workspace_and_bad_numbers_are_refused() {
        let ws = Rect {
            x_m: [-0.2, 0.2],
            y_m: [-0.1, 0.1],
        };
        let config = PlannerConfig::default();
        let p = action_push(&ws, [-1.0, -1.0, 1.0, 1.0], &config).unwrap();
        assert!((p.push.start_in_world - glam::Vec2::new(-0.2, -0.1)).length() < 1e-6);
        assert!((p.push.end_in_world - glam::Vec2::new(0.2, 0.1)).length() < 1e-6);
        // The target: one brick behind the start along the push.
        let along = (p.push.end_in_world - p.push.start_in_world).normalize();
        let t = glam::Vec2::from(p.target_m) - p.push.start_in_world;
        assert!((t.length() - crate::planner::behind_m(&config)).abs() < 1e-6);
        assert!(t.normalize().dot(along) > 0.9999);
        // Out of range clamps to the border; not finite is refused; no length, no direction.
        let q = action_push(&ws, [5.0, 0.0, -5.0, 0.0], &config).unwrap();
        assert!((q.push.start_in_world - glam::Vec2::new(0.2, 0.0)).length() < 1e-6);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let e = action_push(&ws, [0.0, 0.0, bad, 0.5], &config).unwrap_err();
            assert!(e.to_string().contains("action[2]"), "{e}");
        }
        let r = action_push(&ws, [0.5, 0.5, 0.5, 0.5], &config).unwrap();
        assert_eq!(glam::Vec2::from(r.target_m), r.push.start_in_world);
        assert_eq!(r.push.speed_m_per_s, config.push_speed_m_per_s);
    }
}
