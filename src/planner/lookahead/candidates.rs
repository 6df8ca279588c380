//! The lookahead's candidate pushes, and the geometric checks that sort them before any
//! simulation: clearance to the object of interest, grazes, and a count of the bricks in
//! the fingers' corridor.

use glam::Vec2;

use super::geometry::{
    half_extent_across, half_extent_along, segment_polygon_distance, swept_line, Estimate,
    InterestBelief,
};
use super::LookaheadConfig;
use crate::physics::Push;
use crate::planner::{behind_m, to_border_m, PlannerConfig};
use crate::scene::PUSH_HEIGHT_M;
use crate::vision::Perception;

/// Sideways shifts of a push line from a brick's centre, metres: every 4 mm across
/// +-20 mm, so that the fingers' edge can catch a brick that lies beside the object of
/// interest while their corridor passes clear of it.
pub(super) const SHIFTS_M: [f32; 11] = [
    -0.02, -0.016, -0.012, -0.008, -0.004, 0.0, 0.004, 0.008, 0.012, 0.016, 0.02,
];
/// Lengths of the short pushes that bring a brick to where a straight push can take it
/// out, metres.
pub(super) const SHORT_TRAVELS_M: [f32; 3] = [0.04, 0.08, 0.12];
/// A brick within this of the object of interest (centre to centre) gets pushes across
/// the line between them too, metres.
pub(super) const NEAR_INTEREST_M: f32 = 0.08;
/// Directions in a full turn besides the axes and the brick-interest line, for bricks
/// near the object of interest.
const EXTRA_DIRECTIONS: usize = 16;

/// What a candidate is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Aim {
    /// Carry bricks out over a border.
    Out,
    /// Move bricks to where a straight push can carry them out.
    Reposition,
}

/// A candidate push.
#[derive(Clone, Debug)]
pub(super) struct Candidate {
    pub push: Push,
    pub target: Vec2,
    pub reason: &'static str,
    pub(crate) aim: Aim,
    /// Margin its corridor keeps from the object of interest.
    pub(crate) margin_m: f32,
    pub(crate) geometric_hits: usize,
}

/// The geometric checks, with the planner's sizes.
pub(super) struct Checks<'a> {
    pub config: &'a PlannerConfig,
    pub tuning: &'a LookaheadConfig,
}

impl Checks<'_> {
    fn corridor_half_width(&self) -> f32 {
        0.5 * self.config.pusher_width_m
    }

    /// How far the fingers' corridor passes from the object of interest's footprints
    /// (negative: it overlaps them), metres; infinite when the gripper passes over it.
    pub(crate) fn clearance_m(&self, push: &Push, interest: &InterestBelief) -> f32 {
        if push.height_m > interest.top_height_m + 0.002 {
            return f32::INFINITY;
        }
        let (a, b) = swept_line(push, self.config.pusher_length_m);
        interest
            .footprints
            .iter()
            .map(|poly| segment_polygon_distance(a, b, poly))
            .fold(f32::INFINITY, f32::min)
            - self.corridor_half_width()
    }

    /// Whether `push` keeps at least `margin_m` between the fingers' corridor and the
    /// object of interest's footprints, or passes over it.
    pub(crate) fn is_safe_by(&self, push: &Push, interest: &InterestBelief, margin_m: f32) -> bool {
        self.clearance_m(push, interest) > margin_m
    }

    /// Where a brick lies relative to the push: along it (0 at the start) and across it.
    fn relation(push: &Push, at: Vec2) -> (f32, f32) {
        let d = push.direction();
        let rel = at - push.start_in_world;
        (rel.dot(d), rel.perp_dot(d).abs())
    }

    /// Whether `push` grazes a brick: the brick lies ahead of the start and the fingers
    /// overlap its oriented footprint by less than `graze_overlap_m`, so that it
    /// may turn and slide off as easily as go where the push goes.
    pub(crate) fn grazes(&self, push: &Push, estimates: &[Estimate]) -> bool {
        let d = push.direction();
        estimates.iter().any(|e| {
            let (along, off) = Self::relation(push, e.at);
            let half = self.corridor_half_width() + half_extent_across(e.size_m, e.yaw_deg, d);
            along > 0.0
                && along < push.length_m() + ahead_of(self.config, e, d)
                && off < half
                && off > half - self.tuning.graze_overlap_m
        })
    }

    /// Bricks (stack levels above the push height) inside the corridor ahead of the start.
    pub(crate) fn hits(&self, push: &Push, estimates: &[Estimate]) -> usize {
        let d = push.direction();
        let sz = self.config.brick_height_m;
        estimates
            .iter()
            .filter(|e| {
                let (along, off) = Self::relation(push, e.at);
                let half = self.corridor_half_width() + half_extent_across(e.size_m, e.yaw_deg, d);
                along > 0.0 && along < push.length_m() + ahead_of(self.config, e, d) && off < half
            })
            .map(|e| {
                let below = ((push.height_m / sz).floor() as u32).min(e.levels);
                (e.levels - below) as usize
            })
            .sum()
    }
}

