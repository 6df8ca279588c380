//! A frame's geometry, transformed into the world frame on the CPU.
//!
//! Every brick is drawn from one mesh ([`mesh::brick`]), the table from the unit box, and
//! the robot's parts from the unit box and the unit cylinder (their collision shapes,
//! [`crate::robot::Part::shape`]), between the table and the bricks in the buffers.
//! Instead of instanced draws, each frame writes all vertices, already in the world frame,
//! into one vertex buffer, and the renderer draws all bricks' bodies and all their studs
//! with one draw call each. On lavapipe this measured the same as instancing (CPU time a
//! set within noise); it is kept because the shaders then need no per-instance matrices or
//! storage buffer, and the planar shadows project world positions directly. Transforming
//! the 80 vertices of a brick costs a few microseconds (callgrind: about 15,000
//! instructions).

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use glam::{Quat, Vec3};

use super::mesh;
use super::{Lighting, ID_FIRST_BRICK, ID_ROBOT_FIRST, ID_TABLE};
use crate::gpu::GpuContext;
use crate::robot::{Shape, Youbot, PARTS};
use crate::scene::snapshot::Snapshot;

/// Sides of the robot's cylinders (arm links 0 and 1).
const CYLINDER_SEGMENTS: usize = 12;

/// Which of the robot's parts cast shadows in a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Casting {
    /// None of them (their shadows would miss the table).
    None,
    /// The arm, not the base.
    ArmOnly,
    /// All of them.
    All,
}

/// Thickness of the drawn table, metres (its top is z = 0).
pub(crate) const TABLE_THICKNESS_M: f32 = 0.02;

/// One vertex as the shaders read it (`VertexIn` in `shaders/scene.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct SceneVertex {
    /// Position, world frame, metres.
    pub p_in_world: [f32; 3],
    /// Unit normal, world frame.
    pub(crate) n_in_world: [f32; 3],
    /// Linear RGB of the surface.
    pub colour: [f32; 3],
    /// Instance ID: 1 the table, 2 + brick index a brick, [`ID_ROBOT_FIRST`] + part index a
    /// part of the robot.
    pub(crate) instance_id: u32,
}

impl SceneVertex {
    /// The vertex buffer layout of [`SceneVertex`].
    pub(crate) const ATTRIBUTES: [wgpu::VertexAttribute; 4] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Uint32];
}

/// Indices of the table's top face, then its four sides: the box's faces up to and
/// including the top (its bottom, after the top, faces away from every camera and is not
/// drawn).
const TABLE_INDICES: u32 = mesh::BOX_TOP_INDICES.end;

/// The meshes, and the GPU buffers a frame's geometry is written into.
pub(crate) struct Geometry {
    brick_vertices: Vec<mesh::Vertex>,
    brick_indices: Vec<u32>,
    box_vertices: Vec<mesh::Vertex>,
    box_indices: Vec<u32>,
    cylinder_vertices: Vec<mesh::Vertex>,
    /// The robot's parts' indices, relative to the robot's first vertex, and its vertex
    /// count.
    robot_indices: Vec<u32>,
    robot_vertex_count: usize,
    /// Indices of the base (the robot's first part).
    base_index_count: u32,
    capacity_bricks: usize,
    n_bricks: u32,
    robot_drawn: bool,
    vertices: Vec<SceneVertex>,
    /// World-frame vertices: the table, the robot, then each brick.
    pub(crate) vertex_buffer: wgpu::Buffer,
    /// Indices: table top, table sides, the robot, every brick's body, every brick's studs.
    pub(crate) index_buffer: wgpu::Buffer,
}

/// The meshes of the robot's parts in [`PARTS`] order: their indices, offset to one vertex
/// block, and the block's vertex count.
fn robot_mesh(
    box_mesh: (&[mesh::Vertex], &[u32]),
    cylinder: (&[mesh::Vertex], &[u32]),
) -> (Vec<u32>, usize) {
    let mut indices = Vec::new();
    let mut count = 0;
    for part in PARTS {
        let (v, i) = match part.shape().0 {
            Shape::Box { .. } => box_mesh,
            Shape::Cylinder { .. } => cylinder,
        };
        indices.extend(i.iter().map(|k| k + count as u32));
        count += v.len();
    }
    (indices, count)
}

