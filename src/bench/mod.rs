//! Benchmarks behind `isolate bench`: figures, not pass/fail tests.
//!
//! Each benchmark does one warm-up run and then `runs` timed runs, and reports the median
//! with the minimum and maximum, because the machines this runs on are shared and noisy.

use std::time::Instant;

use glam::Vec2;

use crate::physics::{PhysicsConfig, Push, World};
use crate::scene::Scene;

/// The `format` of every JSON object `isolate bench ... --json` prints.
pub const BENCH_FORMAT: &str = "isolate-bench/1";

/// Figures from `isolate bench physics`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PhysicsBenchReport {
    /// Scene swept.
    pub scene: String,
    /// Bricks in the scene.
    pub bricks: usize,
    /// Time step, seconds.
    pub dt_s: f32,
    /// Solver iterations.
    pub solver_iterations: usize,
    /// Length of the sweep, metres.
    pub sweep_length_m: f32,
    /// Sweep speed, metres per second.
    pub speed_m_per_s: f32,
    /// Simulated seconds per sweep.
    pub sim_time_s: f64,
    /// Steps per sweep.
    pub steps: u64,
    /// Timed runs.
    pub runs: usize,
    /// Median wall time of one sweep, seconds.
    pub wall_s: f64,
    /// Fastest run, seconds.
    pub wall_s_min: f64,
    /// Slowest run, seconds.
    pub wall_s_max: f64,
    /// Steps per wall second, at the median.
    pub steps_per_s: f64,
    /// Simulated seconds per wall second, at the median.
    pub real_time_factor: f64,
    /// Bricks the sweep pushed off the table (the same every run: the physics is
    /// deterministic).
    pub bricks_removed: usize,
}

/// The median of a non-empty slice (the mean of the middle two for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One sweep of 0.36 m along +x through the middle of the effective workspace at
/// 0.05 m/s (7.2 s simulated), the arm carrying the gripper along it, on a freshly settled
/// world each run; only the sweep is timed.
pub fn bench_physics(scene: &Scene, config: &PhysicsConfig, runs: usize) -> PhysicsBenchReport {
    let ws = scene.effective_workspace().unwrap_or(scene.table);
    let [cx, cy] = ws.centre_m();
    let (cx, cy) = (cx as f32, cy as f32);
    let push = Push::new(Vec2::new(cx - 0.18, cy), Vec2::new(cx + 0.18, cy));
    let mut walls = Vec::with_capacity(runs);
    let mut steps = 0;
    let mut sim_time_s = 0.0;
    let mut removed = 0;
    for run in 0..=runs {
        let (mut world, _) = World::settled(scene, config.clone());
        let t0 = Instant::now();
        let outcome = world.sweep(&push);
        let wall = t0.elapsed().as_secs_f64();
        if let Ok(outcome) = outcome {
            steps = outcome.steps;
            sim_time_s = outcome.sim_time_s as f64;
            removed = outcome.left.len();
        }
        if run > 0 {
            walls.push(wall);
        }
    }
    let wall_s = median(&walls);
    PhysicsBenchReport {
        scene: scene.name.clone(),
        bricks: scene.bricks.len(),
        dt_s: config.dt_s,
        solver_iterations: config.solver_iterations,
        sweep_length_m: push.length_m(),
        speed_m_per_s: push.speed_m_per_s,
        sim_time_s,
        steps,
        runs: walls.len(),
        wall_s,
        wall_s_min: walls.iter().copied().fold(f64::INFINITY, f64::min),
        wall_s_max: walls.iter().copied().fold(0.0, f64::max),
        steps_per_s: steps as f64 / wall_s,
        real_time_factor: sim_time_s / wall_s,
        bricks_removed: removed,
    }
}

