//! The paper's metrics (its section 5, formulas 1-4) and robot time.
//!
//! - failure (1): empty manipulations / manipulations;
//! - success (2): (manipulations - lost objects - accidental removals) / manipulations;
//! - manipulations per object (3): manipulations / noise objects at the start;
//! - time (4): robot seconds per manipulation, from the arm's joint trajectories
//!   ([`crate::robot::motion`]) plus a perception allowance ([`RobotTime`]).
//!
//! How each category is detected (rapier's contact events name the part that touched):
//! - *empty*: the gripper (palm or a finger) touched noise and no brick left the effective
//!   workspace;
//! - *lost*: the arm moved towards the noise brick the push was planned for (the one
//!   nearest its target), which was out of the gripper's reach while still in the
//!   workspace, and the gripper never touched it: the paper then removes it by hand. A
//!   push the arm refuses is still an attempt: the arm goes as far towards it as it
//!   reaches and back, and is charged that motion's time;
//! - *accidental*: the object of interest left the effective workspace, whatever touched
//!   it;
//! - *missed* (ours, in no formula): nothing left and the gripper touched no noise, with the
//!   target within reach (a push planned from a wrong perception, or one that touched
//!   only the object of interest).
//!
//! Each manipulation is in one category at most, as the paper lists them: where two
//! conditions hold, accidental wins over lost and lost over empty ([`ManipulationEvents::kind`]).
//! Accidental first, because the object of interest leaving ends the isolation whatever
//! else the push did; lost before empty, because the paper's empty manipulation "comes in
//! contact with the noise object" it was sent for, which a lost one by definition never
//! touched (what it nudged on the way was not its target). Each push in `run --json` keeps
//! its raw conditions (`empty`, `lost`, `accidental`) beside its `kind`, so the formulas
//! can be recomputed counting them inclusively.
//!
//! With no manipulation at all (a scene with no noise), failure is 0 % and success 100 %:
//! nothing was attempted and nothing went wrong.

use crate::physics::{Push, PushOutcome};

/// Robot time of a push: its motion (approach, lower, sweep, lift, return, from the
/// joint trajectories) plus taking and processing the top image before it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotTime {
    /// Taking and processing the top image, seconds: an allowance for a camera frame and
    /// the segmentation on the robot's computer (the simulation's own perception takes
    /// about 2 ms), not a measurement.
    pub perception_s: f32,
}

impl Default for RobotTime {
    fn default() -> Self {
        Self { perception_s: 1.0 }
    }
}

/// Robot seconds of a push's approach, lowering, lifting and return together, roughly (at
/// the default settings, for a push in the middle of the workspace): what
/// [`RobotTime::estimate_s`] adds to the sweep.
pub(crate) const MOTION_OVERHEAD_ESTIMATE_S: f32 = 6.5;

impl RobotTime {
    /// Robot seconds of a push carried out (or refused: then perception only).
    pub(crate) fn push_s(&self, outcome: &PushOutcome) -> f32 {
        self.perception_s + outcome.motion.as_ref().map_or(0.0, |m| m.duration_s as f32)
    }

    /// Robot seconds of a push before its motion is planned, for ranking candidates.
    pub(crate) fn estimate_s(&self, push: &Push) -> f32 {
        self.perception_s + MOTION_OVERHEAD_ESTIMATE_S + push.length_m() / push.speed_m_per_s
    }
}

/// What one manipulation did, from the physics events.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ManipulationEvents {
    /// Noise bricks any part of the robot touched.
    pub(crate) touched_noise: usize,
    /// Whether the gripper (palm or fingers) touched noise.
    pub(crate) gripper_touched_noise: bool,
    /// Whether any part of the robot touched the object of interest.
    pub touched_interest: bool,
    /// Noise bricks that left the effective workspace during it.
    pub noise_left: usize,
    /// Whether the object of interest left the effective workspace during it.
    pub interest_left: bool,
    /// Whether the noise brick the push was planned for was out of the gripper's reach
    /// (still in the workspace) when the push began.
    pub target_out_of_reach: bool,
    /// Whether the gripper touched that brick.
    pub target_touched: bool,
    /// Whether that brick left the workspace during the push (pushed by another).
    pub(crate) target_left: bool,
    /// Whether the arm moved (the push, or for a refused one the attempt towards it).
    pub attempted: bool,
    /// Robot seconds it took.
    pub robot_time_s: f32,
}

