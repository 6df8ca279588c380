//! The environment stepped from Rust: the loop the Python environment is measured against
//! (`isolate.benchmark`), push for push the same work.

use std::time::Instant;

use isolate::scene::Scene;

/// Figures of the environment stepped from Rust: the loop the Python environment is
/// compared with.
#[derive(Clone, Debug, serde::Serialize)]
pub(crate) struct EnvStepsReport {
    /// Steps taken.
    pub steps: usize,
    /// Episodes started (a reset at the start and after each episode that ended).
    pub(crate) resets: usize,
    /// Wall seconds, resets included.
    pub wall_s: f64,
    /// Steps per second.
    pub steps_per_s: f64,
}

/// Steps an [`isolate::episode::Env`] with `actions` (normalised pushes, see
/// [`isolate::episode::action_push`]) in order, starting on `scenes[0]` and moving to the next
/// scene (round) whenever an episode is terminated or truncated: the same work, push for
/// push, that the Python environment does when given the same actions and scenes.
pub(crate) fn env_steps<C, P>(
    env: &mut isolate::episode::Env<C, P>,
    scenes: &[Scene],
    actions: &[[f32; 4]],
) -> Result<EnvStepsReport, isolate::episode::EpisodeError>
where
    C: std::ops::Deref<Target = isolate::gpu::GpuContext>,
    P: std::ops::DerefMut<Target = isolate::vision::Perceiver>,
{
    if scenes.is_empty() {
        return Ok(EnvStepsReport {
            steps: 0,
            resets: 0,
            wall_s: 0.0,
            steps_per_s: 0.0,
        });
    }
    let config = isolate::planner::PlannerConfig::default();
    let t0 = Instant::now();
    let mut resets = 0;
    let mut next_scene = 0;
    let mut reset = |env: &mut isolate::episode::Env<C, P>| {
        let scene = &scenes[next_scene % scenes.len()];
        next_scene += 1;
        resets += 1;
        env.reset(scene).map(|_| ())
    };
    reset(env)?;
    for action in actions {
        let plan = isolate::episode::action_push(&env.workspace()?, *action, &config)?;
        let (_, out) = env.step(plan)?;
        if out.terminated || out.truncated {
            reset(env)?;
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(EnvStepsReport {
        steps: actions.len(),
        resets,
        wall_s,
        steps_per_s: actions.len() as f64 / wall_s.max(1e-9),
    })
}
