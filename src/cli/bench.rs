//! The `isolate bench` commands: figures, not pass/fail.

use std::path::Path;
use std::process::ExitCode;

use anyhow::bail;

use super::{bench_scene, check_size, paper_01};
use crate::gpu::{AdapterChoice, GpuContext};
use crate::physics::PhysicsConfig;
use crate::planner::PlannerKind;
use crate::render;

pub(super) fn cmd_bench_physics(
    json: bool,
    runs: usize,
    dt: Option<f32>,
) -> anyhow::Result<ExitCode> {
    let mut config = PhysicsConfig::default();
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0 && dt <= 0.05) {
            bail!("--dt {dt}: the time step must be in (0, 0.05] seconds");
        }
        config.dt_s = dt;
    }
    let scene = paper_01()?;
    let r = crate::bench::bench_physics(&scene, &config, runs);
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "physics: {} ({} bricks), sweep {:.2} m at {:.2} m/s = {:.1} s simulated, dt {:.5} s, {} iterations",
            r.scene, r.bricks, r.sweep_length_m, r.speed_m_per_s, r.sim_time_s, r.dt_s, r.solver_iterations
        );
        println!(
            "  median of {} runs: {:.4} s wall [{:.4} .. {:.4}], {:.0} steps/s, real-time factor {:.0}x, {} bricks pushed off",
            r.runs, r.wall_s, r.wall_s_min, r.wall_s_max, r.steps_per_s, r.real_time_factor, r.bricks_removed
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_bench_render(
    json: bool,
    scene: Option<&Path>,
    runs: usize,
    frames: usize,
    size: u32,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    check_size(size)?;
    let scene = bench_scene(scene)?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_render(&ctx, &scene, size, runs, frames)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "render: {} at {}x{} on {}: median of {} runs of {} sets: {:.0} four-view sets/s ({:.3} ms a set) [{:.0} .. {:.0}]; without the robot {:.0} sets/s ({:.3} ms); the robot costs {:.1} %",
            r.scene, r.size_px, r.size_px, r.adapter, r.runs, r.frames_per_run, r.view_sets_per_s, r.ms_per_view_set, r.view_sets_per_s_min, r.view_sets_per_s_max,
            r.view_sets_per_s_without_robot, r.ms_per_view_set_without_robot, r.robot_cost_pct
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_bench_perceive(
    json: bool,
    scene: Option<&Path>,
    runs: usize,
    frames: usize,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let scene = bench_scene(scene)?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_perceive(&ctx, &scene, runs, frames)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "perceive: {} at 128x128 on {}: median of {} runs of {}: {:.0} perceptions/s ({:.3} ms each) [{:.0} .. {:.0}]",
            r.scene, r.adapter, r.runs, r.frames_per_run, r.perceptions_per_s, r.ms_per_perception, r.perceptions_per_s_min, r.perceptions_per_s_max
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_bench_episode(
    json: bool,
    runs: usize,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let scene = paper_01()?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_episode(&ctx, &scene, runs)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "episode: {} on {}: {} pushes, {:.1} s simulated in {} steps; median of {} runs {:.4} s wall [{:.4} .. {:.4}] (physics {:.4}, perception {:.4}, final render {:.4}); {} noise bricks off, object of interest {}",
            r.scene, r.adapter, r.pushes, r.sim_time_s, r.steps, r.runs, r.episode_wall_s, r.episode_wall_s_min, r.episode_wall_s_max,
            r.physics_s, r.perception_s, r.render_s, r.noise_removed, if r.interest_kept { "kept" } else { "lost" }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Resident memory of this process in kB (Linux), or 0 where unknown.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

pub(super) fn cmd_bench_dataset(
    json: bool,
    samples: usize,
    planner: PlannerKind,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    use crate::dataset::{generate, DatasetArgs};
    let ctx = GpuContext::new(choice)?;
    let dir = std::env::temp_dir().join(format!("isolate-bench-dataset-{}", std::process::id()));
    let args = DatasetArgs {
        scenes: samples,
        seed: 1,
        planner,
        every_step: false,
        size_px: render::DEFAULT_SIZE_PX,
    };
    let checkpoints = std::sync::Mutex::new(Vec::<(usize, u64)>::new());
    let record = |done: usize| {
        if done == 10 || done % 100 == 0 || done == samples {
            if let Ok(mut c) = checkpoints.lock() {
                c.push((done, rss_kb()));
            }
        }
    };
    let progress = crate::report::progress_bar(samples as u64, "samples");
    let result = generate(&ctx, &args, None, &dir, true, &progress, &record);
    progress.finish_and_clear();
    let _ = std::fs::remove_dir_all(&dir);
    let summary = result?;
    let mut rss = checkpoints.into_inner().unwrap_or_default();
    rss.sort_unstable();
    let eps = summary.samples as f64 / summary.seconds;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "episodes_per_s": eps,
                "samples": summary.samples,
                "images": summary.images,
                "seconds": summary.seconds,
                "planner": planner,
                "threads": rayon::current_num_threads(),
                "adapter": ctx.summary().name,
                "rss_kb_after": rss.iter().map(|(n, kb)| serde_json::json!({"samples": n, "rss_kb": kb})).collect::<Vec<_>>(),
            }))?
        );
    } else {
        println!(
            "dataset: {} samples with the {planner} planner, {} images, {:.2} s: {:.2} episodes/s on {} threads ({})",
            summary.samples, summary.images, summary.seconds, eps, rayon::current_num_threads(), ctx.summary().name
        );
        for (n, kb) in rss {
            println!(
                "  resident memory after {n} samples: {:.1} MB",
                kb as f64 / 1024.0
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
