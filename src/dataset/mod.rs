//! Training-image datasets: random scenes (with optional distractors), an isolation
//! episode each, and the four views of the states `--states` names (by default the initial
//! state and the state before every push) with COCO annotations.
//!
//! Layout of a dataset folder:
//! - `arguments.json`: what made it, written first (a resumed or extended run must match it);
//! - `samples/NNNNNN/`: one folder per sample, written under a temporary name and renamed
//!   into place when complete: `scene.json` (the randomised scene, replayable),
//!   `episode.json` (what was drawn, lighting, cameras, planner, pushes and metrics),
//!   `states.json` (every written state's poses, joints and cameras), and for each state
//!   and camera `<state>-<camera>.png` (RGB), `-ids.png` (16-bit instance IDs: 0
//!   background, 1 table, 2 + brick index, 65280 + part index the robot's parts) and
//!   `-depth.png` (16-bit millimetres), and `annotations.json` (this sample's COCO images
//!   and annotations: categories 1 interest, 2 noise, 3 the robot, one instance of all its
//!   parts, 4 distractor), and last `files.sha256`, the SHA-256 of every other file
//!   (`sha256sum -c` format): a resumed run keeps a sample only when all of them hold, and
//!   writes it again otherwise;
//! - `annotations/{train,val,test}.json` (with `--split`) or `annotations.json`: COCO, all
//!   samples of the split in index order, streamed from the samples';
//! - `README.md`: the dataset card;
//! - `manifest.json`, last: arguments, version, seed, per-sample split, status and SHA-256
//!   checksums;
//! - `.isolate-output.json`: what in the folder this program wrote (see [`crate::fsutil`]).
//!
//! One process writes a dataset folder at a time: a second is refused while the first holds
//! its lock.
//!
//! Every sample depends only on the seed and its index, so a shard (`--shard K/N` takes the
//! samples with index % N == K) writes exactly the sample folders an unsharded run writes,
//! and [`merge`] rebuilds the same `annotations.json` and `manifest.json` from them.

use std::path::Path;

use crate::planner::PlannerKind;

mod bop;
mod coco;
mod error;
mod export;
mod finish;
mod generate;
mod merge;
mod options;
mod pose;
mod sample;
mod sample_folder;
pub mod surface;
mod yolo;

pub use bop::export_bop;
pub use error::{ArgumentError, DatasetError, NotADataset};
pub use export::{export_webdataset, ExportOptions, ExportSummary};
pub use yolo::{export_yolo, YoloLabels};

pub(crate) use coco::{coco_for_view, ViewRecord};
pub(crate) use coco::{CATEGORY_DISTRACTOR, CATEGORY_ROBOT};
pub(crate) use options::SPLIT_NAMES;
pub use options::{AppearanceMode, RleFormat, Split, States};
pub use sample::{sample_spec, SampleSpec};

pub use generate::{generate, GenerateSummary, Progress};
pub use merge::{merge, MergeError, MergeSummary};

/// The format string of `manifest.json`.
pub(crate) const FORMAT: &str = "isolate-dataset/2";

