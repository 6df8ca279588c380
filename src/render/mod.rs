//! The off-screen renderer: four cameras, each drawing colour, instance IDs and depth.
//!
//! State flows world -> [`Snapshot`] -> [`Renderer::render`]; the renderer never touches the
//! physics. Meshes, pipelines, render targets and the staging buffer are made once in
//! [`Renderer::new`]; a frame writes the vertices of the table and every brick, already in
//! the world frame, into one vertex buffer (see `geometry.rs` for why not instancing) and the
//! camera uniforms, then records a shadow pass and one render pass over the four cameras
//! into one command encoder, copies the three image atlases into one buffer, submits once
//! and maps once.
//!
//! Per camera: the robot's parts first, lit per vertex (large flat faces: a shadow that falls
//! on the robot is interpolated between its corners), then the table top lit (no shadow
//! lookup), the bricks' bodies and the robot's parts projected along the light onto the
//! table as its shadows, the table's sides and the bodies shaded with the shadow map, and
//! the studs lit per vertex (`shaders/scene.wgsl` says why).

mod amodal;
pub mod appearance;
mod atlas;
pub mod files;
mod geometry;
mod lighting;
pub mod mesh;
mod pipelines;
mod response;
mod sets;
mod view;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};

use crate::gpu::readback::Texture2DBufferInfo;
use crate::gpu::{GpuContext, GpuError};
use crate::scene::camera::{Camera, CameraRig};
use crate::scene::snapshot::Snapshot;
use crate::scene::Rect;
use crate::scene::SIZE_RANGE_PX;
pub use amodal::InstanceBits;
pub use appearance::Appearance;
pub(crate) use atlas::atlas_origin_px;
use atlas::atlas_size_px;
pub use lighting::Lighting;
pub use view::{
    is_robot_id, View, ViewSet, ID_BACKGROUND, ID_FIRST_BRICK, ID_ROBOT_FIRST, ID_TABLE,
};

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_M_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SHADOW_SIZE_PX: u32 = 256;
/// Uniform slots: the light, then the four cameras; each 256 bytes (dynamic offsets).
const UNIFORM_SLOT_BYTES: u64 = 256;
const N_VIEWS: usize = 4;

/// The uniform block of one pass, mirrored in `shaders/scene.wgsl` (`Frame`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct FrameUniform {
    clip_from_world: [[f32; 4]; 4],
    camera_from_world: [[f32; 4]; 4],
    light_clip_from_world: [[f32; 4]; 4],
    to_light_in_world: [f32; 4],
    light: [f32; 4],
    table_in_world: [f32; 4],
    table_colour: [f32; 4],
}

struct Targets {
    colour: wgpu::Texture,
    ids: wgpu::Texture,
    depth_m: wgpu::Texture,
    colour_view: wgpu::TextureView,
    id_view: wgpu::TextureView,
    depth_m_view: wgpu::TextureView,
    z_view: wgpu::TextureView,
    _z: wgpu::Texture,
}

/// The renderer; one per thread that renders, all sharing one [`GpuContext`].
pub struct Renderer {
    size_px: u32,
    /// Views the targets hold (4, or 1 for [`Renderer::top_only`]).
    views: usize,
    /// Where the four cameras stand.
    rig: CameraRig,
    lighting: Lighting,
    /// The randomised look, or `None` for the plain one.
    appearance: Option<Appearance>,
    /// The looks uniform no longer says what `lighting` and `appearance` do.
    looks_stale: bool,
    looks_buffer: wgpu::Buffer,
    looks_bind_group: wgpu::BindGroup,
    /// Frames encoded since the appearance was last set: each frame's noise differs.
    frames_since_appearance: u64,
    /// The camera response pass, made the first time an appearance needs it.
    response: Option<response::ResponsePass>,
    /// The camera pass's pipelines for the plain look, and (made the first time an
    /// appearance is drawn) for a randomised one.
    camera: pipelines::CameraPipelines,
    randomised_camera: Option<pipelines::CameraPipelines>,
    /// What the randomised pipelines are made from.
    shader: wgpu::ShaderModule,
    scene_layout: wgpu::PipelineLayout,
    shadow_pipeline: wgpu::RenderPipeline,
    uniform_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    shadow_bind_group: wgpu::BindGroup,
    shadow_view: wgpu::TextureView,
    geometry: geometry::Geometry,
    targets: Targets,
    layout: Texture2DBufferInfo,
    readback: wgpu::Buffer,
    /// The amodal pass, made the first time it is asked for.
    amodal: Option<amodal::AmodalPass>,
}

