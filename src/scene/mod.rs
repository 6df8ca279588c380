//! Scenes: the table, where the robot stands, the brick type and where each brick is placed.
//!
//! The on-disk form is the JSON format `isolate-scene/1`, documented in
//! `docs/scene-format.md` and read and written by [`mod@format`]: every broken rule is reported
//! with the key path that broke it (`bricks[3].x`), all of them at once.
//!
//! World frame: the table top is z = 0, x right, y away from the robot, z up; lengths in
//! metres, angles in degrees (as in the file).
//!
//! The effective workspace (the paper's `x_border_min/max`, `y_border_min/max`) is not a
//! property of the file: it is derived from the robot's reach ([`Scene::effective_workspace`]),
//! and lies on the table, which is larger.

pub mod camera;
pub mod error;
pub mod format;
pub mod generate;
pub(crate) mod rules;
pub mod snapshot;
pub mod suite;

use std::fmt;
use std::path::Path;

pub use error::{SceneError, SceneProblem};

use crate::robot::{Placement, Youbot, BASE_SIZE_M};

/// The `format` string of version 1 of the scene format.
pub(crate) const FORMAT: &str = "isolate-scene/1";

/// Default Duplo 2x2 brick size in metres (x, y, z).
pub(crate) const DEFAULT_BRICK_SIZE_M: [f64; 3] = [0.032, 0.032, 0.019];
/// Default brick mass in kilograms.
pub(crate) const DEFAULT_BRICK_MASS_KG: f64 = 0.0035;
/// The largest scene file read, bytes: 1 MiB (500 bricks, the most a scene may have, take
/// about 40 kB).
pub const MAX_FILE_BYTES: u64 = crate::fsutil::read::SCENE_FILE.max_bytes;

/// Smallest and largest supported image size, pixels.
pub const SIZE_RANGE_PX: std::ops::RangeInclusive<u32> = 32..=1024;

/// Default image size, pixels.
pub const DEFAULT_SIZE_PX: u32 = 128;

/// Height of the gripper's tip above the table when it pushes at the bottom of the bricks,
/// metres: the height the effective workspace is derived at.
pub const PUSH_HEIGHT_M: f64 = 0.002;
/// Half the width of the default table, metres (it reaches past the effective workspace
/// on both sides).
pub const TABLE_HALF_WIDTH_M: f64 = 0.35;
/// Depth of the default table from its near edge, metres (it reaches past the effective
/// workspace and the top camera's view).
pub const TABLE_DEPTH_M: f64 = 0.55;
/// Gap between the robot's base and the default table's near edge, metres: more than a
/// brick's width, so that a brick pushed towards the robot falls off the table's edge
/// instead of stopping against the base.
pub const TABLE_GAP_M: f64 = 0.035;

/// The role of a brick: the one object of interest, noise to be cleared away, or a
/// distractor: an object of another colour (and often another shape) that is neither.
/// The segmentation knows green and blue only, so the planners do not see distractors:
/// to them a distractor is an unseen obstacle the arm may push like any other body; the
/// metrics count noise alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The object of interest (green).
    Interest,
    /// A noise object (blue).
    Noise,
    /// Neither (red by default).
    Distractor,
}

impl Role {
    /// The default colour of bricks with this role, linear RGB in 0..1.
    pub fn default_colour(self) -> [f64; 3] {
        match self {
            Role::Interest => [0.10, 0.62, 0.18],
            Role::Noise => [0.10, 0.25, 0.80],
            Role::Distractor => [0.80, 0.10, 0.08],
        }
    }

    /// The name used in scene files.
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Role::Interest => "interest",
            Role::Noise => "noise",
            Role::Distractor => "distractor",
        }
    }
}

/// Colours distractors are drawn in, linear RGB: none green or blue, so the segmentation
/// never takes one for the object of interest or for noise.
pub(crate) const DISTRACTOR_COLOURS: [(&str, [f64; 3]); 5] = [
    ("red", [0.80, 0.10, 0.08]),
    ("yellow", [0.85, 0.68, 0.04]),
    ("orange", [0.90, 0.35, 0.05]),
    ("white", [0.85, 0.85, 0.85]),
    ("black", [0.04, 0.04, 0.04]),
];

/// Shapes distractors are drawn in: other Duplo bricks, `[x, y, z]` metres.
pub(crate) const DISTRACTOR_SHAPES: [(&str, [f64; 3]); 4] = [
    ("duplo 2x4", [0.0636, 0.0318, 0.0192]),
    ("duplo 1x2", [0.0318, 0.0159, 0.0192]),
    ("duplo 2x2 tall", [0.0318, 0.0318, 0.0384]),
    ("duplo 2x2", [0.0318, 0.0318, 0.0192]),
];

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An axis-aligned rectangle on the table plane, world frame: the table top, or the
/// effective workspace.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    /// `[x_min, x_max]` in metres.
    pub x_m: [f64; 2],
    /// `[y_min, y_max]` in metres.
    pub y_m: [f64; 2],
}

