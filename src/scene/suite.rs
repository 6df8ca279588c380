//! The scene suite: families of clutter, in two tiers, for judging planners on scenes they
//! were not tuned on (`isolate scenes suite`, `isolate bench planners`).
//!
//! Scene `i` of a suite drawn with `--seed S` is family [`Family::ALL`]`[i % 9]` drawn with
//! seed `S + i`, so that every family is present in any suite of 9 scenes or more and a
//! scene is the same whatever the suite's count. Its name says its tier, family and seed
//! (`hard-shell-corner-1000004`), so a suite is an ordinary folder of scene files that
//! `isolate run --scene DIR` reads too, and [`family_of`] groups results by family.
//!
//! Every brick is placed inside the effective workspace of the robot and table the family
//! sets, within the gripper's reach, as the paper's generators do ([`super::generate`]).
//!
//! Seeds: planners are tuned on [`DEVELOPMENT_SEEDS`] and reported on [`TEST_SEEDS`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::generate::{normal, Placer};
use super::{
    rotate_hue, Rect, Role, Scene, SceneError, DISTRACTOR_COLOURS, DISTRACTOR_SHAPES, TABLE_GAP_M,
};
use crate::robot::{Placement, BASE_SIZE_M};

/// Suite seeds planners are tuned on: `--seed 0` with a count up to 100,000.
pub const DEVELOPMENT_SEEDS: std::ops::Range<u64> = 0..100_000;
/// Suite seeds planners are only reported on, never tuned on: `--seed 1000000`.
pub const TEST_SEEDS: std::ops::Range<u64> = 1_000_000..1_100_000;
/// Most scenes one suite command draws.
pub const MAX_COUNT: usize = 10_000;

/// How hard a suite is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tier {
    /// Fewer bricks (8-18), gaps of a few millimetres, stacks of two.
    Moderate,
    /// 16-28 bricks packed tight, touching shells, towers of three, more distractors.
    Hard,
}

impl Tier {
    /// Both tiers.
    pub const ALL: [Tier; 2] = [Tier::Moderate, Tier::Hard];

    /// Its name on the command line and in scene names.
    pub fn as_str(self) -> &'static str {
        match self {
            Tier::Moderate => "moderate",
            Tier::Hard => "hard",
        }
    }
}

/// A family of scenes (see the README's "Scene suite" for each in words).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// Noise packed around the object of interest, up to 28 bricks, stacking where full.
    Dense,
    /// A shell of noise touching (hard) or nearly touching the object of interest, which
    /// stands near one of the four borders.
    ShellBorder,
    /// The same at a corner of the effective workspace the gripper reaches.
    ShellCorner,
    /// The object of interest at the bottom of a stack (of two; of three when hard), with
    /// more stacks and towers around.
    Tower,
    /// Walls of noise side by side in front of and behind the object of interest.
    Rows,
    /// The object of interest near the far edge of the reach, noise beside and behind it.
    FarEdge,
    /// Noise of several Duplo sizes (2x2, 2x4, 1x2, 2x2 tall).
    MixedSizes,
    /// Tinted colours (hue and brightness) and distractors of other shapes and colours.
    Tinted,
    /// The robot moved sideways and a table of another size.
    RobotMoved,
}

impl Family {
    /// Every family, in suite order.
    pub const ALL: [Family; 9] = [
        Family::Dense,
        Family::ShellBorder,
        Family::ShellCorner,
        Family::Tower,
        Family::Rows,
        Family::FarEdge,
        Family::MixedSizes,
        Family::Tinted,
        Family::RobotMoved,
    ];

