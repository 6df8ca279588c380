//! The families issue 31 grew the suite by (`Family::GROWN`): two rings around the object
//! of interest, the object walled at a border, towers of four beside it, 30-40 bricks over
//! the whole workspace, the robot moved to either side, 2x4 walls around the object, and
//! clutter in the far corners of the reach.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::place::{interest_near_centre, place_interest, place_sized, scatter_uniform, try_place};
use super::{Family, Placer};
use crate::robot::Placement;
use crate::scene::{Role, Scene, SceneError, DISTRACTOR_COLOURS};

/// The robot 12-18 cm to either side of the default table's middle (the table stays):
/// the effective workspace is then the reach's side of the table, lopsided.
pub(super) fn move_robot_aside(scene: &mut Scene, rng: &mut ChaCha8Rng) {
    let shift = rng.gen_range(0.12..0.18) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let [bx, by] = Placement::PAPER.base_in_world_m;
    scene.robot = Placement {
        base_in_world_m: [crate::scene::round_0_1_mm(bx + shift), by],
        ..Placement::PAPER
    };
}

/// Two rings of bricks around the object of interest, `gap` (the inner) and a little more (the outer) apart.
pub(super) fn double_ring(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    yaw: f64,
    gap: f64,
) -> Result<(), SceneError> {
    let pitch = p.scene.brick.size_m[0] + gap;
    let (ix, iy) = interest_near_centre(p, rng, [0.15, 0.1], yaw)?;
    // The inner ring's eight places, then the outer ring's sixteen (the 5 x 5
    // frame around it), each taken with a chance, in the object's frame.
    let (inner, outer) = if hard { (0.85, 0.7) } else { (0.6, 0.45) };
    let (s, c) = yaw.to_radians().sin_cos();
    let outer_gap = if hard { gap } else { gap + 0.004 };
    for (ring, chance, step) in [(1i32, inner, pitch), (2, outer, pitch + outer_gap)] {
        for u in -ring..=ring {
            for v in -ring..=ring {
                if i32::max(u.abs(), v.abs()) != ring || !rng.gen_bool(chance) {
                    continue;
                }
                let (du, dv) = (f64::from(u) * step, f64::from(v) * step);
                let (x, y) = (ix + c * du - s * dv, iy + s * du + c * dv);
                try_place(p, Role::Noise, x, y, yaw + rng.gen_range(-3.0..3.0));
            }
        }
    }
    if ring_members(p, 0.02, 0.055) < 3 || ring_members(p, 0.055, 0.11) < 3 {
        return Err(SceneError::Generate(
            "fewer than three bricks fit in a ring".into(),
        ));
    }
    Ok(())
}

/// The object of interest at a border, walled on its three other sides `gap` from it.
pub(super) fn walled_border(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    gap: f64,
) -> Result<(), SceneError> {
    let pitch = p.scene.brick.size_m[0] + gap;
    // Axis-aligned, so that its sides face the borders.
    let (ix, iy, outward) = at_border(p, rng)?;
    let inward = [-outward[0], -outward[1]];
    let across = [-outward[1], outward[0]];
    let mut walled = 0;
    for (k, side) in [inward, across, [-across[0], -across[1]]]
        .iter()
        .enumerate()
    {
        let mut here = 0;
        // The side's middle, and for the inner wall its two corners too.
        let offsets: &[f64] = if k == 0 { &[0.0, 1.0, -1.0] } else { &[0.0] };
        for &o in offsets {
            let x = ix + side[0] * pitch + across[0] * o * pitch;
            let y = iy + side[1] * pitch + across[1] * o * pitch;
            if try_place(p, Role::Noise, x, y, rng.gen_range(-2.0..2.0)) {
                here += 1;
            }
        }
        walled += usize::from(here > 0);
    }
    if walled < 3 {
        return Err(SceneError::Generate(
            "the object of interest is not walled on three sides".into(),
        ));
    }
    fill(p, rng, if hard { 14..=20 } else { 8..=12 })?;
    Ok(())
}

