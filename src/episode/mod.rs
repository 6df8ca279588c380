//! Isolation episodes: settle, then perceive -> plan -> push -> record, until the planner
//! sees the workspace clear (from perception, never from ground truth) or the cap.
//!
//! The world stays inside this module: the planner gets `&Perception` and nothing else.
//! Ground truth (the physics) is used only to score, and to play the experimenter's hand
//! that removes a lost object, as the paper does. Between pushes the arm is at home, out of
//! the top camera's view, when the top image is taken (the paper's "move manipulators to
//! default position", then "obtain picture input").

mod env;

pub use env::{action_push, Env, EnvConfig, Observation, RewardWeights, StepOutcome};

use crate::gpu::{GpuContext, GpuError};
use crate::metrics::{EpisodeMetrics, ManipulationEvents};
use crate::physics::PushOutcome;
use crate::planner::{PlannedPush, PlannerConfig, PlannerSetup, PlannerSpec};
use crate::quality::Quality;
use crate::render::ViewSet;
use crate::scene::Scene;
use crate::vision::{Perceiver, VisionError};

/// The cap on an episode's manipulations, per noise brick at its start (the paper's
/// truncation; `isolate run`, the dataset and the environments all default to it).
pub(crate) const DEFAULT_CAP_PER_NOISE: usize = 3;

/// What happens after a lost object (the pusher touched nothing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LostPolicy {
    /// As in the paper: the lost object (the noise brick nearest the push's target, out of
    /// the gripper's reach) is removed by hand.
    #[default]
    Remove,
    /// Leave it where it is.
    Keep,
}

/// Parameters of an episode.
#[derive(Clone, Debug)]
pub struct EpisodeConfig {
    /// The planner: a built-in one (`PlannerKind::Paper.into()`) or anyone's
    /// ([`crate::planner::PlannerSpec::custom`]).
    pub planner: PlannerSpec,
    /// Its parameters.
    pub planner_config: PlannerConfig,
    /// The environment the episode runs in: its physics, lost-object policy, push cap,
    /// robot time and reward ([`EnvConfig`]; the planner is made with the same robot time
    /// and physics). With [`EnvConfig::record_trace`], each push's physics trace
    /// ([`Manipulation::trace`]) and every state's scene, perception and four views
    /// ([`EpisodeResult::states`]) are kept: what a recording plays back. Its
    /// `observe_views` is the loop's to set (the views are rendered when a frame or a
    /// state keeps them).
    pub env: EnvConfig,
    /// Keep the top view before each push (for animations).
    pub record_frames: bool,
    /// Keep a snapshot of the scene before each push and at the end (for datasets).
    pub(crate) record_snapshots: bool,
    /// Set from elsewhere (a Ctrl-C handler) to stop the episode before its next push:
    /// [`run_episode`] then returns [`EpisodeError::Cancelled`].
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Counted up by one after each push, for a progress display shared by a run's
    /// episodes (a long episode shows that it moves).
    pub pushes_done: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>,
    /// Render the four views before the first push and after the last, and score their
    /// image quality ([`EpisodeResult::initial_views`], `quality_before` and the final
    /// ones). `false` leaves those empty (no views, no cameras scored, score 0), for a
    /// caller that renders the states itself with other cameras, as a dataset does.
    pub(crate) evaluation_views: bool,
}

impl EpisodeConfig {
    /// Defaults for a planner.
    pub fn new(planner: impl Into<PlannerSpec>) -> Self {
        Self {
            planner: planner.into(),
            planner_config: PlannerConfig::default(),
            env: EnvConfig::default(),
            record_frames: false,
            record_snapshots: false,
            cancel: None,
            pushes_done: None,
            evaluation_views: true,
        }
    }
}

impl EpisodeConfig {
    /// The environment's parameters of these episodes: [`EpisodeConfig::env`], its four
    /// views rendered only where a frame or a recorded state keeps them (the perception
    /// renders the top view itself).
    pub(crate) fn env_config(&self) -> EnvConfig {
        EnvConfig {
            observe_views: self.record_frames || self.env.record_trace,
            ..self.env.clone()
        }
    }

    /// What the planner is made with: its parameters, the episode's robot time and physics.
    pub fn planner_setup(&self) -> PlannerSetup<'_> {
        PlannerSetup {
            config: &self.planner_config,
            time: &self.env.time,
            physics: &self.env.physics,
        }
    }
}

