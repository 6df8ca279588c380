//! # isolate
//!
//! A simulated robot isolates one object of interest (a green Duplo brick) from clutter
//! (blue bricks) by pushing, after the method of Shen, Fahmi and Mohd Annuar, "Efficient
//! Object Isolation in Complex Environment Using Manipulation Primitive".
//!
//! The pipeline, one module per stage:
//! - [`scene`]: the scene model, its JSON format and the seeded generators;
//! - [`robot`]: the KUKA youBot: kinematics, reach, the effective workspace, motion timing;
//! - [`physics`]: the rapier3d world, settling and pushes;
//! - [`gpu`]: the shared GPU context, adapter choice, error scopes and readback;
//! - [`render`]: the four off-screen cameras (colour, instance IDs, depth);
//! - [`vision`]: GPU colour segmentation of the top view and regions for the planner;
//! - [`planner`]: the paper's rule, a naive baseline and our lookahead planner;
//! - [`episode`]: the perceive-plan-push loop; [`metrics`]: the paper's formulas;
//! - [`quality`]: image quality of the object of interest from the evaluation views;
//! - [`record`]: rerun recordings of episodes (`.rrd`, the `rerun` feature);
//! - [`dataset`]: training-image datasets with COCO annotations, sharded and resumable;
//! - [`report`]: tables, JSON, charts, animations and contact sheets;
//! - [`error`]: how an error reads ([`error::Chain`]: the message and its causes);
//! - [`fsutil`]: every file read and written (bounded reads, atomic writes, one writer per
//!   output folder).
//!
//! The command line (`isolate ...`) and its benchmarks (`isolate bench ...`) are the
//! binary's own; `ARCHITECTURE.md` gives the layers
//! and the data flow. A push on a paper configuration, without a GPU:
//!
//! ```
//! use isolate::physics::{PhysicsConfig, World};
//! use isolate::Push;
//!
//! let (_, scene) = isolate::paper_scenes().remove(0);
//! let scene = scene?;
//! let (mut world, _settling) = World::settled(&scene, PhysicsConfig::default());
//! let before = world.snapshot();
//! // Sweep across the middle of the effective workspace, left to right.
//! let ws = before.workspace_m();
//! let y = (0.5 * (ws.y_m[0] + ws.y_m[1])) as f32;
//! let push = Push::new([ws.x_m[0] as f32, y].into(), [ws.x_m[1] as f32, y].into());
//! let outcome = world.execute(&push)?;
//! println!("touched {:?}, {} left the workspace", outcome.touched, outcome.left.len());
//! assert!(outcome.sim_time_s > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod dataset;
pub mod episode;
pub mod error;
pub mod fsutil;
pub mod gpu;
pub mod metrics;
pub mod physics;
pub mod planner;
pub mod quality;
pub mod record;
pub mod render;
pub mod report;
pub mod robot;
pub mod scene;
pub mod vision;

pub use physics::{Push, PushOutcome, World};
pub use scene::Scene;

/// The paper's ten configurations as committed in `assets/scenes`, embedded in the binary.
pub fn paper_scenes() -> Vec<(String, Result<Scene, scene::SceneError>)> {
    PAPER_FILES
        .iter()
        .map(|(name, text)| {
            let origin = std::path::Path::new("assets/scenes").join(name);
            (name.to_string(), Scene::from_json_str(text, &origin))
        })
        .collect()
}

macro_rules! paper_files {
    ($($n:literal),*) => {
        [$((concat!("paper-", $n, ".json"), include_str!(concat!("../assets/scenes/paper-", $n, ".json")))),*]
    };
}

/// File name and text of each committed paper configuration.
pub(crate) const PAPER_FILES: [(&str, &str); 10] =
    paper_files!("01", "02", "03", "04", "05", "06", "07", "08", "09", "10");