impl Geometry {
    /// Meshes with studs of `stud_segments` sides, and buffers for 64 bricks.
    pub(crate) fn new(device: &wgpu::Device, stud_segments: usize) -> Geometry {
        let (brick_vertices, brick_indices) = mesh::brick(stud_segments);
        let (box_vertices, box_indices) = mesh::unit_box();
        let (cylinder_vertices, cylinder_indices) = mesh::unit_cylinder(CYLINDER_SEGMENTS);
        let (robot_indices, robot_vertex_count) = robot_mesh(
            (&box_vertices, &box_indices),
            (&cylinder_vertices, &cylinder_indices),
        );
        debug_assert_eq!(PARTS[0], crate::robot::Part::Base);
        let base_index_count = box_indices.len() as u32;
        let mut g = Geometry {
            brick_vertices,
            brick_indices,
            box_vertices,
            box_indices,
            cylinder_vertices,
            robot_indices,
            robot_vertex_count,
            base_index_count,
            capacity_bricks: 0,
            n_bricks: 0,
            robot_drawn: false,
            vertices: Vec::new(),
            vertex_buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("scene vertices (empty)"),
                size: 4,
                usage: wgpu::BufferUsages::VERTEX,
                mapped_at_creation: false,
            }),
            index_buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("scene indices (empty)"),
                size: 4,
                usage: wgpu::BufferUsages::INDEX,
                mapped_at_creation: false,
            }),
        };
        g.grow(device, 64);
        g
    }

    /// Makes the buffers hold `capacity_bricks` bricks.
    fn grow(&mut self, device: &wgpu::Device, capacity_bricks: usize) {
        use wgpu::util::DeviceExt;
        self.capacity_bricks = capacity_bricks;
        let n_vertices = self.first_brick_vertex() + capacity_bricks * self.brick_vertices.len();
        self.vertex_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("scene vertices ({capacity_bricks} bricks)")),
            size: (n_vertices * std::mem::size_of::<SceneVertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let indices = self.index_list();
        self.index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("scene indices ({capacity_bricks} bricks)")),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
    }

    fn first_brick_vertex(&self) -> usize {
        self.box_vertices.len() + self.robot_vertex_count
    }

    /// Table top, table sides, the robot, then the bodies of every brick the buffers hold,
    /// then their studs.
    fn index_list(&self) -> Vec<u32> {
        let top = mesh::BOX_TOP_INDICES;
        let body = mesh::BRICK_BODY_INDICES;
        let bi = &self.brick_indices;
        let mut out = Vec::with_capacity(
            TABLE_INDICES as usize + self.robot_indices.len() + self.capacity_bricks * bi.len(),
        );
        out.extend_from_slice(&self.box_indices[top.start as usize..top.end as usize]);
        out.extend_from_slice(&self.box_indices[..top.start as usize]);
        let robot_base = self.box_vertices.len() as u32;
        out.extend(self.robot_indices.iter().map(|i| i + robot_base));
        let base = |k: usize| (self.first_brick_vertex() + k * self.brick_vertices.len()) as u32;
        for k in 0..self.capacity_bricks {
            let b = base(k);
            out.extend(bi[..body.end as usize].iter().map(|i| i + b));
        }
        for k in 0..self.capacity_bricks {
            let b = base(k);
            out.extend(bi[body.end as usize..].iter().map(|i| i + b));
        }
        out
    }

    fn stud_index_count(&self) -> u32 {
        (self.brick_indices.len() - mesh::BRICK_BODY_INDICES.end as usize) as u32
    }

    /// Writes the table, the robot (when the snapshot has one) and the bricks of
    /// `snapshot` into the vertex buffer, growing the buffers when the snapshot has more
    /// bricks than they hold.
    pub(crate) fn write(&mut self, ctx: &GpuContext, snapshot: &Snapshot, lighting: &Lighting) {
        let n = snapshot.bricks.len();
        if n > self.capacity_bricks {
            self.grow(&ctx.device, n.next_power_of_two());
        }
        self.n_bricks = n as u32;
        let t = snapshot.table;
        let table_size_m = Vec3::new(t[0][1] - t[0][0], t[1][1] - t[1][0], TABLE_THICKNESS_M);
        let table_centre_in_world = Vec3::new(
            0.5 * (t[0][0] + t[0][1]),
            0.5 * (t[1][0] + t[1][1]),
            -0.5 * TABLE_THICKNESS_M,
        );
        self.vertices.clear();
        push_transformed(
            &mut self.vertices,
            &self.box_vertices,
            table_size_m,
            Quat::IDENTITY,
            table_centre_in_world,
            lighting.table_colour,
            ID_TABLE,
        );
        self.robot_drawn = snapshot.robot.is_some();
        match &snapshot.robot {
            Some(state) => {
                let poses = Youbot::new(state.placement).part_poses(&state.joints);
                for (i, pose) in poses.iter().enumerate() {
                    let (mesh, size) = match pose.shape {
                        Shape::Box { half_m } => (&self.box_vertices, half_m.map(|h| 2.0 * h)),
                        Shape::Cylinder {
                            radius_m,
                            half_length_m,
                        } => (
                            &self.cylinder_vertices,
                            [2.0 * radius_m, 2.0 * radius_m, 2.0 * half_length_m],
                        ),
                    };
                    let m = pose.world_from_shape;
                    let rotation = glam::DQuat::from_mat3(&m.matrix3).normalize();
                    push_transformed(
                        &mut self.vertices,
                        mesh,
                        Vec3::from(size.map(|v| v as f32)),
                        rotation.as_quat(),
                        m.translation.as_vec3(),
                        pose.part.colour(),
                        ID_ROBOT_FIRST + i as u32,
                    );
                }
            }
            // Not drawn: the draw ranges skip these.
            None => self
                .vertices
                .resize(self.first_brick_vertex(), SceneVertex::zeroed()),
        }
        for b in &snapshot.bricks {
            push_transformed(
                &mut self.vertices,
                &self.brick_vertices,
                b.size_or(snapshot.brick_size_m),
                b.world_from_brick,
                b.p_in_world,
                b.colour,
                ID_FIRST_BRICK + b.index as u32,
            );
        }
        ctx.queue
            .write_buffer(&self.vertex_buffer, 0, bytemuck::cast_slice(&self.vertices));
    }

    /// Bricks in the last frame written.
    pub(crate) fn n_bricks(&self) -> u32 {
        self.n_bricks
    }

    /// The table's top face.
    pub(crate) fn table_top(&self) -> Range<u32> {
        0..mesh::BOX_TOP_INDICES.end - mesh::BOX_TOP_INDICES.start
    }

    /// The robot's parts (empty when the last frame had no robot): drawn lit per vertex.
    pub(crate) fn robot(&self) -> Range<u32> {
        let start = TABLE_INDICES;
        if self.robot_drawn {
            start..start + self.robot_indices.len() as u32
        } else {
            start..start
        }
    }

    /// Every brick's body.
    fn bodies(&self) -> Range<u32> {
        let start = TABLE_INDICES + self.robot_indices.len() as u32;
        start..start + mesh::BRICK_BODY_INDICES.end * self.n_bricks
    }

    /// What casts shadows: the robot's parts that `casting` says and every brick's body;
    /// empty when there is none of them.
    pub(crate) fn casters(&self, casting: Casting) -> Range<u32> {
        let robot = self.robot();
        let start = match (self.robot_drawn, casting) {
            (true, Casting::All) => robot.start,
            (true, Casting::ArmOnly) => robot.start + self.base_index_count,
            _ => robot.end,
        };
        start..self.bodies().end
    }

    /// What the shadowed pipeline draws: the table's sides and every brick's body.
    pub(crate) fn shadowed(&self) -> [Range<u32>; 2] {
        [self.table_top().end..TABLE_INDICES, self.bodies()]
    }

    /// Every brick's studs.
    pub(crate) fn studs(&self) -> Range<u32> {
        let start = self.robot().end + mesh::BRICK_BODY_INDICES.end * self.capacity_bricks as u32;
        start..start + self.stud_index_count() * self.n_bricks
    }
}

