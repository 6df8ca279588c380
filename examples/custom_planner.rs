//! A planner of one's own, run beside the built-in ones on the paper's ten configurations
//! with the same report `isolate run` prints:
//!
//! ```text
//! cargo run --release --example custom_planner
//! ```
//!
//! "Away from the object": push the noise region nearest the object of interest straight
//! away from it, out over the border that line meets; if the arm cannot carry that push
//! out whole, try the next region.

use std::process::ExitCode;

use glam::Vec2;
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::planner::{
    executable, push_out, PlannedPush, Planner, PlannerConfig, PlannerKind, PlannerSpec,
};
use isolate::report::run_planners;
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::vision::Perception;

/// Pushes the noise nearest the object of interest straight away from it.
struct AwayFromInterest {
    config: PlannerConfig,
    /// Where the object of interest was last seen (it may be hidden under a stack).
    last_interest: Option<Vec2>,
}

impl Planner for AwayFromInterest {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        if let Some(i) = &perception.interest {
            self.last_interest = Some(Vec2::from(i.centroid_m));
        }
        let interest = self.last_interest.unwrap_or_else(|| {
            let [x, y] = perception.workspace.centre_m();
            Vec2::new(x as f32, y as f32)
        });
        let mut noise: Vec<Vec2> = perception
            .noise
            .iter()
            .map(|r| Vec2::from(r.centroid_m))
            .collect();
        noise.sort_by(|a, b| a.distance(interest).total_cmp(&b.distance(interest)));
        let push_for = |target: Vec2| {
            let dir = (target - interest).try_normalize().unwrap_or(Vec2::Y);
            push_out(&self.config, perception, target, dir)
        };
        let target = noise
            .iter()
            .copied()
            .find(|&t| executable(&perception.robot, &push_for(t)))
            .or_else(|| noise.first().copied())?;
        Some(PlannedPush {
            push: push_for(target),
            target_m: target.to_array(),
            reason: "noise nearest the object of interest, straight away from it".into(),
        })
    }
}

fn main() -> ExitCode {
    let scenes: Vec<_> = match (1..=10).map(|k| paper_config(k, PAPER_SEED)).collect() {
        Ok(scenes) => scenes,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let ctx = match GpuContext::new(AdapterChoice::Auto) {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let planners = [
        PlannerSpec::custom("away", |config: &PlannerConfig| AwayFromInterest {
            config: config.clone(),
            last_interest: None,
        }),
        PlannerKind::Paper.into(),
        PlannerKind::Lookahead.into(),
    ];
    let (report, failed) = run_planners(&ctx, &scenes, &planners, |_| {});
    print!("{}", report.table());
    for f in &failed {
        eprintln!("episode failed: {f}");
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    }
}
