//! The arguments of every command (their definitions only; the commands are elsewhere).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use isolate::scene::generate;

use super::values::{
    AdapterArg, AppearanceArg, FamiliesArg, LostPolicyArg, PatternArg, PlannerArg, RleArg, TierArg,
};

/// `isolate dataset ...`: generate, or `merge`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DatasetCommand {
    /// `merge`: shard outputs into one dataset.
    #[command(subcommand)]
    pub sub: Option<DatasetSub>,
    /// Generation arguments.
    #[command(flatten)]
    pub generate: DatasetGenerateArgs,
}

/// Subcommands of `isolate dataset`.
#[derive(Debug, Subcommand)]
pub enum DatasetSub {
    /// Merge shard outputs (made with the same arguments) into one dataset, equal to an
    /// unsharded run.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged dataset's folder.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite a non-empty --out.
        #[arg(long)]
        force: bool,
    },
    /// Export a finished dataset in another layout: WebDataset tar shards (a record per
    /// image: colour, IDs, depth, JSON), to stream it at scale; ultralytics YOLO's
    /// images, labels and data.yaml (boxes or instance polygons); or BOP's scenes and
    /// models for 6D pose estimation.
    Export {
        /// The dataset's folder.
        dir: PathBuf,
        /// The layout.
        #[arg(long, value_enum, default_value_t = ExportFormat::Webdataset)]
        format: ExportFormat,
        /// The export's folder.
        #[arg(long)]
        out: PathBuf,
        /// Records (images) per shard (WebDataset only).
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
        shard_size: u64,
        /// Leave out the annotations of instances with fewer visible pixels than this
        /// (slivers at an image's edge or behind another brick; `area` is the visible pixel
        /// count). 0 keeps every annotation. WebDataset and YOLO only: BOP keeps every
        /// instance, with its `visib_fract`.
        #[arg(long, value_name = "PIXELS", default_value_t = 0)]
        min_visible_px: u64,
        /// Replace an earlier export in --out.
        #[arg(long)]
        force: bool,
    },
}

/// Layouts `isolate dataset export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// WebDataset tar shards.
    Webdataset,
    /// ultralytics YOLO, detection: `class cx cy w h` labels and data.yaml.
    Yolo,
    /// ultralytics YOLO, segmentation: `class x1 y1 x2 y2 ...` polygons and data.yaml.
    YoloSeg,
    /// BOP (6D pose): scenes with rgb, depth, masks and scene_camera/gt/gt_info.json, and
    /// the objects' models (needs a dataset made with --amodal).
    Bop,
}

