//! The command line: the argument definitions ([`args`], like ripgrep's flags), one function
//! per command (`commands`, `bench`), and the dispatch between them.
//!
//! Exit codes: 0 success; 1 the command ran and found a problem it was asked to look for
//! (an invalid scene under `scenes validate`); 2 an error (bad arguments, unreadable or
//! invalid input, a file that cannot be written); killed by SIGPIPE (141 in a shell) when
//! standard output is closed early, as `| head` does.

pub mod args;
mod bench;
mod commands;
mod progress;
mod values;

use std::path::Path;
use std::process::ExitCode;

use anyhow::{bail, Context};
use clap::{Parser, Subcommand};

pub use args::{
    BenchArgs, BenchCommand, CompareArgs, DatasetCommand, DatasetGenerateArgs, DatasetSub,
    DoctorArgs, ExportFormat, PerceiveArgs, PlannerChoice, RenderArgs, RobotArgs, RunArgs,
    ScenesCommand,
};

use bench::cmd_bench;
use commands::{
    cmd_compare, cmd_dataset, cmd_doctor, cmd_perceive, cmd_render, cmd_robot, cmd_run,
    cmd_scenes_random, cmd_scenes_suite, cmd_scenes_validate, cmd_scenes_write,
};

use isolate::scene::Scene;

/// Object isolation by pushing, seen through simulated cameras.
#[derive(Debug, Parser)]
#[command(name = "isolate", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Isolation episodes: every planner on the paper's ten configurations by default, with
    /// the paper's metrics and its published figures beside ours.
    Run(RunArgs),
    /// Write, validate and generate scene files.
    #[command(subcommand)]
    Scenes(ScenesCommand),
    /// Settle a scene and render the four camera views (colour, IDs, depth, cameras.json).
    Render(RenderArgs),
    /// Settle a scene, render and segment the top view, and print the regions the planner sees.
    Perceive(PerceiveArgs),
    /// Report the GPU adapter, its limits and a timed smoke render, for bug reports.
    Doctor(DoctorArgs),
    /// Generate a training-image dataset (COCO annotations), or merge shards of one.
    Dataset(DatasetCommand),
    /// The robot: its placement, joint limits, reach and effective workspace, and a
    /// picture of the reach over the table.
    Robot(RobotArgs),
    /// Measure speed; figures, not pass/fail.
    Bench(BenchArgs),
    /// Compare two `isolate run --json` results per planner and metric; exit 1 when the
    /// current one is worse than the baseline past the tolerance (a CI regression gate).
    Compare(CompareArgs),
}

/// Restores the default action of SIGPIPE (the Rust runtime ignores it, so that a write to
/// a closed pipe returns an error; `println!` turns that error into a panic, exit 101).
/// With the default, a closed stdout ends the process at once, silently, with the status
/// every Unix filter has then (128 + 13 in a shell). Files are written atomically, so none
/// is left half-written; call it once at start.
pub fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with SIG_DFL installs no handler code; it only changes the action
    // the kernel takes, and it is called before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(args) => cmd_run(&args),
        Command::Compare(args) => cmd_compare(&args),
        Command::Scenes(ScenesCommand::Write { dir, seed, force }) => {
            cmd_scenes_write(&dir, seed, force)
        }
        Command::Scenes(ScenesCommand::Validate { files }) => cmd_scenes_validate(&files),
        Command::Scenes(ScenesCommand::Suite {
            out,
            tier,
            families,
            seed,
            count,
            force,
        }) => cmd_scenes_suite(&out, families.into(), tier.into(), seed, count, force),
        Command::Scenes(ScenesCommand::Random {
            seed,
            bricks,
            pattern,
            out,
            force,
        }) => cmd_scenes_random(seed, bricks, pattern.into(), out.as_deref(), force),
        Command::Bench(args) => cmd_bench(&args),
        Command::Render(args) => cmd_render(&args),
        Command::Robot(args) => cmd_robot(&args),
        Command::Doctor(args) => cmd_doctor(args.json, args.adapter.adapter.into()),
        Command::Perceive(args) => cmd_perceive(&args),
        Command::Dataset(cmd) => cmd_dataset(cmd),
    }
}

pub(crate) fn check_size(size: u32) -> anyhow::Result<()> {
    if !isolate::scene::SIZE_RANGE_PX.contains(&size) {
        bail!("--size {size}: images must be 32 to 1024 pixels");
    }
    Ok(())
}

/// The scene file a benchmark was given, else the embedded paper-01.
pub(crate) fn bench_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    match path {
        Some(path) => Ok(Scene::load(path)?),
        None => paper_01(),
    }
}

/// The embedded paper-01, the scene every benchmark uses by default.
pub(crate) fn paper_01() -> anyhow::Result<Scene> {
    let (name, scene) = isolate::paper_scenes()
        .into_iter()
        .next()
        .context("no embedded paper scene")?;
    scene.with_context(|| format!("embedded scene {name}"))
}

/// The progress of `len` `what` on standard error (see [`progress::Progress`]).
pub(crate) fn progress_bar(len: u64, what: &str) -> progress::Progress {
    progress::Progress::new(len, what)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_printed_chain_says_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        // Context over a library error that hands its cause on (and does not print it).
        let err = anyhow::Error::new(isolate::scene::SceneError::Io {
            path: "a.json".into(),
            source: io,
        })
        .context("loading the scene");
        assert_eq!(
            format!("{err:#}"),
            "loading the scene: a.json: no such file"
        );
    }
}
