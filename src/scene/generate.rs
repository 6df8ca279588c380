//! Seeded scene generators: the paper's ten configurations (its section 4) and random
//! clutter for datasets.
//!
//! Every scene is in the paper's setup (the robot where the paper has it, the default
//! table). Generators place bricks inside the effective workspace and within the gripper's
//! reach (the whole footprint, with a margin: every brick can be pushed at the start; the
//! paper's lost objects come from pushing), without overlap (footprints at least 1 mm
//! apart), and build stacks explicitly with `level`; the physics then settles whatever they
//! make. Positions are rounded to 0.1 mm and yaws to 0.1 degree so that the committed files
//! read well and round-trip exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Brick, BrickSpec, Rect, Role, Scene, SceneError, PUSH_HEIGHT_M};
use crate::robot::Youbot;

/// The seed of the committed `assets/scenes/paper-NN.json` files.
pub const PAPER_SEED: u64 = 2023;
/// Number of bricks in each paper configuration (1 interest + 17 noise).
pub(crate) const PAPER_BRICKS: usize = 18;
/// Smallest gap between two footprints on the same level, metres.
pub(crate) const GAP_M: f64 = 0.001;
/// Margin kept between a generated footprint and the workspace border, metres.
pub(crate) const BORDER_MARGIN_M: f64 = 0.004;
/// Margin by which a generated footprint lies inside the gripper's reach, metres.
pub(crate) const REACH_MARGIN_M: f64 = 0.005;

/// The range of brick counts the random generator accepts.
pub(crate) const RANDOM_BRICKS: std::ops::RangeInclusive<usize> = 2..=40;

/// A clutter pattern for [`random_scene`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Noise spread evenly over the workspace.
    Uniform,
    /// Noise densest around the object of interest, thinning outwards.
    Radial,
    /// Noise in two to four tight clusters, one of them near the object of interest.
    Clusters,
    /// Noise in stacks of two and three around the object of interest.
    Stacks,
}

impl Pattern {
    /// All patterns.
    pub const ALL: [Pattern; 4] = [
        Pattern::Uniform,
        Pattern::Radial,
        Pattern::Clusters,
        Pattern::Stacks,
    ];

    /// Its name on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Pattern::Uniform => "uniform",
            Pattern::Radial => "radial",
            Pattern::Clusters => "clusters",
            Pattern::Stacks => "stacks",
        }
    }
}

/// The file name (without folder) of paper configuration `kind` (1-10).
pub fn paper_file_name(kind: u8) -> String {
    format!("paper-{kind:02}.json")
}

