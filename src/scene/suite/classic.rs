//! The layouts of the nine classic families ([`Family::ALL`]) into a placer (the robot already
//! placed), each from the draws every family makes first (`hard`: the tier; `total`: the
//! bricks in all the family fills up to; `gap`: a shell's or a row's from the object of
//! interest; `yaw`: the object's) and the scene's random stream after them.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::place::{
    distractors, far_edge, interest_near_centre, near_border, near_corner, scatter,
    scatter_uniform, shell, try_place,
};
use super::{Family, Placer};
use crate::scene::{rotate_hue, Role, SceneError};

/// The object of interest near the middle, `total` bricks scattered densely around it.
pub(super) fn dense(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    yaw: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.2, 0.2], yaw)?;
    let total = if hard {
        rng.gen_range(20..=28)
    } else {
        rng.gen_range(12..=16)
    };
    let spread = if hard { 0.07 } else { 0.10 };
    scatter(p, rng, total, |rng| {
        let r = 0.036 + spread * rng.gen::<f64>().powf(1.2);
        let a = rng.gen_range(0.0..std::f64::consts::TAU);
        (ix + r * a.cos(), iy + r * a.sin())
    })?;
    Ok(())
}

/// The object of interest at a border (`ShellBorder`) or in a corner (`ShellCorner`) in a shell of bricks `gap` from it, the rest scattered.
pub(super) fn shell_around(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    family: Family,
    hard: bool,
    total: usize,
    yaw: f64,
    gap: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = if family == Family::ShellBorder {
        near_border(p, rng, yaw)?
    } else {
        near_corner(p, rng, yaw)?
    };
    let members = if hard {
        rng.gen_range(5..=8)
    } else {
        rng.gen_range(2..=4)
    };
    if shell(p, rng, ix, iy, yaw, gap, members) < 2 {
        return Err(SceneError::Generate(
            "fewer than two shell bricks fit".into(),
        ));
    }
    scatter_uniform(p, rng, total)?;
    Ok(())
}

/// The object of interest under one or two bricks, towers of two or three elsewhere, the rest scattered.
pub(super) fn tower(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    total: usize,
    yaw: f64,
) -> Result<(), SceneError> {
    let ws = p.workspace;
    let (ix, iy) = interest_near_centre(p, rng, [0.25, 0.25], yaw)?;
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
    scatter_uniform(p, rng, total)?;
    Ok(())
}

/// The object of interest beside one or two rows of bricks, `gap` apart along a row, the rest scattered.
pub(super) fn rows(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    total: usize,
    gap: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.2, 0.15], 0.0)?;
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
            try_place(p, Role::Noise, x, y, rng.gen_range(-3.0..3.0));
        }
    }
    scatter_uniform(p, rng, total)?;
    Ok(())
}

/// The object of interest at the far edge of the reach, bricks beside and behind it, the rest scattered.
pub(super) fn far_edge_shell(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    total: usize,
    yaw: f64,
    gap: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = far_edge(p, rng, yaw)?;
    // Beside and behind it (between it and the reach's edge, where one fits).
    let members = if hard {
        rng.gen_range(3..=5)
    } else {
        rng.gen_range(1..=3)
    };
    if shell(p, rng, ix, iy, yaw, gap.max(0.002), members) == 0 {
        return Err(SceneError::Generate(
            "no brick fits beside the object of interest".into(),
        ));
    }
    scatter_uniform(p, rng, total)?;
    Ok(())
}

/// Bricks of four sizes (2x2, 2x4, 1x2, a double-height 2x2) around the object of interest.
pub(super) fn mixed_sizes(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    total: usize,
    yaw: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.2, 0.2], yaw)?;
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
    Ok(())
}

/// Bricks of jittered hue and value around the object of interest, and distractors of other colours.
pub(super) fn tinted(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    hard: bool,
    total: usize,
    yaw: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.2, 0.2], yaw)?;
    scatter(p, rng, total, |rng| {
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
    distractors(p, rng, n, (ix, iy));
    Ok(())
}

/// Bricks around the object of interest, the robot already moved.
pub(super) fn robot_moved(
    p: &mut Placer,
    rng: &mut ChaCha8Rng,
    total: usize,
    yaw: f64,
) -> Result<(), SceneError> {
    let (ix, iy) = interest_near_centre(p, rng, [0.25, 0.25], yaw)?;
    scatter(p, rng, total, |rng| {
        let r = 0.036 + 0.13 * rng.gen::<f64>().powf(1.3);
        let a = rng.gen_range(0.0..std::f64::consts::TAU);
        (ix + r * a.cos(), iy + r * a.sin())
    })?;
    Ok(())
}