/// Towers of four beside the object of interest.
pub(super) fn tower_four(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    yaw: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.2, 0.1], yaw)?;
    let towers = if hard { 2 } else { 1 };
    let mut built = 0;
    for _ in 0..40 {
        if built == towers {
            break;
        }
        let r = rng.gen_range(0.04..0.07);
        let a = rng.gen_range(0.0..std::f64::consts::TAU);
        let (x, y) = (ix + r * a.cos(), iy + r * a.sin());
        if try_place(p, Role::Noise, x, y, rng.gen_range(0.0..90.0)) {
            // Where it was placed (rounded to a tenth of a millimetre).
            let (x, y) = p.scene.bricks.last().map_or((x, y), |b| (b.x_m, b.y_m));
            for level in 1..4 {
                p.force_jittered(rng, Role::Noise, x, y, level);
            }
            built += 1;
        }
    }
    if built < towers {
        return Err(SceneError::Generate(
            "no tower of four fits beside the object of interest".into(),
        ));
    }
    fill(p, rng, if hard { 14..=20 } else { 8..=12 })?;
    Ok(())
}

/// Bricks over the whole workspace: 30-40 (`Crowd`), or as many as a classic family (`RobotSide`, the robot already moved aside).
pub(super) fn crowd_or_robot_side(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    family: Family,
    hard: bool,
    yaw: f64,
) -> Result<(), SceneError> {
    interest_near_centre(p, rng, [0.25, 0.25], yaw)?;
    let total = match (family, hard) {
        (Family::Crowd, true) => 36..=40,
        (Family::Crowd, false) => 30..=34,
        (_, true) => 16..=24,
        (_, false) => 8..=14,
    };
    fill(p, rng, total)?;
    Ok(())
}

/// 2x4 walls on two or three sides of the object of interest, `gap` from it (a 2x4 distractor in the hard tier).
pub(super) fn walls_2x4(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    yaw: f64,
    gap: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.15, 0.1], yaw)?;
    let [long, short, tall] = TWO_BY_FOUR_M;
    let half = 0.5 * p.scene.brick.size_m[0];
    let walls = if hard { 3 } else { 2 };
    let mut sides = [0.0f64, 90.0, 180.0, 270.0];
    for i in (1..sides.len()).rev() {
        sides.swap(i, rng.gen_range(0..=i));
    }
    let mut built = 0;
    for side in sides {
        if built == walls {
            break;
        }
        // The wall's long side faces the object of interest, `gap` from it, slid
        // along as a pinwheel's blade so that walls on neighbouring sides keep
        // 3 mm apart.
        let a = (yaw + side).to_radians();
        let out = half + gap + 0.5 * short;
        let along = 0.5 * long - half - gap + 0.003;
        let (x, y) = (
            ix + out * a.cos() - along * a.sin(),
            iy + out * a.sin() + along * a.cos(),
        );
        let wall_yaw = yaw + side + 90.0 + rng.gen_range(-1.0..1.0);
        if place_sized(p, Role::Noise, (x, y, wall_yaw), [long, short, tall], None) {
            built += 1;
        }
    }
    if built < walls {
        return Err(SceneError::Generate(
            "the 2x4 walls do not fit around the object of interest".into(),
        ));
    }
    // More 2x4 noise, and 2x4 distractors in the hard tier.
    place_2x4_away(p, rng, Role::Noise, (ix, iy), 0.06);
    if hard {
        place_2x4_away(p, rng, Role::Distractor, (ix, iy), 0.05);
    }
    fill(p, rng, if hard { 14..=20 } else { 8..=12 })?;
    Ok(())
}