    /// Its name in scene names and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::Dense => "dense",
            Family::ShellBorder => "shell-border",
            Family::ShellCorner => "shell-corner",
            Family::Tower => "tower",
            Family::Rows => "rows",
            Family::FarEdge => "far-edge",
            Family::MixedSizes => "mixed-sizes",
            Family::Tinted => "tinted",
            Family::RobotMoved => "robot-moved",
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The tier and family a suite scene's name says (`hard-shell-corner-1000004`); `None` for
/// any other name.
pub fn family_of(name: &str) -> Option<(Tier, Family)> {
    let (rest, seed) = name.rsplit_once('-')?;
    seed.parse::<u64>().ok()?;
    let (tier, family) = rest.split_once('-')?;
    let tier = Tier::ALL.into_iter().find(|t| t.as_str() == tier)?;
    let family = Family::ALL.into_iter().find(|f| f.as_str() == family)?;
    Some((tier, family))
}

/// The suite of `count` scenes of `tier` drawn from `seed` (see the module's doc).
pub fn suite(tier: Tier, seed: u64, count: usize) -> Result<Vec<Scene>, SceneError> {
    if count == 0 || count > MAX_COUNT {
        return Err(SceneError::Generate(format!(
            "suite count {count} is out of range: 1 to {MAX_COUNT} scenes"
        )));
    }
    (0..count)
        .map(|i| {
            let family = Family::ALL[i % Family::ALL.len()];
            let s = seed.checked_add(i as u64).ok_or_else(|| {
                SceneError::Generate(format!("suite seed {seed} + {i} overflows"))
            })?;
            suite_scene(tier, family, s)
        })
        .collect()
}

/// Attempts at a family's layout before the generator gives up (each draws anew).
const LAYOUT_ATTEMPTS: u64 = 30;

/// One scene of `family` in `tier`, drawn with `seed`.
pub fn suite_scene(tier: Tier, family: Family, seed: u64) -> Result<Scene, SceneError> {
    let name = format!("{}-{}-{seed}", tier.as_str(), family.as_str());
    let mut last = None;
    for attempt in 0..LAYOUT_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(
            seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (tier as u64) << 56
                ^ (family as u64) << 48
                ^ attempt,
        );
        match layout(tier, family, &name, &mut rng) {
            Ok(scene) => match scene.validate() {
                Ok(()) if scene.outside_workspace().is_empty() => return Ok(scene),
                Ok(()) => {
                    last = Some(format!(
                        "bricks {:?} outside the effective workspace",
                        scene.outside_workspace()
                    ))
                }
                Err(problems) => {
                    last = Some(format!(
                        "{} problems, first: {}",
                        problems.len(),
                        problems
                            .first()
                            .map(ToString::to_string)
                            .unwrap_or_default()
                    ))
                }
            },
            Err(e) => last = Some(e.to_string()),
        }
    }
    Err(SceneError::Generate(format!(
        "{name}: no layout after {LAYOUT_ATTEMPTS} attempts ({})",
        last.unwrap_or_default()
    )))
}

