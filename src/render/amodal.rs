//! Amodal masks: each instance's whole silhouette in each view, occlusion ignored.
//!
//! One extra render pass per frame, in the same submission as the four views: the bricks'
//! bodies and studs and the robot's parts are drawn again for every camera with no depth
//! test and no colour target, and each fragment sets its instance's bit in a per-pixel bit
//! set held in a storage buffer (`shaders/amodal.wgsl`). Every instance's amodal mask then
//! comes from one pass, not one render per instance. Its cost is a second rasterisation of
//! the bricks and the robot (not the table) and a readback of `words` x 4 bytes a pixel,
//! where `words` = (bricks + 1) / 32 rounded up.

use super::{
    atlas_origin_px, atlas_size_px, frame_bind_group, Renderer, ViewSet, ID_FIRST_BRICK,
    ID_ROBOT_FIRST, N_VIEWS, UNIFORM_SLOT_BYTES,
};
use crate::gpu::readback::map_and_read;
use crate::gpu::{buffer_entry, GpuContext, GpuError};
use crate::scene::snapshot::Snapshot;

/// Every instance's amodal mask in one view: a bit set per pixel, row-major from the
/// top-left, `words` u32 per pixel; bit 0 the robot, bit 1 + i brick i.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceBits {
    /// Image side, pixels.
    pub size_px: u32,
    /// u32 words per pixel.
    pub(crate) words: usize,
    /// The bits, `size_px * size_px * words`.
    pub bits: Vec<u32>,
}

impl InstanceBits {
    fn bit(&self, pixel: usize, bit: usize) -> bool {
        let word = bit / 32;
        word < self.words && self.bits[pixel * self.words + word] & (1 << (bit % 32)) != 0
    }

    /// The amodal mask of brick `index`.
    pub fn brick_mask(&self, index: usize) -> Vec<bool> {
        let n = (self.size_px * self.size_px) as usize;
        (0..n).map(|p| self.bit(p, index + 1)).collect()
    }

    /// The amodal mask of the robot (all its parts).
    pub fn robot_mask(&self) -> Vec<bool> {
        let n = (self.size_px * self.size_px) as usize;
        (0..n).map(|p| self.bit(p, 0)).collect()
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    atlas_width: u32,
    words: u32,
    first_brick: u32,
    robot_first: u32,
}

/// The pipeline and buffers of the amodal pass (sized for `words` words a pixel).
pub(super) struct AmodalPass {
    pipeline: wgpu::RenderPipeline,
    frame_bind_group: wgpu::BindGroup,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    bits: wgpu::Buffer,
    readback: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    words: u32,
}

fn bits_bytes(atlas: (u32, u32), words: u32) -> u64 {
    u64::from(atlas.0) * u64::from(atlas.1) * u64::from(words) * 4
}

impl AmodalPass {
    fn new(ctx: &GpuContext, renderer: &Renderer, words: u32) -> AmodalPass {
        let device = &ctx.device;
        let shader = device.create_shader_module(wgpu::include_wgsl!("../../shaders/amodal.wgsl"));
        let frame_layout = super::pipelines::frame_uniform_layout(device, "amodal frame uniforms");
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("amodal bits"),
            entries: &[
                buffer_entry(
                    0,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::BufferBindingType::Uniform,
                    false,
                    std::mem::size_of::<Params>() as u64,
                ),
                buffer_entry(
                    1,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::BufferBindingType::Storage { read_only: false },
                    false,
                    4,
                ),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("amodal"),
            bind_group_layouts: &[Some(&frame_layout), Some(&layout)],
            immediate_size: 0,
        });
        // The camera pipelines' culling, so that the same triangles cover the same pixels.
        let pipeline = super::pipelines::scene_pipeline(
            device,
            &super::pipelines::SceneGeometryPipeline {
                label: "amodal",
                layout: &pipeline_layout,
                shader: &shader,
                vertex_entry: "vs_amodal",
                fragment_entry: Some("fs_amodal"),
                targets: &[],
                cull: Some(wgpu::Face::Back),
                depth_write: false,
                depth_compare: wgpu::CompareFunction::Always,
                bias: Default::default(),
                constants: &[],
            },
        );
        let frame_bind_group = frame_bind_group(device, &frame_layout, &renderer.uniform_buffer);
        let atlas = atlas_size_px(renderer.views, renderer.size_px);
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("amodal params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (bits, readback, bind_group) = Self::buffers(device, &layout, &params, atlas, words);
        AmodalPass {
            pipeline,
            frame_bind_group,
            layout,
            params,
            bits,
            readback,
            bind_group,
            words,
        }
    }

    fn buffers(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        params: &wgpu::Buffer,
        atlas: (u32, u32),
        words: u32,
    ) -> (wgpu::Buffer, wgpu::Buffer, wgpu::BindGroup) {
        let size = bits_bytes(atlas, words);
        let bits = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("amodal bits"),
            size,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("amodal readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("amodal bits"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: bits.as_entire_binding(),
                },
            ],
        });
        (bits, readback, bind_group)
    }
}