/// Errors of an episode.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// Perception failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// Rendering failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// No perceiver could be made for the episode (the pool the runners share).
    #[error("setting up perception")]
    Perceiver(#[source] VisionError),
    /// A push could not be executed.
    #[error(transparent)]
    Physics(#[from] crate::physics::PhysicsError),
    /// An action that is not a push (a number that is not finite).
    #[error("invalid action: {0}")]
    InvalidAction(String),
    /// The episode was cancelled ([`EpisodeConfig::cancel`]).
    #[error("cancelled")]
    Cancelled,
    /// The environment was stepped or read before its first `reset`.
    #[error("the environment has no episode: call reset first")]
    NotStarted,
}

/// One manipulation as it happened.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Manipulation {
    /// 1-based order.
    pub order: usize,
    /// What the planner asked for.
    pub planned: PlannedPush,
    /// What the physics did.
    pub outcome: PushOutcome,
    /// The figures the metrics count.
    pub events: ManipulationEvents,
    /// Classification: "ok", "empty", "lost", "missed", "accidental".
    pub kind: &'static str,
    /// After a lost object with `--lost-policy remove`: the brick taken out by hand.
    pub removed_by_hand: Option<usize>,
    /// Noise regions the planner saw before planning it.
    pub(crate) noise_regions_seen: usize,
    /// The push step by step (the arm's joints and the bricks after every physics step,
    /// the settling and a removal by hand included), with [`EnvConfig::record_trace`]
    /// (in [`EpisodeConfig::env`]); shared, so that a copy of the manipulation is cheap.
    #[serde(skip)]
    pub trace: Option<std::sync::Arc<Vec<crate::physics::TraceStep>>>,
}

/// Why an episode stopped. The rules are the same for a planner in `isolate run` and a
/// policy stepping the [`Env`]: the episode ends when the workspace holds no noise with the
/// object of interest in it (isolated) or the object of interest has left it (both
/// `terminated` in the environment), when the planner makes no push (it sees no noise, or
/// gives up), or at the push cap (`truncated`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The planner saw no noise (though some is left: hidden, or not segmented).
    Clear,
    /// No noise is left in the workspace and the object of interest is in it.
    Isolated,
    /// The object of interest left the workspace.
    InterestLost,
    /// The manipulation cap was reached.
    Cap,
    /// The planner saw noise but found no push it would risk.
    GaveUp,
}

/// A finished episode.
#[derive(Clone, Debug)]
pub struct EpisodeResult {
    /// Scene name.
    pub scene: String,
    /// The planner's name.
    pub planner: String,
    /// The paper's metrics.
    pub metrics: EpisodeMetrics,
    /// Every manipulation.
    pub manipulations: Vec<Manipulation>,
    /// Why it stopped.
    pub stop: StopReason,
    /// The top view before each push and at the end, with the push planned then
    /// (only with `record_frames`).
    pub frames: Vec<(Vec<u8>, Option<PlannedPush>)>,
    /// The scene before each push and at the end (only with `record_snapshots`).
    pub(crate) snapshots: Vec<crate::scene::snapshot::Snapshot>,
    /// Every state as a recording shows it, before each push and at the end (only with
    /// `record_trace`).
    pub states: Vec<RecordedState>,
    /// Wall seconds the planner took for each push it made.
    pub planning_s: Vec<f64>,
    /// When the planner gave up: why, as it says ([`crate::planner::Planner::gave_up_reason`]).
    pub(crate) gave_up_reason: Option<String>,
    /// The effective workspace the episode ran in.
    pub workspace: crate::scene::Rect,
    /// The four views of the settled scene before the first push.
    pub(crate) initial_views: ViewSet,
    /// The four views at the end.
    pub final_views: ViewSet,
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// Image quality of the object of interest on the settled scene before the first push.
    pub quality_before: Quality,
    /// The same after the last push.
    pub quality_after: Quality,
    /// What is suspicious about the scene, found while settling it: bricks placed outside
    /// the effective workspace, bricks the settling threw out (overlapping or stacked too
    /// high), a scene that did not come to rest.
    pub warnings: Vec<String>,
    /// Where the episode's wall time went.
    pub profile: EpisodeProfile,
}

/// One state of an episode (before a push, or the last) as a recording shows it.
#[derive(Clone, Debug)]
pub struct RecordedState {
    /// The scene.
    pub snapshot: crate::scene::snapshot::Snapshot,
    /// What the planner saw.
    pub perception: crate::vision::Perception,
    /// The four views (empty when the environment does not observe them).
    pub views: ViewSet,
    /// The world's simulated time, seconds.
    pub sim_time_s: f64,
}

impl RecordedState {
    /// The environment's current state.
    pub fn of<C, P>(env: &Env<C, P>) -> Result<RecordedState, EpisodeError>
    where
        C: std::ops::Deref<Target = GpuContext>,
        P: std::ops::DerefMut<Target = Perceiver>,
    {
        let observation = env.observation()?;
        Ok(RecordedState {
            snapshot: env.snapshot()?.clone(),
            perception: observation.perception.clone(),
            views: ViewSet {
                views: observation.views.to_vec(),
            },
            sim_time_s: env.sim_time_s()?,
        })
    }
}