impl ManipulationEvents {
    /// "Empty manipulation: ... the gripper moves to and successfully comes in contact with
    /// the noise object but fails to remove the/a object from the scene." The raw
    /// condition; the category ([`Self::kind`]) gives way to lost and accidental.
    pub(crate) fn is_empty(&self) -> bool {
        self.gripper_touched_noise && self.noise_left == 0 && !self.interest_left
    }

    /// "Lost object: ... fails to come in contact with the object due to it previously
    /// being pushed out of range of the end effector while still within the scene": the
    /// arm moved, the target out of reach was neither touched nor carried out. The raw
    /// condition; the category ([`Self::kind`]) gives way to accidental.
    pub(crate) fn is_lost(&self) -> bool {
        self.attempted && self.target_out_of_reach && !self.target_touched && !self.target_left
    }

    /// Nothing came of it, for no reason the paper names (ours).
    pub(crate) fn is_missed(&self) -> bool {
        !self.gripper_touched_noise
            && self.noise_left == 0
            && !self.interest_left
            && !self.is_lost()
    }

    /// The category, exactly one: "accidental", "lost", "empty", "missed" or "ok", the
    /// first that applies (see the module's doc for why in that order).
    pub fn kind(&self) -> &'static str {
        if self.interest_left {
            "accidental"
        } else if self.is_lost() {
            "lost"
        } else if self.is_empty() {
            "empty"
        } else if self.is_missed() {
            "missed"
        } else {
            "ok"
        }
    }
}

/// An episode's figures, as the paper defines them.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeMetrics {
    /// Executed pushes.
    pub manipulations: usize,
    /// Empty manipulations (exclusive: neither lost nor accidental).
    pub empty: usize,
    /// Lost objects (exclusive: not accidental).
    pub lost: usize,
    /// Accidental removals of the object of interest (0 or 1).
    pub accidental: usize,
    /// Missed manipulations (ours: nothing came of them, in no formula).
    pub missed: usize,
    /// Noise bricks at the start.
    pub noise_objects: usize,
    /// Noise bricks off the table at the end (pushed off or, after a lost object, by hand).
    pub noise_removed: usize,
    /// Of those, removed by hand.
    pub removed_by_hand: usize,
    /// The object of interest is on the table and no noise brick is.
    pub isolated: bool,
    /// Formula 1, percent.
    pub failure_pct: f64,
    /// Formula 2, percent.
    pub success_pct: f64,
    /// Formula 3.
    pub manipulations_per_object: f64,
    /// Robot seconds in all.
    pub robot_time_s: f64,
    /// Robot seconds per manipulation (the paper's formula 4; 0 without manipulations).
    pub seconds_per_manipulation: f64,
    /// Wall-clock seconds the simulation took.
    pub wall_time_s: f64,
}

