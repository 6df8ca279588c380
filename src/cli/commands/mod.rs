//! One file per command; what several share is here.

mod compare;
mod dataset;
mod doctor;
mod perceive;
mod render;
mod robot;
mod run;
mod scenes;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use isolate::fsutil::{OutputDir, Policy};
use isolate::scene::Scene;

pub(super) use compare::cmd_compare;
pub(super) use dataset::cmd_dataset;
pub(super) use doctor::cmd_doctor;
pub(super) use perceive::cmd_perceive;
pub(super) use render::cmd_render;
pub(super) use robot::cmd_robot;
pub(super) use run::cmd_run;
pub(super) use scenes::{
    cmd_scenes_random, cmd_scenes_suite, cmd_scenes_validate, cmd_scenes_write,
};

/// Scene files not run, and why: `(file, why)`.
pub(in crate::cli) type Skipped = Vec<(String, String)>;

/// Scenes named on the command line: files, and the `.json` files of folders (sorted).
/// A bad scene is reported and skipped; it does not stop the others. The skipped ones are
/// returned as `(file, why)`, for the run's report.
pub(in crate::cli) fn load_scenes(paths: &[PathBuf]) -> anyhow::Result<(Vec<Scene>, Skipped)> {
    if paths.is_empty() {
        let mut scenes = Vec::new();
        for (name, scene) in isolate::paper_scenes() {
            scenes.push(scene.with_context(|| format!("embedded scene {name}"))?);
        }
        return Ok((scenes, Vec::new()));
    }
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut in_dir: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|e| e == "json"))
                // Hidden files are not scenes: `.isolate-output.json` is the manifest of a
                // folder this program wrote (`scenes write`, `scenes suite`).
                .filter(|f| {
                    f.file_name()
                        .is_some_and(|n| !n.to_string_lossy().starts_with('.'))
                })
                .collect();
            in_dir.sort();
            if in_dir.is_empty() {
                bail!("{}: folder holds no .json scene files", p.display());
            }
            files.extend(in_dir);
        } else {
            files.push(p.clone());
        }
    }
    let mut scenes = Vec::new();
    let mut skipped = Vec::new();
    for f in &files {
        match Scene::load(f) {
            Ok(s) => scenes.push(s),
            Err(e) => {
                let why = isolate::error::chain_text(&e);
                eprintln!("skipped: {why}");
                skipped.push((f.display().to_string(), why));
            }
        }
    }
    Ok((scenes, skipped))
}

/// Refuses scenes that share a name: their files and rows could not be told apart.
pub(in crate::cli) fn refuse_duplicate_names(scenes: &[Scene]) -> anyhow::Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    let dups: std::collections::BTreeSet<&str> = scenes
        .iter()
        .map(|s| s.name.as_str())
        .filter(|n| !seen.insert(*n))
        .collect();
    if !dups.is_empty() {
        let names: Vec<&str> = dups.into_iter().collect();
        bail!(
            "more than one scene is named {}: their results and animations would overwrite each other; give each scene file its own `name` (nothing was run)",
            names.join(", ")
        );
    }
    Ok(())
}

/// Opens the output folder `out` for `command` before any work. Refused: a folder another
/// process is writing; without `--force`, a symlink, a folder holding files isolate did not
/// write, or an earlier output; with it, a user's file under one of the `names` the command
/// writes (those are checked now, not after the work).
/// Refuses, before any work, a single output file `path` (`--urdf`, `scenes random --out`,
/// `run --rerun`) that something other than a regular file holds (with or without `--force`,
/// which replaces regular files only), or that a file holds without `--force`. `flag` names
/// the option in the message.
pub(in crate::cli) fn check_output_file(
    path: &Path,
    flag: &str,
    force: bool,
) -> anyhow::Result<()> {
    isolate::fsutil::check_replaceable(path)
        .with_context(|| format!("{flag} {}", path.display()))?;
    if path.exists() && !force {
        anyhow::bail!(
            "{flag} {}: the file exists; pass --force to replace it (nothing was written)",
            path.display()
        );
    }
    Ok(())
}

pub(in crate::cli) fn open_out<S: AsRef<str>>(
    out: &Path,
    command: &str,
    force: bool,
    names: &[S],
) -> anyhow::Result<OutputDir> {
    let policy = if force {
        Policy::Replace
    } else {
        Policy::Refuse
    };
    Ok(OutputDir::open_for(out, command, policy, force, names)?)
}