/// Arguments of `isolate dataset` (generation).
#[derive(Debug, Args)]
pub struct DatasetGenerateArgs {
    /// Number of samples (random scenes, an episode each; 1 to 1,000,000).
    #[arg(long)]
    pub scenes: Option<usize>,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder; an interrupted run resumes when given the same arguments.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Planner of the episodes.
    #[arg(long, value_enum, default_value_t = PlannerArg::Lookahead)]
    pub planner: PlannerArg,
    /// The states of each episode to write, comma-separated: initial, pushes (every later
    /// state before a push), final (after the last push, often the object of interest alone).
    #[arg(long, default_value = "initial,pushes", value_name = "LIST")]
    pub states: isolate::dataset::States,
    /// Every state, the final one included: `--states initial,pushes,final`.
    #[arg(long, conflicts_with = "states")]
    pub every_step: bool,
    /// How masks' RLE `counts` are written: a list of numbers, or COCO's compressed string
    /// (for `pycocotools.mask.decode` and Detectron2's `bitmask` masks).
    #[arg(long, value_enum, default_value_t = RleArg::Uncompressed)]
    pub rle: RleArg,
    /// Train, validation and test shares of the samples, such as 0.8,0.1,0.1 (whole
    /// samples, drawn from the seed and each sample's index): annotations/train.json,
    /// val.json, test.json instead of one annotations.json.
    #[arg(long, value_name = "TRAIN,VAL,TEST")]
    pub split: Option<isolate::dataset::Split>,
    /// Also write each instance's amodal (unoccluded) mask and box.
    #[arg(long)]
    pub amodal: bool,
    /// Also write each view's surface normals in the camera frame (`-normals.png`, 16-bit
    /// RGB, (n + 1) / 2) for the bricks and the table.
    #[arg(long)]
    pub normals: bool,
    /// Also write each view's object coordinates (`-nocs.png`, 16-bit RGB): every brick
    /// pixel's point in its brick's frame, normalised by its box to 0-1, as NOCS does.
    #[arg(long)]
    pub nocs: bool,
    /// Gaussian noise added to the depth images, standard deviation in millimetres (0-100;
    /// 0: none).
    #[arg(long, default_value_t = 0.0, value_name = "MM")]
    pub depth_noise_mm: f64,
    /// The most distractors a sample gets (0 to this many each): other Duplo shapes in
    /// other colours (COCO category `distractor`), which the planners do not see.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub distractors: usize,
    /// How the samples look. plain (the default) keeps datasets made before appearances
    /// existed byte for byte, and a resumed one as it began; randomised draws materials,
    /// lights and a camera response per sample (the dataset card lists the ranges), for
    /// detectors meant for real cameras.
    #[arg(long, value_enum, default_value_t = AppearanceArg::Plain)]
    pub appearance: AppearanceArg,
    /// Also write each sample's rerun recording (samples/NNNNNN/recording.rrd: its views as
    /// its images show them, the arm's motion, each push). Needs the `rerun` feature.
    #[arg(long)]
    pub rerun: bool,
    /// Take the samples with index % N == K (K from 0; N at most 100,000 and at most
    /// --scenes), for array jobs.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<isolate::dataset::Shard>,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = isolate::scene::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Start over in an --out that holds another dataset.
    #[arg(long)]
    pub force: bool,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Adapter choice, on every command that renders.
#[derive(Debug, Args, Clone, Copy)]
pub struct AdapterArgs {
    /// auto: a GPU if there is one, else software; gpu: a GPU only; software: a CPU
    /// adapter such as lavapipe only. WGPU_BACKEND, WGPU_ADAPTER_NAME and WGPU_POWER_PREF
    /// are honoured.
    #[arg(long, value_enum, default_value_t = AdapterArg::Auto)]
    pub adapter: AdapterArg,
}

/// Arguments of `isolate doctor`.
#[derive(Debug, clap::Args)]
pub struct DoctorArgs {
    /// Print one JSON object (`format` "isolate-doctor/1") instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Arguments of `isolate perceive`.
#[derive(Debug, Args)]
pub struct PerceiveArgs {
    /// The scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Print one JSON object (`interest`, `noise`, `brick_area_px`).
    #[arg(long)]
    pub json: bool,
    /// Also write labels.png, overlay.png and perception.json into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite existing files in --out.
    #[arg(long)]
    pub force: bool,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = isolate::scene::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Arguments of `isolate render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "render")]
    pub out: PathBuf,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = isolate::scene::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Overwrite existing files.
    #[arg(long)]
    pub force: bool,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Which planners `isolate run` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerChoice {
    /// The paper's rule.
    Paper,
    /// One object at a time.
    Naive,
    /// Ours.
    Lookahead,
    /// All three.
    All,
}

/// Arguments of `isolate run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Planner(s) to run.
    #[arg(long, value_enum, default_value_t = PlannerChoice::All)]
    pub planner: PlannerChoice,
    /// Scene files or folders of them (default: the ten embedded paper configurations).
    #[arg(long = "scene", value_name = "FILE|DIR")]
    pub scenes: Vec<PathBuf>,
    /// Write results.json, report.md, charts, animations and a contact sheet here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write into a non-empty --out folder.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write a rerun recording of every episode to FILE (one recording each, named
    /// scene/planner: the views, the world in 3D with the arm moving, each push); inside
    /// --out it is one of the run's files, elsewhere --force replaces an existing FILE.
    /// Needs a build with the `rerun` feature.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
    /// After a lost object: remove the nearest noise brick by hand (the paper) or keep it.
    #[arg(long, value_enum, default_value_t = LostPolicyArg::Remove)]
    pub lost_policy: LostPolicyArg,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// `isolate scenes ...`.
#[derive(Debug, Subcommand)]
pub enum ScenesCommand {
    /// Write the paper's ten configurations (paper-01.json .. paper-10.json) into DIR.
    Write {
        /// Target folder (created if missing).
        dir: PathBuf,
        /// Seed of the generator.
        #[arg(long, default_value_t = generate::PAPER_SEED)]
        seed: u64,
        /// Overwrite existing files.
        #[arg(long)]
        force: bool,
    },
    /// Check scene files; report every problem in each. Exit 0 only when all are valid.
    Validate {
        /// The files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Draw a scene suite (families of clutter, for judging planners on scenes they were
    /// not tuned on) into DIR: `<tier>-<family>-<seed>.json`, scene i of family i mod the
    /// families' count (9 classic, 7 grown).
    Suite {
        /// Target folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// How hard.
        #[arg(long, value_enum)]
        tier: TierArg,
        /// Which families.
        #[arg(long, value_enum, default_value = "classic")]
        families: FamiliesArg,
        /// The first scene's seed (scene i has seed S + i). Development seeds: 0 up to
        /// 99,999; test seeds (report only, never tune): from 1,000,000.
        #[arg(long)]
        seed: u64,
        /// Number of scenes (1-10,000).
        #[arg(long, default_value_t = 90)]
        count: usize,
        /// Overwrite existing files.
        #[arg(long)]
        force: bool,
    },
    /// Generate a random scene and print it (or write it with --out).
    Random {
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Number of bricks, the object of interest included (2-40).
        #[arg(long, default_value_t = 18)]
        bricks: usize,
        /// Clutter pattern.
        #[arg(long, value_enum, default_value_t = PatternArg::Radial)]
        pattern: PatternArg,
        /// Write to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing --out file.
        #[arg(long)]
        force: bool,
    },
}

/// `isolate bench [--json] [--runs N] [--adapter ...] <benchmark>`: the flags every
/// benchmark shares (given before or after the benchmark's name), then which one.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The shared flags.
    #[command(flatten)]
    pub common: BenchCommon,
    /// Which benchmark.
    #[command(subcommand)]
    pub which: BenchCommand,
}

/// The flags of every benchmark.
#[derive(Debug, Args, Clone, Copy)]
pub struct BenchCommon {
    /// Print one JSON object (`format` "isolate-bench/1", `bench` naming which).
    #[arg(long, global = true)]
    pub json: bool,
    /// Timed runs after one warm-up, of the benchmarks that time runs (default 7 for
    /// physics, 5 for episode, perceive and render; 1 to 1000); the median is reported.
    #[arg(long, global = true, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub runs: Option<u64>,
    /// auto: a GPU if there is one, else software; gpu: a GPU only; software: a CPU
    /// adapter such as lavapipe only (every benchmark but physics renders).
    #[arg(long, global = true, value_enum)]
    pub adapter: Option<AdapterArg>,
}

impl BenchCommand {
    /// The benchmark's name, as `bench` in its JSON.
    pub fn name(&self) -> &'static str {
        match self {
            BenchCommand::Physics { .. } => "physics",
            BenchCommand::Episode => "episode",
            BenchCommand::Dataset { .. } => "dataset",
            BenchCommand::Planners { .. } => "planners",
            BenchCommand::Memory { .. } => "memory",
            BenchCommand::Perceive { .. } => "perceive",
            BenchCommand::Render { .. } => "render",
            BenchCommand::Profile { .. } => "profile",
            BenchCommand::PerceptionError { .. } => "perception-error",
            BenchCommand::Appearance { .. } => "appearance",
        }
    }