/// Where an episode's wall time went (wall seconds; a figure, not a result: it differs
/// between two runs of the same episode).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct EpisodeProfile {
    /// The whole episode.
    pub total_s: f64,
    /// The physics of the episode's world, by phase and settling (building and the first
    /// settle included).
    pub physics: crate::physics::PhysicsProfile,
    /// Perceiving every state (and the observed views, when the environment observes them).
    pub perception_s: f64,
    /// The planner (the lookahead's proxy simulations included).
    pub planning_s: f64,
    /// The planner's own simulations, part of `planning_s` (`None` for a planner that
    /// simulates nothing).
    pub planner_simulations: Option<crate::planner::SimulationProfile>,
    /// The four views before and after and their image quality, and the recorded frames.
    pub views_and_quality_s: f64,
}

/// Perceivers (renderer + segmenter, with their GPU pipelines) for parallel episodes: one is
/// made the first time a thread finds none free and is kept for the next episode, so a run
/// makes as many as it has threads, however many episodes it runs. (rayon's `map_init`
/// makes one per split of the work, hundreds in a long run, and every one compiles its
/// pipelines again.)
pub(crate) struct PerceiverPool<'a> {
    ctx: &'a GpuContext,
    size_px: u32,
    free: std::sync::Mutex<Vec<Perceiver>>,
}

impl<'a> PerceiverPool<'a> {
    /// A pool of perceivers at `size_px`, with the default lighting and thresholds.
    pub(crate) fn new(ctx: &'a GpuContext, size_px: u32) -> PerceiverPool<'a> {
        PerceiverPool {
            ctx,
            size_px,
            free: std::sync::Mutex::new(Vec::new()),
        }
    }

    /// Runs `f` with a perceiver of the pool (a new one when none is free).
    pub(crate) fn with<T>(&self, f: impl FnOnce(&mut Perceiver) -> T) -> Result<T, VisionError> {
        let free = || {
            self.free
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        };
        let taken = free().pop();
        let mut perceiver = match taken {
            Some(p) => p,
            None => Perceiver::new(
                self.ctx,
                self.size_px,
                crate::render::Lighting::default(),
                crate::vision::Thresholds::default(),
            )?,
        };
        let value = f(&mut perceiver);
        free().push(perceiver);
        Ok(value)
    }
}

/// Every planner on every scene, scene by scene: the episodes of a run, each configured by
/// `configure`.
pub fn jobs<'s>(
    scenes: &'s [Scene],
    planners: &[PlannerSpec],
    configure: impl Fn(&mut EpisodeConfig),
) -> Vec<(&'s Scene, EpisodeConfig)> {
    let configure = &configure;
    scenes
        .iter()
        .flat_map(|s| {
            planners.iter().map(move |p| {
                let mut config = EpisodeConfig::new(p.clone());
                configure(&mut config);
                (s, config)
            })
        })
        .collect()
}

/// Runs episodes in parallel over one GPU context (rayon's threads, a perceiver each from a
/// [`PerceiverPool`]) and hands each result (or why it failed) to `finish` as it completes,
/// with its index in `jobs`, returning what `finish` made of each, in the order of `jobs`.
/// Only what `finish` keeps
/// outlives an episode: its views, frames and snapshots are dropped when it returns, so
/// memory does not grow with the number of jobs.
pub(crate) fn run_jobs<T, F>(
    ctx: &GpuContext,
    jobs: &[(&Scene, EpisodeConfig)],
    finish: F,
) -> Vec<T>
where
    T: Send,
    F: Fn(usize, &Scene, &EpisodeConfig, Result<EpisodeResult, EpisodeError>) -> T + Sync,
{
    use rayon::prelude::*;
    let pool = PerceiverPool::new(ctx, crate::scene::DEFAULT_SIZE_PX);
    jobs.par_iter()
        .enumerate()
        .map(|(index, (scene, config))| {
            let result = pool
                .with(|perceiver| run_episode(ctx, perceiver, scene, config))
                .map_err(EpisodeError::Perceiver)
                .and_then(|r| r);
            finish(index, scene, config, result)
        })
        .collect()
}

/// What an episode keeps of each state it passes, as its configuration asks.
#[derive(Default)]
struct Kept {
    frames: Vec<(Vec<u8>, Option<PlannedPush>)>,
    snapshots: Vec<crate::scene::snapshot::Snapshot>,
    states: Vec<RecordedState>,
    /// Wall seconds spent keeping the frames (counted with the views and the quality).
    frames_s: f64,
}

