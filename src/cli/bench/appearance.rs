//! What the randomised appearance costs and what it does to the planner's segmentation
//! (`isolate bench appearance`).
//!
//! - Segmentation: for each of the first `samples` dataset samples (seed 1), drawn once
//!   plain and once randomised (the same scene, light, table and cameras; the randomised one
//!   adds its materials, lights and camera response), the settled scene's top view is
//!   segmented exactly as the planner segments it (GPU, default thresholds, the top camera
//!   the planner uses) and every pixel's label is compared with the instance IDs: interest,
//!   noise, or anything else (table, background, robot, distractors). The IoU per class is
//!   pooled over all samples' pixels.
//! - Throughput: a dataset of `dataset_samples` samples generated plain, randomised, and
//!   randomised with normals and object coordinates, in turn, `runs` times, images per
//!   second each.

use isolate::dataset::{generate, sample_spec, AppearanceMode, DatasetArgs, DatasetError};
use isolate::gpu::GpuContext;
use isolate::physics::{PhysicsConfig, World};
use isolate::planner::PlannerKind;
use isolate::render::ID_FIRST_BRICK;
use isolate::scene::Role;
use isolate::vision::{Label, Perceiver, Thresholds};

use super::memory::BenchError;
use super::Spread;

/// Pixel IoU of one appearance.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SegmentationAccuracy {
    /// The appearance.
    pub appearance: AppearanceMode,
    /// Samples (top views) compared.
    pub samples: usize,
    /// IoU of the label `other` (table, background, robot, distractors), pooled.
    pub iou_other: f64,
    /// IoU of the object of interest, pooled.
    pub iou_interest: f64,
    /// IoU of the noise, pooled.
    pub iou_noise: f64,
    /// The lowest interest IoU of one sample.
    pub iou_interest_worst_sample: f64,
    /// Samples whose object of interest got no pixel at all.
    pub interest_missed: usize,
}

/// One configuration's dataset throughput.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AppearanceRun {
    /// "plain", "randomised", "randomised+normals+nocs".
    pub config: String,
    /// Images per second over the runs.
    pub images_per_s: Spread,
    /// Images a run writes.
    pub images: usize,
}

/// The report of `isolate bench appearance`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AppearanceBenchReport {
    /// The adapter.
    pub adapter: String,
    /// Threads generating the datasets.
    pub threads: usize,
    /// Planner of the datasets' episodes.
    pub planner: PlannerKind,
    /// Samples of each timed dataset.
    pub dataset_samples: usize,
    /// Plain, then randomised.
    pub segmentation: Vec<SegmentationAccuracy>,
    /// Plain, randomised, randomised with normals and object coordinates.
    pub throughput: Vec<AppearanceRun>,
    /// Randomised images per second over plain's, medians (1: free).
    pub randomised_over_plain: f64,
}

/// Measures the segmentation on `samples` top views of each appearance, then the
/// throughput of datasets of `dataset_samples` samples by `planner`, `runs` times.
pub fn bench_appearance(
    ctx: &GpuContext,
    samples: usize,
    dataset_samples: usize,
    runs: usize,
    planner: PlannerKind,
) -> Result<AppearanceBenchReport, BenchError> {
    let segmentation = [AppearanceMode::Plain, AppearanceMode::Randomised]
        .into_iter()
        .map(|mode| segmentation_accuracy(ctx, samples, mode))
        .collect::<Result<Vec<_>, _>>()?;
    let configs: [(&str, AppearanceMode, bool); 3] = [
        ("plain", AppearanceMode::Plain, false),
        ("randomised", AppearanceMode::Randomised, false),
        ("randomised+normals+nocs", AppearanceMode::Randomised, true),
    ];
    let mut rates = vec![Vec::new(); configs.len()];
    let mut images = vec![0; configs.len()];
    // Alternating, so that a slow minute of a shared machine falls on every configuration.
    for _ in 0..runs.max(1) {
        for (k, &(name, mode, layers)) in configs.iter().enumerate() {
            let mut args = DatasetArgs::new(dataset_samples, 1, planner);
            args.appearance = mode;
            args.normals = layers;
            args.nocs = layers;
            let dir = std::env::temp_dir().join(format!(
                "isolate-bench-appearance-{}-{name}",
                std::process::id()
            ));
            let result = generate(ctx, &args, None, &dir, true, &|_| {});
            let _ = std::fs::remove_dir_all(&dir);
            let summary = result?;
            rates[k].push(summary.images as f64 / summary.seconds);
            images[k] = summary.images;
        }
    }
    let throughput: Vec<AppearanceRun> = configs
        .iter()
        .zip(rates.iter().zip(images))
        .map(|(&(name, _, _), (r, images))| AppearanceRun {
            config: name.to_string(),
            images_per_s: Spread::of(r),
            images,
        })
        .collect();
    let randomised_over_plain =
        throughput[1].images_per_s.median / throughput[0].images_per_s.median;
    Ok(AppearanceBenchReport {
        adapter: ctx.summary().name,
        threads: rayon::current_num_threads(),
        planner,
        dataset_samples,
        segmentation,
        throughput,
        randomised_over_plain,
    })
}