/// Computes the paper's metrics from the manipulations' events and the final state.
pub(crate) fn episode_metrics(
    events: &[ManipulationEvents],
    noise_objects: usize,
    noise_on_table_at_end: usize,
    removed_by_hand: usize,
    interest_on_table_at_end: bool,
    wall_time_s: f64,
) -> EpisodeMetrics {
    let n = events.len();
    // Each push in one category at most (kind): the paper lists them apart.
    let count = |kind: &str| events.iter().filter(|e| e.kind() == kind).count();
    let (empty, lost, accidental, missed) = (
        count("empty"),
        count("lost"),
        count("accidental"),
        count("missed"),
    );
    // fold from +0.0: `sum` of nothing is -0.0, which would print as "-0.0".
    let robot_time_s: f64 = events
        .iter()
        .map(|e| e.robot_time_s as f64)
        .fold(0.0, |a, b| a + b);
    let pct = |k: usize| {
        if n == 0 {
            0.0
        } else {
            100.0 * k as f64 / n as f64
        }
    };
    EpisodeMetrics {
        manipulations: n,
        empty,
        lost,
        accidental,
        missed,
        noise_objects,
        noise_removed: noise_objects.saturating_sub(noise_on_table_at_end),
        removed_by_hand,
        isolated: interest_on_table_at_end && noise_on_table_at_end == 0,
        failure_pct: pct(empty),
        success_pct: if n == 0 {
            100.0
        } else {
            100.0 * (n as f64 - lost as f64 - accidental as f64) / n as f64
        },
        manipulations_per_object: if noise_objects == 0 {
            0.0
        } else {
            n as f64 / noise_objects as f64
        },
        robot_time_s,
        seconds_per_manipulation: if n == 0 { 0.0 } else { robot_time_s / n as f64 },
        wall_time_s,
    }
}

/// Per-planner averages over episodes (the paper averages its per-configuration figures).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Planner name.
    pub planner: String,
    /// Episodes averaged.
    pub episodes: usize,
    /// Episodes that ended isolated.
    pub isolated_count: usize,
    /// Mean manipulations.
    pub manipulations: f64,
    /// Mean empty manipulations.
    pub empty: f64,
    /// Mean lost objects.
    pub lost: f64,
    /// Mean accidental removals.
    pub accidental: f64,
    /// Mean missed manipulations.
    pub missed: f64,
    /// Mean noise objects.
    pub noise_objects: f64,
    /// Mean noise removed.
    pub noise_removed: f64,
    /// Share of episodes isolated, 0-1.
    pub isolated: f64,
    /// Mean failure percent.
    pub failure_pct: f64,
    /// Mean success percent.
    pub success_pct: f64,
    /// Mean manipulations per object.
    pub manipulations_per_object: f64,
    /// Mean robot seconds per episode.
    pub robot_time_s: f64,
    /// Mean robot seconds per manipulation (the paper's formula 4).
    pub seconds_per_manipulation: f64,
    /// Mean wall seconds per episode.
    pub wall_time_s: f64,
}

/// Averages episode metrics.
pub(crate) fn summarize(planner: &str, episodes: &[&EpisodeMetrics]) -> Summary {
    let n = episodes.len().max(1) as f64;
    // fold from +0.0: `sum` of nothing is -0.0.
    let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| {
        episodes.iter().map(|e| f(e)).fold(0.0, |a, b| a + b) / n
    };
    Summary {
        planner: planner.to_string(),
        episodes: episodes.len(),
        isolated_count: episodes.iter().filter(|e| e.isolated).count(),
        manipulations: mean(&|e| e.manipulations as f64),
        empty: mean(&|e| e.empty as f64),
        lost: mean(&|e| e.lost as f64),
        accidental: mean(&|e| e.accidental as f64),
        missed: mean(&|e| e.missed as f64),
        noise_objects: mean(&|e| e.noise_objects as f64),
        noise_removed: mean(&|e| e.noise_removed as f64),
        isolated: mean(&|e| if e.isolated { 1.0 } else { 0.0 }),
        failure_pct: mean(&|e| e.failure_pct),
        success_pct: mean(&|e| e.success_pct),
        manipulations_per_object: mean(&|e| e.manipulations_per_object),
        robot_time_s: mean(&|e| e.robot_time_s),
        seconds_per_manipulation: mean(&|e| e.seconds_per_manipulation),
        wall_time_s: mean(&|e| e.wall_time_s),
    }
}