/// Whether an estimate has the standard brick's footprint (not a 2x4's).
fn is_standard(config: &PlannerConfig, e: &Estimate) -> bool {
    e.size_m.max_element() <= config.brick_m + 0.001
}

/// How far a brick reaches ahead of its centre along `dir`, metres: half a standard
/// brick's side (a bound the corridor checks have always used), or half a longer brick's
/// extent along `dir`.
fn ahead_of(config: &PlannerConfig, e: &Estimate, dir: Vec2) -> f32 {
    if is_standard(config, e) {
        0.5 * config.brick_m
    } else {
        half_extent_along(e.size_m, e.yaw_deg, dir)
    }
}

/// How far behind `e`'s centre a push along `dir` starts: [`behind_m`] for a standard
/// brick (half its diagonal, whatever its yaw); for a longer one (a 2x4), at least its
/// half extent along `dir` and 4 mm for its yaw's error, so that the gripper comes down
/// clear of its end, with the same pusher and air.
pub(super) fn behind_of(config: &PlannerConfig, e: &Estimate, dir: Vec2) -> f32 {
    let standard = behind_m(config);
    if is_standard(config, e) {
        return standard;
    }
    let half_diagonal = 0.5 * config.brick_m * std::f32::consts::SQRT_2;
    standard - half_diagonal
        + half_diagonal.max(half_extent_along(e.size_m, e.yaw_deg, dir) + 0.004)
}

/// A push that starts `behind` (metres, [`behind_of`]) behind `target` and carries it
/// along `dir` until its centre is past the border.
pub(super) fn push_out_along(
    config: &PlannerConfig,
    perception: &Perception,
    target: Vec2,
    dir: Vec2,
    behind: f32,
) -> Push {
    let ahead = 0.5 * config.pusher_length_m + 0.5 * config.brick_m;
    let travel = to_border_m(perception, target, dir) + config.past_border_m - ahead;
    Push::new(
        target - dir * behind,
        target + dir * travel.max(0.01 - behind),
    )
    .with_speed(config.push_speed_m_per_s)
}

/// Candidates as they are made, in order (pushes shorter than a millimetre left out).
struct Made(Vec<Candidate>);

impl Made {
    fn add(&mut self, push: Push, target: Vec2, reason: &'static str, aim: Aim, margin_m: f32) {
        if push.length_m() > 1e-3 {
            self.0.push(Candidate {
                push,
                target,
                reason,
                aim,
                margin_m,
                geometric_hits: 0,
            });
        }
    }
}

/// The four axis directions.
const AXES: [Vec2; 4] = [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y];

/// Every candidate for the perception (see the module doc of the lookahead), in the order
/// they are ranked from: each brick's pushes (straight, shifted, short, then raised over a
/// stack's bottom), the sweeps through each region, then the pushes angled through two
/// bricks.
pub(super) fn candidates(
    config: &PlannerConfig,
    tuning: &LookaheadConfig,
    perception: &Perception,
    interest: &InterestBelief,
    estimates: &[Estimate],
) -> Vec<Candidate> {
    let mut made = Made(Vec::new());
    for est in estimates {
        around_brick(&mut made, config, tuning, perception, interest, est);
        raised(&mut made, config, tuning, perception, interest, est);
    }
    sweeps(&mut made, config, tuning, perception);
    angled_pairs(&mut made, config, tuning, perception, estimates);
    made.0
}

