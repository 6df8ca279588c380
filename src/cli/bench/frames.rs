//! `isolate bench render` and `isolate bench perceive`: frames per second of the views
//! and of the top view's perception.

use std::time::Instant;

use super::{median, timed, Spread};
use isolate::physics::{PhysicsConfig, World};
use isolate::scene::Scene;

/// Figures from `isolate bench render`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderBenchReport {
    /// Scene rendered.
    pub scene: String,
    /// The adapter used.
    pub adapter: String,
    /// Adapter details.
    pub(crate) adapter_info: isolate::gpu::AdapterSummary,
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
    /// Median four-view sets per second, robot drawn, rendered two worlds at a time in one
    /// submission ([`isolate::render::Renderer::render_batch`], each its own renderer).
    pub view_sets_per_s_in_pairs: f64,
    /// What rendering in pairs gains over one submission a set, percent (median of the
    /// runs' ratios; negative: it loses).
    pub pairs_gain_pct: f64,
}

/// Renders the settled scene `frames` times per run, with the robot, without it, and with
/// the robot and the amodal pass, in rotating order (one warm-up round first).
pub fn bench_render(
    ctx: &isolate::gpu::GpuContext,
    scene: &Scene,
    size_px: u32,
    runs: usize,
    frames: usize,
) -> Result<RenderBenchReport, isolate::gpu::GpuError> {
    let (world, _) = World::settled(scene, PhysicsConfig::default());
    let with = world.snapshot();
    let without = with.without_robot();
    let new_renderer =
        || isolate::render::Renderer::new(ctx, size_px, isolate::render::Lighting::default());
    let (mut renderer, mut second) = (new_renderer()?, new_renderer()?);
    // Per timed run: the rates with the robot, without it, with the amodal pass, and in
    // pairs of worlds.
    let rounds = timed(runs, |run| {
        let mut rate = [0.0; 4];
        // Rotate which goes first, so none always follows another.
        for j in 0..4 {
            let k = (run + j) % 4;
            let t0 = Instant::now();
            let mut sets = 0;
            while sets < frames {
                match k {
                    0 => drop(std::hint::black_box(renderer.render(ctx, &with)?)),
                    1 => drop(std::hint::black_box(renderer.render(ctx, &without)?)),
                    2 => drop(std::hint::black_box(
                        renderer.render_with_amodal(ctx, &with)?,
                    )),
                    _ => {
                        let batch = &mut [(&mut renderer, &with), (&mut second, &with)];
                        drop(std::hint::black_box(
                            isolate::render::Renderer::render_batch(ctx, batch)?,
                        ));
                        sets += 1;
                    }
                }
                sets += 1;
            }
            rate[k] = sets as f64 / t0.elapsed().as_secs_f64();
        }
        Ok::<_, isolate::gpu::GpuError>(rate)
    })?;
    let of = |f: fn(&[f64; 4]) -> f64| rounds.iter().map(f).collect::<Vec<f64>>();
    let rates = Spread::of(&of(|r| r[0]));
    let rate_without = median(&of(|r| r[1]));
    let info = ctx.summary();
    Ok(RenderBenchReport {
        scene: scene.name.clone(),
        adapter: info.name.clone(),
        adapter_info: info,
        size_px,
        runs: rates.runs,
        frames_per_run: frames,
        view_sets_per_s: rates.median,
        view_sets_per_s_min: rates.min,
        view_sets_per_s_max: rates.max,
        ms_per_view_set: 1e3 / rates.median,
        view_sets_per_s_without_robot: rate_without,
        ms_per_view_set_without_robot: 1e3 / rate_without,
        robot_cost_pct: median(&of(|r| 100.0 * (r[1] / r[0] - 1.0))),
        view_sets_per_s_with_amodal: median(&of(|r| r[2])),
        amodal_cost_pct: median(&of(|r| 100.0 * (r[0] / r[2] - 1.0))),
        view_sets_per_s_in_pairs: median(&of(|r| r[3])),
        pairs_gain_pct: median(&of(|r| 100.0 * (r[3] / r[0] - 1.0))),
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
    pub(crate) noise_regions: usize,
}

/// Perceives the settled scene `frames` times per run; one warm-up run.
pub fn bench_perceive(
    ctx: &isolate::gpu::GpuContext,
    scene: &Scene,
    runs: usize,
    frames: usize,
) -> Result<PerceiveBenchReport, isolate::vision::VisionError> {
    let (world, _) = World::settled(scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let mut p = isolate::vision::Perceiver::new(
        ctx,
        isolate::scene::DEFAULT_SIZE_PX,
        isolate::render::Lighting::default(),
        isolate::vision::Thresholds::default(),
    )?;
    let mut noise_regions = 0;
    let rates = Spread::of(&timed(runs, |_| {
        let t0 = Instant::now();
        for _ in 0..frames {
            let (perception, _) = p.perceive(ctx, &snap)?;
            noise_regions = perception.noise.len();
        }
        Ok::<_, isolate::vision::VisionError>(frames as f64 / t0.elapsed().as_secs_f64())
    })?);
    Ok(PerceiveBenchReport {
        scene: scene.name.clone(),
        adapter: ctx.summary().name,
        runs: rates.runs,
        frames_per_run: frames,
        perceptions_per_s: rates.median,
        perceptions_per_s_min: rates.min,
        perceptions_per_s_max: rates.max,
        ms_per_perception: 1e3 / rates.median,
        noise_regions,
    })
}
