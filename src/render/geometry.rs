//! A frame's geometry, transformed into the world frame on the CPU.
//!
//! Every brick is drawn from one mesh ([`mesh::brick`]) and the table from the unit box.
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
use super::{Lighting, ID_FIRST_BRICK, ID_TABLE};
use crate::gpu::GpuContext;
use crate::physics::Snapshot;

/// Thickness of the drawn table, metres (its top is z = 0).
pub const TABLE_THICKNESS_M: f32 = 0.02;

/// One vertex as the shaders read it (`VertexIn` in `shaders/scene.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SceneVertex {
    /// Position, world frame, metres.
    pub p_in_world: [f32; 3],
    /// Unit normal, world frame.
    pub n_in_world: [f32; 3],
    /// Linear RGB of the surface.
    pub colour: [f32; 3],
    /// Instance ID: 1 the table, 2 + brick index a brick.
    pub instance_id: u32,
}

impl SceneVertex {
    /// The vertex buffer layout of [`SceneVertex`].
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 4] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Uint32];
}

/// Indices of the table's top face, then its four sides: the box's faces up to and
/// including the top (its bottom, after the top, faces away from every camera and is not
/// drawn).
const TABLE_INDICES: u32 = mesh::BOX_TOP_INDICES.end;

/// The meshes, and the GPU buffers a frame's geometry is written into.
pub struct Geometry {
    brick_vertices: Vec<mesh::Vertex>,
    brick_indices: Vec<u32>,
    box_vertices: Vec<mesh::Vertex>,
    box_indices: Vec<u32>,
    capacity_bricks: usize,
    n_bricks: u32,
    vertices: Vec<SceneVertex>,
    /// World-frame vertices: the table, then each brick.
    pub vertex_buffer: wgpu::Buffer,
    /// Indices: table top, table sides, every brick's body, every brick's studs.
    pub index_buffer: wgpu::Buffer,
}

impl Geometry {
    /// Meshes with studs of `stud_segments` sides, and buffers for 64 bricks.
    pub fn new(device: &wgpu::Device, stud_segments: usize) -> Geometry {
        let (brick_vertices, brick_indices) = mesh::brick(stud_segments);
        let (box_vertices, box_indices) = mesh::unit_box();
        let capacity_bricks = 64;
        let (vertex_buffer, index_buffer) = Self::buffers(
            device,
            capacity_bricks,
            box_vertices.len() + capacity_bricks * brick_vertices.len(),
            &Self::index_list(
                (&box_indices, box_vertices.len()),
                (&brick_indices, brick_vertices.len()),
                capacity_bricks,
            ),
        );
        Geometry {
            brick_vertices,
            brick_indices,
            box_vertices,
            box_indices,
            capacity_bricks,
            n_bricks: 0,
            vertices: Vec::new(),
            vertex_buffer,
            index_buffer,
        }
    }

