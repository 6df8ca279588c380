//! `isolate bench episode` (the peer benchmark's episode) and the environment stepped from
//! Rust, which the Python environment is measured against.

use std::time::Instant;

use glam::Vec2;

use super::{median, timed, Spread};
use isolate::physics::{PhysicsConfig, Push, World};
use isolate::scene::Scene;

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
    ctx: &isolate::gpu::GpuContext,
    scene: &Scene,
    runs: usize,
) -> Result<EpisodeBenchReport, isolate::episode::EpisodeError> {
    use isolate::scene::Role;
    let mut perceiver = isolate::vision::Perceiver::new(
        ctx,
        isolate::scene::DEFAULT_SIZE_PX,
        isolate::render::Lighting::default(),
        isolate::vision::Thresholds::default(),
    )?;
    let ws = scene.effective_workspace().unwrap_or(scene.table);
    let [cx, cy] = ws.centre_m().map(|v| v as f32);
    let lanes: Vec<f32> = (0..10).map(|k| cy - 0.08 + 0.0133 * k as f32).collect();
    let mut last = (0.0, 0, 0, true);
    // Per timed run: the wall, physics, perception and render seconds.
    let times = timed(runs, |_| {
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
        Ok::<_, isolate::episode::EpisodeError>([wall, t_phys, t_perc, t_render])
    })?;
    let of = |k: usize| times.iter().map(|t| t[k]).collect::<Vec<f64>>();
    let wall = Spread::of(&of(0));
    Ok(EpisodeBenchReport {
        scene: scene.name.clone(),
        adapter: ctx.summary().name,
        runs: wall.runs,
        episode_wall_s: wall.median,
        episode_wall_s_min: wall.min,
        episode_wall_s_max: wall.max,
        physics_s: median(&of(1)),
        perception_s: median(&of(2)),
        render_s: median(&of(3)),
        sim_time_s: last.0,
        steps: last.1,
        pushes: 10,
        noise_removed: last.2,
        interest_kept: last.3,
    })
}