/// Figures from `isolate bench render`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderBenchReport {
    /// Scene rendered.
    pub scene: String,
    /// The adapter used.
    pub adapter: String,
    /// Adapter details.
    pub adapter_info: crate::gpu::AdapterSummary,
    /// Image size, pixels.
    pub size_px: u32,
    /// Timed runs of each kind.
    pub runs: usize,
    /// View sets per run.
    pub frames_per_run: usize,
    /// Median four-view sets (colour + IDs + depth, read back) per second, robot drawn.
    pub view_sets_per_s: f64,
    /// Slowest run, robot drawn.
    pub view_sets_per_s_min: f64,
    /// Fastest run, robot drawn.
    pub view_sets_per_s_max: f64,
    /// Milliseconds per set at the median, robot drawn.
    pub ms_per_view_set: f64,
    /// Median four-view sets per second of the same scene without the robot, in runs
    /// alternating with those above.
    pub view_sets_per_s_without_robot: f64,
    /// Milliseconds per set at that median.
    pub ms_per_view_set_without_robot: f64,
    /// What drawing the robot costs: the median of each pair of runs' extra time a set
    /// over the time without it, percent.
    pub robot_cost_pct: f64,
    /// Median four-view sets per second with every instance's amodal mask too (the
    /// dataset's render: one more pass and its readback), with the robot.
    pub view_sets_per_s_with_amodal: f64,
    /// What the amodal pass costs over the plain render with the robot, percent (median
    /// of the runs' ratios).
    pub amodal_cost_pct: f64,
}

/// Renders the settled scene `frames` times per run, with the robot, without it, and with
/// the robot and the amodal pass, in rotating order (one warm-up round first).
pub fn bench_render(
    ctx: &crate::gpu::GpuContext,
    scene: &Scene,
    size_px: u32,
    runs: usize,
    frames: usize,
) -> Result<RenderBenchReport, crate::gpu::GpuError> {
    let (world, _) = World::settled(scene, PhysicsConfig::default());
    let with = world.snapshot();
    let without = with.without_robot();
    let mut renderer =
        crate::render::Renderer::new(ctx, size_px, crate::render::Lighting::default())?;
    let cameras = renderer.cameras(&with.workspace_m());
    let (mut rates, mut rates_without, mut costs) = (Vec::new(), Vec::new(), Vec::new());
    let (mut rates_amodal, mut amodal_costs) = (Vec::new(), Vec::new());
    for run in 0..=runs {
        let mut rate = [0.0; 3];
        // Rotate which goes first, so none always follows another.
        for j in 0..3 {
            let k = (run + j) % 3;
            let t0 = Instant::now();
            for _ in 0..frames {
                match k {
                    0 => drop(std::hint::black_box(renderer.render(ctx, &with)?)),
                    1 => drop(std::hint::black_box(renderer.render(ctx, &without)?)),
                    _ => drop(std::hint::black_box(
                        renderer.render_with_amodal(ctx, &with, &cameras)?,
                    )),
                }
            }
            rate[k] = frames as f64 / t0.elapsed().as_secs_f64();
        }
        if run > 0 {
            rates.push(rate[0]);
            rates_without.push(rate[1]);
            rates_amodal.push(rate[2]);
            costs.push(100.0 * (rate[1] / rate[0] - 1.0));
            amodal_costs.push(100.0 * (rate[0] / rate[2] - 1.0));
        }
    }
    let rate = median(&rates);
    let rate_without = median(&rates_without);
    let info = ctx.summary();
    Ok(RenderBenchReport {
        scene: scene.name.clone(),
        adapter: info.name.clone(),
        adapter_info: info,
        size_px,
        runs: rates.len(),
        frames_per_run: frames,
        view_sets_per_s: rate,
        view_sets_per_s_min: rates.iter().copied().fold(f64::INFINITY, f64::min),
        view_sets_per_s_max: rates.iter().copied().fold(0.0, f64::max),
        ms_per_view_set: 1e3 / rate,
        view_sets_per_s_without_robot: rate_without,
        ms_per_view_set_without_robot: 1e3 / rate_without,
        robot_cost_pct: median(&costs),
        view_sets_per_s_with_amodal: median(&rates_amodal),
        amodal_cost_pct: median(&amodal_costs),
    })
}

