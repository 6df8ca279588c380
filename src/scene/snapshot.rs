//! The state of a settled world as plain data: what physics produces and the renderer,
//! perception, metrics and datasets read (no simulation types in it).

use glam::{Quat, Vec3};

use crate::robot::{JointAngles, Placement};
use crate::scene::{Rect, Role};

/// The pose of one brick still in the scene: what the renderer and metrics read.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BrickPose {
    /// Scene index.
    pub index: usize,
    /// Role.
    pub role: Role,
    /// Colour, RGB 0..1.
    pub colour: [f32; 3],
    /// Centre of the brick's box in the world frame, metres.
    pub p_in_world: Vec3,
    /// Orientation: rotation from brick frame to world frame.
    pub world_from_brick: Quat,
    /// Its size when it is not the snapshot's `brick_size_m` (another shape), metres.
    #[serde(default)]
    pub size_m: Option<Vec3>,
}

impl BrickPose {
    /// Its size in a snapshot whose standard brick is `standard_m`.
    pub fn size_or(&self, standard_m: [f32; 3]) -> Vec3 {
        self.size_m.unwrap_or(Vec3::from(standard_m))
    }
}

/// The robot as a snapshot holds it: where it stands and its joint angles (the renderer
/// poses its parts with [`crate::robot::Youbot::part_poses`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    /// Its placement.
    pub placement: Placement,
    /// Its arm's joint angles.
    pub joints: JointAngles,
}

/// A plain copy of the scene's state: the renderer's input.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// The effective workspace, `[[x_min, x_max], [y_min, y_max]]`, metres.
    pub workspace: [[f32; 2]; 2],
    /// The table top, same layout.
    pub table: [[f32; 2]; 2],
    /// Brick size in metres.
    pub brick_size_m: [f32; 3],
    /// The bricks still in the scene, by ascending index.
    pub bricks: Vec<BrickPose>,
    /// The robot; `None` draws the scene without it.
    pub robot: Option<RobotState>,
}

impl Snapshot {
    fn rect(r: &[[f32; 2]; 2]) -> Rect {
        Rect {
            x_m: [r[0][0] as f64, r[0][1] as f64],
            y_m: [r[1][0] as f64, r[1][1] as f64],
        }
    }

    /// The effective workspace, metres.
    pub fn workspace_m(&self) -> Rect {
        Self::rect(&self.workspace)
    }

    /// The table top, metres.
    pub(crate) fn table_m(&self) -> Rect {
        Self::rect(&self.table)
    }

    /// The same scene without the robot (to draw it, or measure what drawing it costs).
    pub fn without_robot(&self) -> Snapshot {
        Snapshot {
            robot: None,
            ..self.clone()
        }
    }

    /// The pose of brick `index`, if it is still in the scene.
    pub fn brick(&self, index: usize) -> Option<&BrickPose> {
        self.bricks.iter().find(|b| b.index == index)
    }

    /// Number of bricks of a role still in the scene.
    pub fn count(&self, role: Role) -> usize {
        self.bricks.iter().filter(|b| b.role == role).count()
    }

    /// Stack level of each brick from its height (0 on the table), by position in `bricks`.
    pub fn levels(&self) -> Vec<u32> {
        let sz = self.brick_size_m[2];
        self.bricks
            .iter()
            .map(|b| ((b.p_in_world.z / sz) - 0.5).round().max(0.0) as u32)
            .collect()
    }
}
