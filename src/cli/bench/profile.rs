//! `isolate bench profile`: where `isolate run`'s episodes spend their wall time, by the
//! program's own timers (the physics by phase and settling, perception, planning, the views
//! and their quality), the ten paper configurations one after another on one thread so that
//! each figure is the episode's own.

use isolate::episode::{run_episode, EpisodeConfig, EpisodeError, EpisodeProfile};
use isolate::gpu::GpuContext;
use isolate::planner::PlannerKind;

use super::memory::BenchError;

/// One planner's episodes, their profiles summed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProfileRow {
    /// The planner.
    pub planner: PlannerKind,
    /// Episodes run.
    pub episodes: usize,
    /// Pushes made.
    pub pushes: usize,
    /// The sums.
    #[serde(flatten)]
    pub profile: EpisodeProfile,
    /// Wall seconds no timer covers (the loop, the metrics, the environment's bookkeeping).
    pub other_s: f64,
}

/// What `isolate bench profile` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProfileReport {
    /// Adapter name.
    pub adapter: String,
    /// Whether the episodes recorded the frames `isolate run --out` draws.
    pub(crate) frames_recorded: bool,
    /// Per planner.
    pub planners: Vec<ProfileRow>,
}

/// Runs each planner on the ten paper configurations, one episode after another, and sums
/// where their wall time went; `record_frames` adds the per-push frames `run --out` draws.
pub fn bench_profile(
    ctx: &GpuContext,
    planners: &[PlannerKind],
    record_frames: bool,
) -> Result<ProfileReport, BenchError> {
    // One thread, the planner's parallel simulations included: every figure is the
    // episode's own and the shares add up.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()?
        .install(|| profile_on_this_thread(ctx, planners, record_frames))
}

fn profile_on_this_thread(
    ctx: &GpuContext,
    planners: &[PlannerKind],
    record_frames: bool,
) -> Result<ProfileReport, BenchError> {
    let scenes = super::memory::paper_scenes()?;
    let mut perceiver = isolate::vision::Perceiver::new(
        ctx,
        isolate::scene::DEFAULT_SIZE_PX,
        isolate::render::Lighting::default(),
        isolate::vision::Thresholds::default(),
    )
    .map_err(EpisodeError::from)?;
    let mut rows = Vec::new();
    for &planner in planners {
        let mut config = EpisodeConfig::new(planner);
        config.record_frames = record_frames;
        let mut sum = EpisodeProfile::default();
        let mut pushes = 0;
        for scene in &scenes {
            let e = run_episode(ctx, &mut perceiver, scene, &config)?;
            let p = e.profile;
            pushes += e.manipulations.len();
            sum.total_s += p.total_s;
            sum.physics.add(&p.physics);
            sum.perception_s += p.perception_s;
            sum.planning_s += p.planning_s;
            if let Some(sim) = &p.planner_simulations {
                sum.planner_simulations
                    .get_or_insert_with(Default::default)
                    .add(sim);
            }
            sum.views_and_quality_s += p.views_and_quality_s;
        }
        let covered =
            sum.physics.wall_s() + sum.perception_s + sum.planning_s + sum.views_and_quality_s;
        rows.push(ProfileRow {
            planner,
            episodes: scenes.len(),
            pushes,
            other_s: sum.total_s - covered,
            profile: sum,
        });
    }
    Ok(ProfileReport {
        adapter: ctx.summary().name,
        frames_recorded: record_frames,
        planners: rows,
    })
}