/// What a dataset is made from; equal arguments give identical datasets.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetArgs {
    /// Number of samples (scenes).
    pub scenes: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Planner of the episodes.
    pub planner: PlannerKind,
    /// The states of each episode written.
    pub states: States,
    /// Image size, pixels.
    pub size_px: u32,
    /// How masks' RLE is written.
    pub rle: RleFormat,
    /// Train/val/test shares; `None` writes one `annotations.json`.
    pub split: Option<Split>,
    /// Also write each instance's amodal (unoccluded) mask and box.
    pub amodal: bool,
    /// Also write each view's surface normals (`-normals.png`, [`surface`]).
    #[serde(default)]
    pub normals: bool,
    /// Also write each view's object coordinates (`-nocs.png`, [`surface`]).
    #[serde(default)]
    pub nocs: bool,
    /// Standard deviation of the Gaussian noise added to the depth images, millimetres
    /// (0: none; the ID images and annotations are exact either way).
    #[serde(default)]
    pub depth_noise_mm: f64,
    /// The most distractors a sample gets (each draws 0 to this many): other Duplo shapes
    /// in other colours, category `distractor`, unseen by the planners.
    #[serde(default)]
    pub distractors: usize,
    /// Also write each sample's rerun recording, `recording.rrd` in its folder (checksummed
    /// with the rest): every state's views as the sample's images show them, the world in
    /// 3D with the arm moving, each push. Needs a build with the `rerun` feature.
    #[serde(default)]
    pub rerun: bool,
    /// How the samples look: plain, or with randomised materials, lights and camera
    /// response ([`AppearanceMode`]).
    #[serde(default, skip_serializing_if = "AppearanceMode::is_plain")]
    pub appearance: AppearanceMode,
}

impl DatasetArgs {
    /// The arguments of a dataset of `scenes` samples with everything else at its default.
    pub fn new(scenes: usize, seed: u64, planner: PlannerKind) -> DatasetArgs {
        DatasetArgs {
            scenes,
            seed,
            planner,
            states: States::DEFAULT,
            size_px: crate::scene::DEFAULT_SIZE_PX,
            rle: RleFormat::Uncompressed,
            split: None,
            amodal: false,
            normals: false,
            nocs: false,
            depth_noise_mm: 0.0,
            distractors: 0,
            rerun: false,
            appearance: AppearanceMode::Plain,
        }
    }
}

/// The most samples a dataset holds: its COCO annotations (about 6 kB an image: 3.5 kB
/// before the poses and box corners) are read whole by trainers; a larger run is sharded
/// and merged.
pub(crate) const MAX_SCENES: usize = 1_000_000;
/// The most shards a run is split into (Kubernetes' limit on an Indexed Job's completions).
pub(crate) const MAX_SHARDS: usize = 100_000;

/// A share of the samples: those with `index % count == index_of_shard`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?}: expected K/N, such as 0/4"))?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: K is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: N is not a number"))?;
        if count > MAX_SHARDS {
            return Err(format!("--shard {s:?}: at most {MAX_SHARDS} shards"));
        }
        if count == 0 || index >= count {
            return Err(format!(
                "--shard {s:?}: needs 0 <= K < N (shards are numbered from 0)"
            ));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether sample `k` belongs to this shard.
    pub(crate) fn contains(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// What is recorded in `arguments.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct ArgumentsFile {
    format: String,
    arguments: DatasetArgs,
    shard: Option<Shard>,
    /// The sizes the dataset had before each extension (a larger `--scenes`), oldest first.
    #[serde(default)]
    extended_from: Vec<usize>,
}

impl ArgumentsFile {
    /// The same dataset: format, arguments and shard (its history aside).
    fn same_dataset(&self, other: &ArgumentsFile) -> bool {
        self.format == other.format
            && self.arguments == other.arguments
            && self.shard == other.shard
    }

    /// `other` is this dataset with more samples.
    fn extends_to(&self, other: &ArgumentsFile) -> bool {
        let mut grown = self.arguments.clone();
        grown.scenes = other.arguments.scenes;
        self.format == other.format
            && self.shard == other.shard
            && grown == other.arguments
            && other.arguments.scenes > self.arguments.scenes
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        let s: Shard = "1/3".parse().unwrap();
        assert!(s.contains(4) && !s.contains(3));
        assert!("3/3".parse::<Shard>().is_err());
        assert!("x/3".parse::<Shard>().is_err());
        assert!("2".parse::<Shard>().is_err());
        let covered: Vec<usize> = (0..10)
            .filter(|k| (0..3).any(|i| Shard { index: i, count: 3 }.contains(*k)))
            .collect();
        assert_eq!(covered.len(), 10);
    }
}
