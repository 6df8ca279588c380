//! `isolate bench planners`: planners side by side on a scene suite, per tier and family
//! ([`crate::scene::suite`]): isolated count with its 95 % Wilson interval, the paper's
//! figures, accidents, lost objects and the planning time per push.

use std::fmt::Write as _;

use crate::episode::{run_jobs, EpisodeConfig, StopReason};
use crate::gpu::GpuContext;
use crate::metrics::{wilson_interval, EpisodeMetrics};
use crate::planner::PlannerSpec;
use crate::scene::suite::family_of;
use crate::scene::Scene;

/// One episode as the planner benchmark keeps it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PlannerEpisode {
    /// Scene name.
    pub scene: String,
    /// `<tier>/<family>` of a suite scene, else `other`.
    pub group: String,
    /// Planner name.
    pub planner: String,
    /// Why it stopped.
    pub stop: StopReason,
    /// The paper's metrics.
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    /// Wall seconds of each planning call that made a push.
    pub planning_s: Vec<f64>,
    /// When the planner gave up, why.
    pub(crate) gave_up_reason: Option<String>,
}

/// One planner's figures over a group of episodes.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GroupFigures {
    /// `<tier>/<family>`, `<tier>/all`, `other` or `all`.
    pub group: String,
    /// Planner name.
    pub planner: String,
    /// Episodes.
    pub episodes: usize,
    /// Episodes that ended isolated.
    pub isolated: usize,
    /// The 95 % Wilson interval of the isolated share, percent.
    pub isolated_ci_pct: [f64; 2],
    /// Mean success percent (formula 2).
    pub success_pct: f64,
    /// Mean failure percent (formula 1).
    pub failure_pct: f64,
    /// Mean manipulations per object (formula 3).
    pub manipulations_per_object: f64,
    /// Mean robot minutes per episode.
    pub minutes: f64,
    /// Episodes in which the object of interest left the workspace.
    pub(crate) accident_episodes: usize,
    /// Lost objects, all episodes together.
    pub lost: usize,
    /// Episodes that ended with the planner giving up.
    pub(crate) gave_up: usize,
    /// Median planning time per push, milliseconds.
    pub planning_ms_median: f64,
    /// 95th percentile of the planning time per push, milliseconds.
    pub(crate) planning_ms_p95: f64,
}

/// What `isolate bench planners` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PlannersReport {
    /// Per group and planner: each family, each tier's `all`, then `all`.
    pub groups: Vec<GroupFigures>,
    /// Every episode.
    pub episodes: Vec<PlannerEpisode>,
    /// Episodes that failed to run, with why.
    pub failed: Vec<String>,
    /// Wall seconds of the whole benchmark.
    pub wall_time_s: f64,
    /// Adapter name.
    pub adapter: String,
}

/// The group of a scene by its name.
pub(crate) fn group_of(scene: &str) -> String {
    family_of(scene).map_or_else(
        || "other".to_string(),
        |(tier, family)| format!("{}/{}", tier.as_str(), family.as_str()),
    )
}

/// A planning time for the table: `-` where there was none to time (no push planned; the
/// JSON has `null` there).
fn milliseconds(ms: f64) -> String {
    if ms.is_finite() {
        format!("{ms:.1}")
    } else {
        "-".into()
    }
}

/// The `q`-quantile (0-1) of `values` by the nearest rank; NaN for none.
pub(crate) fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

/// One planner's figures over `episodes` (all of that planner, in `group`).
pub(crate) fn figures(group: &str, planner: &str, episodes: &[&PlannerEpisode]) -> GroupFigures {
    let n = episodes.len();
    let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| {
        episodes
            .iter()
            .map(|e| f(&e.metrics))
            .fold(0.0, |a, b| a + b)
            / n.max(1) as f64
    };
    let isolated = episodes.iter().filter(|e| e.metrics.isolated).count();
    let (lo, hi) = wilson_interval(isolated, n);
    let planning: Vec<f64> = episodes
        .iter()
        .flat_map(|e| e.planning_s.iter().map(|s| s * 1e3))
        .collect();
    GroupFigures {
        group: group.to_string(),
        planner: planner.to_string(),
        episodes: n,
        isolated,
        isolated_ci_pct: [100.0 * lo, 100.0 * hi],
        success_pct: mean(&|m| m.success_pct),
        failure_pct: mean(&|m| m.failure_pct),
        manipulations_per_object: mean(&|m| m.manipulations_per_object),
        minutes: mean(&|m| m.robot_time_s / 60.0),
        accident_episodes: episodes.iter().filter(|e| e.metrics.accidental > 0).count(),
        lost: episodes.iter().map(|e| e.metrics.lost).sum(),
        gave_up: episodes
            .iter()
            .filter(|e| e.stop == StopReason::GaveUp)
            .count(),
        planning_ms_median: quantile(&planning, 0.5),
        planning_ms_p95: quantile(&planning, 0.95),
    }
}

