//! `isolate run`: episodes of every planner on scenes, the table and the files.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use crate::cli::PlannerChoice;
use crate::cli::RunArgs;
use isolate::fsutil::{AtomicFile, OutputDir};
use isolate::gpu::GpuContext;
use isolate::planner::PlannerKind;

use super::{load_scenes, open_out, refuse_duplicate_names};

/// Refuses an output folder that is a folder of the scenes run: its `results.json` would be
/// read as a scene by the next run, and its scene files sit among what `--force` replaces.
fn refuse_scene_folder_as_out(scenes: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    let out_abs =
        isolate::fsutil::resolve(out).with_context(|| format!("--out {}", out.display()))?;
    for dir in scenes.iter().filter(|p| p.is_dir()) {
        let dir_abs =
            isolate::fsutil::resolve(dir).with_context(|| format!("--scene {}", dir.display()))?;
        if dir_abs == out_abs {
            bail!(
                "--out {} is the folder of the scenes given with --scene {}: the run's results.json would be read as a scene next time; write the run into another folder (nothing was run)",
                out.display(),
                dir.display()
            );
        }
    }
    Ok(())
}

pub(in crate::cli) fn cmd_run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    use isolate::report::{RunReport, RunWriter, RUN_FILES};
    let (scenes, skipped) = load_scenes(&args.scenes)?;
    if scenes.is_empty() {
        bail!("no valid scene to run ({} skipped)", skipped.len());
    }
    refuse_duplicate_names(&scenes)?;
    if let Some(out) = &args.out {
        refuse_scene_folder_as_out(&args.scenes, out)?;
    }
    let planners: Vec<PlannerKind> = match args.planner {
        PlannerChoice::All => PlannerKind::ALL.to_vec(),
        PlannerChoice::Paper => vec![PlannerKind::Paper],
        PlannerChoice::Naive => vec![PlannerKind::Naive],
        PlannerChoice::Lookahead => vec![PlannerKind::Lookahead],
    };
    let out = match &args.out {
        Some(path) => Some(open_out(path, "run", args.force, &RUN_FILES)?),
        None => None,
    };
    let rerun = args
        .rerun
        .as_deref()
        .map(|path| RrdTarget::choose(path, out.as_ref(), args.force))
        .transpose()?;
    let ctx = GpuContext::new(args.adapter.adapter.into())?;
    let specs: Vec<isolate::planner::PlannerSpec> = planners.iter().map(|&p| p.into()).collect();
    let pushes = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let jobs = isolate::episode::jobs(&scenes, &specs, |config| {
        config.pushes_done = Some(pushes.clone());
        config.record_frames = args.out.is_some();
        config.env.record_trace = rerun.is_some();
        config.env.lost_policy = args.lost_policy.into();
    });
    // The recording is encoded into its (temporary) file as the episodes finish.
    let recorder = match &rerun {
        Some(target) => Some(isolate::record::RrdWriter::to(
            target.create(out.as_ref())?,
        )?),
        None => None,
    };
    let writer = out
        .as_ref()
        .map(|o| RunWriter::start(o, &jobs))
        .transpose()?;
    let t0 = Instant::now();
    let progress =
        crate::cli::progress::Progress::with_pushes(jobs.len() as u64, "episodes", Some(pushes));
    let (results, mut write_error) =
        isolate::report::run_and_record(&ctx, &jobs, writer.as_ref(), recorder.as_ref(), &|done| {
            progress.set_position(done as u64)
        });
    progress.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut rows = Vec::new();
    let mut failed = 0;
    for r in results {
        match r {
            Ok(row) => rows.push(row),
            Err(e) => {
                eprintln!("episode failed: {e}");
                failed += 1;
            }
        }
    }
    let mut run = RunReport::new(rows, &planners, wall_s, ctx.summary().name);
    run.skipped_scenes = skipped;
    for (scene, warning) in &run.warnings {
        eprintln!("warning: {scene}: {warning}");
    }
    if let (Some(w), None) = (writer, &write_error) {
        if let Err(e) = w.finish(&run) {
            write_error = Some(e);
        }
    }
    let mut recorded = None;
    if let (Some(r), Some(target), None) = (recorder, &rerun, &write_error) {
        let size = r
            .finish()
            .map_err(anyhow::Error::new)
            .and_then(|file| Ok(file.commit()?))
            .and_then(|()| Ok(std::fs::metadata(&target.path)?.len()))
            .with_context(|| {
                format!(
                    "writing the recording {} (nothing was written there)",
                    target.path.display()
                )
            })?;
        recorded = Some((size, target));
    }
    let report = out.as_ref().filter(|_| write_error.is_none());
    print_run(&run, args.json, recorded, report)?;
    if let (Some(e), Some(out)) = (write_error, &out) {
        return Err(anyhow::Error::new(e).context(format!(
            "writing the run's files in {} (the results are on standard output above; {} holds every episode finished before the failure)",
            out.path().display(),
            out.path().join("results.jsonl").display()
        )));
    }
    Ok(if !run.skipped_scenes.is_empty() || failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// The run on standard output: its JSON, or its table and where its recording (its size in
/// bytes) and its report were written.
fn print_run(
    run: &isolate::report::RunReport,
    json: bool,
    recorded: Option<(u64, &RrdTarget)>,
    report: Option<&OutputDir>,
) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    if json {
        let mut w = std::io::BufWriter::new(&mut stdout);
        serde_json::to_writer_pretty(&mut w, &run.json())?;
        writeln!(w)?;
        w.flush()?;
        return Ok(());
    }
    write!(stdout, "{}", run.table())?;
    if let Some((size, target)) = recorded {
        writeln!(
            stdout,
            "recording written to {} ({:.1} MB; open it with `rerun {}`)",
            target.path.display(),
            size as f64 / 1e6,
            target.path.display()
        )?;
    }
    if let Some(out) = report {
        writeln!(
            stdout,
            "report written to {} (open it in a browser) and {}",
            out.path().join("report.html").display(),
            out.path().join("report.md").display()
        )?;
    }
    Ok(())
}

