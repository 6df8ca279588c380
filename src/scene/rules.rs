//! The semantic rules of a scene: the physical limits of every value, one object of
//! interest, bricks on the table and in view; every problem named by its key.

use super::{Brick, Rect, Role, Scene, SceneProblem};

/// The physical limits of a scene, each documented in `docs/scene-format.md`: outside them
/// a scene is refused, naming the key and the limit.
pub mod limits {
    /// Each side of a brick, metres: at least 15 mm (4 pixels in the default 128 px top
    /// view, the least the segmentation sees as a brick), at most 0.1 m (more than that
    /// fills over half the effective workspace's depth).
    pub(crate) const BRICK_SIZE_M: [f64; 2] = [0.015, 0.1];
    /// The fewest pixels a brick's footprint side may span in the top view at the default
    /// 128 px: the effective workspace grows wider as the table gets shallower, so a brick
    /// inside [`BRICK_SIZE_M`] can still be too small to see.
    pub(crate) const MIN_BRICK_PX: f64 = 4.0;
    /// A brick's mass, kilograms: 0.1 g to 1 kg.
    pub(crate) const BRICK_MASS_KG: [f64; 2] = [1e-4, 1.0];
    /// A brick's yaw, degrees.
    pub(crate) const YAW_DEG: [f64; 2] = [-360.0, 360.0];
    /// The highest stack level (a brick at level 20 starts about 0.4 m up).
    pub(crate) const MAX_LEVEL: u32 = 20;
    /// Most bricks in a scene.
    pub(crate) const MAX_BRICKS: usize = 500;
    /// Each side of the table, metres.
    pub(crate) const TABLE_SIDE_M: [f64; 2] = [0.05, 2.0];
    /// How far from the world origin the table's edges and the robot's base may be, metres.
    pub(crate) const MAX_COORDINATE_M: f64 = 5.0;
}

fn out_of_limits(
    key: String,
    value: f64,
    [min, max]: [f64; 2],
    unit: &'static str,
    problems: &mut Vec<SceneProblem>,
) {
    if !(min..=max).contains(&value) {
        problems.push(SceneProblem::OutOfLimits {
            key,
            value,
            min,
            max,
            unit,
        });
    }
}

/// The semantic rules: everything that is not about JSON types and keys. `table_key` is the
/// name the table was given under (`table`, or `workspace` in files written before the
/// robot); brick `k` of `scene` is `bricks[brick_keys[k]]` in the file (bricks that failed
/// to parse are missing from the scene); with `bricks_incomplete`, the rule of one object of
/// interest is not judged (a brick that could not be read may be it).
pub(crate) fn check_scene_keys(
    scene: &Scene,
    table_key: &str,
    brick_keys: &[usize],
    bricks_incomplete: bool,
) -> Vec<SceneProblem> {
    let mut problems = Vec::new();
    check_name(&scene.name, &mut problems);
    let table_ok = check_table(scene.table, table_key, &mut problems);
    let base_ok = check_robot_base(scene.robot.base_in_world_m, &mut problems);
    if table_ok && base_ok {
        let footprint = Rect::from_ranges(scene.youbot().base_footprint_m());
        if footprint.intersection(&scene.table).is_some() {
            problems.push(SceneProblem::RobotOnTable { footprint });
        } else if scene.effective_workspace().is_none() {
            problems.push(SceneProblem::TableOutOfReach {
                base_m: scene.robot.base_in_world_m,
            });
        }
    }
    let workspace = (table_ok && base_ok)
        .then(|| scene.effective_workspace())
        .flatten();
    check_brick_defaults(scene, workspace, &mut problems);
    let key_of = |k: usize| brick_keys.get(k).copied().unwrap_or(k);
    check_brick_counts(scene, brick_keys, bricks_incomplete, key_of, &mut problems);
    let table = table_ok.then_some(scene.table);
    for (k, b) in scene.bricks.iter().enumerate() {
        check_brick(b, key_of(k), table, &mut problems);
    }
    problems
}