/// Runs every planner on every scene (in parallel over one GPU context, `configure`
/// adjusting each episode) and reports them by group.
pub fn bench_planners(
    ctx: &GpuContext,
    scenes: &[Scene],
    planners: &[PlannerSpec],
    configure: impl Fn(&mut EpisodeConfig),
) -> PlannersReport {
    let t0 = std::time::Instant::now();
    let planners = &PlannerSpec::with_unique_names(planners);
    let jobs = crate::episode::jobs(scenes, planners, configure);
    let results = run_jobs(ctx, &jobs, |_, scene, config, result| {
        result
            .map(|e| PlannerEpisode {
                group: group_of(&e.scene),
                scene: e.scene,
                planner: e.planner,
                stop: e.stop,
                metrics: e.metrics,
                planning_s: e.planning_s,
                gave_up_reason: e.gave_up_reason,
            })
            .map_err(|e| {
                let why = crate::error::Chain(&e);
                format!("{} with {}: {why}", scene.name, config.planner.name())
            })
    });
    let mut episodes = Vec::new();
    let mut failed = Vec::new();
    for r in results {
        match r {
            Ok(e) => episodes.push(e),
            Err(e) => failed.push(e),
        }
    }
    let names: Vec<&str> = planners.iter().map(PlannerSpec::name).collect();
    PlannersReport {
        groups: group_figures(&episodes, &names),
        episodes,
        failed,
        wall_time_s: t0.elapsed().as_secs_f64(),
        adapter: ctx.summary().name,
    }
}

/// The figures per group (each family, then each tier's `all`, then `all`) and planner.
pub(crate) fn group_figures(episodes: &[PlannerEpisode], planners: &[&str]) -> Vec<GroupFigures> {
    let mut groups: Vec<String> = episodes.iter().map(|e| e.group.clone()).collect();
    groups.sort();
    groups.dedup();
    let mut tiers: Vec<String> = groups
        .iter()
        .filter_map(|g| g.split_once('/').map(|(t, _)| t.to_string()))
        .collect();
    tiers.dedup();
    let mut out = Vec::new();
    let mut add = |name: &str, keep: &dyn Fn(&PlannerEpisode) -> bool| {
        for p in planners {
            let of: Vec<&PlannerEpisode> = episodes
                .iter()
                .filter(|e| e.planner == *p && keep(e))
                .collect();
            if !of.is_empty() {
                out.push(figures(name, p, &of));
            }
        }
    };
    for g in &groups {
        add(g, &|e| e.group == *g);
    }
    for t in &tiers {
        let prefix = format!("{t}/");
        add(&format!("{t}/all"), &|e| e.group.starts_with(&prefix));
    }
    add("all", &|_| true);
    out
}

impl PlannersReport {
    /// The table: a row per group and planner.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{:<24} {:<10} {:>4} {:>9} {:>13} {:>9} {:>9} {:>8} {:>7} {:>6} {:>5} {:>6} {:>10} {:>9}",
            "group",
            "planner",
            "n",
            "isolated",
            "95% CI %",
            "success%",
            "failure%",
            "manip/o",
            "minutes",
            "accid",
            "lost",
            "gaveup",
            "plan ms",
            "p95 ms"
        );
        for g in &self.groups {
            let _ = writeln!(
                t,
                "{:<24} {:<10} {:>4} {:>9} {:>13} {:>9.1} {:>9.1} {:>8.2} {:>7.2} {:>6} {:>5} {:>6} {:>10} {:>9}",
                g.group,
                g.planner,
                g.episodes,
                format!("{}/{}", g.isolated, g.episodes),
                format!("{:.0}-{:.0}", g.isolated_ci_pct[0], g.isolated_ci_pct[1]),
                g.success_pct,
                g.failure_pct,
                g.manipulations_per_object,
                g.minutes,
                g.accident_episodes,
                g.lost,
                g.gave_up,
                milliseconds(g.planning_ms_median),
                milliseconds(g.planning_ms_p95),
            );
        }
        let _ = writeln!(
            t,
            "\n{} episodes in {:.1} s wall time on {}{}",
            self.episodes.len(),
            self.wall_time_s,
            self.adapter,
            if self.failed.is_empty() {
                String::new()
            } else {
                format!("; {} failed", self.failed.len())
            }
        );
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.95), 5.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert!(quantile(&[], 0.5).is_nan());
        // The table says "-" where the JSON says null, not NaN.
        assert_eq!(milliseconds(quantile(&[], 0.5)), "-");
        assert_eq!(milliseconds(12.345), "12.3");
    }

    #[test]
    fn groups_come_from_suite_names() {
        assert_eq!(group_of("hard-shell-corner-1000004"), "hard/shell-corner");
        assert_eq!(group_of("paper-01"), "other");
    }
}