/// Clutter in both far corners of the reach.
pub(super) fn far_corners(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    yaw: f64,
) -> Result<(), SceneError> {
    let ws = p.workspace;
    let [w, d] = ws.size_m();
    let [cx, cy] = ws.centre_m();
    let (ix, iy) = (
        cx + rng.gen_range(-0.15..0.15) * w,
        cy + rng.gen_range(-0.2..0.0) * d,
    );
    place_interest(p, ix, iy, yaw)?;
    let per_corner = if hard {
        rng.gen_range(5..=8)
    } else {
        rng.gen_range(3..=5)
    };
    for corner_x in [ws.x_m[0], ws.x_m[1]] {
        let inwards = if corner_x == ws.x_m[0] { 1.0 } else { -1.0 };
        let mut placed = 0;
        for _ in 0..200 {
            if placed == per_corner {
                break;
            }
            // In the outer third on that side, as far from the robot as a brick fits there.
            let x = corner_x + inwards * rng.gen_range(0.016..0.3 * w);
            let brick_yaw = rng.gen_range(0.0..90.0);
            let mut y = ws.y_m[1];
            while y > cy && !p.footprint_fits(x, y, brick_yaw) {
                y -= 0.002;
            }
            let y = y - rng.gen_range(0.0..0.03);
            if y > cy && try_place(p, Role::Noise, x, y, brick_yaw) {
                placed += 1;
            }
        }
        if placed < 2 {
            return Err(SceneError::Generate(
                "fewer than two bricks fit in a far corner of the reach".into(),
            ));
        }
    }
    fill(p, rng, if hard { 16..=24 } else { 8..=14 })?;
    Ok(())
}

/// Scattered noise until the scene holds a number of bricks drawn from `total`.
fn fill(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    total: std::ops::RangeInclusive<usize>,
) -> Result<(), SceneError> {
    let total = rng.gen_range(total);
    scatter_uniform(p, rng, total)
}

/// A 2x4 brick of `role` somewhere in the workspace more than `min_m` from `interest`
/// (40 tries, else none).
fn place_2x4_away(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    role: Role,
    interest: (f64, f64),
    min_m: f64,
) {
    let ws = p.workspace;
    for _ in 0..40 {
        let x = rng.gen_range(ws.x_m[0]..ws.x_m[1]);
        let y = rng.gen_range(ws.y_m[0]..ws.y_m[1]);
        if (x - interest.0).hypot(y - interest.1) > min_m
            && place_sized(
                p,
                role,
                (x, y, rng.gen_range(0.0..180.0)),
                TWO_BY_FOUR_M,
                (role == Role::Distractor).then_some(DISTRACTOR_COLOURS[0].1),
            )
        {
            return;
        }
    }
}

/// A 2x4 Duplo brick's size, metres (as the mixed-sizes family's).
const TWO_BY_FOUR_M: [f64; 3] = [0.0636, 0.0318, 0.0192];

/// Noise bricks on the table whose centres lie `from_m` to `to_m` from the object of
/// interest's.
fn ring_members(p: &Placer, from_m: f64, to_m: f64) -> usize {
    let Some(i) = p.scene.interest_index() else {
        return 0;
    };
    let (ix, iy) = (p.scene.bricks[i].x_m, p.scene.bricks[i].y_m);
    p.scene
        .bricks
        .iter()
        .filter(|b| b.role == Role::Noise && b.level == 0)
        .filter(|b| (from_m..to_m).contains(&(b.x_m - ix).hypot(b.y_m - iy)))
        .count()
}

