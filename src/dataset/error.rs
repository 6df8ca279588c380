//! The errors of the dataset commands: each names the file, folder, sample or flag at
//! fault, and keeps its cause.

use std::path::PathBuf;

use crate::episode::EpisodeError;
use crate::gpu::GpuError;

use super::merge;

/// Errors of dataset generation.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A sample's recording could not be made.
    #[error("sample {sample}: the recording")]
    Record {
        /// The sample.
        sample: usize,
        /// The cause.
        #[source]
        source: crate::record::RecordError,
    },
    /// A file could not be read or written (a full disk shows here).
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The output folder holds a dataset made with other arguments.
    #[error("{} holds a dataset made with other arguments ({found}); use another --out, the same arguments to resume (or a larger --scenes to add samples), or --force to start over", path.display())]
    OtherArguments {
        /// The folder.
        path: PathBuf,
        /// What it was made with.
        found: String,
    },
    /// A file of the dataset could not be read (not a regular file, a symlink, too large).
    #[error(transparent)]
    Read(#[from] crate::fsutil::ReadError),
    /// The output folder refused (another process holds it, or it holds a user's files).
    #[error(transparent)]
    Output(#[from] crate::fsutil::OutputError),
    /// A file's contents could not be serialised.
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
    /// An argument out of its range.
    #[error(transparent)]
    Argument(#[from] ArgumentError),
    /// A folder given as a dataset is not one.
    #[error("{}: {why}", path.display())]
    NotADataset {
        /// The folder.
        path: PathBuf,
        /// What it lacks.
        why: NotADataset,
    },
    /// A sample's scene could not be drawn or breaks the format.
    #[error("sample {index}")]
    SampleScene {
        /// The sample.
        index: usize,
        /// The cause.
        #[source]
        source: crate::scene::SceneError,
    },
    /// Shards that do not belong together.
    #[error("cannot merge")]
    Merge(#[from] merge::MergeError),
    /// An episode failed.
    #[error("sample {sample}")]
    Episode {
        /// The sample.
        sample: usize,
        /// The cause.
        #[source]
        source: Box<EpisodeError>,
    },
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A perceiver could not be made for a sample's episode.
    #[error("making a perceiver")]
    Vision(#[from] crate::vision::VisionError),
    /// An image could not be encoded.
    #[error("{}: encoding failed", path.display())]
    Encode {
        /// The file it was for.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A sample a command needs is not there.
    #[error("{} is missing", path.display())]
    SampleMissing {
        /// The sample's folder.
        path: PathBuf,
    },
    /// A sample fails its checksums.
    #[error("{} fails its checksums ({why}); resume the dataset to write it again", path.display())]
    SampleCorrupt {
        /// The sample's folder.
        path: PathBuf,
        /// What fails.
        why: String,
    },
    /// A file could not be parsed.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// An argument of a dataset command out of its range (the messages name the flag).
#[derive(Debug, thiserror::Error)]
pub enum ArgumentError {
    /// No sample asked for.
    #[error("--scenes must be at least 1")]
    NoScenes,
    /// More samples than a dataset may hold.
    #[error("--scenes {0}: at most {max} samples a dataset (its annotations are read whole; shard a larger run with --shard and merge)", max = super::MAX_SCENES)]
    TooManyScenes(usize),
    /// More shards than samples, or than an array job has tasks.
    #[error("--shard {index}/{count}: {why}")]
    Shards {
        /// The shard.
        index: usize,
        /// How many shards.
        count: usize,
        /// What is wrong.
        why: String,
    },
    /// `--rerun` in a build without recordings.
    #[error("--rerun: {0}")]
    RerunNotBuilt(crate::record::RecordError),
    /// The depth noise out of range.
    #[error("--depth-noise-mm {0}: the noise's standard deviation must be 0 to 100 mm")]
    DepthNoise(f64),
    /// Too many distractors.
    #[error("--distractors {0}: at most 50 a sample")]
    Distractors(usize),
    /// An image size out of range.
    #[error("--size {0}: images must be 32 to 1024 pixels")]
    Size(u32),
    /// Shards of no record.
    #[error("--shard-size must be at least 1 record")]
    ShardSize,
}

/// Why a folder given as a dataset is not one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NotADataset {
    /// It is not a folder.
    #[error("is not a folder: give a dataset folder")]
    NotAFolder,
    /// It has no `arguments.json`.
    #[error("holds no dataset (no arguments.json)")]
    NoArguments,
    /// It has no `manifest.json`.
    #[error("is not finished (no manifest.json): finish or resume it first")]
    Unfinished,
    /// Its `samples` is a symbolic link or not a folder (isolate writes a folder there).
    #[error("its `samples` is not the folder isolate writes (a symbolic link, or not a folder): samples are read only from inside the dataset")]
    SamplesNotAFolder,
    /// It was made without `--amodal`, which the BOP layout needs.
    #[error("was made without --amodal: the BOP layout's mask/, bbox_obj and px_count_all are the amodal masks; make the dataset with --amodal")]
    NoAmodalMasks,
}
