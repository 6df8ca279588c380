//! The camera response pass: `shaders/response.wgsl` over the colour atlas, into a second
//! atlas copied back over the first, in the frame's own command encoder.

use bytemuck::{Pod, Zeroable};

use super::appearance::CameraResponse;
use super::atlas::{atlas_origin_px, atlas_texture};
use super::COLOUR_FORMAT;
use crate::gpu::{buffer_entry, loaded_texture_entry};

/// One view's entry of the `Response` uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ViewUniform {
    gains: [f32; 4],
    noise: [f32; 4],
    blur: [f32; 4],
    origin: [u32; 4],
}

/// The `Response` uniform of `shaders/response.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ResponseUniform {
    views: [ViewUniform; 4],
    count: [u32; 4],
}

/// The pipeline, its uniforms and the atlas it writes.
pub(super) struct ResponsePass {
    pipeline: wgpu::ComputePipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    out: wgpu::Texture,
    atlas_px: (u32, u32),
}

/// A frame's seed for camera `view`: the camera's seed and the frame's number mixed, so
/// that no two frames of a sample share their noise.
fn frame_seed(seed: u32, frame: u64, view: usize) -> u32 {
    let mut h = (seed as u64) ^ frame.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((view as u64) << 56);
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 33;
    h as u32
}

impl ResponsePass {
    /// Builds the pass over `colour`, an atlas of `atlas_px`.
    pub(super) fn new(
        device: &wgpu::Device,
        colour: &wgpu::TextureView,
        atlas_px: (u32, u32),
    ) -> ResponsePass {
        let module =
            device.create_shader_module(wgpu::include_wgsl!("../../shaders/response.wgsl"));
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera response"),
            entries: &[
                buffer_entry(
                    0,
                    wgpu::ShaderStages::COMPUTE,
                    wgpu::BufferBindingType::Uniform,
                    false,
                    std::mem::size_of::<ResponseUniform>() as u64,
                ),
                loaded_texture_entry(1, wgpu::ShaderStages::COMPUTE),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: COLOUR_FORMAT,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("camera response"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("camera response"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("cs_response"),
            compilation_options: Default::default(),
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera response"),
            size: std::mem::size_of::<ResponseUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (out, out_view) = atlas_texture(
            device,
            "colour after the camera response",
            atlas_px,
            COLOUR_FORMAT,
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera response"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(colour),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&out_view),
                },
            ],
        });
        ResponsePass {
            pipeline,
            uniforms,
            bind_group,
            out,
            atlas_px,
        }
    }

    /// Applies `cameras[i]` to view `i` (of `views` views of `size_px`) of `colour`, drawn
    /// with `headroom` ([`super::Appearance::headroom`]), frame number `frame`: the pass,
    /// then the copy back over `colour`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        colour: &wgpu::Texture,
        cameras: &[CameraResponse; 4],
        headroom: f32,
        views: usize,
        size_px: u32,
        frame: u64,
    ) {
        let mut u: ResponseUniform = Zeroable::zeroed();
        u.count[0] = views as u32;
        for (i, (c, v)) in cameras.iter().zip(&mut u.views).enumerate().take(views) {
            let exposure = 2f32.powf(c.exposure_ev) * headroom;
            let g = c.white_balance_gains;
            v.gains = [g[0] * exposure, g[1] * exposure, g[2] * exposure, 0.0];
            let seed = frame_seed(c.noise_seed, frame, i);
            v.noise = [c.shot_noise.max(0.0), c.read_noise.max(0.0), 0.0, 0.0];
            let angle = c.motion_blur_angle_deg.to_radians();
            v.blur = [
                c.defocus_sigma_px.max(0.0),
                c.motion_blur_px.max(0.0),
                angle.cos(),
                angle.sin(),
            ];
            let (x, y) = atlas_origin_px(i, size_px);
            v.origin = [x, y, size_px, seed];
        }
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("camera response"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            // Each invocation does a run of 8 pixels (RUN_PX in the shader).
            pass.dispatch_workgroups(
                self.atlas_px.0.div_ceil(8 * 8),
                self.atlas_px.1.div_ceil(8),
                1,
            );
        }
        let extent = wgpu::Extent3d {
            width: self.atlas_px.0,
            height: self.atlas_px.1,
            depth_or_array_layers: 1,
        };
        encoder.copy_texture_to_texture(self.out.as_image_copy(), colour.as_image_copy(), extent);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uniform_matches_the_shader_and_frames_get_their_own_seeds() {
        // Four views of four vec4s, then a vec4<u32>.
        assert_eq!(std::mem::size_of::<ResponseUniform>(), 4 * 64 + 16);
        let seeds: std::collections::BTreeSet<u32> = (0..100)
            .flat_map(|frame| (0..4).map(move |view| frame_seed(7, frame, view)))
            .collect();
        assert_eq!(seeds.len(), 400);
    }
}
