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

use super::generate::Placer;
use super::{Scene, SceneError};

mod classic;
mod grown;
mod place;

use place::{distractors, interest_xy, move_robot};

/// Suite seeds planners are tuned on: `--seed 0` with a count up to 100,000.
pub const DEVELOPMENT_SEEDS: std::ops::Range<u64> = 0..100_000;
/// Suite seeds planners are only reported on, never tuned on: `--seed 1000000`.
pub const TEST_SEEDS: std::ops::Range<u64> = 1_000_000..1_100_000;
/// Most scenes one suite command draws.
pub(crate) const MAX_COUNT: usize = 10_000;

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
    /// Two rings of noise around the object of interest (issue 31's grown suite).
    DoubleRing,
    /// The object of interest at a border, walled by noise on its three other sides.
    WalledBorder,
    /// Towers of four bricks beside the object of interest.
    TowerFour,
    /// 30-40 bricks over the whole workspace, stacking where full.
    Crowd,
    /// The robot moved 12-18 cm to either side of the default table's middle.
    RobotSide,
    /// Walls of 2x4 noise bricks on two or three sides of the object of interest.
    Walls2x4,
    /// Clutter in the two far corners of the reach.
    FarCorners,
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

    /// The families issue 31 grew the suite by, in their own suite order (a suite of
    /// [`Families::Grown`]); [`Family::ALL`]'s suites stay what they were.
    pub(crate) const GROWN: [Family; 7] = [
        Family::DoubleRing,
        Family::WalledBorder,
        Family::TowerFour,
        Family::Crowd,
        Family::RobotSide,
        Family::Walls2x4,
        Family::FarCorners,
    ];

    /// Its name in scene names and reports.
    pub(crate) fn as_str(self) -> &'static str {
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
            Family::DoubleRing => "double-ring",
            Family::WalledBorder => "walled-border",
            Family::TowerFour => "tower-four",
            Family::Crowd => "crowd",
            Family::RobotSide => "robot-side",
            Family::Walls2x4 => "walls-2x4",
            Family::FarCorners => "far-corners",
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
    let family = Family::ALL
        .into_iter()
        .chain(Family::GROWN)
        .find(|f| f.as_str() == family)?;
    Some((tier, family))
}

/// Which families a suite rotates through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Families {
    /// The nine of [`Family::ALL`] (the suites every figure before issue 31 was measured on).
    Classic,
    /// The seven families issue 31 grew the suite by (double-ring to far-corners).
    Grown,
}

impl Families {
    /// The families, in suite order.
    pub(crate) fn list(self) -> &'static [Family] {
        match self {
            Families::Classic => &Family::ALL,
            Families::Grown => &Family::GROWN,
        }
    }
}

/// The suite of `count` scenes of `tier` drawn from `seed` (see the module's doc).
pub fn suite(tier: Tier, seed: u64, count: usize) -> Result<Vec<Scene>, SceneError> {
    suite_of(Families::Classic, tier, seed, count)
}

/// The suite of `count` scenes of `tier` drawn from `seed`, rotating through `families`.
pub fn suite_of(
    families: Families,
    tier: Tier,
    seed: u64,
    count: usize,
) -> Result<Vec<Scene>, SceneError> {
    if count == 0 || count > MAX_COUNT {
        return Err(SceneError::Generate(format!(
            "suite count {count} is out of range: 1 to {MAX_COUNT} scenes"
        )));
    }
    (0..count)
        .map(|i| {
            let list = families.list();
            let family = list[i % list.len()];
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
pub(crate) fn suite_scene(tier: Tier, family: Family, seed: u64) -> Result<Scene, SceneError> {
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
            Err(e) => last = Some(crate::error::chain_text(&e)),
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
    if family == Family::RobotSide {
        grown::move_robot_aside(&mut scene, rng);
    }
    let mut p = Placer::new(scene);
    p.max_stack_level = 1;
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
        Family::Dense => classic::dense(&mut p, rng, hard, yaw)?,
        Family::ShellBorder | Family::ShellCorner => {
            classic::shell_around(&mut p, rng, family, hard, total, yaw, gap)?
        }
        Family::Tower => classic::tower(&mut p, rng, hard, total, yaw)?,
        Family::Rows => classic::rows(&mut p, rng, hard, total, gap)?,
        Family::FarEdge => classic::far_edge_shell(&mut p, rng, hard, total, yaw, gap)?,
        Family::MixedSizes => classic::mixed_sizes(&mut p, rng, total, yaw)?,
        Family::Tinted => classic::tinted(&mut p, rng, hard, total, yaw)?,
        Family::RobotMoved => classic::robot_moved(&mut p, rng, total, yaw)?,
        Family::DoubleRing => grown::double_ring(&mut p, rng, hard, yaw, gap)?,
        Family::WalledBorder => grown::walled_border(&mut p, rng, hard, gap)?,
        Family::TowerFour => grown::tower_four(&mut p, rng, hard, yaw)?,
        Family::Crowd | Family::RobotSide => {
            grown::crowd_or_robot_side(&mut p, rng, family, hard, yaw)?
        }
        Family::Walls2x4 => grown::walls_2x4(&mut p, rng, hard, yaw, gap)?,
        Family::FarCorners => grown::far_corners(&mut p, rng, hard, yaw)?,
    }
    if family != Family::Tinted && hard && rng.gen_bool(0.3) {
        let [ix, iy] = interest_xy(&p);
        let n = rng.gen_range(1..=2);
        distractors(&mut p, rng, n, (ix, iy));
    }
    Ok(p.into_scene())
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
