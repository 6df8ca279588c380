//! Recordings of episodes for the rerun viewer (`.rrd` files): every state's four views
//! (colour, instance IDs as a segmentation image, depth) under each camera's pinhole and
//! pose, the world in 3D (the table, every brick as a box, the robot as the tree of its
//! URDF's links) with the arm's joints and the bricks at the physics rate during each push,
//! and per push the planned and swept lines, the perception's regions, the planner's reason,
//! the contacts and the paper's metrics. One recording per episode (its id `scene/planner`),
//! on two timelines: `push` (state k is the scene after push k) and `sim_time_s`.
//!
//! The entity tree (`docs/recordings.md` says what each holds):
//!
//! ```text
//! world                               the world frame (z up), the annotation context
//! world/table                         a box
//! world/bricks/<index>                a box, its pose over time (cleared when it leaves)
//! world/robot/base_link/arm_link_0/…  the URDF's links, each its joint's transform
//!   …/<link>/shape                    the link's collision shape
//! world/cameras/<camera>              world_from_camera and the pinhole (K)
//!   …/colour, …/ids, …/depth          the views of each state
//! world/cameras/top/regions           the perception's regions, 2D boxes
//! world/push/planned, world/push/swept  arrows coloured by the push's outcome
//! world/push/contacts                 where a part touched a brick
//! log/planner                         the planner's reason and the outcome, a text log
//! metrics/<name>                      noise left, success, failure, robot time, by push
//! urdf                                the robot's URDF, a text document
//! ```
//!
//! Writing needs the `rerun` cargo feature (which brings the `rerun` crate); without it
//! [`RrdWriter::to`] says so. The data a recording is made of is kept by an episode run
//! with [`crate::episode::EnvConfig::record_trace`].

#[cfg(feature = "rerun")]
mod rrd;

use crate::episode::{EpisodeResult, Manipulation, RecordedState};

/// Errors of a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// This build has no rerun support.
    #[error(
        "this isolate was built without rerun recordings: build it with `--features rerun` \
         (cargo install --path . --features rerun)"
    )]
    NotBuilt,
    /// An episode was run without what a recording needs.
    #[error("episode {episode}: {what} was not kept (run it with EnvConfig::record_trace)")]
    Incomplete {
        /// `scene/planner`.
        episode: String,
        /// What is missing.
        what: &'static str,
    },
    /// Rendering a state's views for the recording failed.
    #[error("rendering the views of a state")]
    Gpu(#[from] crate::gpu::GpuError),
    /// The rerun SDK failed.
    #[error("rerun: {0}")]
    Rerun(String),
}

/// One episode, as a recording shows it.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeLog<'a> {
    /// The scene's name.
    pub scene: &'a str,
    /// The planner's name (or the policy's).
    pub planner: &'a str,
    /// Every state: before each push and the last, in order (one more than the pushes, or
    /// as many while an episode is still under way).
    pub states: &'a [RecordedState],
    /// The pushes, each with its trace.
    pub manipulations: &'a [Manipulation],
}

impl<'a> EpisodeLog<'a> {
    /// The recording of a finished episode ([`RrdWriter::add`] refuses it when the episode
    /// ran without [`crate::episode::EnvConfig::record_trace`]).
    pub(crate) fn of(result: &'a EpisodeResult) -> EpisodeLog<'a> {
        EpisodeLog {
            scene: &result.scene,
            planner: &result.planner,
            states: &result.states,
            manipulations: &result.manipulations,
        }
    }

    /// The recording's id: `scene/planner`.
    pub(crate) fn recording_id(&self) -> String {
        format!("{}/{}", self.scene, self.planner)
    }

    /// Refuses a log without its states, views or traces.
    pub(crate) fn check(&self) -> Result<(), RecordError> {
        let incomplete = |what| RecordError::Incomplete {
            episode: self.recording_id(),
            what,
        };
        if self.states.is_empty() || self.states.len() < self.manipulations.len() {
            return Err(incomplete("a state per push"));
        }
        if self.states.iter().any(|s| s.views.views.is_empty()) {
            return Err(incomplete("the four views of every state"));
        }
        if self.manipulations.iter().any(|m| m.trace.is_none()) {
            return Err(incomplete("the trace of every push"));
        }
        Ok(())
    }
}

/// Writes one `.rrd` file of many recordings, one per episode, in the order of their
/// indices whatever order they are added in (episodes run in parallel), so that the file
/// holds the same for the same episodes. Each recording is encoded into `W` (the file's
/// bytes in memory, `Vec<u8>`, or a file being written) as soon as those before it are in;
/// [`RrdWriter::finish`] ends the stream and gives `W` back.
pub struct RrdWriter<W: std::io::Write + Send = Vec<u8>> {
    #[cfg(feature = "rerun")]
    inner: rrd::Writer<W>,
    #[cfg(not(feature = "rerun"))]
    inner: std::marker::PhantomData<fn() -> W>,
}

impl RrdWriter<Vec<u8>> {
    /// A writer of the file's bytes in memory.
    pub fn new() -> Result<RrdWriter<Vec<u8>>, RecordError> {
        RrdWriter::to(Vec::new())
    }

    /// Whether this build writes recordings (the `rerun` feature).
    pub fn available() -> bool {
        cfg!(feature = "rerun")
    }
}

impl<W: std::io::Write + Send> RrdWriter<W> {
    /// A writer encoding into `write` (an [`crate::fsutil::AtomicFile`], say: only the
    /// episodes waiting for an earlier one are then held in memory).
    pub fn to(write: W) -> Result<RrdWriter<W>, RecordError> {
        #[cfg(feature = "rerun")]
        {
            Ok(RrdWriter {
                inner: rrd::Writer::new(write)?,
            })
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = write;
            Err(RecordError::NotBuilt)
        }
    }

    /// Adds episode `index`'s recording (each index once, counting from 0).
    pub fn add(&self, index: usize, log: &EpisodeLog<'_>) -> Result<(), RecordError> {
        log.check()?;
        #[cfg(feature = "rerun")]
        {
            self.inner.add(index, log)
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = index;
            Err(RecordError::NotBuilt)
        }
    }

    /// Marks episode `index` as one that has no recording (it failed), so that those after
    /// it are not held back.
    pub(crate) fn skip(&self, index: usize) -> Result<(), RecordError> {
        #[cfg(feature = "rerun")]
        {
            self.inner.skip(index)
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = index;
            Err(RecordError::NotBuilt)
        }
    }

    /// Encodes what is left (in index order), ends the stream and gives the writer back.
    pub fn finish(self) -> Result<W, RecordError> {
        #[cfg(feature = "rerun")]
        {
            self.inner.finish()
        }
        #[cfg(not(feature = "rerun"))]
        {
            Err(RecordError::NotBuilt)
        }
    }
}