/// A brick's pushes at the push height: straight out along the axes and radially away
/// from the object of interest (and, near it, across the line to it and at angles beside
/// it), each shifted across the brick, in full and short.
fn around_brick(
    made: &mut Made,
    c: &PlannerConfig,
    tuning: &LookaheadConfig,
    perception: &Perception,
    interest: &InterestBelief,
    est: &Estimate,
) {
    let axes = AXES;
    let e = est.at;
    let away = e - interest.at;
    let near = away.length() < NEAR_INTEREST_M && away.length() > 1e-3;
    let mut dirs: Vec<(Vec2, &'static str)> = axes
        .iter()
        .map(|&d| (d, "straight out through a brick"))
        .collect();
    if away.length() > 1e-3 {
        dirs.push((
            away.normalize(),
            "radially away from the object of interest",
        ));
    }
    if near {
        // Across the line to the object of interest, both ways: the brick slides past
        // it instead of towards it or over where it stands.
        let across = away.normalize().perp();
        dirs.push((across, "across the line to the object of interest"));
        dirs.push((-across, "across the line to the object of interest"));
        for k in 0..EXTRA_DIRECTIONS {
            let a = k as f32 * std::f32::consts::TAU / EXTRA_DIRECTIONS as f32;
            let d = Vec2::new(a.cos(), a.sin());
            // Never towards the object of interest.
            if d.dot(away.normalize()) > -0.2 {
                dirs.push((d, "out at an angle, beside the object of interest"));
            }
        }
    }
    for &(dir, reason) in &dirs {
        let side = dir.perp();
        for shift in SHIFTS_M {
            let at = e + side * shift;
            let behind = behind_of(c, est, dir);
            made.add(
                push_out_along(c, perception, at, dir, behind),
                e,
                reason,
                Aim::Out,
                tuning.interest_margin_m,
            );
            // Shorter: to where a straight push can take it out (towards the robot,
            // or towards the centre line, where the reach is deepest).
            for travel in SHORT_TRAVELS_M {
                let start = at - dir * behind;
                let end = at + dir * travel;
                made.add(
                    Push::new(start, end).with_speed(c.push_speed_m_per_s),
                    e,
                    "short, to where a straight push reaches it",
                    Aim::Reposition,
                    if travel <= tuning.short_push_max_m {
                        tuning.reposition_margin_m
                    } else {
                        tuning.interest_margin_m
                    },
                );
            }
        }
    }
}

/// Raised pushes over the bottom of a stack: they take its top and leave what is below.
fn raised(
    made: &mut Made,
    c: &PlannerConfig,
    tuning: &LookaheadConfig,
    perception: &Perception,
    interest: &InterestBelief,
    est: &Estimate,
) {
    let axes = AXES;
    let sz = c.brick_height_m;
    let e = est.at;
    let away = e - interest.at;
    // Raised pushes take the top of a stack and leave what is below.
    for keep in 1..est.levels {
        let h = keep as f32 * sz + 0.003;
        let mut raised_dirs: Vec<Vec2> = axes.to_vec();
        if away.length() > 1e-3 {
            raised_dirs.push(away.normalize());
        }
        for dir in raised_dirs {
            for shift in [-0.008, 0.0, 0.008] {
                made.add(
                    push_out_along(
                        c,
                        perception,
                        e + dir.perp() * shift,
                        dir,
                        behind_of(c, est, dir),
                    )
                    .at_height(h),
                    e,
                    "raised, over the bottom of a stack",
                    Aim::Out,
                    tuning.interest_margin_m,
                );
            }
        }
    }
}

/// Sweeps through each noise region along both axes, as far as the arm reaches.
fn sweeps(made: &mut Made, c: &PlannerConfig, tuning: &LookaheadConfig, perception: &Perception) {
    let ws = perception.workspace;
    let robot = &perception.robot;
    for r in &perception.noise {
        let p = Vec2::from(r.centroid_m);
        let (x0, x1) = (ws.x_m[0] as f32, ws.x_m[1] as f32);
        let (y0, y1) = (ws.y_m[0] as f32, ws.y_m[1] as f32);
        for (s, e) in [
            (Vec2::new(x0, p.y), Vec2::new(x1, p.y)),
            (Vec2::new(x1, p.y), Vec2::new(x0, p.y)),
            (Vec2::new(p.x, y0), Vec2::new(p.x, y1)),
            (Vec2::new(p.x, y1), Vec2::new(p.x, y0)),
        ] {
            // The part of the full-width sweep the arm reaches.
            let Some([t0, t1]) = robot.reachable_part(
                s.as_dvec2().to_array(),
                e.as_dvec2().to_array(),
                PUSH_HEIGHT_M,
            ) else {
                continue;
            };
            let (a, b) = (s.lerp(e, t0 as f32), s.lerp(e, t1 as f32));
            if a.distance(b) > 0.05 {
                made.add(
                    Push::new(a, b).with_speed(c.push_speed_m_per_s),
                    p,
                    "sweep through a region, as far as the arm reaches",
                    Aim::Reposition,
                    tuning.interest_margin_m,
                );
            }
        }
    }
}

/// Pushes angled through two bricks at most 10 cm apart, from either end.
fn angled_pairs(
    made: &mut Made,
    c: &PlannerConfig,
    tuning: &LookaheadConfig,
    perception: &Perception,
    estimates: &[Estimate],
) {
    for (i, ea) in estimates.iter().enumerate() {
        for eb in &estimates[i + 1..] {
            let (a, b) = (ea.at, eb.at);
            let d = b - a;
            if d.length() < 1e-3 || d.length() > 0.1 {
                continue;
            }
            let dir = d.normalize();
            made.add(
                push_out_along(c, perception, a, dir, behind_of(c, ea, dir)),
                a,
                "angled through two bricks",
                Aim::Out,
                tuning.interest_margin_m,
            );
            made.add(
                push_out_along(c, perception, b, -dir, behind_of(c, eb, -dir)),
                b,
                "angled through two bricks",
                Aim::Out,
                tuning.interest_margin_m,
            );
        }
    }
}