/// The paper's configuration `kind` (1-10) drawn with `seed`.
///
/// - 1-3: scattered radially, densest near the object of interest; stacks of up to 2.
/// - 4-5: more noise on the right (+x); 6-7: on the left (-x); 8-9: in front (-y).
/// - 10: stacks of 3 in the middle, one over the object of interest.
///
/// The object of interest is at the workspace centre in every configuration.
pub fn paper_config(kind: u8, seed: u64) -> Result<Scene, SceneError> {
    if !(1..=10).contains(&kind) {
        return Err(SceneError::Generate(format!(
            "paper configuration {kind} does not exist: the paper has configurations 1 to 10"
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1000).wrapping_add(kind as u64));
    let mut p = Placer::new(Scene::new(format!("paper-{kind:02}"), Vec::new()));
    let [cx, cy] = p.workspace.centre_m();
    let n_noise = PAPER_BRICKS - 1;
    p.push(Role::Interest, cx, cy, 0.0, 0);
    match kind {
        1..=3 => {
            // "scattered radially with its highest density in the middle where the object of
            // interest is and decreasing as it reaches the outer areas ... with maximum
            // stacking height of 2 blocks".
            let n_stacked = 2 + (kind as usize % 2);
            for _ in 0..(n_noise - n_stacked) {
                p.place_sampled(&mut rng, |rng| {
                    let r = 0.036 + 0.105 * rng.gen::<f64>().powf(2.5);
                    let a = rng.gen_range(0.0..std::f64::consts::TAU);
                    (cx + r * a.cos(), cy + r * a.sin())
                })?;
            }
            for _ in 0..n_stacked {
                p.stack_on_nearest_noise(&mut rng, cx, cy, 1)?;
            }
        }
        4..=9 => {
            // "more blocks on the right of the object of interest" (4-5), "on the left" (6-7),
            // "at the front" (8-9). The front is -y: between the object and the robot.
            let (dir_x, dir_y): (f64, f64) = match kind {
                4 | 5 => (1.0, 0.0),
                6 | 7 => (-1.0, 0.0),
                _ => (0.0, -1.0),
            };
            // The effective workspace is wide and shallow: as far as it goes that way, and
            // spread wider across a shallow side.
            let [w, d] = p.workspace.size_m();
            let reach = 0.5 * if dir_x != 0.0 { w } else { d } - 0.02;
            let spread = if dir_x != 0.0 { 0.04 } else { 0.07 };
            let n_major = 12 + (kind as usize % 2);
            // The paper sets these no stacking limit; where one side is full, stacks of three.
            p.max_stack_level = 2;
            for i in 0..n_noise {
                let side = if i < n_major { 1.0 } else { -1.0 };
                p.place_sampled(&mut rng, |rng| {
                    let along = side * (0.036 + (reach - 0.036) * rng.gen::<f64>().powf(1.3));
                    let across = spread * normal(rng);
                    (
                        cx + along * dir_x + across * dir_y.abs(),
                        cy + along * dir_y + across * dir_x.abs(),
                    )
                })?;
            }
        }
        _ => {
            // "the blocks piled up to stacks of 3 heavily concentrated at the middle above the
            // object of interest": the object is the bottom of the central stack.
            for level in 1..=2 {
                p.force_jittered(&mut rng, Role::Noise, cx, cy, level);
            }
            let n_stacks = (n_noise - 2) / 3;
            let phase = rng.gen_range(0.0..std::f64::consts::TAU);
            for s in 0..n_stacks {
                let base = phase + s as f64 * std::f64::consts::TAU / n_stacks as f64;
                let (x, y, yaw) = p.place_sampled(&mut rng, |rng| {
                    let r = rng.gen_range(0.05..0.075);
                    let a = base + rng.gen_range(-0.3..0.3);
                    (cx + r * a.cos(), cy + r * a.sin())
                })?;
                let _ = yaw;
                for level in 1..=2 {
                    p.force_jittered(&mut rng, Role::Noise, x, y, level);
                }
            }
        }
    }
    Ok(p.into_scene())
}

/// A random scene: `count` bricks (2-40, one of them the object of interest) in `pattern`.
pub fn random_scene(seed: u64, count: usize, pattern: Pattern) -> Result<Scene, SceneError> {
    if !RANDOM_BRICKS.contains(&count) {
        return Err(SceneError::Generate(format!(
            "brick count {count} is out of range: random scenes have {} to {} bricks",
            RANDOM_BRICKS.start(),
            RANDOM_BRICKS.end()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let name = format!("random-{}-{count}-{seed}", pattern.as_str());
    let mut p = Placer::new(Scene::new(name, Vec::new()));
    let ws = p.workspace;
    let [w, d] = ws.size_m();
    let [cx0, cy0] = ws.centre_m();
    // The object of interest somewhere in the middle half of the workspace.
    let ix = cx0 + rng.gen_range(-0.25..0.25) * w;
    let iy = cy0 + rng.gen_range(-0.25..0.25) * d;
    p.push(Role::Interest, ix, iy, rng.gen_range(0.0..90.0), 0);
    let n_noise = count - 1;
    // Radial layouts follow the workspace's shape: an ellipse of its half width and depth.
    let (hx, hy) = (0.5 * w, 0.5 * d);
    match pattern {
        Pattern::Uniform => {
            for _ in 0..n_noise {
                p.place_or_stack(&mut rng, |rng| {
                    (
                        rng.gen_range(ws.x_m[0]..ws.x_m[1]),
                        rng.gen_range(ws.y_m[0]..ws.y_m[1]),
                    )
                })?;
            }
        }
        Pattern::Radial => {
            for _ in 0..n_noise {
                p.place_or_stack(&mut rng, |rng| {
                    let u = rng.gen::<f64>().powf(1.6);
                    let a = rng.gen_range(0.0..std::f64::consts::TAU);
                    (
                        ix + (0.036 + (0.8 * hx - 0.036) * u) * a.cos(),
                        iy + (0.036 + (0.8 * hy - 0.036) * u) * a.sin(),
                    )
                })?;
            }
        }
        Pattern::Clusters => {
            let n_clusters = rng.gen_range(2..=4);
            let mut centres = vec![(ix + 0.05 * normal(&mut rng), iy + 0.05 * normal(&mut rng))];
            for _ in 1..n_clusters {
                centres.push((
                    rng.gen_range(ws.x_m[0] + 0.04..ws.x_m[1] - 0.04),
                    rng.gen_range(ws.y_m[0] + 0.04..ws.y_m[1] - 0.04),
                ));
            }
            for i in 0..n_noise {
                let (ccx, ccy) = centres[i % centres.len()];
                p.place_or_stack(&mut rng, |rng| {
                    (ccx + 0.03 * normal(rng), ccy + 0.03 * normal(rng))
                })?;
            }
        }
        Pattern::Stacks => {
            let mut left = n_noise;
            while left > 0 {
                let height = left.min(rng.gen_range(2..=3));
                let (x, y, _) = p.place_or_stack(&mut rng, |rng| {
                    let u = rng.gen_range(0.0..1.0);
                    let a = rng.gen_range(0.0..std::f64::consts::TAU);
                    (
                        ix + (0.04 + (0.8 * hx - 0.04) * u) * a.cos(),
                        iy + (0.04 + (0.8 * hy - 0.04) * u) * a.sin(),
                    )
                })?;
                for level in 1..height {
                    p.force_jittered(&mut rng, Role::Noise, x, y, level as u32);
                }
                left -= height;
            }
        }
    }
    Ok(p.into_scene())
}

/// A standard normal sample (Box-Muller), so that no extra crate is needed.
pub(super) fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

pub(super) fn round_to(v: f64, step: f64) -> f64 {
    let r = (v / step).round() * step;
    // Strip float noise such as 0.041000000000000002 so the files read as written.
    (r * 1e6).round() / 1e6
}

/// Places bricks one by one into a scene, keeping footprints on the same level apart, inside
/// the effective workspace and within reach.
pub(super) struct Placer {
    pub(super) scene: Scene,
    pub(super) workspace: Rect,
    robot: Youbot,
    brick: BrickSpec,
    /// The highest level [`Placer::place_sampled`] stacks on when the layout's area is full.
    pub(super) max_stack_level: u32,
}

/// Attempts per brick before the generator gives up on a free spot.
const ATTEMPTS: usize = 400;

impl Placer {
    /// A placer for `scene` (in the paper's setup, its table and robot validated).
    pub(super) fn new(scene: Scene) -> Self {
        let workspace = scene.effective_workspace().unwrap_or(scene.table);
        Self {
            robot: scene.youbot(),
            brick: scene.brick,
            workspace,
            scene,
            max_stack_level: 1,
        }
    }

    pub(super) fn push(&mut self, role: Role, x_m: f64, y_m: f64, yaw_deg: f64, level: u32) {
        self.scene.bricks.push(Brick {
            role,
            x_m: round_to(x_m, 1e-4),
            y_m: round_to(y_m, 1e-4),
            yaw_deg: round_to(yaw_deg, 0.1),
            level,
            colour: None,
            size_m: None,
        });
    }

    /// A brick on top of (x, y) with a small offset and yaw, as a hand would stack it.
    pub(super) fn force_jittered(
        &mut self,
        rng: &mut impl Rng,
        role: Role,
        x_m: f64,
        y_m: f64,
        level: u32,
    ) {
        let dx = rng.gen_range(-0.002..0.002);
        let dy = rng.gen_range(-0.002..0.002);
        let below_yaw = self
            .scene
            .bricks
            .iter()
            .rev()
            .find(|b| (b.x_m - x_m).abs() < 0.004 && (b.y_m - y_m).abs() < 0.004)
            .map_or(0.0, |b| b.yaw_deg);
        let yaw = below_yaw + rng.gen_range(-4.0..4.0);
        self.push(role, x_m + dx, y_m + dy, yaw, level);
    }

    pub(super) fn footprint_fits(&self, x_m: f64, y_m: f64, yaw_deg: f64) -> bool {
        self.footprint_fits_sized(x_m, y_m, yaw_deg, self.brick.size_m)
    }

    /// Whether a footprint of `size_m` (x and y used) fits at (x, y, yaw): inside the
    /// effective workspace by [`BORDER_MARGIN_M`], within reach, and clear of every brick
    /// on the table by [`GAP_M`].
    pub(super) fn footprint_fits_sized(
        &self,
        x_m: f64,
        y_m: f64,
        yaw_deg: f64,
        size_m: [f64; 3],
    ) -> bool {
        let ws = self.workspace;
        let spec = BrickSpec {
            size_m,
            ..self.brick
        };
        let r = footprint_radius_x(spec, yaw_deg);
        let ry = footprint_radius_y(spec, yaw_deg);
        let inside = x_m - r >= ws.x_m[0] + BORDER_MARGIN_M
            && x_m + r <= ws.x_m[1] - BORDER_MARGIN_M
            && y_m - ry >= ws.y_m[0] + BORDER_MARGIN_M
            && y_m + ry <= ws.y_m[1] - BORDER_MARGIN_M;
        inside
            && self.within_reach(x_m, y_m, r, ry)
            && self.scene.bricks.iter().filter(|b| b.level == 0).all(|b| {
                !footprints_overlap_sized(
                    (x_m, y_m, yaw_deg, [size_m[0], size_m[1]]),
                    (b.x_m, b.y_m, b.yaw_deg, {
                        let s = b.size_or(&self.brick);
                        [s[0], s[1]]
                    }),
                    GAP_M,
                )
            })
    }

    fn try_sample(
        &mut self,
        rng: &mut ChaCha8Rng,
        mut sample: impl FnMut(&mut ChaCha8Rng) -> (f64, f64),
    ) -> Option<(f64, f64, f64)> {
        for _ in 0..ATTEMPTS {
            let (x, y) = sample(rng);
            let yaw = rng.gen_range(0.0..90.0);
            let (x, y, yaw) = (round_to(x, 1e-4), round_to(y, 1e-4), round_to(yaw, 0.1));
            if self.footprint_fits(x, y, yaw) {
                self.push(Role::Noise, x, y, yaw, 0);
                return Some((x, y, yaw));
            }
        }
        None
    }

    /// Places one noise brick on the table at a sampled free spot.
    pub(super) fn place_sampled(
        &mut self,
        rng: &mut ChaCha8Rng,
        sample: impl FnMut(&mut ChaCha8Rng) -> (f64, f64),
    ) -> Result<(f64, f64, f64), SceneError> {
        if let Some(spot) = self.try_sample(rng, sample) {
            return Ok(spot);
        }
        // The area the layout asks for is full: stack on a noise brick (as a hand
        // scattering bricks would), up to `max_stack_level + 1` high, before giving up.
        let [cx, cy] = self.workspace.centre_m();
        self.stack_on_nearest_noise(rng, cx, cy, self.max_stack_level)
    }

    /// Places one noise brick on the table where `sample` says, else anywhere on it within
    /// reach, else on top of an existing noise stack (up to level 2).
    pub(super) fn place_or_stack(
        &mut self,
        rng: &mut ChaCha8Rng,
        sample: impl FnMut(&mut ChaCha8Rng) -> (f64, f64),
    ) -> Result<(f64, f64, f64), SceneError> {
        if let Some(spot) = self.try_sample(rng, sample) {
            return Ok(spot);
        }
        let ws = self.workspace;
        if let Some(spot) = self.try_sample(rng, |rng| {
            (
                rng.gen_range(ws.x_m[0]..ws.x_m[1]),
                rng.gen_range(ws.y_m[0]..ws.y_m[1]),
            )
        }) {
            return Ok(spot);
        }
        let [cx, cy] = self.workspace.centre_m();
        self.stack_on_nearest_noise(rng, cx, cy, 2)
    }

    /// Puts a noise brick on the top of a noise stack near (x, y) that is lower than
    /// `max_level + 1` bricks.
    pub(super) fn stack_on_nearest_noise(
        &mut self,
        rng: &mut ChaCha8Rng,
        x_m: f64,
        y_m: f64,
        max_level: u32,
    ) -> Result<(f64, f64, f64), SceneError> {
        // Candidates: bases (level 0 noise) whose stack top is below max_level; the nearer
        // to (x, y), the likelier.
        let mut bases: Vec<(usize, u32, f64)> = Vec::new();
        for (i, b) in self.scene.bricks.iter().enumerate() {
            if b.level != 0 || b.role != Role::Noise {
                continue;
            }
            let top = self
                .scene
                .bricks
                .iter()
                .filter(|o| (o.x_m - b.x_m).abs() < 0.005 && (o.y_m - b.y_m).abs() < 0.005)
                .map(|o| o.level)
                .max()
                .unwrap_or(0);
            if top < max_level {
                let d = (b.x_m - x_m).hypot(b.y_m - y_m);
                bases.push((i, top, d));
            }
        }
        if bases.is_empty() {
            return Err(SceneError::Generate(format!(
                "no room left for brick {}: the table and the stacks are full",
                self.scene.bricks.len()
            )));
        }
        bases.sort_by(|a, b| a.2.total_cmp(&b.2));
        let pick = (rng.gen::<f64>().powi(2) * bases.len() as f64) as usize;
        let (i, top, _) = bases[pick.min(bases.len() - 1)];
        let (bx, by) = (self.scene.bricks[i].x_m, self.scene.bricks[i].y_m);
        self.force_jittered(rng, Role::Noise, bx, by, top + 1);
        let b = &self.scene.bricks[self.scene.bricks.len() - 1];
        Ok((b.x_m, b.y_m, b.yaw_deg))
    }

    /// Whether the footprint's centre and the corners of its box, grown by
    /// [`REACH_MARGIN_M`], are all within the gripper's reach at push height.
    fn within_reach(&self, x_m: f64, y_m: f64, rx: f64, ry: f64) -> bool {
        let (ex, ey) = (rx + REACH_MARGIN_M, ry + REACH_MARGIN_M);
        [(0.0, 0.0), (-ex, -ey), (ex, -ey), (ex, ey), (-ex, ey)]
            .iter()
            .all(|(dx, dy)| self.robot.reachable([x_m + dx, y_m + dy], PUSH_HEIGHT_M))
    }

    pub(super) fn into_scene(self) -> Scene {
        self.scene
    }
}

fn footprint_radius_x(brick: BrickSpec, yaw_deg: f64) -> f64 {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    0.5 * (brick.size_m[0] * c.abs() + brick.size_m[1] * s.abs())
}

fn footprint_radius_y(brick: BrickSpec, yaw_deg: f64) -> f64 {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    0.5 * (brick.size_m[0] * s.abs() + brick.size_m[1] * c.abs())
}

/// Whether two brick footprints (x, y, yaw in degrees) come closer than `gap_m`
/// (separating-axis test on the two rectangles).
#[cfg(test)]
pub(crate) fn footprints_overlap(
    brick: BrickSpec,
    a: (f64, f64, f64),
    b: (f64, f64, f64),
    gap_m: f64,
) -> bool {
    let size = [brick.size_m[0], brick.size_m[1]];
    footprints_overlap_sized((a.0, a.1, a.2, size), (b.0, b.1, b.2, size), gap_m)
}

/// [`footprints_overlap`] for two footprints of their own sizes: (x, y, yaw in degrees,
/// `[size_x, size_y]` in metres).
pub(crate) fn footprints_overlap_sized(
    a: (f64, f64, f64, [f64; 2]),
    b: (f64, f64, f64, [f64; 2]),
    gap_m: f64,
) -> bool {
    let half = |s: [f64; 2]| [0.5 * s[0] + 0.5 * gap_m, 0.5 * s[1] + 0.5 * gap_m];
    let (ha, hb) = (half(a.3), half(b.3));
    let axes = |yaw_deg: f64| {
        let (s, c) = yaw_deg.to_radians().sin_cos();
        [(c, s), (-s, c)]
    };
    let (ax, bx) = (axes(a.2), axes(b.2));
    let d = (b.0 - a.0, b.1 - a.1);
    let project = |axes: &[(f64, f64); 2], half: [f64; 2], n: (f64, f64)| {
        half[0] * (axes[0].0 * n.0 + axes[0].1 * n.1).abs()
            + half[1] * (axes[1].0 * n.0 + axes[1].1 * n.1).abs()
    };
    for n in ax.iter().chain(bx.iter()) {
        let dist = (d.0 * n.0 + d.1 * n.1).abs();
        if dist > project(&ax, ha, *n) + project(&bx, hb, *n) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_configs_are_valid_and_deterministic() {
        for kind in 1..=10 {
            let a = paper_config(kind, PAPER_SEED).unwrap();
            let b = paper_config(kind, PAPER_SEED).unwrap();
            assert_eq!(a, b);
            a.validate().unwrap();
            assert_eq!(a.bricks.len(), PAPER_BRICKS);
            assert_eq!(a.noise_count(), PAPER_BRICKS - 1);
        }
    }

    #[test]
    fn every_kind_generates_for_many_seeds() {
        for seed in 0..150 {
            for kind in 1..=10 {
                let s = paper_config(kind, seed)
                    .unwrap_or_else(|e| panic!("kind {kind} seed {seed}: {e}"));
                assert_eq!(s.bricks.len(), PAPER_BRICKS);
                s.validate().unwrap();
            }
        }
    }

    #[test]
    fn paper_config_out_of_range_is_an_error() {
        assert!(paper_config(0, 1).is_err());
        assert!(paper_config(11, 1).is_err());
    }

    #[test]
    fn random_scenes_hold_their_count_for_every_pattern() {
        for pattern in Pattern::ALL {
            for count in [2, 5, 18, 30, 40] {
                for seed in 0..3 {
                    let s = random_scene(seed, count, pattern)
                        .unwrap_or_else(|e| panic!("{pattern:?} {count} {seed}: {e}"));
                    s.validate().unwrap();
                    assert_eq!(s.bricks.len(), count, "{pattern:?} {count} {seed}");
                    assert_eq!(s, random_scene(seed, count, pattern).unwrap());
                }
            }
        }
    }

    #[test]
    fn random_count_out_of_range_is_an_error() {
        assert!(random_scene(0, 1, Pattern::Uniform).is_err());
        assert!(random_scene(0, 41, Pattern::Uniform).is_err());
    }

    #[test]
    fn overlap_test() {
        let b = BrickSpec::default();
        assert!(footprints_overlap(
            b,
            (0.0, 0.0, 0.0),
            (0.03, 0.0, 0.0),
            0.001
        ));
        assert!(!footprints_overlap(
            b,
            (0.0, 0.0, 0.0),
            (0.034, 0.0, 0.0),
            0.001
        ));
        // Rotated 45 degrees, the corner reaches 0.0226 out.
        assert!(footprints_overlap(
            b,
            (0.0, 0.0, 0.0),
            (0.036, 0.0, 45.0),
            0.001
        ));
        assert!(!footprints_overlap(
            b,
            (0.0, 0.0, 0.0),
            (0.040, 0.0, 45.0),
            0.001
        ));
    }
}