/// `v` is finite, or a problem at `key` says it is not.
fn finite(key: String, v: f64, problems: &mut Vec<SceneProblem>) -> bool {
    if v.is_finite() {
        true
    } else {
        problems.push(SceneProblem::NonFinite { key });
        false
    }
}

/// A brick's side at `key`: finite, positive and within [`limits::BRICK_SIZE_M`].
fn check_side(key: String, side_m: f64, problems: &mut Vec<SceneProblem>) {
    if finite(key.clone(), side_m, problems) {
        if side_m <= 0.0 {
            problems.push(SceneProblem::NotPositive { key, value: side_m });
        } else {
            out_of_limits(key, side_m, limits::BRICK_SIZE_M, "m", problems);
        }
    }
}

/// 1 to 64 characters of letters, digits, `.`, `_` and `-`.
fn check_name(name: &str, problems: &mut Vec<SceneProblem>) {
    let name_ok = (1..=64).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if !name_ok {
        problems.push(SceneProblem::Name {
            found: shorten(name),
        });
    }
}

/// The table's ranges, finite, not empty and within the limits; whether they are usable.
fn check_table(table: Rect, table_key: &str, problems: &mut Vec<SceneProblem>) -> bool {
    use limits::{MAX_COORDINATE_M, TABLE_SIDE_M};
    let mut table_ok = true;
    for (axis, range) in [("x", table.x_m), ("y", table.y_m)] {
        let key = format!("{table_key}.{axis}");
        let ok = finite(format!("{key}[0]"), range[0], problems)
            & finite(format!("{key}[1]"), range[1], problems);
        if ok && range[0] >= range[1] {
            problems.push(SceneProblem::EmptyRange {
                key,
                min: range[0],
                max: range[1],
            });
            table_ok = false;
        } else if ok {
            let before = problems.len();
            for (k, v) in range.iter().enumerate() {
                let lim = [-MAX_COORDINATE_M, MAX_COORDINATE_M];
                out_of_limits(format!("{key}[{k}]"), *v, lim, "m", problems);
            }
            out_of_limits(
                key,
                range[1] - range[0],
                TABLE_SIDE_M,
                "m (its side)",
                problems,
            );
            table_ok &= problems.len() == before;
        }
        table_ok &= ok;
    }
    table_ok
}

/// The robot's base position, finite and within the limits; whether it is usable.
fn check_robot_base(base_in_world_m: [f64; 2], problems: &mut Vec<SceneProblem>) -> bool {
    let [bx, by] = base_in_world_m;
    let base_ok =
        finite("robot.base[0]".into(), bx, problems) & finite("robot.base[1]".into(), by, problems);
    if !base_ok {
        return false;
    }
    let before = problems.len();
    for (k, v) in [bx, by].iter().enumerate() {
        let lim = [-limits::MAX_COORDINATE_M, limits::MAX_COORDINATE_M];
        out_of_limits(format!("robot.base[{k}]"), *v, lim, "m", problems);
    }
    problems.len() == before
}

/// The default brick's size (within the limits, and enough pixels in the top view of the
/// `workspace` when there is one) and mass.
fn check_brick_defaults(scene: &Scene, workspace: Option<Rect>, problems: &mut Vec<SceneProblem>) {
    use limits::{BRICK_MASS_KG, MIN_BRICK_PX};
    let before_size = problems.len();
    for (i, s) in scene.brick.size_m.iter().enumerate() {
        check_side(format!("brick.size[{i}]"), *s, problems);
    }
    if let (true, Some(ws)) = (problems.len() == before_size, workspace) {
        let (_, half_view_m) = crate::scene::camera::top_view_on_table(&ws);
        let view_m = 2.0 * f64::from(half_view_m);
        let size_px = crate::scene::DEFAULT_SIZE_PX;
        let side_m = scene.brick.size_m[0].min(scene.brick.size_m[1]);
        let px = side_m / view_m * f64::from(size_px);
        if px < MIN_BRICK_PX {
            problems.push(SceneProblem::TooFewPixels {
                side_m,
                px,
                size_px,
                view_m,
                min_px: MIN_BRICK_PX,
            });
        }
    }
    let m = scene.brick.mass_kg;
    if finite("brick.mass".into(), m, problems) {
        if m <= 0.0 {
            problems.push(SceneProblem::NotPositive {
                key: "brick.mass".into(),
                value: m,
            });
        } else {
            out_of_limits("brick.mass".into(), m, BRICK_MASS_KG, "kg", problems);
        }
    }
}