impl Rect {
    /// Whether the point lies inside (borders included).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        x_m >= self.x_m[0] && x_m <= self.x_m[1] && y_m >= self.y_m[0] && y_m <= self.y_m[1]
    }

    /// The centre, world frame.
    pub fn centre_m(&self) -> [f64; 2] {
        [
            0.5 * (self.x_m[0] + self.x_m[1]),
            0.5 * (self.y_m[0] + self.y_m[1]),
        ]
    }

    /// Width (x) and depth (y) in metres.
    pub fn size_m(&self) -> [f64; 2] {
        [self.x_m[1] - self.x_m[0], self.y_m[1] - self.y_m[0]]
    }

    /// The overlap of two rectangles, if they overlap with a positive area.
    pub(crate) fn intersection(&self, other: &Rect) -> Option<Rect> {
        let x = [self.x_m[0].max(other.x_m[0]), self.x_m[1].min(other.x_m[1])];
        let y = [self.y_m[0].max(other.y_m[0]), self.y_m[1].min(other.y_m[1])];
        (x[0] < x[1] && y[0] < y[1]).then_some(Rect { x_m: x, y_m: y })
    }

    /// From a `([x_min, x_max], [y_min, y_max])` pair.
    pub(crate) fn from_ranges((x_m, y_m): ([f64; 2], [f64; 2])) -> Rect {
        Rect { x_m, y_m }
    }

    /// The default table for a robot at `placement`: its near edge [`TABLE_GAP_M`] in front
    /// of the base, [`TABLE_HALF_WIDTH_M`] to either side of the base's centre line and
    /// [`TABLE_DEPTH_M`] deep.
    pub fn table_in_front_of(placement: &Placement) -> Rect {
        let [bx, by] = placement.base_in_world_m;
        let front = by + 0.5 * BASE_SIZE_M[0] + TABLE_GAP_M;
        Rect {
            x_m: [bx - TABLE_HALF_WIDTH_M, bx + TABLE_HALF_WIDTH_M].map(round_0_1_mm),
            y_m: [front, front + TABLE_DEPTH_M].map(round_0_1_mm),
        }
    }
}

/// The robot's placement for a table given without one: the base centred on the table's
/// near (-y) edge, [`TABLE_GAP_M`] in front of it.
pub(crate) fn placement_at_table(table: &Rect) -> Placement {
    Placement {
        base_in_world_m: [
            0.5 * (table.x_m[0] + table.x_m[1]),
            table.y_m[0] - TABLE_GAP_M - 0.5 * BASE_SIZE_M[0],
        ]
        .map(round_0_1_mm),
        ..Placement::PAPER
    }
}

/// Rotates an RGB colour's hue (HSV) by `deg` and scales its value, rounding to 1e-4.
pub fn rotate_hue(rgb: [f64; 3], deg: f64, value_scale: f64) -> [f64; 3] {
    let [r, g, b] = rgb;
    let mx = r.max(g).max(b);
    let mn = r.min(g).min(b);
    let d = mx - mn;
    let h = if d == 0.0 {
        0.0
    } else if mx == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if mx == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let h = (h + deg).rem_euclid(360.0);
    let v = (mx * value_scale).clamp(0.0, 1.0);
    let s = if mx == 0.0 { 0.0 } else { d / mx };
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r1, g1, b1) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r1 + m, g1 + m, b1 + m].map(|v| (v.clamp(0.0, 1.0) * 1e4).round() / 1e4)
}

/// Rounded to 0.1 mm, without float noise (0.1083, not 0.10830000000000001), so that
/// derived figures written to files read as written and round-trip exactly.
pub(crate) fn round_0_1_mm(v: f64) -> f64 {
    ((v * 1e4).round() * 100.0).round() / 1e6
}

/// The brick type shared by every brick of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrickSpec {
    /// Size `[sx, sy, sz]` in metres.
    pub size_m: [f64; 3],
    /// Mass in kilograms.
    pub(crate) mass_kg: f64,
}

impl Default for BrickSpec {
    fn default() -> Self {
        Self {
            size_m: DEFAULT_BRICK_SIZE_M,
            mass_kg: DEFAULT_BRICK_MASS_KG,
        }
    }
}

/// One brick as placed (before the physics settles the scene).
#[derive(Clone, Debug, PartialEq)]
pub struct Brick {
    /// Interest or noise.
    pub role: Role,
    /// Footprint centre x in the world frame, metres.
    pub x_m: f64,
    /// Footprint centre y in the world frame, metres.
    pub y_m: f64,
    /// Rotation about z, degrees.
    pub yaw_deg: f64,
    /// Stack level: 0 on the table, n rests on whatever is below it.
    pub level: u32,
    /// Colour override, RGB in 0..1.
    pub colour: Option<[f64; 3]>,
    /// Size override `[x, y, z]` in metres (another Duplo shape); `None`: the scene's brick.
    pub size_m: Option<[f64; 3]>,
}