impl Kept {
    /// Keeps the environment's current state, whose plan is `plan`.
    fn keep<C, P>(
        &mut self,
        env: &Env<C, P>,
        config: &EpisodeConfig,
        plan: &Option<PlannedPush>,
    ) -> Result<(), EpisodeError>
    where
        C: std::ops::Deref<Target = GpuContext>,
        P: std::ops::DerefMut<Target = Perceiver>,
    {
        if config.record_snapshots {
            self.snapshots.push(env.snapshot()?.clone());
        }
        if config.env.record_trace {
            self.states.push(RecordedState::of(env)?);
        }
        if config.record_frames {
            let t0 = std::time::Instant::now();
            let top = env
                .observation()?
                .views
                .first()
                .map(|v| v.colour_rgba8.clone())
                .unwrap_or_default();
            self.frames.push((top, plan.clone()));
            self.frames_s += t0.elapsed().as_secs_f64();
        }
        Ok(())
    }
}

/// Runs one episode on `scene` with a perceiver (renderer + segmenter) of the caller's: an
/// [`Env`] driven by the configuration's planner, until the planner sees the workspace clear
/// (or gives up) or the push cap.
#[inline(never)] // scripts/instructions.py collects inside it
pub fn run_episode(
    ctx: &GpuContext,
    perceiver: &mut Perceiver,
    scene: &Scene,
    config: &EpisodeConfig,
) -> Result<EpisodeResult, EpisodeError> {
    if config
        .cancel
        .as_ref()
        .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    {
        return Err(EpisodeError::Cancelled);
    }
    let started = std::time::Instant::now();
    let mut planner = config.planner.build(&config.planner_setup());
    let mut env = Env::new(ctx, perceiver, config.env_config());
    env.reset(scene)?;
    let t_views = std::time::Instant::now();
    let evaluate = |env: &mut Env<_, _>| -> Result<(ViewSet, Quality), EpisodeError> {
        if !config.evaluation_views {
            return Ok((ViewSet { views: Vec::new() }, Quality::none()));
        }
        let views = env.render_views()?;
        let quality = env.quality(&views)?;
        Ok((views, quality))
    };
    let (initial_views, quality_before) = evaluate(&mut env)?;
    let mut views_and_quality_s = t_views.elapsed().as_secs_f64();
    let mut all_planning_s = 0.0;
    let mut kept = Kept::default();
    let mut planning_s = Vec::new();
    let mut gave_up_reason = None;
    let mut ended: Option<StopReason> = env.is_over()?;
    let cancelled = || {
        config
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    };
    let stop = loop {
        if cancelled() {
            return Err(EpisodeError::Cancelled);
        }
        let perception = env.observation()?.perception;
        let plan = if env.at_cap() || ended.is_some() {
            None
        } else {
            let t0 = std::time::Instant::now();
            let plan = planner.plan(perception);
            let took_s = t0.elapsed().as_secs_f64();
            all_planning_s += took_s;
            if plan.is_some() {
                planning_s.push(took_s);
            }
            plan
        };
        let clear = perception.is_clear();
        kept.keep(&env, config, &plan)?;
        let Some(plan) = plan else {
            if ended.is_none() && !clear && !env.at_cap() {
                gave_up_reason = planner.gave_up_reason();
            }
            break if let Some(reason) = ended {
                reason
            } else if clear {
                StopReason::Clear
            } else if env.at_cap() {
                StopReason::Cap
            } else {
                StopReason::GaveUp
            };
        };
        env.step(plan)?;
        if let Some(pushes) = &config.pushes_done {
            pushes.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        ended = env.is_over()?;
    };
    let t_views = std::time::Instant::now();
    let (final_views, quality_after) = evaluate(&mut env)?;
    views_and_quality_s += t_views.elapsed().as_secs_f64() + kept.frames_s;
    let metrics = env.metrics()?;
    let (physics, perception_s) = env.profile()?;
    let profile = EpisodeProfile {
        total_s: started.elapsed().as_secs_f64(),
        physics,
        perception_s,
        planning_s: all_planning_s,
        planner_simulations: planner.simulation_profile(),
        views_and_quality_s,
    };
    Ok(EpisodeResult {
        scene: scene.name.clone(),
        planner: config.planner.name().to_string(),
        metrics,
        stop,
        frames: kept.frames,
        snapshots: kept.snapshots,
        states: kept.states,
        planning_s,
        gave_up_reason,
        workspace: env.workspace()?,
        initial_views,
        final_views,
        sim_time_s: env.sim_time_s()?,
        quality_before,
        quality_after,
        warnings: env.warnings().to_vec(),
        manipulations: env.take_manipulations(),
        profile,
    })
}