/// The object of interest (at yaw 0) 3-8 mm inside one of the four borders, and that
/// border's outward direction.
fn at_border(p: &mut Placer, rng: &mut ChaCha8Rng) -> Result<(f64, f64, [f64; 2]), SceneError> {
    let ws = p.workspace;
    let half = 0.5 * p.scene.brick.size_m[0];
    for _ in 0..400 {
        let inset = half + rng.gen_range(0.003..0.008);
        let (x, y, outward) = match rng.gen_range(0..4) {
            0 => (
                ws.x_m[0] + inset,
                rng.gen_range(ws.y_m[0]..ws.y_m[1]),
                [-1.0, 0.0],
            ),
            1 => (
                ws.x_m[1] - inset,
                rng.gen_range(ws.y_m[0]..ws.y_m[1]),
                [1.0, 0.0],
            ),
            2 => (
                rng.gen_range(ws.x_m[0]..ws.x_m[1]),
                ws.y_m[0] + inset,
                [0.0, -1.0],
            ),
            _ => (
                rng.gen_range(ws.x_m[0]..ws.x_m[1]),
                ws.y_m[1] - inset,
                [0.0, 1.0],
            ),
        };
        if try_place(p, Role::Interest, x, y, 0.0) {
            return Ok((x, y, outward));
        }
    }
    Err(SceneError::Generate(
        "no spot at a border fits the object of interest".into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::super::{family_of, suite_of, Families, Tier};
    use super::*;

    /// Every grown family's property, in both tiers over 12 seeds each, drawn twice alike.
    #[test]
    fn each_grown_family_holds_what_it_says_and_is_drawn_the_same_twice() {
        for tier in Tier::ALL {
            let scenes = suite_of(Families::Grown, tier, 0, 60).unwrap();
            assert_eq!(scenes, suite_of(Families::Grown, tier, 0, 60).unwrap());
            for s in &scenes {
                let (t, family) = family_of(&s.name).unwrap();
                assert_eq!(t, tier);
                assert!(Family::GROWN.contains(&family), "{}", s.name);
                let i = s.interest_index().unwrap();
                let (ix, iy) = (s.bricks[i].x_m, s.bricks[i].y_m);
                let noise = || s.bricks.iter().filter(|b| b.role == Role::Noise);
                let within = |from: f64, to: f64| {
                    noise()
                        .filter(|b| b.level == 0)
                        .filter(|b| (from..to).contains(&(b.x_m - ix).hypot(b.y_m - iy)))
                        .count()
                };
                let hard = tier == Tier::Hard;
                match family {
                    Family::DoubleRing => {
                        assert!(within(0.02, 0.055) >= 3, "{}: inner ring", s.name);
                        assert!(within(0.055, 0.11) >= 3, "{}: outer ring", s.name);
                    }
                    Family::WalledBorder => {
                        let ws = s.effective_workspace().unwrap();
                        let to_border = [
                            ix - ws.x_m[0],
                            ws.x_m[1] - ix,
                            iy - ws.y_m[0],
                            ws.y_m[1] - iy,
                        ]
                        .into_iter()
                        .fold(f64::INFINITY, f64::min);
                        assert!(to_border < 0.016 + 0.009, "{}: {to_border} m", s.name);
                        // Three sides: bricks beside it, one pitch away, in three directions.
                        let sides = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
                            .into_iter()
                            .filter(|(ux, uy)| {
                                noise().any(|b| {
                                    let (dx, dy) = (b.x_m - ix, b.y_m - iy);
                                    (dx * ux + dy * uy - 0.036).abs() < 0.008
                                        && (dx * uy - dy * ux).abs() < 0.01
                                })
                            })
                            .count();
                        assert!(sides >= 3, "{}: walled on {sides} sides", s.name);
                    }
                    Family::TowerFour => {
                        let towers = noise()
                            .filter(|b| b.level == 3)
                            .filter(|b| (b.x_m - ix).hypot(b.y_m - iy) < 0.075)
                            .count();
                        assert!(towers >= if hard { 2 } else { 1 }, "{}", s.name);
                    }
                    Family::Crowd => {
                        let n = s.bricks.len();
                        let range = if hard { 36..=40 } else { 30..=34 };
                        assert!(range.contains(&n), "{}: {n} bricks", s.name);
                    }
                    Family::RobotSide => {
                        let shift = (s.robot.base_in_world_m[0]
                            - Placement::PAPER.base_in_world_m[0])
                            .abs();
                        assert!((0.12..=0.18).contains(&shift), "{}: {shift} m", s.name);
                    }
                    Family::Walls2x4 => {
                        let walls = noise()
                            .filter(|b| b.size_m == Some(TWO_BY_FOUR_M))
                            .filter(|b| (b.x_m - ix).hypot(b.y_m - iy) < 0.045)
                            .count();
                        assert!(
                            walls >= if hard { 3 } else { 2 },
                            "{}: {walls} walls",
                            s.name
                        );
                    }
                    Family::FarCorners => {
                        let ws = s.effective_workspace().unwrap();
                        for corner_x in ws.x_m {
                            let [_, cy] = ws.centre_m();
                            let near = noise()
                                .filter(|b| {
                                    (b.x_m - corner_x).abs() < 0.31 * ws.size_m()[0] && b.y_m > cy
                                })
                                .count();
                            assert!(near >= 2, "{}: {near} by {corner_x}", s.name);
                        }
                    }
                    _ => unreachable!(),
                }
            }
        }
    }
}