/// Figures from `isolate bench episode`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EpisodeBenchReport {
    /// Scene.
    pub scene: String,
    /// Adapter used.
    pub adapter: String,
    /// Timed runs.
    pub runs: usize,
    /// Median wall seconds of one episode.
    pub episode_wall_s: f64,
    /// Fastest run.
    pub episode_wall_s_min: f64,
    /// Slowest run.
    pub episode_wall_s_max: f64,
    /// Median seconds spent stepping the physics.
    pub physics_s: f64,
    /// Median seconds spent perceiving (top render + segmentation + regions).
    pub perception_s: f64,
    /// Median seconds spent on the final render.
    pub render_s: f64,
    /// Simulated seconds per episode.
    pub sim_time_s: f64,
    /// Physics steps per episode.
    pub steps: u64,
    /// Pushes per episode.
    pub pushes: usize,
    /// Noise bricks off the table at the end, and whether the object of interest is still on it.
    pub noise_removed: usize,
    /// Whether the object of interest is still on the table at the end.
    pub interest_kept: bool,
}

/// The peer benchmark's episode (PyBullet and MuJoCo scripts of the same task): build and
/// settle 0.5 s, then 10 times (perceive the top view, choose the lane of 10 that covers
/// the most noise and keeps clear of the object of interest, sweep it for 5.6 s), settle
/// 0.5 s, and render the evaluation views: 57 s simulated. The peers' floating pusher
/// sweeps 0.56 m at 0.1 m/s; the arm cannot reach that far, so here it carries the gripper
/// 0.28 m at 0.05 m/s along lanes it reaches, the same simulated time and step count.
pub fn bench_episode(
    ctx: &crate::gpu::GpuContext,
    scene: &Scene,
    runs: usize,
) -> Result<EpisodeBenchReport, crate::episode::EpisodeError> {
    use crate::scene::Role;
    let mut perceiver = crate::vision::Perceiver::new(
        ctx,
        crate::scene::DEFAULT_SIZE_PX,
        crate::render::Lighting::default(),
        crate::vision::Thresholds::default(),
    )?;
    let ws = scene.effective_workspace().unwrap_or(scene.table);
    let [cx, cy] = ws.centre_m().map(|v| v as f32);
    let lanes: Vec<f32> = (0..10).map(|k| cy - 0.08 + 0.0133 * k as f32).collect();
    let mut walls = Vec::new();
    let (mut physics, mut perception_t, mut render_t) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = (0.0, 0, 0, true);
    for run in 0..=runs {
        let t0 = Instant::now();
        let mut t_phys = 0.0;
        let mut t_perc = 0.0;
        let tp = Instant::now();
        let mut world = World::new(scene, PhysicsConfig::default());
        world.wait(0.5);
        t_phys += tp.elapsed().as_secs_f64();
        for _ in 0..10 {
            let tq = Instant::now();
            let (p, _) = perceiver.perceive(ctx, &world.snapshot())?;
            let interest_y = p.interest.as_ref().map(|r| r.centroid_m[1]);
            let lane = lanes
                .iter()
                .copied()
                .filter(|y| interest_y.is_none_or(|iy| (iy - y).abs() > 0.045))
                .max_by_key(|y| {
                    p.noise
                        .iter()
                        .flat_map(|r| &r.bricks)
                        .filter(|b| (b.centroid_m[1] - y).abs() < 0.03)
                        .count()
                })
                .unwrap_or(lanes[0]);
            t_perc += tq.elapsed().as_secs_f64();
            let tp = Instant::now();
            let push =
                Push::new(Vec2::new(cx - 0.14, lane), Vec2::new(cx + 0.14, lane)).with_speed(0.05);
            world.sweep(&push)?;
            t_phys += tp.elapsed().as_secs_f64();
        }
        let tp = Instant::now();
        world.wait(0.5);
        t_phys += tp.elapsed().as_secs_f64();
        let tr = Instant::now();
        let snap = world.snapshot();
        std::hint::black_box(perceiver.renderer_mut().render(ctx, &snap)?);
        let t_render = tr.elapsed().as_secs_f64();
        let wall = t0.elapsed().as_secs_f64();
        last = (
            world.time_s(),
            world.steps(),
            scene.noise_count() - snap.count(Role::Noise),
            snap.count(Role::Interest) == 1,
        );
        if run > 0 {
            walls.push(wall);
            physics.push(t_phys);
            perception_t.push(t_perc);
            render_t.push(t_render);
        }
    }
    Ok(EpisodeBenchReport {
        scene: scene.name.clone(),
        adapter: ctx.summary().name,
        runs: walls.len(),
        episode_wall_s: median(&walls),
        episode_wall_s_min: walls.iter().copied().fold(f64::INFINITY, f64::min),
        episode_wall_s_max: walls.iter().copied().fold(0.0, f64::max),
        physics_s: median(&physics),
        perception_s: median(&perception_t),
        render_s: median(&render_t),
        sim_time_s: last.0,
        steps: last.1,
        pushes: 10,
        noise_removed: last.2,
        interest_kept: last.3,
    })
}

