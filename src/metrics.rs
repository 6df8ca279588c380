//! The paper's metrics (its section 5, formulas 1-4) and the robot time model.
//!
//! - failure (1): empty manipulations / manipulations;
//! - success (2): (manipulations - lost objects - accidental removals) / manipulations;
//! - manipulations per object (3): manipulations / noise objects at the start;
//! - time (4): robot seconds, from [`RobotTimeModel`].
//!
//! With no manipulation at all (a scene with no noise), failure is 0 % and success 100 %:
//! nothing was attempted and nothing went wrong.

use glam::{Vec2, Vec3};

use crate::physics::Push;

/// How long the robot takes for one push: perceive, travel from its home pose to above the
/// start, lower, sweep at the push speed, lift, travel home. Defaults put a full-width
/// sweep at about 17 s and a short push at about 10 s, the paper's range (17.11 s a push).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotTimeModel {
    /// Taking and processing the top image, seconds.
    pub perception_s: f32,
    /// Home pose of the gripper, world frame, metres (in front of the table, raised).
    pub home_in_world: Vec3,
    /// Travel speed between home and the push, metres per second.
    pub travel_speed_m_per_s: f32,
    /// Height above the table at which the gripper travels to the start, metres.
    pub travel_height_m: f32,
    /// Lowering and lifting speed, metres per second.
    pub vertical_speed_m_per_s: f32,
}

impl Default for RobotTimeModel {
    fn default() -> Self {
        Self {
            perception_s: 1.5,
            home_in_world: Vec3::new(0.0, -0.30, 0.25),
            travel_speed_m_per_s: 0.15,
            travel_height_m: 0.07,
            vertical_speed_m_per_s: 0.05,
        }
    }
}

impl RobotTimeModel {
    /// Robot seconds for one push.
    pub fn push_time_s(&self, push: &Push) -> f32 {
        let above = |p: Vec2| p.extend(self.travel_height_m);
        let approach = self.home_in_world.distance(above(push.start_in_world));
        let retreat = above(push.end_in_world).distance(self.home_in_world);
        let vertical = 2.0 * (self.travel_height_m - push.height_m).max(0.0);
        self.perception_s
            + (approach + retreat) / self.travel_speed_m_per_s
            + vertical / self.vertical_speed_m_per_s
            + push.length_m() / push.speed_m_per_s
    }
}

/// What one manipulation did, from the physics events.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ManipulationEvents {
    /// Bricks the pusher touched.
    pub touched_noise: usize,
    /// Whether the pusher touched the object of interest.
    pub touched_interest: bool,
    /// Noise bricks that left the scene during it.
    pub noise_left: usize,
    /// Whether the object of interest left the scene during it.
    pub interest_left: bool,
    /// Robot seconds it took.
    pub robot_time_s: f32,
}

impl ManipulationEvents {
    /// "Empty manipulation: ... comes in contact with the noise object but fails to
    /// remove the/a object from the scene."
    pub fn is_empty(&self) -> bool {
        self.touched_noise > 0 && self.noise_left == 0
    }

    /// "Lost object: ... fails to come in contact with the object": the pusher touched
    /// no brick at all.
    pub fn is_lost(&self) -> bool {
        self.touched_noise == 0 && !self.touched_interest
    }
}

/// An episode's figures, as the paper defines them.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeMetrics {
    /// Executed pushes.
    pub manipulations: usize,
    /// Empty manipulations.
    pub empty: usize,
    /// Lost objects.
    pub lost: usize,
    /// Accidental removals of the object of interest (0 or 1).
    pub accidental: usize,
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
    /// Wall-clock seconds the simulation took.
    pub wall_time_s: f64,
}

/// Computes the paper's metrics from the manipulations' events and the final state.
pub fn episode_metrics(
    events: &[ManipulationEvents],
    noise_objects: usize,
    noise_on_table_at_end: usize,
    removed_by_hand: usize,
    interest_on_table_at_end: bool,
    wall_time_s: f64,
) -> EpisodeMetrics {
    let n = events.len();
    let empty = events.iter().filter(|e| e.is_empty()).count();
    let lost = events.iter().filter(|e| e.is_lost()).count();
    let accidental = events.iter().filter(|e| e.interest_left).count();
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
        robot_time_s: events.iter().map(|e| e.robot_time_s as f64).sum(),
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
    /// Mean wall seconds per episode.
    pub wall_time_s: f64,
}

