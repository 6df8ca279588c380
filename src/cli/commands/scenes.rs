//! `isolate scenes write | suite | validate | random`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use isolate::scene::generate::{self, Pattern};
use isolate::scene::{Role, Scene, SceneError};

use super::{check_output_file, open_out};

pub(in crate::cli) fn cmd_scenes_write(
    dir: &Path,
    seed: u64,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let mut scenes = Vec::new();
    for kind in 1..=10 {
        let scene = generate::paper_config(kind, seed)
            .with_context(|| format!("generating paper configuration {kind}"))?;
        scenes.push((generate::paper_file_name(kind), scene));
    }
    let names: Vec<&String> = scenes.iter().map(|(name, _)| name).collect();
    let out = open_out(dir, "scenes write", force, &names)?;
    for (name, scene) in &scenes {
        let path = out.write(Path::new(name), scene.to_json_string().as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub(in crate::cli) fn cmd_scenes_suite(
    dir: &Path,
    families: isolate::scene::suite::Families,
    tier: isolate::scene::suite::Tier,
    seed: u64,
    count: usize,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let scenes = isolate::scene::suite::suite_of(families, tier, seed, count)
        .with_context(|| format!("drawing the {} suite from seed {seed}", tier.as_str()))?;
    let names: Vec<String> = scenes.iter().map(|s| format!("{}.json", s.name)).collect();
    let out = open_out(dir, "scenes suite", force, &names)?;
    for (name, scene) in names.iter().zip(&scenes) {
        out.write(Path::new(name), scene.to_json_string().as_bytes())?;
    }
    println!(
        "wrote {} {} scenes (seeds {}..={}) to {}",
        scenes.len(),
        tier.as_str(),
        seed,
        seed + count as u64 - 1,
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(in crate::cli) fn cmd_scenes_validate(files: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        match Scene::load(f) {
            Ok(s) => {
                let outside = s.outside_workspace();
                let note = match (outside.is_empty(), s.effective_workspace()) {
                    (false, Some(ws)) => format!(
                        "; {} of them outside the effective workspace x [{:.3}, {:.3}], y [{:.3}, {:.3}], out of the scene from the start",
                        outside.len(),
                        ws.x_m[0],
                        ws.x_m[1],
                        ws.y_m[0],
                        ws.y_m[1]
                    ),
                    _ => String::new(),
                };
                println!(
                    "{}: ok ({} bricks, {} noise){note}",
                    f.display(),
                    s.bricks.len(),
                    s.noise_count()
                )
            }
            Err(e @ (SceneError::Invalid { .. } | SceneError::Io { .. } | SceneError::Read(_))) => {
                bad += 1;
                eprintln!("{}", isolate::error::Chain(&e));
            }
            Err(e) => return Err(e.into()),
        }
    }
    if bad > 0 {
        eprintln!("{bad} of {} scene files are invalid", files.len());
        Ok(ExitCode::from(1))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

pub(in crate::cli) fn cmd_scenes_random(
    seed: u64,
    bricks: usize,
    pattern: Pattern,
    out: Option<&Path>,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let scene = generate::random_scene(seed, bricks, pattern)?;
    match out {
        None => print!("{}", scene.to_json_string()),
        Some(path) => {
            check_output_file(path, "--out", force)?;
            scene.save(path)?;
            let interest = match scene.interest_index().map(|i| &scene.bricks[i]) {
                Some(b) => format!("the object of interest at ({:.4}, {:.4}) m", b.x_m, b.y_m),
                None => "no object of interest".into(),
            };
            eprintln!(
                "wrote {} ({} bricks, {interest})",
                path.display(),
                scene.bricks.len(),
            );
        }
    }
    debug_assert!(
        scene
            .bricks
            .iter()
            .filter(|b| b.role == Role::Interest)
            .count()
            == 1
    );
    Ok(ExitCode::SUCCESS)
}