fn layout(
    tier: Tier,
    family: Family,
    name: &str,
    rng: &mut ChaCha8Rng,
) -> Result<Scene, SceneError> {
    let hard = tier == Tier::Hard;
    let mut scene = Scene::new(name, Vec::new());
    if family == Family::RobotMoved {
        move_robot(&mut scene, rng);
    }
    let mut p = Placer::new(scene);
    p.max_stack_level = 1;
    let ws = p.workspace;
    let [w, d] = ws.size_m();
    let [cx, cy] = ws.centre_m();
    // Bricks in all (the object of interest included) the family fills up to.
    let total = if hard {
        rng.gen_range(16..=24)
    } else {
        rng.gen_range(8..=14)
    };
    // Gap between a shell's or a wall's bricks and the object of interest.
    let gap = if hard {
        rng.gen_range(0.001..0.003)
    } else {
        rng.gen_range(0.004..0.010)
    };
    let yaw = rng.gen_range(0.0..90.0);
    match family {
        Family::Dense => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.2..0.2) * w,
                cy + rng.gen_range(-0.2..0.2) * d,
            );
            place_interest(&mut p, ix, iy, yaw)?;
            let total = if hard {
                rng.gen_range(20..=28)
            } else {
                rng.gen_range(12..=16)
            };
            let spread = if hard { 0.07 } else { 0.10 };
            scatter(&mut p, rng, total, |rng| {
                let r = 0.036 + spread * rng.gen::<f64>().powf(1.2);
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                (ix + r * a.cos(), iy + r * a.sin())
            })?;
        }
        Family::ShellBorder | Family::ShellCorner => {
            let (ix, iy) = if family == Family::ShellBorder {
                near_border(&mut p, rng, yaw)?
            } else {
                near_corner(&mut p, rng, yaw)?
            };
            let members = if hard {
                rng.gen_range(5..=8)
            } else {
                rng.gen_range(2..=4)
            };
            if shell(&mut p, rng, ix, iy, yaw, gap, members) < 2 {
                return Err(SceneError::Generate(
                    "fewer than two shell bricks fit".into(),
                ));
            }
            scatter_uniform(&mut p, rng, total)?;
        }
        Family::Tower => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.25..0.25) * w,
                cy + rng.gen_range(-0.25..0.25) * d,
            );
            place_interest(&mut p, ix, iy, yaw)?;
            let above = if hard { 2 } else { 1 };
            for level in 1..=above {
                p.force_jittered(rng, Role::Noise, ix, iy, level);
            }
            let towers = if hard {
                rng.gen_range(3..=5)
            } else {
                rng.gen_range(1..=3)
            };
            for _ in 0..towers {
                let (x, y, _) = p.place_or_stack(rng, |rng| {
                    (
                        rng.gen_range(ws.x_m[0]..ws.x_m[1]),
                        rng.gen_range(ws.y_m[0]..ws.y_m[1]),
                    )
                })?;
                let height = if hard { rng.gen_range(2..=3) } else { 2 };
                for level in 1..height {
                    p.force_jittered(rng, Role::Noise, x, y, level);
                }
            }
            scatter_uniform(&mut p, rng, total)?;
        }
        Family::Rows => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.2..0.2) * w,
                cy + rng.gen_range(-0.15..0.15) * d,
            );
            place_interest(&mut p, ix, iy, 0.0)?;
            let pitch = p.scene.brick.size_m[0] + gap;
            let row_gap = if hard { gap } else { rng.gen_range(0.01..0.03) };
            let rows: &[f64] = if hard {
                &[-1.0, 1.0]
            } else if rng.gen_bool(0.5) {
                &[-1.0]
            } else {
                &[1.0]
            };
            for &side in rows {
                let y = iy + side * (p.scene.brick.size_m[1] + row_gap);
                let n = if hard {
                    rng.gen_range(3..=5)
                } else {
                    rng.gen_range(2..=4)
                };
                let first = -(n as f64 - 1.0) / 2.0 + rng.gen_range(-0.5..0.5);
                for k in 0..n {
                    let x = ix + (first + k as f64) * pitch;
                    try_place(&mut p, Role::Noise, x, y, rng.gen_range(-3.0..3.0));
                }
            }
            scatter_uniform(&mut p, rng, total)?;
        }
        Family::FarEdge => {
            let (ix, iy) = far_edge(&mut p, rng, yaw)?;
            // Beside and behind it (between it and the reach's edge, where one fits).
            let members = if hard {
                rng.gen_range(3..=5)
            } else {
                rng.gen_range(1..=3)
            };
            if shell(&mut p, rng, ix, iy, yaw, gap.max(0.002), members) == 0 {
                return Err(SceneError::Generate(
                    "no brick fits beside the object of interest".into(),
                ));
            }
            scatter_uniform(&mut p, rng, total)?;
        }
        Family::MixedSizes => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.2..0.2) * w,
                cy + rng.gen_range(-0.2..0.2) * d,
            );
            place_interest(&mut p, ix, iy, yaw)?;
            let mut placed = 1;
            let mut tries = 0;
            while placed < total && tries < 400 {
                tries += 1;
                let shapes = [
                    [0.032, 0.032, 0.019],
                    [0.0636, 0.0318, 0.0192],
                    [0.0318, 0.0159, 0.0192],
                    [0.0318, 0.0318, 0.0384],
                ];
                let size = shapes[rng.gen_range(0..shapes.len())];
                let r = 0.04 + 0.12 * rng.gen::<f64>();
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                let (x, y, yaw) = (
                    ix + r * a.cos(),
                    iy + r * a.sin(),
                    rng.gen_range(0.0..180.0),
                );
                if p.footprint_fits_sized(x, y, yaw, size) {
                    p.push(Role::Noise, x, y, yaw, 0);
                    if size != p.scene.brick.size_m {
                        if let Some(b) = p.scene.bricks.last_mut() {
                            b.size_m = Some(size);
                        }
                    }
                    placed += 1;
                }
            }
        }
        Family::Tinted => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.2..0.2) * w,
                cy + rng.gen_range(-0.2..0.2) * d,
            );
            place_interest(&mut p, ix, iy, yaw)?;
            scatter(&mut p, rng, total, |rng| {
                let r = 0.036 + 0.12 * rng.gen::<f64>();
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                (ix + r * a.cos(), iy + r * a.sin())
            })?;
            let (hue, value) = if hard { (12.0, 0.2) } else { (8.0, 0.12) };
            for b in &mut p.scene.bricks {
                b.colour = Some(rotate_hue(
                    b.role.default_colour(),
                    rng.gen_range(-hue..hue),
                    rng.gen_range(1.0 - value..1.0 + value),
                ));
            }
            let n = if hard {
                rng.gen_range(2..=5)
            } else {
                rng.gen_range(1..=3)
            };
            distractors(&mut p, rng, n, (ix, iy));
        }
        Family::RobotMoved => {
            let (ix, iy) = (
                cx + rng.gen_range(-0.25..0.25) * w,
                cy + rng.gen_range(-0.25..0.25) * d,
            );
            place_interest(&mut p, ix, iy, yaw)?;
            scatter(&mut p, rng, total, |rng| {
                let r = 0.036 + 0.13 * rng.gen::<f64>().powf(1.3);
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                (ix + r * a.cos(), iy + r * a.sin())
            })?;
        }
    }
    if family != Family::Tinted && hard && rng.gen_bool(0.3) {
        let [ix, iy] = interest_xy(&p);
        let n = rng.gen_range(1..=2);
        distractors(&mut p, rng, n, (ix, iy));
    }
    Ok(p.into_scene())
}

