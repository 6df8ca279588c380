//! `isolate bench physics`: one sweep through a settled scene.

use std::time::Instant;

use glam::Vec2;

use super::{timed, Spread};
use isolate::physics::{PhysicsConfig, Push, World};
use isolate::scene::Scene;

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

/// One sweep of 0.36 m along +x through the middle of the effective workspace at
/// 0.05 m/s (7.2 s simulated), the arm carrying the gripper along it, on a freshly settled
/// world each run; only the sweep is timed.
pub fn bench_physics(scene: &Scene, config: &PhysicsConfig, runs: usize) -> PhysicsBenchReport {
    let ws = scene.effective_workspace().unwrap_or(scene.table);
    let [cx, cy] = ws.centre_m();
    let (cx, cy) = (cx as f32, cy as f32);
    let push = Push::new(Vec2::new(cx - 0.18, cy), Vec2::new(cx + 0.18, cy));
    let (mut steps, mut sim_time_s, mut removed) = (0, 0.0, 0);
    let Ok(walls) = timed(runs, |_| {
        let (mut world, _) = World::settled(scene, config.clone());
        let t0 = Instant::now();
        let outcome = world.sweep(&push);
        let wall = t0.elapsed().as_secs_f64();
        if let Ok(outcome) = outcome {
            steps = outcome.steps;
            sim_time_s = outcome.sim_time_s as f64;
            removed = outcome.left.len();
        }
        Ok::<_, std::convert::Infallible>(wall)
    });
    let wall = Spread::of(&walls);
    PhysicsBenchReport {
        scene: scene.name.clone(),
        bricks: scene.bricks.len(),
        dt_s: config.dt_s,
        solver_iterations: config.solver_iterations,
        sweep_length_m: push.length_m(),
        speed_m_per_s: push.speed_m_per_s,
        sim_time_s,
        steps,
        runs: wall.runs,
        wall_s: wall.median,
        wall_s_min: wall.min,
        wall_s_max: wall.max,
        steps_per_s: steps as f64 / wall.median,
        real_time_factor: sim_time_s / wall.median,
        bricks_removed: removed,
    }
}