    fn buffers(
        device: &wgpu::Device,
        capacity_bricks: usize,
        n_vertices: usize,
        indices: &[u32],
    ) -> (wgpu::Buffer, wgpu::Buffer) {
        use wgpu::util::DeviceExt;
        let vertex_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("scene vertices ({capacity_bricks} bricks)")),
            size: (n_vertices * std::mem::size_of::<SceneVertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("scene indices ({capacity_bricks} bricks)")),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        (vertex_buffer, index_buffer)
    }

    /// Table top, table sides, then the bodies of `capacity` bricks, then their studs.
    /// `table` and `brick`: a mesh's indices and its vertex count.
    fn index_list(table: (&[u32], usize), brick: (&[u32], usize), capacity: usize) -> Vec<u32> {
        let (box_indices, box_vertex_count) = table;
        let (brick_indices, brick_vertex_count) = brick;
        let top = mesh::BOX_TOP_INDICES;
        let body = mesh::BRICK_BODY_INDICES;
        let mut out = Vec::with_capacity(TABLE_INDICES as usize + capacity * brick_indices.len());
        out.extend_from_slice(&box_indices[top.start as usize..top.end as usize]);
        out.extend_from_slice(&box_indices[..top.start as usize]);
        let base = |k: usize| (box_vertex_count + k * brick_vertex_count) as u32;
        for k in 0..capacity {
            let b = base(k);
            out.extend(brick_indices[..body.end as usize].iter().map(|i| i + b));
        }
        for k in 0..capacity {
            let b = base(k);
            out.extend(brick_indices[body.end as usize..].iter().map(|i| i + b));
        }
        out
    }

    fn stud_index_count(&self) -> u32 {
        (self.brick_indices.len() - mesh::BRICK_BODY_INDICES.end as usize) as u32
    }

    /// Writes the table and the bricks of `snapshot` into the vertex buffer, growing the
    /// buffers when the snapshot has more bricks than they hold.
    pub fn write(&mut self, ctx: &GpuContext, snapshot: &Snapshot, lighting: &Lighting) {
        let n = snapshot.bricks.len();
        if n > self.capacity_bricks {
            self.capacity_bricks = n.next_power_of_two();
            let indices = Self::index_list(
                (&self.box_indices, self.box_vertices.len()),
                (&self.brick_indices, self.brick_vertices.len()),
                self.capacity_bricks,
            );
            (self.vertex_buffer, self.index_buffer) = Self::buffers(
                &ctx.device,
                self.capacity_bricks,
                self.box_vertices.len() + self.capacity_bricks * self.brick_vertices.len(),
                &indices,
            );
        }
        self.n_bricks = n as u32;
        let ws = snapshot.workspace;
        let table_size_m = Vec3::new(ws[0][1] - ws[0][0], ws[1][1] - ws[1][0], TABLE_THICKNESS_M);
        let table_centre_in_world = Vec3::new(
            0.5 * (ws[0][0] + ws[0][1]),
            0.5 * (ws[1][0] + ws[1][1]),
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
        let brick_size_m = Vec3::from(snapshot.brick_size_m);
        for b in &snapshot.bricks {
            push_transformed(
                &mut self.vertices,
                &self.brick_vertices,
                brick_size_m,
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
    pub fn n_bricks(&self) -> u32 {
        self.n_bricks
    }

    /// The table's top face.
    pub fn table_top(&self) -> Range<u32> {
        0..mesh::BOX_TOP_INDICES.end - mesh::BOX_TOP_INDICES.start
    }

    /// The table's sides and every brick's body: one draw with the shadowed pipeline.
    pub fn table_sides_and_bodies(&self) -> Range<u32> {
        self.table_top().end..self.bodies().end
    }

    /// Every brick's body.
    pub fn bodies(&self) -> Range<u32> {
        TABLE_INDICES..TABLE_INDICES + mesh::BRICK_BODY_INDICES.end * self.n_bricks
    }

    /// Every brick's studs.
    pub fn studs(&self) -> Range<u32> {
        let start = TABLE_INDICES + mesh::BRICK_BODY_INDICES.end * self.capacity_bricks as u32;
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
    fn the_index_list_is_table_then_bodies_then_studs() {
        let (bv, bi) = mesh::brick(4);
        let (xv, xi) = mesh::unit_box();
        let list = Geometry::index_list((&xi, xv.len()), (&bi, bv.len()), 3);
        let studs = bi.len() - 36;
        assert_eq!(list.len(), 30 + 3 * bi.len());
        // The top face first, then the sides.
        assert_eq!(&list[..6], &xi[24..30]);
        assert_eq!(&list[6..30], &xi[..24]);
        // Brick 2's body and studs, shifted past the table and bricks 0 and 1.
        let shift = (24 + 2 * bv.len()) as u32;
        let body2 = &list[30 + 2 * 36..30 + 3 * 36];
        assert!(body2.iter().zip(&bi[..36]).all(|(a, b)| *a == b + shift));
        let studs2 = &list[30 + 3 * 36 + 2 * studs..];
        assert!(studs2.iter().zip(&bi[36..]).all(|(a, b)| *a == b + shift));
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