/// Figures from `isolate bench perceive`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PerceiveBenchReport {
    /// Scene perceived.
    pub scene: String,
    /// Adapter used.
    pub adapter: String,
    /// Timed runs.
    pub runs: usize,
    /// Perceptions per run.
    pub frames_per_run: usize,
    /// Median perceptions (top render + segmentation + readback + regions) per second.
    pub perceptions_per_s: f64,
    /// Slowest run.
    pub perceptions_per_s_min: f64,
    /// Fastest run.
    pub perceptions_per_s_max: f64,
    /// Milliseconds per perception at the median.
    pub ms_per_perception: f64,
    /// Noise regions found (a check that the work was real).
    pub noise_regions: usize,
}

/// Perceives the settled scene `frames` times per run; one warm-up run.
pub fn bench_perceive(
    ctx: &crate::gpu::GpuContext,
    scene: &Scene,
    runs: usize,
    frames: usize,
) -> Result<PerceiveBenchReport, crate::vision::VisionError> {
    let (world, _) = World::settled(scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let mut p = crate::vision::Perceiver::new(
        ctx,
        crate::scene::DEFAULT_SIZE_PX,
        crate::render::Lighting::default(),
        crate::vision::Thresholds::default(),
    )?;
    let mut rates = Vec::with_capacity(runs);
    let mut noise_regions = 0;
    for run in 0..=runs {
        let t0 = Instant::now();
        for _ in 0..frames {
            let (perception, _) = p.perceive(ctx, &snap)?;
            noise_regions = perception.noise.len();
        }
        if run > 0 {
            rates.push(frames as f64 / t0.elapsed().as_secs_f64());
        }
    }
    let rate = median(&rates);
    Ok(PerceiveBenchReport {
        scene: scene.name.clone(),
        adapter: ctx.summary().name,
        runs: rates.len(),
        frames_per_run: frames,
        perceptions_per_s: rate,
        perceptions_per_s_min: rates.iter().copied().fold(f64::INFINITY, f64::min),
        perceptions_per_s_max: rates.iter().copied().fold(0.0, f64::max),
        ms_per_perception: 1e3 / rate,
        noise_regions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}

/// Figures of the environment stepped from Rust: the loop the Python environment is
/// compared with.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EnvStepsReport {
    /// Steps taken.
    pub steps: usize,
    /// Episodes started (a reset at the start and after each episode that ended).
    pub resets: usize,
    /// Wall seconds, resets included.
    pub wall_s: f64,
    /// Steps per second.
    pub steps_per_s: f64,
}

/// Steps an [`crate::episode::Env`] with `actions` (normalised pushes, see
/// [`crate::episode::action_push`]) in order, starting on `scenes[0]` and moving to the next
/// scene (round) whenever an episode is terminated or truncated: the same work, push for
/// push, that the Python environment does when given the same actions and scenes.
pub fn env_steps<C, P>(
    env: &mut crate::episode::Env<C, P>,
    scenes: &[Scene],
    actions: &[[f32; 4]],
) -> Result<EnvStepsReport, crate::episode::EpisodeError>
where
    C: std::ops::Deref<Target = crate::gpu::GpuContext>,
    P: std::ops::DerefMut<Target = crate::vision::Perceiver>,
{
    if scenes.is_empty() {
        return Ok(EnvStepsReport {
            steps: 0,
            resets: 0,
            wall_s: 0.0,
            steps_per_s: 0.0,
        });
    }
    let config = crate::planner::PlannerConfig::default();
    let t0 = Instant::now();
    let mut resets = 0;
    let mut next_scene = 0;
    let mut reset = |env: &mut crate::episode::Env<C, P>| {
        let scene = &scenes[next_scene % scenes.len()];
        next_scene += 1;
        resets += 1;
        env.reset(scene).map(|_| ())
    };
    reset(env)?;
    for action in actions {
        let plan = crate::episode::action_push(&env.workspace()?, *action, &config)?;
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