/// The robot moved sideways by 4-12 cm and a table of another size (0.5-0.7 m wide,
/// 0.42-0.55 m deep), its near edge where the default table's is.
fn move_robot(scene: &mut Scene, rng: &mut ChaCha8Rng) {
    let shift = rng.gen_range(0.04..0.12) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let [bx, by] = Placement::PAPER.base_in_world_m;
    scene.robot = Placement {
        base_in_world_m: [super::round_0_1_mm(bx + shift), by],
        ..Placement::PAPER
    };
    let half_width = rng.gen_range(0.25..0.35);
    let depth = rng.gen_range(0.42..0.55);
    let front = by + 0.5 * BASE_SIZE_M[0] + TABLE_GAP_M;
    scene.table = Rect {
        x_m: [-half_width, half_width].map(super::round_0_1_mm),
        y_m: [front, front + depth].map(super::round_0_1_mm),
    };
}

fn interest_xy(p: &Placer) -> [f64; 2] {
    p.scene
        .interest_index()
        .map_or(p.workspace.centre_m(), |i| {
            [p.scene.bricks[i].x_m, p.scene.bricks[i].y_m]
        })
}

fn place_interest(p: &mut Placer, x: f64, y: f64, yaw: f64) -> Result<(), SceneError> {
    if try_place(p, Role::Interest, x, y, yaw) {
        Ok(())
    } else {
        Err(SceneError::Generate(format!(
            "the object of interest does not fit at ({x:.3}, {y:.3})"
        )))
    }
}