impl Renderer {
    /// As [`Renderer::render`], and every instance's amodal mask in each view (from one more
    /// pass in the same submission; see the module's documentation).
    pub fn render_with_amodal(
        &mut self,
        ctx: &GpuContext,
        snapshot: &Snapshot,
    ) -> Result<(ViewSet, Vec<InstanceBits>), GpuError> {
        let cameras = self.cameras(&snapshot.workspace_m());
        let cameras = cameras.as_slice();
        self.check_cameras(cameras)?;
        let flags = ctx.adapter.get_downlevel_capabilities().flags;
        if !flags.contains(wgpu::DownlevelFlags::FRAGMENT_WRITABLE_STORAGE) {
            return Err(GpuError::Cameras(
                "amodal masks need fragment shaders that write storage buffers, which this adapter does not allow".into(),
            ));
        }
        let max_index = snapshot.bricks.iter().map(|b| b.index).max().unwrap_or(0);
        let words = (max_index as u32 + 2).div_ceil(32);
        let atlas = atlas_size_px(self.views, self.size_px);
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if bits_bytes(atlas, words) > limit {
            return Err(GpuError::Cameras(format!(
                "amodal masks of {} bricks at {} px need {} MB of bit sets; the device allows {} MB",
                max_index + 1,
                self.size_px,
                bits_bytes(atlas, words) >> 20,
                limit >> 20
            )));
        }
        ctx.scoped("rendering the four views with amodal masks", || {
            let rebuild = self.amodal.as_ref().is_none_or(|p| p.words < words);
            if rebuild {
                let pass = match self.amodal.take() {
                    // The pipeline stays; only the buffers grow.
                    Some(mut p) => {
                        let (bits, readback, bind_group) =
                            AmodalPass::buffers(&ctx.device, &p.layout, &p.params, atlas, words);
                        (p.bits, p.readback, p.bind_group, p.words) =
                            (bits, readback, bind_group, words);
                        p
                    }
                    None => AmodalPass::new(ctx, self, words.max(1)),
                };
                self.amodal = Some(pass);
            }
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("four views with amodal masks"),
                });
            self.encode(ctx, &mut encoder, snapshot, cameras);
            self.encode_amodal(ctx, &mut encoder, cameras.len());
            self.encode_copies(&mut encoder);
            if let Some(p) = &self.amodal {
                encoder.copy_buffer_to_buffer(
                    &p.bits,
                    0,
                    &p.readback,
                    0,
                    bits_bytes(atlas, p.words),
                );
            }
            ctx.queue.submit(Some(encoder.finish()));
        })?;
        let views = self.read_views(ctx, cameras)?;
        let Some(pass) = &self.amodal else {
            return Err(GpuError::Cameras("the amodal pass was not made".into()));
        };
        let s = self.size_px as usize;
        let stride = pass.words as usize;
        let used = words as usize;
        let bits = map_and_read(&ctx.device, &pass.readback, |bytes| {
            let all: &[u32] = bytemuck::cast_slice(bytes);
            let atlas_w = atlas.0 as usize;
            (0..N_VIEWS)
                .map(|view| {
                    let (x0, y0) = atlas_origin_px(view, self.size_px);
                    let mut out = Vec::with_capacity(s * s * used);
                    for y in 0..s {
                        for x in 0..s {
                            let p = (y0 as usize + y) * atlas_w + x0 as usize + x;
                            out.extend_from_slice(&all[p * stride..p * stride + used]);
                        }
                    }
                    InstanceBits {
                        size_px: self.size_px,
                        words: used,
                        bits: out,
                    }
                })
                .collect::<Vec<_>>()
        })?;
        Ok((views, bits))
    }

    /// Records the amodal pass over the first `n_cameras` views (the frame's uniforms and
    /// geometry, written by [`Renderer::encode`], are reused).
    fn encode_amodal(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        n_cameras: usize,
    ) {
        let Some(pass) = &self.amodal else {
            return;
        };
        let atlas = atlas_size_px(self.views, self.size_px);
        let params = Params {
            atlas_width: atlas.0,
            words: pass.words,
            first_brick: ID_FIRST_BRICK,
            robot_first: ID_ROBOT_FIRST,
        };
        ctx.queue
            .write_buffer(&pass.params, 0, bytemuck::bytes_of(&params));
        encoder.clear_buffer(&pass.bits, 0, None);
        let g = &self.geometry;
        let mut rp = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("amodal"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.targets.z_view,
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
        rp.set_pipeline(&pass.pipeline);
        rp.set_bind_group(1, &pass.bind_group, &[]);
        rp.set_vertex_buffer(0, g.vertex_buffer.slice(..));
        rp.set_index_buffer(g.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
        let s = self.size_px;
        let [_, bodies] = g.shadowed();
        for view in 0..n_cameras.min(self.views) {
            let (x, y) = atlas_origin_px(view, s);
            rp.set_viewport(x as f32, y as f32, s as f32, s as f32, 0.0, 1.0);
            rp.set_scissor_rect(x, y, s, s);
            let offset = (UNIFORM_SLOT_BYTES * (view as u64 + 1)) as u32;
            rp.set_bind_group(0, &pass.frame_bind_group, &[offset]);
            for range in [g.robot(), bodies.clone(), g.studs()] {
                if !range.is_empty() {
                    rp.draw_indexed(range, 0, 0..1);
                }
            }
        }
    }
}