/// At most [`limits::MAX_BRICKS`] bricks (counting keys past the last one read), and one
/// object of interest (unless the bricks read are incomplete and hold at most one).
fn check_brick_counts(
    scene: &Scene,
    brick_keys: &[usize],
    bricks_incomplete: bool,
    key_of: impl Fn(usize) -> usize,
    problems: &mut Vec<SceneProblem>,
) {
    let total = brick_keys
        .iter()
        .map(|k| k + 1)
        .max()
        .unwrap_or(0)
        .max(scene.bricks.len());
    if total > limits::MAX_BRICKS {
        problems.push(SceneProblem::TooManyBricks {
            count: total,
            max: limits::MAX_BRICKS,
        });
    }
    let interest: Vec<usize> = scene
        .bricks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.role == Role::Interest)
        .map(|(i, _)| key_of(i))
        .collect();
    let interest_count_known = !bricks_incomplete || interest.len() > 1;
    if interest.len() != 1 && interest_count_known {
        problems.push(SceneProblem::InterestCount {
            count: interest.len(),
            indices: if interest.len() > 1 { interest } else { vec![] },
        });
    }
}

/// One brick, `bricks[i]` in the file: finite pose, yaw and level within the limits, on the
/// `table` (when the table is usable), colour channels in 0..=1, its own size if it has one.
fn check_brick(b: &Brick, i: usize, table: Option<Rect>, problems: &mut Vec<SceneProblem>) {
    use limits::{MAX_LEVEL, YAW_DEG};
    let key = format!("bricks[{i}]");
    let xy_ok =
        finite(format!("{key}.x"), b.x_m, problems) & finite(format!("{key}.y"), b.y_m, problems);
    if finite(format!("{key}.yaw"), b.yaw_deg, problems) {
        out_of_limits(
            format!("{key}.yaw"),
            b.yaw_deg,
            YAW_DEG,
            "degrees",
            problems,
        );
    }
    if b.level > MAX_LEVEL {
        problems.push(SceneProblem::OutOfLimits {
            key: format!("{key}.level"),
            value: b.level as f64,
            min: 0.0,
            max: MAX_LEVEL as f64,
            unit: "",
        });
    }
    if let (true, Some(table)) = (xy_ok, table) {
        if !table.contains(b.x_m, b.y_m) {
            problems.push(SceneProblem::OutsideTable {
                key,
                x_m: b.x_m,
                y_m: b.y_m,
                table,
            });
        }
    }
    if let Some(c) = b.colour {
        for (j, v) in c.iter().enumerate() {
            let key = format!("bricks[{i}].colour[{j}]");
            if finite(key.clone(), *v, problems) && !(0.0..=1.0).contains(v) {
                problems.push(SceneProblem::Colour { key, value: *v });
            }
        }
    }
    if let Some(size) = b.size_m {
        for (j, v) in size.iter().enumerate() {
            check_side(format!("bricks[{i}].size[{j}]"), *v, problems);
        }
    }
}

/// [`check_scene_keys`] for a scene built in code (every brick present, keyed by position).
pub(crate) fn check_scene(scene: &Scene, table_key: &str) -> Vec<SceneProblem> {
    check_scene_keys(scene, table_key, &[], false)
}

/// At most [`SHORTEN_CHARS`] characters of `s`, with "..." and the full length past that:
/// a 10 MB name must not make 10 MB of messages.
pub(crate) fn shorten(s: &str) -> String {
    let n = s.chars().count();
    if n <= SHORTEN_CHARS {
        s.to_string()
    } else {
        let head: String = s.chars().take(SHORTEN_CHARS).collect();
        format!("{head}... ({n} characters)")
    }
}

/// How much of a value a message quotes.
pub(crate) const SHORTEN_CHARS: usize = 60;