/// Places a brick at (x, y, yaw) if its footprint fits there.
fn try_place(p: &mut Placer, role: Role, x: f64, y: f64, yaw: f64) -> bool {
    let (x, y, yaw) = (
        super::generate::round_to(x, 1e-4),
        super::generate::round_to(y, 1e-4),
        super::generate::round_to(yaw, 0.1),
    );
    let fits = p.footprint_fits(x, y, yaw);
    if fits {
        p.push(role, x, y, yaw, 0);
    }
    fits
}

/// Noise bricks where `sample` says (else anywhere, else stacked) until the scene holds
/// `total` bricks.
fn scatter(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    total: usize,
    mut sample: impl FnMut(&mut ChaCha8Rng) -> (f64, f64),
) -> Result<(), SceneError> {
    while p.scene.bricks.len() < total {
        p.place_or_stack(rng, &mut sample)?;
    }
    Ok(())
}

fn scatter_uniform(p: &mut Placer, rng: &mut ChaCha8Rng, total: usize) -> Result<(), SceneError> {
    let ws = p.workspace;
    scatter(p, rng, total, |rng| {
        (
            rng.gen_range(ws.x_m[0]..ws.x_m[1]),
            rng.gen_range(ws.y_m[0]..ws.y_m[1]),
        )
    })
}

/// Up to `members` noise bricks around (x, y) in the object of interest's frame (its four
/// sides and four corners), `gap` from it, each where it fits; how many were placed.
fn shell(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    x: f64,
    y: f64,
    yaw: f64,
    gap: f64,
    members: usize,
) -> usize {
    let [sx, sy, _] = p.scene.brick.size_m;
    let mut slots: Vec<(f64, f64)> = vec![
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (1.0, 1.0),
        (-1.0, 1.0),
        (1.0, -1.0),
        (-1.0, -1.0),
    ];
    // Shuffle: which sides are taken varies.
    for i in (1..slots.len()).rev() {
        slots.swap(i, rng.gen_range(0..=i));
    }
    let (s, c) = yaw.to_radians().sin_cos();
    let mut placed = 0;
    for (u, v) in slots {
        if placed == members {
            break;
        }
        // Along the side, a little slid; at a corner, diagonally out.
        let slide = if u == 0.0 || v == 0.0 {
            normal(rng) * 0.006
        } else {
            0.0
        };
        let (du, dv) = (
            u * (sx + gap) + if u == 0.0 { slide } else { 0.0 },
            v * (sy + gap) + if v == 0.0 { slide } else { 0.0 },
        );
        let (bx, by) = (x + c * du - s * dv, y + s * du + c * dv);
        if try_place(p, Role::Noise, bx, by, yaw + rng.gen_range(-2.0..2.0)) {
            placed += 1;
        }
    }
    placed
}

/// The object of interest 4-25 mm (its footprint's edge) from one of the four borders.
fn near_border(p: &mut Placer, rng: &mut ChaCha8Rng, yaw: f64) -> Result<(f64, f64), SceneError> {
    let ws = p.workspace;
    let half = 0.5 * p.scene.brick.size_m[0] * std::f64::consts::SQRT_2;
    for _ in 0..400 {
        let inset = half + rng.gen_range(0.004..0.025);
        let (x, y) = match rng.gen_range(0..4) {
            0 => (ws.x_m[0] + inset, rng.gen_range(ws.y_m[0]..ws.y_m[1])),
            1 => (ws.x_m[1] - inset, rng.gen_range(ws.y_m[0]..ws.y_m[1])),
            2 => (rng.gen_range(ws.x_m[0]..ws.x_m[1]), ws.y_m[0] + inset),
            _ => (rng.gen_range(ws.x_m[0]..ws.x_m[1]), ws.y_m[1] - inset),
        };
        if try_place(p, Role::Interest, x, y, yaw) {
            return Ok((x, y));
        }
    }
    Err(SceneError::Generate(
        "no spot near a border fits the object of interest".into(),
    ))
}