fn frame_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame uniforms"),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: uniforms,
                offset: 0,
                size: wgpu::BufferSize::new(std::mem::size_of::<FrameUniform>() as u64),
            }),
        }],
    })
}

fn to_rows(m: Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

impl Renderer {
    /// Builds pipelines, meshes, targets and the staging buffer for four views of
    /// `size_px` images.
    pub fn new(ctx: &GpuContext, size_px: u32, lighting: Lighting) -> Result<Renderer, GpuError> {
        Self::with_views(ctx, size_px, lighting, N_VIEWS)
    }

    /// As [`Renderer::new`], with targets for the first camera only: for
    /// callers that draw the top view alone (the planner's perception),
    /// whose every frame would otherwise clear and bin four views' targets.
    /// [`Renderer::render`] needs four views and refuses.
    pub fn top_only(
        ctx: &GpuContext,
        size_px: u32,
        lighting: Lighting,
    ) -> Result<Renderer, GpuError> {
        Self::with_views(ctx, size_px, lighting, 1)
    }

    fn with_views(
        ctx: &GpuContext,
        size_px: u32,
        lighting: Lighting,
        views: usize,
    ) -> Result<Renderer, GpuError> {
        if !SIZE_RANGE_PX.contains(&size_px) {
            return Err(GpuError::BadSize(size_px));
        }
        ctx.scoped("creating the renderer", || {
            Self::build(ctx, size_px, lighting, views)
        })
    }

    /// Image size in pixels (square).
    pub fn size_px(&self) -> u32 {
        self.size_px
    }

    /// The lighting in use.
    pub(crate) fn lighting(&self) -> &Lighting {
        &self.lighting
    }

    /// Changes the lighting for the following frames.
    pub fn set_lighting(&mut self, lighting: Lighting) {
        if lighting != self.lighting {
            self.lighting = lighting;
            self.looks_stale = true;
        }
    }

    /// The randomised appearance in use, `None` for the plain look.
    pub fn appearance(&self) -> Option<&Appearance> {
        self.appearance.as_ref()
    }

    /// Changes the appearance for the following frames (`None`: the plain look) and starts
    /// its frame count again, so that the noise of a sample's frames depends on the sample
    /// alone and not on what the renderer drew before.
    pub fn set_appearance(&mut self, appearance: Option<Appearance>) {
        self.appearance = appearance;
        self.looks_stale = true;
        self.frames_since_appearance = 0;
    }

    /// The camera rig in use.
    pub fn rig(&self) -> &CameraRig {
        &self.rig
    }

    /// Changes the camera rig for the following four-view sets; a fixed rig must be four
    /// cameras of this renderer's size, for a renderer of four views.
    pub fn set_rig(&mut self, rig: CameraRig) -> Result<(), GpuError> {
        if let CameraRig::Fixed(cameras) = &rig {
            self.check_cameras(cameras)?;
        }
        self.rig = rig;
        Ok(())
    }

    /// The four cameras the rig has for an effective workspace at this renderer's size.
    pub fn cameras(&self, workspace: &Rect) -> Vec<Camera> {
        self.rig.cameras(workspace, self.size_px)
    }

    /// The light's `clip_from_world`: an orthographic view along the light direction
    /// covering a disc of `radius_m` around `centre` (depth 0..1 over 0.5..1.5 m).
    fn light_clip_from_world(&self, centre: Vec3, radius_m: f32) -> Mat4 {
        let to_light = self.lighting.to_light_in_world.normalize();
        let eye = centre + to_light;
        let up = if to_light.cross(Vec3::Y).length() < 1e-3 {
            Vec3::X
        } else {
            Vec3::Y
        };
        let light = Camera::look_at("light", 1, 90.0, eye, centre, up);
        let (near_m, far_m) = (0.5, 1.5);
        let clip_from_light = Mat4::from_cols(
            Vec4::new(1.0 / radius_m, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -1.0 / radius_m, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 1.0 / (far_m - near_m), 0.0),
            Vec4::new(0.0, 0.0, -near_m / (far_m - near_m), 1.0),
        );
        clip_from_light * light.camera_from_world()
    }

    /// Which of the robot's parts can throw a shadow on the table (and so on what stands on
    /// it) under this lighting: a part's box moved along the light onto the table plane
    /// reaches the table. With the default light, from beyond the table, neither the base
    /// nor the arm at home does; leaving them out saves drawing them into the shadow map and
    /// onto the table, most of the robot's cost.
    fn robot_casting(&self, snapshot: &Snapshot) -> geometry::Casting {
        let Some(state) = &snapshot.robot else {
            return geometry::Casting::None;
        };
        let l = self.lighting.to_light_in_world.normalize();
        if l.z <= 0.02 {
            return geometry::Casting::None;
        }
        let t = snapshot.table;
        let poses = crate::robot::Youbot::new(state.placement).part_poses(&state.joints);
        let reaches = |pose: &crate::robot::PartPose| {
            let half = match pose.shape {
                crate::robot::Shape::Box { half_m } => half_m,
                crate::robot::Shape::Cylinder {
                    radius_m,
                    half_length_m,
                } => [radius_m, radius_m, half_length_m],
            };
            let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
            for k in 0..8 {
                let corner = glam::DVec3::new(
                    if k & 1 == 0 { -half[0] } else { half[0] },
                    if k & 2 == 0 { -half[1] } else { half[1] },
                    if k & 4 == 0 { -half[2] } else { half[2] },
                );
                let p = pose.world_from_shape.transform_point3(corner).as_vec3();
                // The corner and its shadow on the table plane bound the part's shadow.
                let h = p.z.max(0.0);
                for q in [p.truncate(), p.truncate() - l.truncate() * (h / l.z)] {
                    lo = [lo[0].min(q.x), lo[1].min(q.y)];
                    hi = [hi[0].max(q.x), hi[1].max(q.y)];
                }
            }
            lo[0] < t[0][1] && hi[0] > t[0][0] && lo[1] < t[1][1] && hi[1] > t[1][0]
        };
        if reaches(&poses[0]) {
            geometry::Casting::All
        } else if poses[1..].iter().any(reaches) {
            geometry::Casting::ArmOnly
        } else {
            geometry::Casting::None
        }
    }

    fn write_frame(&mut self, ctx: &GpuContext, snapshot: &Snapshot, cameras: &[Camera]) {
        // The shadow map covers the effective workspace (where bricks are) and a margin.
        let ws = snapshot.workspace;
        let centre = Vec3::new(
            0.5 * (ws[0][0] + ws[0][1]),
            0.5 * (ws[1][0] + ws[1][1]),
            0.0,
        );
        let radius = 0.5 * (ws[0][1] - ws[0][0]).hypot(ws[1][1] - ws[1][0]) + 0.05;
        let t = snapshot.table;
        let light_clip = self.light_clip_from_world(centre, radius);
        let l = &self.lighting;
        let frame = |clip_from_world: Mat4, camera_from_world: Mat4| FrameUniform {
            clip_from_world: to_rows(clip_from_world),
            camera_from_world: to_rows(camera_from_world),
            light_clip_from_world: to_rows(light_clip),
            to_light_in_world: l.to_light_in_world.normalize().extend(0.0).to_array(),
            light: [
                l.ambient,
                l.diffuse,
                0.0015,
                l.table_grain_period_m.max(1e-4),
            ],
            table_in_world: [t[0][0], t[0][1], t[1][0], t[1][1]],
            table_colour: Vec3::from(l.table_colour)
                .extend(l.table_grain.clamp(0.0, 0.9))
                .to_array(),
        };
        let mut bytes = vec![0u8; (UNIFORM_SLOT_BYTES as usize) * (N_VIEWS + 1)];
        let slots = std::iter::once(frame(light_clip, Mat4::IDENTITY)).chain(
            cameras
                .iter()
                .take(self.views)
                .map(|c| frame(c.clip_from_world(), c.camera_from_world())),
        );
        for (i, f) in slots.enumerate() {
            let start = i * UNIFORM_SLOT_BYTES as usize;
            bytes[start..start + std::mem::size_of::<FrameUniform>()]
                .copy_from_slice(bytemuck::bytes_of(&f));
        }
        ctx.queue.write_buffer(&self.uniform_buffer, 0, &bytes);
        if self.looks_stale {
            let looks = appearance::LooksUniform::new(&self.lighting, self.appearance.as_ref());
            ctx.queue
                .write_buffer(&self.looks_buffer, 0, bytemuck::bytes_of(&looks));
            self.looks_stale = false;
        }

        self.geometry.write(ctx, snapshot, &self.lighting);
    }

    /// Records the shadow pass and one camera pass drawing `cameras` (in atlas order; past
    /// the views this renderer holds, 4 or 1, they are ignored) into `encoder`, after writing this frame's uniforms and instances. The images stay on the GPU (the colour atlas of the targets)
    /// until [`Renderer::render`] reads them back.
    pub(crate) fn encode(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        snapshot: &Snapshot,
        cameras: &[Camera],
    ) {
        self.write_frame(ctx, snapshot, cameras);
        let n_bricks = self.geometry.n_bricks();
        let g = &self.geometry;
        let casters = g.casters(self.robot_casting(snapshot));
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            // Brick bodies and the robot only: the table shadows nothing (the light is above
            // it), and a stud's shadow is under a pixel.
            if !casters.is_empty() {
                pass.set_pipeline(&self.shadow_pipeline);
                pass.set_bind_group(0, &self.frame_bind_group, &[0]);
                pass.set_vertex_buffer(0, g.vertex_buffer.slice(..));
                pass.set_index_buffer(g.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(casters.clone(), 0, 0..1);
            }
        }
        let views = cameras.len().min(self.views);
        if self.appearance.is_some() && self.randomised_camera.is_none() {
            self.randomised_camera = Some(pipelines::camera_pipelines(
                &ctx.device,
                &self.shader,
                &self.scene_layout,
                true,
            ));
        }
        self.encode_cameras(encoder, cameras, casters, n_bricks);
        let responding = self.appearance.as_ref().filter(|a| a.has_response());
        if let Some(a) = responding {
            let response = self.response.get_or_insert_with(|| {
                response::ResponsePass::new(
                    &ctx.device,
                    &self.targets.colour_view,
                    atlas_size_px(self.views, self.size_px),
                )
            });
            response.encode(
                &ctx.queue,
                encoder,
                &self.targets.colour,
                &a.cameras,
                a.headroom(),
                views,
                self.size_px,
                self.frames_since_appearance,
            );
        }
        self.frames_since_appearance += 1;
    }

    /// The camera pass of [`Renderer::encode`].
    fn encode_cameras(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        cameras: &[Camera],
        casters: std::ops::Range<u32>,
        n_bricks: u32,
    ) {
        let g = &self.geometry;
        let pipelines = match (&self.appearance, &self.randomised_camera) {
            (Some(_), Some(randomised)) => randomised,
            _ => &self.camera,
        };
        // The world beyond the table is lit by the room: under a randomised appearance it
        // takes the key light's colour, which the cameras' white balance then all but
        // cancels, as it does the table's.
        let tint = self.appearance.as_ref().map_or([1.0; 3], |a| {
            appearance::temperature_rgb(a.key_temperature_k)
        });
        let bg = std::array::from_fn::<f64, 3, _>(|k| {
            ((self.lighting.background_colour[k] * tint[k]).clamp(0.0, 1.0) as f64).sqrt()
        });
        let t = &self.targets;
        let clear_zero = wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            store: wgpu::StoreOp::Store,
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("four cameras"),
            color_attachments: &[
                Some(wgpu::RenderPassColorAttachment {
                    view: &t.colour_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0],
                            g: bg[1],
                            b: bg[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                }),
                Some(wgpu::RenderPassColorAttachment {
                    view: &t.id_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear_zero,
                }),
                Some(wgpu::RenderPassColorAttachment {
                    view: &t.depth_m_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear_zero,
                }),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &t.z_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(1, &self.shadow_bind_group, &[]);
        pass.set_bind_group(2, &self.looks_bind_group, &[]);
        pass.set_vertex_buffer(0, g.vertex_buffer.slice(..));
        pass.set_index_buffer(g.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
        let s = self.size_px;
        // With the light at or below the horizon the whole table top is unlit and planar
        // shadows (a projection along the light) are undefined: none are drawn.
        let planar_shadows =
            !casters.is_empty() && self.lighting.to_light_in_world.normalize().z > 0.02;
        // Only the cameras given: the planner's perception draws the top camera alone.
        for view in 0..cameras.len().min(self.views) {
            let (x, y) = atlas_origin_px(view, s);
            pass.set_viewport(x as f32, y as f32, s as f32, s as f32, 0.0, 1.0);
            pass.set_scissor_rect(x, y, s, s);
            let offset = (UNIFORM_SLOT_BYTES * (view as u64 + 1)) as u32;
            pass.set_bind_group(0, &self.frame_bind_group, &[offset]);
            // The robot first and lit per vertex (its faces are flat and large): what it
            // hides of the table is then rejected by the depth test unshaded.
            let robot = g.robot();
            if !robot.is_empty() {
                pass.set_pipeline(&pipelines.stud);
                pass.draw_indexed(robot, 0, 0..1);
            }
            pass.set_pipeline(&pipelines.table_top);
            pass.draw_indexed(g.table_top(), 0, 0..1);
            if planar_shadows {
                pass.set_pipeline(&pipelines.planar_shadow);
                pass.draw_indexed(casters.clone(), 0, 0..1);
            }
            pass.set_pipeline(&pipelines.scene);
            for range in g.shadowed() {
                pass.draw_indexed(range, 0, 0..1);
            }
            if n_bricks > 0 {
                pass.set_pipeline(&pipelines.stud);
                pass.draw_indexed(g.studs(), 0, 0..1);
            }
        }
    }

    /// The depth (metres) atlas as it lies on the GPU, same layout as the colour atlas.
    pub(crate) fn depth_texture(&self) -> &wgpu::Texture {
        &self.targets.depth_m
    }

    /// A view of the whole colour atlas, for binding in a compute pass.
    pub(crate) fn colour_view(&self) -> &wgpu::TextureView {
        &self.targets.colour_view
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_and_instance_sizes_match_the_shader() {
        // Frame: three mat4x4 and four vec4 = 256 bytes, one uniform slot.
        assert_eq!(std::mem::size_of::<FrameUniform>(), 256);
        assert!(std::mem::size_of::<FrameUniform>() as u64 <= UNIFORM_SLOT_BYTES);
        // Vertex: three vec3 and a u32, tightly packed as the vertex layout says.
        assert_eq!(std::mem::size_of::<geometry::SceneVertex>(), 40);
    }
}
