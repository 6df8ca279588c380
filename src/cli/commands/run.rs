//! `isolate run`: episodes of every planner on scenes, the table and the files.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::bail;

use crate::cli::PlannerChoice;
use crate::cli::RunArgs;
use isolate::episode::{run_jobs, EpisodeConfig};
use isolate::gpu::GpuContext;
use isolate::planner::PlannerKind;
use isolate::scene::Scene;

use super::{load_scenes, open_out, refuse_duplicate_names};

pub(in crate::cli) fn cmd_run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    use isolate::report::{RunReport, RunWriter, RUN_FILES};
    let (scenes, bad) = load_scenes(&args.scenes)?;
    if scenes.is_empty() {
        bail!("no valid scene to run ({bad} skipped)");
    }
    refuse_duplicate_names(&scenes)?;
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
    let ctx = GpuContext::new(args.adapter.adapter.into())?;
    let specs: Vec<isolate::planner::PlannerSpec> = planners.iter().map(|&p| p.into()).collect();
    let jobs = isolate::episode::jobs(&scenes, &specs, |config| {
        config.record_frames = args.out.is_some();
        config.lost_policy = args.lost_policy.into();
    });
    let writer = out
        .as_ref()
        .map(|o| RunWriter::start(o, &jobs))
        .transpose()?;
    let t0 = Instant::now();
    let progress = crate::cli::progress_bar(jobs.len() as u64, "episodes");
    let (results, mut write_error) =
        run_and_record(&ctx, &jobs, writer.as_ref(), &progress, &|_| {});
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
    let run = RunReport::new(rows, &planners, wall_s, ctx.summary().name);
    for (scene, warning) in &run.warnings {
        eprintln!("warning: {scene}: {warning}");
    }
    if let (Some(w), None) = (writer, &write_error) {
        if let Err(e) = w.finish(&run) {
            write_error = Some(e);
        }
    }
    let mut stdout = std::io::stdout().lock();
    if args.json {
        let mut w = std::io::BufWriter::new(&mut stdout);
        serde_json::to_writer_pretty(&mut w, &run.json())?;
        writeln!(w)?;
        w.flush()?;
    } else {
        write!(stdout, "{}", run.table())?;
        if let (Some(out), None) = (&out, &write_error) {
            writeln!(
                stdout,
                "report written to {}",
                out.path().join("report.md").display()
            )?;
        }
    }
    if let (Some(e), Some(out)) = (write_error, &out) {
        return Err(anyhow::Error::new(e).context(format!(
            "writing the run's files in {} (the results are on standard output above; {} holds every episode finished before the failure)",
            out.path().display(),
            out.path().join("results.jsonl").display()
        )));
    }
    Ok(if bad > 0 || failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// Runs `jobs` and reduces each episode to its row as it finishes, its files written first
/// when there is a `writer`; `on_done` gets the count of finished episodes. Returns the rows
/// (or why each failed) in job order and the first error writing the files, after which
/// the episodes still run and their rows are still kept.
pub(in crate::cli) fn run_and_record(
    ctx: &GpuContext,
    jobs: &[(&Scene, EpisodeConfig)],
    writer: Option<&isolate::report::RunWriter<'_>>,
    progress: &indicatif::ProgressBar,
    on_done: &(dyn Fn(usize) + Sync),
) -> (
    Vec<Result<isolate::report::EpisodeRow, String>>,
    Option<isolate::report::ReportError>,
) {
    use isolate::report::{EpisodeRow, ReportError};
    let write_error: std::sync::Mutex<Option<ReportError>> = std::sync::Mutex::new(None);
    let keep_error = |e: ReportError| {
        let mut first = write_error
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        first.get_or_insert(e);
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = run_jobs(ctx, jobs, |scene, config, result| {
        let planner = config.planner.name();
        let row = match result {
            Ok(e) => {
                let row = EpisodeRow::from_episode(&e);
                if let Some(w) = writer {
                    w.episode(&e, &row).unwrap_or_else(keep_error);
                }
                Ok(row)
            }
            Err(e) => {
                if let Some(w) = writer {
                    w.failed(&scene.name, planner, &e)
                        .unwrap_or_else(keep_error);
                }
                Err(format!("{} with {planner}: {e}", scene.name))
            }
        };
        progress.inc(1);
        on_done(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1);
        row
    });
    let write_error = write_error
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    (results, write_error)
}