/// The object of interest in a corner of the effective workspace that the gripper reaches.
fn near_corner(p: &mut Placer, rng: &mut ChaCha8Rng, yaw: f64) -> Result<(f64, f64), SceneError> {
    let ws = p.workspace;
    let half = 0.5 * p.scene.brick.size_m[0] * std::f64::consts::SQRT_2;
    for _ in 0..400 {
        let (fx, fy) = (rng.gen_bool(0.5), rng.gen_bool(0.5));
        let ix = half + rng.gen_range(0.004..0.03);
        let iy = half + rng.gen_range(0.004..0.03);
        let x = if fx { ws.x_m[1] - ix } else { ws.x_m[0] + ix };
        let y = if fy { ws.y_m[1] - iy } else { ws.y_m[0] + iy };
        if try_place(p, Role::Interest, x, y, yaw) {
            return Ok((x, y));
        }
    }
    Err(SceneError::Generate(
        "no reachable corner fits the object of interest".into(),
    ))
}

/// The object of interest as far from the robot as it fits (within 1.5 cm of that), across
/// the middle of the workspace.
fn far_edge(p: &mut Placer, rng: &mut ChaCha8Rng, yaw: f64) -> Result<(f64, f64), SceneError> {
    let ws = p.workspace;
    let [cx, _] = ws.centre_m();
    let [w, _] = ws.size_m();
    for _ in 0..100 {
        let x = cx + rng.gen_range(-0.3..0.3) * w;
        // The farthest y that fits, by 2 mm steps from the far border.
        let mut y = ws.y_m[1];
        while y > ws.y_m[0] && !p.footprint_fits(x, y, yaw) {
            y -= 0.002;
        }
        if y <= ws.y_m[0] {
            continue;
        }
        let y = y - rng.gen_range(0.0..0.015);
        if try_place(p, Role::Interest, x, y, yaw) {
            return Ok((x, y));
        }
    }
    Err(SceneError::Generate(
        "no spot near the far reach edge fits the object of interest".into(),
    ))
}

/// `n` distractors (other Duplo shapes and colours) where they fit, at least 5 cm from the
/// object of interest.
fn distractors(p: &mut Placer, rng: &mut ChaCha8Rng, n: usize, interest: (f64, f64)) {
    let ws = p.workspace;
    for _ in 0..n {
        let (_, size) = DISTRACTOR_SHAPES[rng.gen_range(0..DISTRACTOR_SHAPES.len())];
        let (_, colour) = DISTRACTOR_COLOURS[rng.gen_range(0..DISTRACTOR_COLOURS.len())];
        for _ in 0..50 {
            let x = rng.gen_range(ws.x_m[0]..ws.x_m[1]);
            let y = rng.gen_range(ws.y_m[0]..ws.y_m[1]);
            let yaw = rng.gen_range(0.0..180.0);
            if (x - interest.0).hypot(y - interest.1) < 0.05 {
                continue;
            }
            let (x, y, yaw) = (
                super::generate::round_to(x, 1e-4),
                super::generate::round_to(y, 1e-4),
                super::generate::round_to(yaw, 0.1),
            );
            if p.footprint_fits_sized(x, y, yaw, size) {
                p.push(Role::Distractor, x, y, yaw, 0);
                if let Some(b) = p.scene.bricks.last_mut() {
                    b.size_m = Some(size);
                    b.colour = Some(colour);
                }
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_to_their_family() {
        for tier in Tier::ALL {
            for family in Family::ALL {
                let name = format!("{}-{}-1000004", tier.as_str(), family.as_str());
                assert_eq!(family_of(&name), Some((tier, family)));
            }
        }
        assert_eq!(family_of("paper-01"), None);
        assert_eq!(family_of("hard-dense-x"), None);
        assert_eq!(family_of("hard-nothing-3"), None);
    }

    #[test]
    fn a_bad_count_is_an_error() {
        assert!(suite(Tier::Hard, 0, 0).is_err());
        assert!(suite(Tier::Hard, 0, MAX_COUNT + 1).is_err());
    }
}
