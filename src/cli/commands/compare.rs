//! `isolate compare`: the CI gate over two run results.

use std::io::Write;
use std::process::ExitCode;

pub(in crate::cli) fn cmd_compare(args: &crate::cli::CompareArgs) -> anyhow::Result<ExitCode> {
    use isolate::report::compare::{compare, read_summary, Tolerances};
    let tolerances = Tolerances::parse(&args.tolerance)?;
    let baseline = read_summary(&args.baseline)?;
    let current = read_summary(&args.current)?;
    let c = compare(&baseline, &current, &tolerances);
    let mut stdout = std::io::stdout().lock();
    if args.json {
        let v = serde_json::json!({
            "format": "isolate-compare/1",
            "baseline": args.baseline,
            "current": args.current,
            "regressed": c.regressed(),
            "deltas": c.deltas,
            "missing_planners": c.missing_planners,
            "fewer_episodes": c.fewer_episodes,
            "new_planners": c.new_planners,
        });
        serde_json::to_writer_pretty(&mut stdout, &v)?;
        writeln!(stdout)?;
    } else {
        write!(stdout, "{}", c.table())?;
    }
    Ok(if c.regressed() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