/// Appends `mesh` scaled by `size_m`, rotated and moved to `p_in_world`. Normals go through
/// the inverse transpose of rotation times scale: rotation times the inverse scale.
fn push_transformed(
    out: &mut Vec<SceneVertex>,
    mesh: &[mesh::Vertex],
    size_m: Vec3,
    world_from_model: Quat,
    p_in_world: Vec3,
    colour: [f32; 3],
    instance_id: u32,
) {
    out.extend(mesh.iter().map(|v| {
        SceneVertex {
            p_in_world: (world_from_model * (Vec3::from(v.p_in_model) * size_m) + p_in_world)
                .to_array(),
            n_in_world: (world_from_model * (Vec3::from(v.n_in_model) / size_m))
                .normalize()
                .to_array(),
            colour,
            instance_id,
        }
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_mesh_offsets_every_part_into_one_block() {
        let (bv, bi) = mesh::unit_box();
        let (cv, ci) = mesh::unit_cylinder(CYLINDER_SEGMENTS);
        let (indices, count) = robot_mesh((&bv, &bi), (&cv, &ci));
        // Eight boxes and two cylinders (arm links 0 and 1).
        assert_eq!(count, 8 * bv.len() + 2 * cv.len());
        assert_eq!(indices.len(), 8 * bi.len() + 2 * ci.len());
        assert_eq!(*indices.iter().max().unwrap() as usize, count - 1);
    }

    #[test]
    fn transformed_normals_stay_perpendicular_to_scaled_faces() {
        let (bv, _) = mesh::brick(6);
        let mut out = Vec::new();
        let rot = Quat::from_rotation_z(0.7) * Quat::from_rotation_x(0.3);
        let size = Vec3::new(0.032, 0.032, 0.019);
        push_transformed(
            &mut out,
            &bv,
            size,
            rot,
            Vec3::new(0.1, -0.2, 0.01),
            [0.0; 3],
            5,
        );
        // The body's faces: each quad's edges are perpendicular to its normal.
        for quad in out[..24].chunks_exact(4) {
            let n = Vec3::from(quad[0].n_in_world);
            assert!((n.length() - 1.0).abs() < 1e-5);
            for w in quad.windows(2) {
                let edge = Vec3::from(w[1].p_in_world) - Vec3::from(w[0].p_in_world);
                assert!(edge.dot(n).abs() < 1e-6, "{edge} . {n}");
            }
        }
        assert!(out.iter().all(|v| v.instance_id == 5));
    }
}