/// Where `--rerun` writes: a file of the `--out` folder (claimed there like the run's other
/// files) or a file elsewhere.
struct RrdTarget {
    /// As given.
    path: PathBuf,
    /// Its path inside the `--out` folder, when it is there.
    in_out: Option<PathBuf>,
}

impl RrdTarget {
    /// Checks `path` before any work: an `.rrd` name, a folder that exists, and (outside
    /// `--out`) no file there unless `--force`.
    fn choose(path: &Path, out: Option<&OutputDir>, force: bool) -> anyhow::Result<RrdTarget> {
        if path.extension().is_none_or(|e| e != "rrd") {
            bail!(
                "--rerun {}: the file name must end in .rrd (the rerun viewer opens recordings by their suffix)",
                path.display()
            );
        }
        if !isolate::record::RrdWriter::available() {
            return Err(anyhow::Error::new(isolate::record::RecordError::NotBuilt)
                .context(format!("--rerun {}", path.display())));
        }
        let absolute =
            std::path::absolute(path).with_context(|| format!("--rerun {}", path.display()))?;
        let in_out = out.and_then(|o| {
            let root = std::path::absolute(o.path()).ok()?;
            let root = root.canonicalize().unwrap_or(root);
            let parent = absolute.parent()?;
            let parent = parent.canonicalize().unwrap_or(parent.to_path_buf());
            let rel = parent.strip_prefix(&root).ok()?;
            Some(rel.join(absolute.file_name()?))
        });
        match (&in_out, out) {
            (Some(rel), Some(o)) => {
                let first = rel
                    .components()
                    .next()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned());
                o.check_free(&first.into_iter().collect::<Vec<_>>())?;
            }
            _ => {
                let parent = absolute.parent().unwrap_or(Path::new("/"));
                if !parent.is_dir() {
                    bail!(
                        "--rerun {}: the folder {} does not exist",
                        path.display(),
                        parent.display()
                    );
                }
                super::check_output_file(path, "--rerun", force)?;
            }
        }
        Ok(RrdTarget {
            path: path.to_path_buf(),
            in_out,
        })
    }

    /// Starts writing the recording: a temporary file, renamed into place by its commit
    /// (and removed if the run fails first).
    fn create(&self, out: Option<&OutputDir>) -> anyhow::Result<AtomicFile> {
        Ok(match (&self.in_out, out) {
            (Some(rel), Some(o)) => o.create(rel)?.1,
            _ => AtomicFile::create(&self.path)
                .with_context(|| format!("writing {}", self.path.display()))?,
        })
    }
}
