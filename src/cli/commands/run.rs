//! `isolate run`: episodes of every planner on scenes, the table and the files.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::bail;

use crate::cli::PlannerChoice;
use crate::cli::RunArgs;
use isolate::gpu::GpuContext;
use isolate::planner::PlannerKind;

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
        isolate::report::run_and_record(&ctx, &jobs, writer.as_ref(), &|done| {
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
                "report written to {} (open it in a browser) and {}",
                out.path().join("report.html").display(),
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
