//! `isolate dataset` (generate or resume), `dataset merge`, `dataset export`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use crate::cli::{DatasetCommand, DatasetGenerateArgs, DatasetSub, ExportFormat};
use isolate::gpu::GpuContext;

pub(in crate::cli) fn cmd_dataset(cmd: DatasetCommand) -> anyhow::Result<ExitCode> {
    match cmd.sub {
        Some(DatasetSub::Merge { dirs, out, force }) => cmd_merge(&dirs, &out, force),
        Some(DatasetSub::Export {
            dir,
            format,
            out,
            shard_size,
            min_visible_px,
            force,
        }) => cmd_export(&dir, format, &out, shard_size, min_visible_px, force),
        None => cmd_generate(cmd.generate),
    }
}

/// `isolate dataset merge`.
fn cmd_merge(dirs: &[PathBuf], out: &Path, force: bool) -> anyhow::Result<ExitCode> {
    let m = isolate::dataset::merge(dirs, out, force)?;
    if m.already_merged {
        println!(
            "{} already holds these {} shards merged ({} samples, checksums verified); nothing written",
            out.display(),
            dirs.len(),
            m.samples
        );
    } else {
        println!(
            "merged {} shards: {} samples in {}",
            dirs.len(),
            m.samples,
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `isolate dataset export`.
fn cmd_export(
    dir: &Path,
    format: ExportFormat,
    out: &Path,
    shard_size: u64,
    min_visible_px: u64,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let options = isolate::dataset::ExportOptions {
        shard_size: shard_size as usize,
        min_visible_px,
    };
    let left_out = |n: usize| {
        if min_visible_px > 0 {
            format!(" ({n} annotations under {min_visible_px} visible pixels left out)")
        } else {
            String::new()
        }
    };
    if format == ExportFormat::Bop {
        anyhow::ensure!(
            min_visible_px == 0,
            "--min-visible-px {min_visible_px}: the BOP layout keeps every instance in view (scene_gt_info.json gives each its visib_fract, which BOP's tools filter by); leave it out with --format bop"
        );
        let summary = isolate::dataset::export_bop(dir, out, force)?;
        println!(
            "exported {} images of {} as BOP scenes into {} ({}, models)",
            summary.records,
            dir.display(),
            out.display(),
            summary.shards.join(", ")
        );
        return Ok(ExitCode::SUCCESS);
    }
    let labels = match format {
        ExportFormat::Webdataset | ExportFormat::Bop => None,
        ExportFormat::Yolo => Some(isolate::dataset::YoloLabels::Boxes),
        ExportFormat::YoloSeg => Some(isolate::dataset::YoloLabels::Polygons),
    };
    if let Some(labels) = labels {
        let summary = isolate::dataset::export_yolo(dir, out, labels, &options, force)?;
        println!(
            "exported {} images of {} with YOLO {} into {} ({}){}",
            summary.records,
            dir.display(),
            match labels {
                isolate::dataset::YoloLabels::Boxes => "boxes",
                isolate::dataset::YoloLabels::Polygons => "polygons",
            },
            out.display(),
            summary.shards.join(", "),
            left_out(summary.left_out)
        );
        return Ok(ExitCode::SUCCESS);
    }
    let summary = isolate::dataset::export_webdataset(dir, out, &options, force)?;
    println!(
        "exported {} records of {} into {} WebDataset shards in {}{}",
        summary.records,
        dir.display(),
        summary.shards.len(),
        out.display(),
        left_out(summary.left_out)
    );
    Ok(ExitCode::SUCCESS)
}

/// `isolate dataset` (generate or resume).
fn cmd_generate(g: DatasetGenerateArgs) -> anyhow::Result<ExitCode> {
    use isolate::dataset::{generate, DatasetArgs};
    let scenes = g
        .scenes
        .context("--scenes N is required (or use `isolate dataset merge`)")?;
    let out = g.out.context("--out DIR is required")?;
    let args = DatasetArgs {
        scenes,
        seed: g.seed,
        planner: g.planner.into(),
        states: if g.every_step {
            isolate::dataset::States::ALL
        } else {
            g.states
        },
        size_px: g.size,
        rle: g.rle.into(),
        split: g.split,
        amodal: g.amodal,
        normals: g.normals,
        nocs: g.nocs,
        depth_noise_mm: g.depth_noise_mm,
        distractors: g.distractors,
        rerun: g.rerun,
        appearance: g.appearance.into(),
    };
    let ctx = GpuContext::new(g.adapter.adapter.into())?;
    let progress = crate::cli::progress_bar(scenes as u64, "samples");
    let summary = generate(&ctx, &args, g.shard, &out, g.force, &|p| {
        progress.set_length(p.total as u64);
        progress.set_position(p.done as u64);
    })?;
    progress.finish_and_clear();
    for (k, why) in &summary.redone {
        eprintln!("warning: sample {k:06} failed its checksums ({why}); written again");
    }
    let made = summary.samples - summary.resumed;
    println!(
        "{} samples ({} resumed), {} images, {:.1} s, {:.2} samples/s -> {}",
        summary.samples,
        summary.resumed,
        summary.images,
        summary.seconds,
        made as f64 / summary.seconds.max(1e-9),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