/// The 95 % Wilson score interval of a proportion: `successes` of `trials`, as fractions
/// `(low, high)`; `(0, 1)` for no trials.
pub(crate) fn wilson_interval(successes: usize, trials: usize) -> (f64, f64) {
    if trials == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let n = trials as f64;
    let p = successes.min(trials) as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The paper's published averages (its Fig. 6 and section 5), for the tables and charts.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub(crate) struct Published {
    /// Method name.
    pub(crate) method: &'static str,
    /// Success percent.
    pub success_pct: f64,
    /// Failure percent.
    pub failure_pct: f64,
    /// Manipulations per object.
    pub manipulations_per_object: f64,
    /// Minutes per task.
    pub minutes: f64,
    /// Seconds per manipulation (the paper's; for the sorting methods, per successfully
    /// manipulated brick).
    pub seconds_per_manipulation: f64,
}

/// "ours" (the paper's method), Gupta et al. and naive, as the paper reports them.
pub(crate) const PUBLISHED: [Published; 3] = [
    Published {
        method: "paper (Shen et al.)",
        success_pct: 77.46,
        failure_pct: 9.75,
        manipulations_per_object: 0.56,
        minutes: 2.6,
        seconds_per_manipulation: 17.11,
    },
    Published {
        method: "Gupta et al.",
        success_pct: 97.8,
        failure_pct: 12.0,
        manipulations_per_object: 1.78,
        minutes: 12.58,
        seconds_per_manipulation: 44.7,
    },
    Published {
        method: "naive (paper's)",
        success_pct: 90.3,
        failure_pct: 37.0,
        manipulations_per_object: 1.34,
        minutes: 14.18,
        seconds_per_manipulation: 33.5,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(touched_noise: usize, noise_left: usize, interest_left: bool) -> ManipulationEvents {
        ManipulationEvents {
            touched_noise,
            gripper_touched_noise: touched_noise > 0,
            touched_interest: false,
            noise_left,
            interest_left,
            target_out_of_reach: false,
            target_touched: touched_noise > 0,
            target_left: noise_left > 0,
            attempted: true,
            robot_time_s: 10.0,
        }
    }

    fn lost() -> ManipulationEvents {
        ManipulationEvents {
            target_out_of_reach: true,
            ..ev(0, 0, false)
        }
    }

    #[test]
    fn formulas_on_a_hand_made_log() {
        // 6 pushes: 2 good, 1 empty, 1 lost, 1 missed, 1 that took the object of interest off.
        let log = [
            ev(3, 2, false),
            ev(1, 1, false),
            ev(2, 0, false),
            lost(),
            ev(0, 0, false),
            ev(1, 1, true),
        ];
        let kinds: Vec<&str> = log.iter().map(|e| e.kind()).collect();
        assert_eq!(kinds, ["ok", "ok", "empty", "lost", "missed", "accidental"]);
        let m = episode_metrics(&log, 12, 2, 1, false, 0.5);
        assert_eq!(
            (m.manipulations, m.empty, m.lost, m.accidental, m.missed),
            (6, 1, 1, 1, 1)
        );
        assert!((m.failure_pct - 100.0 / 6.0).abs() < 1e-12);
        assert!((m.success_pct - 400.0 / 6.0).abs() < 1e-12);
        assert_eq!(m.manipulations_per_object, 0.5);
        assert_eq!(m.noise_removed, 10);
        assert!(!m.isolated);
        assert_eq!(m.robot_time_s, 60.0);
        assert_eq!(m.seconds_per_manipulation, 10.0);
    }

    #[test]
    fn zero_manipulations() {
        let m = episode_metrics(&[], 0, 0, 0, true, 0.0);
        assert_eq!(
            (m.failure_pct, m.success_pct, m.manipulations_per_object),
            (0.0, 100.0, 0.0)
        );
        assert_eq!(m.seconds_per_manipulation, 0.0);
        // Not -0.0, which prints as "-0.0" (a float `sum` of nothing is -0.0).
        assert!(m.robot_time_s.is_sign_positive(), "{}", m.robot_time_s);
        assert!(m.isolated);
        let none = summarize("paper", &[]);
        let figures = [
            none.failure_pct,
            none.success_pct,
            none.robot_time_s,
            none.manipulations,
        ];
        assert!(
            figures.iter().all(|f| *f == 0.0 && f.is_sign_positive()),
            "{figures:?}"
        );
        let m = episode_metrics(&[], 3, 3, 0, true, 0.0);
        assert_eq!(m.manipulations_per_object, 0.0);
        assert!(!m.isolated, "noise left on the table");
    }

    #[test]
    fn touching_only_the_interest_is_missed_not_lost_or_empty() {
        let e = ManipulationEvents {
            touched_interest: true,
            ..ev(0, 0, false)
        };
        assert!(!e.is_lost() && !e.is_empty());
        assert_eq!(e.kind(), "missed");
        // A target out of reach, never touched, while the gripper nudged another brick
        // without removing it: lost and empty both.
        let e = ManipulationEvents {
            touched_noise: 1,
            gripper_touched_noise: true,
            ..lost()
        };
        assert!(e.is_lost() && e.is_empty(), "both conditions hold");
        assert_eq!(e.kind(), "lost");
        let m = episode_metrics(std::slice::from_ref(&e), 5, 4, 1, true, 0.0);
        assert_eq!(
            (m.lost, m.empty, m.failure_pct, m.success_pct),
            (1, 0, 0.0, 0.0),
            "counted once, as lost"
        );
        // Lost and accidental at once: accidental, counted once in the success formula.
        let both = ManipulationEvents {
            interest_left: true,
            ..e
        };
        assert_eq!(both.kind(), "accidental");
        let m = episode_metrics(&[both, ev(1, 1, false)], 5, 3, 1, false, 0.0);
        assert_eq!((m.lost, m.accidental, m.success_pct), (0, 1, 50.0));
        // No motion at all (the arm could not even reach towards it): not lost.
        let still = ManipulationEvents {
            attempted: false,
            ..lost()
        };
        assert!(!still.is_lost());
        assert_eq!(still.kind(), "missed");
        // Out of reach but carried out by another brick: not lost.
        let e = ManipulationEvents {
            noise_left: 1,
            target_left: true,
            ..lost()
        };
        assert_eq!(e.kind(), "ok");
    }

    #[test]
    fn wilson_intervals_match_the_formula() {
        // Values from the closed form (z = 1.96), to 4 decimals.
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 5e-5 && (a.1 - b.1).abs() < 5e-5;
        assert!(
            close(wilson_interval(5, 10), (0.2366, 0.7634)),
            "{:?}",
            wilson_interval(5, 10)
        );
        assert!(
            close(wilson_interval(0, 10), (0.0, 0.2775)),
            "{:?}",
            wilson_interval(0, 10)
        );
        assert!(
            close(wilson_interval(10, 10), (0.7225, 1.0)),
            "{:?}",
            wilson_interval(10, 10)
        );
        assert!(
            close(wilson_interval(97, 100), (0.9155, 0.9897)),
            "{:?}",
            wilson_interval(97, 100)
        );
        assert_eq!(wilson_interval(0, 0), (0.0, 1.0));
    }

    #[test]
    fn summaries_average_episodes() {
        let a = episode_metrics(&[ev(1, 1, false)], 2, 0, 0, true, 1.0);
        let b = episode_metrics(&[ev(1, 0, false), ev(0, 0, false)], 2, 2, 0, true, 3.0);
        let s = summarize("x", &[&a, &b]);
        assert_eq!(s.episodes, 2);
        assert_eq!(s.isolated_count, 1);
        assert_eq!(s.failure_pct, 25.0);
        assert_eq!(s.success_pct, 100.0);
        assert_eq!(s.missed, 0.5);
        assert_eq!(s.wall_time_s, 2.0);
    }
}
