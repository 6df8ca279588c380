//! Where a suite family puts its bricks: the object of interest near a border, in a corner
//! or at the far edge of the reach, shells around it, scattered noise, distractors, and the
//! robot moved with another table.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::robot::{Placement, BASE_SIZE_M};
use crate::scene::generate::{normal, Placer};
use crate::scene::{
    Rect, Role, Scene, SceneError, DISTRACTOR_COLOURS, DISTRACTOR_SHAPES, TABLE_GAP_M,
};

/// The robot moved sideways by 4-12 cm and a table of another size (0.5-0.7 m wide,
/// 0.42-0.55 m deep), its near edge where the default table's is.
pub(super) fn move_robot(scene: &mut Scene, rng: &mut ChaCha8Rng) {
    let shift = rng.gen_range(0.04..0.12) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let [bx, by] = Placement::PAPER.base_in_world_m;
    scene.robot = Placement {
        base_in_world_m: [crate::scene::round_0_1_mm(bx + shift), by],
        ..Placement::PAPER
    };
    let half_width = rng.gen_range(0.25..0.35);
    let depth = rng.gen_range(0.42..0.55);
    let front = by + 0.5 * BASE_SIZE_M[0] + TABLE_GAP_M;
    scene.table = Rect {
        x_m: [-half_width, half_width].map(crate::scene::round_0_1_mm),
        y_m: [front, front + depth].map(crate::scene::round_0_1_mm),
    };
}

pub(super) fn interest_xy(p: &Placer) -> [f64; 2] {
    p.scene
        .interest_index()
        .map_or(p.workspace.centre_m(), |i| {
            [p.scene.bricks[i].x_m, p.scene.bricks[i].y_m]
        })
}

pub(super) fn place_interest(p: &mut Placer, x: f64, y: f64, yaw: f64) -> Result<(), SceneError> {
    if try_place(p, Role::Interest, x, y, yaw) {
        Ok(())
    } else {
        Err(SceneError::Generate(format!(
            "the object of interest does not fit at ({x:.3}, {y:.3})"
        )))
    }
}

/// Places a brick at (x, y, yaw) if its footprint fits there.
pub(super) fn try_place(p: &mut Placer, role: Role, x: f64, y: f64, yaw: f64) -> bool {
    let (x, y, yaw) = (
        crate::scene::generate::round_to(x, 1e-4),
        crate::scene::generate::round_to(y, 1e-4),
        crate::scene::generate::round_to(yaw, 0.1),
    );
    let fits = p.footprint_fits(x, y, yaw);
    if fits {
        p.push(role, x, y, yaw, 0);
    }
    fits
}

/// Noise bricks where `sample` says (else anywhere, else stacked) until the scene holds
/// `total` bricks.
pub(super) fn scatter(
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

pub(super) fn scatter_uniform(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    total: usize,
) -> Result<(), SceneError> {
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
pub(super) fn shell(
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
pub(super) fn near_border(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    yaw: f64,
) -> Result<(f64, f64), SceneError> {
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
pub(super) fn near_corner(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    yaw: f64,
) -> Result<(f64, f64), SceneError> {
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
pub(super) fn far_edge(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    yaw: f64,
) -> Result<(f64, f64), SceneError> {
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
pub(super) fn distractors(p: &mut Placer, rng: &mut ChaCha8Rng, n: usize, interest: (f64, f64)) {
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
            if place_sized(p, Role::Distractor, (x, y, yaw), size, Some(colour)) {
                break;
            }
        }
    }
}

/// Places a brick of `role` and `size` (and `colour`, if given) at `(x, y, yaw)` rounded
/// as every suite brick is, if its footprint fits there.
pub(super) fn place_sized(
    p: &mut Placer,
    role: Role,
    (x, y, yaw): (f64, f64, f64),
    size: [f64; 3],
    colour: Option<[f64; 3]>,
) -> bool {
    let (x, y, yaw) = (
        crate::scene::generate::round_to(x, 1e-4),
        crate::scene::generate::round_to(y, 1e-4),
        crate::scene::generate::round_to(yaw, 0.1),
    );
    if !p.footprint_fits_sized(x, y, yaw, size) {
        return false;
    }
    p.push(role, x, y, yaw, 0);
    if let Some(b) = p.scene.bricks.last_mut() {
        b.size_m = Some(size);
        b.colour = colour.or(b.colour);
    }
    true
}

/// The object of interest placed at up to `share` of the workspace's width and depth from
/// its centre, either way.
pub(super) fn interest_near_centre(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    share: [f64; 2],
    yaw: f64,
) -> Result<(f64, f64), SceneError> {
    let [w, d] = p.workspace.size_m();
    let [cx, cy] = p.workspace.centre_m();
    let (ix, iy) = (
        cx + rng.gen_range(-share[0]..share[0]) * w,
        cy + rng.gen_range(-share[1]..share[1]) * d,
    );
    place_interest(p, ix, iy, yaw)?;
    Ok((ix, iy))
}
