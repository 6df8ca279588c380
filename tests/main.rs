//! Integration tests, in one binary (like ripgrep's `tests/tests.rs`) to keep link time down.

#![allow(clippy::unwrap_used)]

mod appearance;
mod bop;
mod cli;
mod dataset;
mod deploy;
mod docs;
mod episodes;
mod fuzz;
mod fuzz_mutator;
mod gate;
mod gpu;
mod ground_truth;
mod hostile;
mod killed;
mod layers;
mod outputs;
mod physics;
mod quality;
mod record;
mod report_html;
mod robot;
mod scenes;
mod shaders;
mod shading;
mod slurm;
mod slurm_hosts;
mod stepping;
mod util;
mod vision;
mod yolo;