    /// The timed runs when `--runs` is not given; None for a benchmark that times one run.
    pub fn default_runs(&self) -> Option<u64> {
        match self {
            BenchCommand::Physics { .. } => Some(7),
            BenchCommand::Appearance { .. } => Some(3),
            BenchCommand::Episode | BenchCommand::Perceive { .. } | BenchCommand::Render { .. } => {
                Some(5)
            }
            BenchCommand::Dataset { .. }
            | BenchCommand::Planners { .. }
            | BenchCommand::Memory { .. }
            | BenchCommand::Profile { .. }
            | BenchCommand::PerceptionError { .. } => None,
        }
    }

    /// Whether it renders (and so takes `--adapter`).
    pub fn renders(&self) -> bool {
        !matches!(self, BenchCommand::Physics { .. })
    }
}

/// `isolate bench ...`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// One 0.36 m sweep at 0.05 m/s through paper-01: wall time, steps/s, real-time factor.
    Physics {
        /// Time step in seconds (default: the program's).
        #[arg(long)]
        dt: Option<f32>,
    },
    /// The peer benchmark's episode: 10 pushes of 5.6 s at 0.1 m/s with a top perception
    /// before each and the evaluation renders at the end (57 s simulated), paper-01.
    Episode,
    /// Dataset generation: episodes per second with all files written (the dataset's
    /// defaults), both cores used, for each planner in turn, resident memory along the way,
    /// and the final step's peak.
    Dataset {
        /// Samples to generate (1 to 100,000).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        samples: u64,
        /// Planners of the episodes, comma-separated: each makes the same samples in turn,
        /// side by side in one run (the dataset's default planner first).
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "lookahead,paper,naive"
        )]
        planner: Vec<PlannerArg>,
    },
    /// Planners side by side on scene suites (`isolate scenes suite`): per tier and
    /// family, isolated count with its 95 % Wilson interval, success, failure,
    /// manipulations per object, minutes, accidents, lost objects and planning time per
    /// push.
    Planners {
        /// Suite folders (or scene files); scenes named `<tier>-<family>-<seed>` are
        /// grouped by family, any other as `other`.
        #[arg(long, required = true, value_name = "DIR")]
        suite: Vec<PathBuf>,
        /// Planners, comma-separated.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "lookahead,paper,naive"
        )]
        planner: Vec<PlannerArg>,
        /// After a lost object.
        #[arg(long, value_enum, default_value_t = LostPolicyArg::Remove)]
        lost_policy: LostPolicyArg,
    },
    /// The perception's error against the ground truth of each settled scene: every
    /// estimated brick's centre, yaw, stack height and levels, and each region's brick
    /// count, by distance from the top camera and by crowding (what the lookahead's worst
    /// case must cover).
    PerceptionError {
        /// Suite folders (or scene files), settled one after another.
        #[arg(long, required = true, value_name = "DIR")]
        suite: Vec<PathBuf>,
        /// Top view size in pixels.
        #[arg(long, default_value_t = isolate::scene::DEFAULT_SIZE_PX)]
        size: u32,
        /// Also draw the errors against the distance from the camera into this PNG.
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
        /// Replace --plot's file.
        #[arg(long)]
        force: bool,
    },
    /// The randomised appearance: the planner's segmentation on plain and randomised top
    /// views (pixel IoU per class against the instance IDs, over --samples dataset samples),
    /// and dataset images per second plain, randomised, and randomised with --normals
    /// --nocs, side by side (--runs times each, alternating).
    Appearance {
        /// Samples whose top views are segmented, each appearance (1 to 10,000).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=10_000))]
        samples: u64,
        /// Samples of each timed dataset (1 to 10,000).
        #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u64).range(1..=10_000))]
        dataset_samples: u64,
        /// Planner of the timed datasets' episodes.
        #[arg(long, value_enum, default_value_t = PlannerArg::Lookahead)]
        planner: PlannerArg,
    },
    /// Resident memory of `isolate run`'s episode loop after 100 episodes and after
    /// --episodes (the ten paper configurations over and over), with --out's files written
    /// into a temporary folder or without.
    Memory {
        /// Episodes to run (100 to 100,000).
        #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u64).range(100..=100_000))]
        episodes: u64,
        /// Planner of the episodes.
        #[arg(long, value_enum, default_value_t = PlannerArg::Paper)]
        planner: PlannerArg,
        /// Write the run's files (animations, final views, results.jsonl) as `--out` does.
        #[arg(long)]
        out: bool,
    },
    /// Perceptions per second (top render + GPU segmentation + readback + regions), paper-01
    /// or --scene.
    Perceive {
        /// Scene to perceive, settled first (default: the embedded paper-01).
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// Perceptions per run (1 to 100,000).
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        frames: u64,
    },
    /// Where `isolate run`'s episodes spend their wall time (the program's own timers): the
    /// physics by phase and settling, perception, planning, the views and their quality;
    /// the ten paper configurations one after another on one thread, per planner.
    Profile {
        /// Planners, comma-separated.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "lookahead,paper,naive"
        )]
        planner: Vec<PlannerArg>,
        /// Record the per-push frames `isolate run --out` draws, as it does.
        #[arg(long)]
        with_frames: bool,
    },
    /// Four-view sets per second (colour + IDs + depth, readback included), paper-01 or
    /// --scene, with the robot and without it in alternating runs.
    Render {
        /// Scene to render, settled first (default: the embedded paper-01).
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// View sets per run (1 to 100,000).
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        frames: u64,
        /// Image size in pixels.
        #[arg(long, default_value_t = isolate::scene::DEFAULT_SIZE_PX)]
        size: u32,
    },
}

/// Arguments of `isolate robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// The scene whose robot to describe (default: the paper's setup).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write reach.png (the reach over the table and the effective workspace) and
    /// robot.json into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the robot as a URDF to this file (the youBot as simulated: links, joints,
    /// limits, speeds, collision and visual shapes, standing where the scene puts it), for
    /// PyBullet, rerun or ROS.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Overwrite existing files in --out, and an existing --urdf file.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `isolate compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The baseline: the JSON of `isolate run --json` (or a run's results.json).
    pub baseline: PathBuf,
    /// The result to check against it.
    pub current: PathBuf,
    /// How much worse a metric may be, absolute, in its unit: `VALUE` for every metric,
    /// `METRIC=VALUE` for one (repeatable; metrics: success_pct, failure_pct,
    /// manipulations_per_object, seconds_per_manipulation, robot_time_s, isolated_count).
    #[arg(long, value_name = "[METRIC=]VALUE")]
    pub tolerance: Vec<String>,
    /// Print the comparison as JSON (`isolate-compare/1`) instead of the table.
    #[arg(long)]
    pub json: bool,
}