/// The class of a pixel with instance ID `id`: what the segmentation should call it.
fn truth(id: u32, roles: &[Role]) -> Label {
    let brick = id.checked_sub(ID_FIRST_BRICK).map(|i| i as usize);
    match brick.and_then(|i| roles.get(i)) {
        Some(Role::Interest) => Label::Interest,
        Some(Role::Noise) => Label::Noise,
        _ => Label::Background,
    }
}

fn segmentation_accuracy(
    ctx: &GpuContext,
    samples: usize,
    mode: AppearanceMode,
) -> Result<SegmentationAccuracy, BenchError> {
    let mut args = DatasetArgs::new(samples.max(1), 1, PlannerKind::Naive);
    args.appearance = mode;
    let first = sample_spec(&args, 0)?;
    let mut perceiver = Perceiver::new(ctx, args.size_px, first.lighting, Thresholds::default())
        .map_err(DatasetError::from)?;
    // [intersection, union] per label, pooled.
    let mut pooled = [[0u64; 2]; 3];
    let (mut worst, mut missed) = (f64::INFINITY, 0);
    for index in 0..samples {
        let spec = sample_spec(&args, index)?;
        let (world, _) = World::settled(&spec.scene, PhysicsConfig::default());
        let snapshot = world.snapshot();
        perceiver.renderer_mut().set_lighting(spec.lighting);
        perceiver.set_appearance(spec.appearance.clone());
        let (_, labels) = perceiver
            .perceive(ctx, &snapshot)
            .map_err(DatasetError::from)?;
        let views = perceiver
            .renderer_mut()
            .render(ctx, &snapshot)
            .map_err(DatasetError::from)?;
        let roles: Vec<Role> = spec.scene.bricks.iter().map(|b| b.role).collect();
        let mut sample = [[0u64; 2]; 3];
        for (&id, &seen) in views.views[0].ids.iter().zip(&labels.labels) {
            let want = truth(id, &roles);
            for (k, counts) in sample.iter_mut().enumerate() {
                let (a, b) = (want as usize == k, seen as usize == k);
                counts[0] += (a && b) as u64;
                counts[1] += (a || b) as u64;
            }
        }
        for k in 0..3 {
            pooled[k][0] += sample[k][0];
            pooled[k][1] += sample[k][1];
        }
        let interest = sample[Label::Interest as usize];
        if interest[0] == 0 {
            missed += 1;
        }
        worst = worst.min(interest[0] as f64 / interest[1].max(1) as f64);
    }
    let iou = |k: Label| {
        let [i, u] = pooled[k as usize];
        i as f64 / u.max(1) as f64
    };
    Ok(SegmentationAccuracy {
        appearance: mode,
        samples,
        iou_other: iou(Label::Background),
        iou_interest: iou(Label::Interest),
        iou_noise: iou(Label::Noise),
        iou_interest_worst_sample: if samples == 0 { f64::NAN } else { worst },
        interest_missed: missed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_are_classed_by_their_brick_role() {
        let roles = [Role::Noise, Role::Interest, Role::Distractor];
        assert_eq!(truth(0, &roles), Label::Background);
        assert_eq!(truth(1, &roles), Label::Background);
        assert_eq!(truth(ID_FIRST_BRICK, &roles), Label::Noise);
        assert_eq!(truth(ID_FIRST_BRICK + 1, &roles), Label::Interest);
        assert_eq!(truth(ID_FIRST_BRICK + 2, &roles), Label::Background);
        assert_eq!(truth(0xFF00, &roles), Label::Background);
    }
}