/// Averages episode metrics.
pub fn summarize(planner: &str, episodes: &[&EpisodeMetrics]) -> Summary {
    let n = episodes.len().max(1) as f64;
    let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| episodes.iter().map(|e| f(e)).sum::<f64>() / n;
    Summary {
        planner: planner.to_string(),
        episodes: episodes.len(),
        isolated_count: episodes.iter().filter(|e| e.isolated).count(),
        manipulations: mean(&|e| e.manipulations as f64),
        empty: mean(&|e| e.empty as f64),
        lost: mean(&|e| e.lost as f64),
        accidental: mean(&|e| e.accidental as f64),
        noise_objects: mean(&|e| e.noise_objects as f64),
        noise_removed: mean(&|e| e.noise_removed as f64),
        isolated: mean(&|e| if e.isolated { 1.0 } else { 0.0 }),
        failure_pct: mean(&|e| e.failure_pct),
        success_pct: mean(&|e| e.success_pct),
        manipulations_per_object: mean(&|e| e.manipulations_per_object),
        robot_time_s: mean(&|e| e.robot_time_s),
        wall_time_s: mean(&|e| e.wall_time_s),
    }
}

/// The paper's published averages (its Fig. 6 and section 5), for the tables and charts.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Published {
    /// Method name.
    pub method: &'static str,
    /// Success percent.
    pub success_pct: f64,
    /// Failure percent.
    pub failure_pct: f64,
    /// Manipulations per object.
    pub manipulations_per_object: f64,
    /// Minutes per task.
    pub minutes: f64,
}

/// "ours" (the paper's method), Gupta et al. and naive, as the paper reports them.
pub const PUBLISHED: [Published; 3] = [
    Published {
        method: "paper (Shen et al.)",
        success_pct: 77.46,
        failure_pct: 9.75,
        manipulations_per_object: 0.56,
        minutes: 2.6,
    },
    Published {
        method: "Gupta et al.",
        success_pct: 97.8,
        failure_pct: 12.0,
        manipulations_per_object: 1.78,
        minutes: 12.58,
    },
    Published {
        method: "naive (paper's)",
        success_pct: 90.3,
        failure_pct: 37.0,
        manipulations_per_object: 1.34,
        minutes: 14.18,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(touched_noise: usize, noise_left: usize, interest_left: bool) -> ManipulationEvents {
        ManipulationEvents {
            touched_noise,
            touched_interest: false,
            noise_left,
            interest_left,
            robot_time_s: 10.0,
        }
    }

    #[test]
    fn formulas_on_a_hand_made_log() {
        // 5 pushes: 2 good, 1 empty, 1 lost, 1 that took the object of interest off.
        let log = [
            ev(3, 2, false),
            ev(1, 1, false),
            ev(2, 0, false),
            ev(0, 0, false),
            ev(1, 1, true),
        ];
        let m = episode_metrics(&log, 10, 2, 1, false, 0.5);
        assert_eq!(
            (m.manipulations, m.empty, m.lost, m.accidental),
            (5, 1, 1, 1)
        );
        assert_eq!(m.failure_pct, 20.0);
        assert_eq!(m.success_pct, 60.0);
        assert_eq!(m.manipulations_per_object, 0.5);
        assert_eq!(m.noise_removed, 8);
        assert!(!m.isolated);
        assert_eq!(m.robot_time_s, 50.0);
    }

    #[test]
    fn zero_manipulations() {
        let m = episode_metrics(&[], 0, 0, 0, true, 0.0);
        assert_eq!(
            (m.failure_pct, m.success_pct, m.manipulations_per_object),
            (0.0, 100.0, 0.0)
        );
        assert!(m.isolated);
        let m = episode_metrics(&[], 3, 3, 0, true, 0.0);
        assert_eq!(m.manipulations_per_object, 0.0);
        assert!(!m.isolated, "noise left on the table");
    }

    #[test]
    fn touching_only_the_interest_is_neither_lost_nor_empty() {
        let e = ManipulationEvents {
            touched_interest: true,
            ..ev(0, 0, false)
        };
        assert!(!e.is_lost() && !e.is_empty());
    }

    #[test]
    fn a_full_sweep_costs_what_the_paper_reports() {
        let t = RobotTimeModel::default();
        let full = Push::new(Vec2::new(-0.16, 0.05), Vec2::new(0.195, 0.05));
        let short = Push::new(Vec2::new(0.08, -0.1), Vec2::new(0.08, -0.2));
        let (a, b) = (t.push_time_s(&full), t.push_time_s(&short));
        assert!((14.0..20.0).contains(&a), "{a}");
        assert!((8.0..14.0).contains(&b), "{b}");
    }

    #[test]
    fn summaries_average_episodes() {
        let a = episode_metrics(&[ev(1, 1, false)], 2, 0, 0, true, 1.0);
        let b = episode_metrics(&[ev(1, 0, false), ev(0, 0, false)], 2, 2, 0, true, 3.0);
        let s = summarize("x", &[&a, &b]);
        assert_eq!(s.episodes, 2);
        assert_eq!(s.isolated_count, 1);
        assert_eq!(s.failure_pct, 25.0);
        assert_eq!(s.success_pct, 75.0);
        assert_eq!(s.wall_time_s, 2.0);
    }
}