impl Brick {
    /// A brick on the table with no yaw and the role's colour.
    pub fn new(role: Role, x_m: f64, y_m: f64) -> Self {
        Self {
            role,
            x_m,
            y_m,
            yaw_deg: 0.0,
            level: 0,
            colour: None,
            size_m: None,
        }
    }

    /// Its size: the override, else the scene's brick.
    pub(crate) fn size_or(&self, spec: &BrickSpec) -> [f64; 3] {
        self.size_m.unwrap_or(spec.size_m)
    }

    /// The colour to draw this brick with.
    pub(crate) fn colour_or_default(&self) -> [f64; 3] {
        self.colour.unwrap_or_else(|| self.role.default_colour())
    }
}

/// A whole scene: what a scene file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short identifier, 1-64 characters of `[A-Za-z0-9._-]`.
    pub name: String,
    /// The table top.
    pub table: Rect,
    /// Where the robot stands.
    pub robot: Placement,
    /// The brick type.
    pub brick: BrickSpec,
    /// The bricks; exactly one has role `interest`.
    pub bricks: Vec<Brick>,
}

impl Scene {
    /// A scene in the paper's setup (the robot where the paper has it, the default table)
    /// with default bricks.
    pub fn new(name: impl Into<String>, bricks: Vec<Brick>) -> Scene {
        let robot = Placement::PAPER;
        Scene {
            name: name.into(),
            table: Rect::table_in_front_of(&robot),
            robot,
            brick: BrickSpec::default(),
            bricks,
        }
    }

    /// The robot at its placement.
    pub fn youbot(&self) -> Youbot {
        Youbot::new(self.robot)
    }

    /// The effective workspace: the rectangle of the arm's extensions over the table at push
    /// height ([`crate::robot::reach`]). `None` when the arm reaches no part of the table (a
    /// validated scene always has one).
    pub fn effective_workspace(&self) -> Option<Rect> {
        let bounds = (self.table.x_m, self.table.y_m);
        let ws = Rect::from_ranges(
            self.youbot()
                .effective_workspace_within(PUSH_HEIGHT_M, bounds),
        );
        (ws.x_m[0] < ws.x_m[1] && ws.y_m[0] < ws.y_m[1]).then_some(ws)
    }

    /// Index of the object of interest in `bricks`.
    ///
    /// A validated scene always has exactly one; `None` only for a scene built by hand that
    /// has none.
    pub fn interest_index(&self) -> Option<usize> {
        self.bricks.iter().position(|b| b.role == Role::Interest)
    }

    /// Number of noise bricks.
    pub fn noise_count(&self) -> usize {
        self.bricks.iter().filter(|b| b.role == Role::Noise).count()
    }

    /// Indices of the bricks placed outside the effective workspace: they are out of the
    /// scene from the start (the paper scatters its bricks within the effective workspace).
    pub fn outside_workspace(&self) -> Vec<usize> {
        let Some(ws) = self.effective_workspace() else {
            return (0..self.bricks.len()).collect();
        };
        (0..self.bricks.len())
            .filter(|&i| !ws.contains(self.bricks[i].x_m, self.bricks[i].y_m))
            .collect()
    }

    /// Checks every rule of the format on a scene built in code; the same rules as loading.
    pub fn validate(&self) -> Result<(), Vec<SceneProblem>> {
        let problems = format::check_scene(self, "table");
        if problems.is_empty() {
            Ok(())
        } else {
            Err(problems)
        }
    }

    /// Parses and validates scene JSON. `origin` names the source in error messages.
    pub fn from_json_str(text: &str, origin: &Path) -> Result<Scene, SceneError> {
        format::from_json_str(text, origin)
    }

    /// Reads, parses and validates a scene file: a regular file (or a symlink to one) of at
    /// most [`MAX_FILE_BYTES`]; a FIFO or a device is refused at once, never read.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let bytes = crate::fsutil::read_file(path, crate::fsutil::read::SCENE_FILE)?;
        format::from_json_bytes(&bytes, path)
    }

    /// The scene as JSON text in the file format, pretty-printed, ending in a newline.
    ///
    /// The table, the robot and the brick type are always written out; `yaw`, `level` and
    /// `colour` only where they differ from their defaults.
    pub fn to_json_string(&self) -> String {
        format::to_json_string(self)
    }

    /// Writes the scene to `path` atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        crate::fsutil::write_atomic(path, self.to_json_string().as_bytes()).map_err(|source| {
            SceneError::Io {
                path: path.to_path_buf(),
                source,
            }
        })
    }
}
