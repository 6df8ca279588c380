//! Vision: the paper's step 1, "segmentation into category", and its Fig. 2 boxes
//! "determine location of object of interest" and "determine the cluster / region to
//! manipulate". The planner sees the scene only through [`Perception`].
//!
//! The top camera's colour image is segmented on the GPU by `shaders/segment.wgsl` in the
//! same submission as the render ([`Perceiver`]); [`segment_cpu`] is the CPU reference of
//! the same integer classification. Connected components, their table-plane geometry and
//! the split of multi-brick regions into per-brick estimates (the crate-private `regions`) run on the CPU.

pub mod draw;
mod regions;
mod shapes;

use bytemuck::{Pod, Zeroable};

use crate::gpu::readback::map_and_read;
use crate::gpu::{buffer_entry, loaded_texture_entry, GpuContext, GpuError};
use crate::render::{Lighting, Renderer};
use crate::robot::{Placement, Youbot};
use crate::scene::camera::{self, Camera};
use crate::scene::snapshot::Snapshot;
use crate::scene::{Rect, Role};
pub(crate) use regions::footprint_yaw_deg;
pub use regions::{BrickEstimate, Perception, Region};

/// What a pixel shows, by colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Label {
    /// Background or table.
    Background = 0,
    /// The object of interest (green).
    Interest = 1,
    /// Noise (blue).
    Noise = 2,
}

impl Label {
    /// From the shader's number.
    pub(crate) fn from_u32(v: u32) -> Label {
        match v {
            1 => Label::Interest,
            2 => Label::Noise,
            _ => Label::Background,
        }
    }
}

/// Colour thresholds of the segmentation. Hues in degrees (a range whose low end is above
/// its high end wraps through 0), saturation and value in 0..1 of the gamma-encoded image.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Thresholds {
    /// Hue range of the object of interest, degrees.
    pub(crate) interest_hue_deg: [u32; 2],
    /// Hue range of noise, degrees.
    pub(crate) noise_hue_deg: [u32; 2],
    /// Smallest saturation of a coloured brick (the table is greyish).
    pub(crate) saturation_min: f32,
    /// Smallest value (brightness): darker pixels are background.
    pub(crate) value_min: f32,
}

impl Default for Thresholds {
    /// Green is about 128 degrees and blue about 224 after shading; the ranges leave room
    /// for +-10 degrees of colour jitter and +-30 % brightness, and the saturation floor
    /// sits between the table (under 0.15) and the shadowed sides of bricks (over 0.5).
    fn default() -> Self {
        Self {
            interest_hue_deg: [75, 170],
            noise_hue_deg: [185, 265],
            saturation_min: 0.3,
            value_min: 0.12,
        }
    }
}

impl Thresholds {
    fn saturation_min_255(&self) -> i32 {
        (self.saturation_min.clamp(0.0, 1.0) * 255.0).round() as i32
    }

    fn value_min_255(&self) -> i32 {
        (self.value_min.clamp(0.0, 1.0) * 255.0).round() as i32
    }

    /// Checks that every number is in range.
    pub(crate) fn check(&self) -> Result<(), VisionError> {
        let hues = self.interest_hue_deg.iter().chain(&self.noise_hue_deg);
        if hues.clone().any(|&h| h >= 360) {
            return Err(VisionError::Thresholds(format!(
                "hues must be 0-359 degrees, found {:?} and {:?}",
                self.interest_hue_deg, self.noise_hue_deg
            )));
        }
        for (name, v) in [
            ("saturation_min", self.saturation_min),
            ("value_min", self.value_min),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(VisionError::Thresholds(format!(
                    "{name} must be in 0-1, found {v}"
                )));
            }
        }
        Ok(())
    }
}

/// Errors of the vision stage.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// Thresholds out of range.
    #[error("invalid segmentation thresholds: {0}")]
    Thresholds(String),
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A view given to perceive is not of this perceiver's top camera.
    #[error("cannot perceive this view: {0}")]
    Mismatch(String),
}

fn hue_in(h: i32, range: [u32; 2]) -> bool {
    let (lo, hi) = (range[0] as i32, range[1] as i32);
    if lo <= hi {
        h >= lo && h <= hi
    } else {
        h >= lo || h <= hi
    }
}

/// The CPU reference of `cs_segment`: the same integer arithmetic, the same labels.
pub(crate) fn classify_rgb(rgb: [u8; 3], t: &Thresholds) -> Label {
    let [r, g, b] = rgb.map(i32::from);
    let mx = r.max(g).max(b);
    let mn = r.min(g).min(b);
    let d = mx - mn;
    if d == 0 || mx < t.value_min_255() || d * 255 < t.saturation_min_255() * mx {
        return Label::Background;
    }
    let h = if mx == r {
        let h = (60 * (g - b)) / d;
        if h < 0 {
            h + 360
        } else {
            h
        }
    } else if mx == g {
        120 + (60 * (b - r)) / d
    } else {
        240 + (60 * (r - g)) / d
    };
    if hue_in(h, t.interest_hue_deg) {
        Label::Interest
    } else if hue_in(h, t.noise_hue_deg) {
        Label::Noise
    } else {
        Label::Background
    }
}

/// A label per pixel of a square image, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelImage {
    /// Side in pixels.
    pub size_px: u32,
    /// The labels.
    pub labels: Vec<Label>,
    /// Pixel count per label (background, interest, noise).
    pub counts: [u32; 3],
    /// Sum of pixel x per label.
    pub sum_x: [u32; 3],
    /// Sum of pixel y per label.
    pub sum_y: [u32; 3],
    /// Height above the table of what each pixel shows, metres (0 for the background and
    /// the table), from the top camera's depth image: the "D" of an RGB-D camera. Empty
    /// when no depth was given.
    pub height_m: Vec<f32>,
}

impl LabelImage {
    /// The label at (x, y).
    pub fn at(&self, x: u32, y: u32) -> Label {
        self.labels[(y * self.size_px + x) as usize]
    }

    fn from_labels(size_px: u32, labels: Vec<Label>) -> LabelImage {
        let mut counts = [0u32; 3];
        let mut sum_x = [0u32; 3];
        let mut sum_y = [0u32; 3];
        for (i, l) in labels.iter().enumerate() {
            let k = *l as usize;
            counts[k] += 1;
            sum_x[k] += i as u32 % size_px;
            sum_y[k] += i as u32 / size_px;
        }
        LabelImage {
            size_px,
            labels,
            counts,
            sum_x,
            sum_y,
            height_m: Vec::new(),
        }
    }

    /// Adds heights above the table from a straight-down camera's depth along its axis.
    pub(crate) fn with_depth(mut self, depth_m: &[f32], camera_height_m: f32) -> LabelImage {
        self.height_m = depth_m
            .iter()
            .map(|&d| {
                if d > 0.0 {
                    (camera_height_m - d).max(0.0)
                } else {
                    0.0
                }
            })
            .collect();
        self
    }
}

/// The regions of a snapshot's top-view labels, as the planners see them: the robot pushing
/// is the snapshot's (a snapshot drawn without one gets the paper's), its bricks' size too.
fn regions_of(labels: &LabelImage, top: &Camera, snapshot: &Snapshot) -> Perception {
    let shapes = shapes::Shapes::of_sizes(
        snapshot.brick_size_m,
        snapshot
            .bricks
            .iter()
            .filter(|b| b.role == Role::Noise)
            .filter_map(|b| b.size_m.map(|s| s.to_array())),
    );
    let robot = Youbot::new(snapshot.robot.map_or(Placement::PAPER, |r| r.placement));
    regions::find_regions(
        labels,
        top,
        &snapshot.workspace_m(),
        &snapshot.table_m(),
        &robot,
        &shapes,
    )
}

/// Segments an RGBA8 image on the CPU (the reference for the GPU path).
pub fn segment_cpu(rgba: &[u8], size_px: u32, t: &Thresholds) -> LabelImage {
    let labels = rgba
        .chunks_exact(4)
        .map(|p| classify_rgb([p[0], p[1], p[2]], t))
        .collect();
    LabelImage::from_labels(size_px, labels)
}

/// Mirrors `Params` in `shaders/segment.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct SegmentParams {
    interest_hue_lo: u32,
    interest_hue_hi: u32,
    noise_hue_lo: u32,
    noise_hue_hi: u32,
    saturation_min: u32,
    value_min: u32,
    size_px: u32,
    origin_x: u32,
    origin_y: u32,
    _pad: [u32; 3],
}

/// Renders the top view and segments it on the GPU in one submission; reads back only the
/// labels and the per-label sums, then finds regions on the CPU.
pub struct Perceiver {
    /// Four views, for the evaluation cameras; its lighting is the perceiver's.
    renderer: Renderer,
    /// The top view alone, for perception: a quarter of the targets to clear and bin.
    top: Renderer,
    thresholds: Thresholds,
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
    labels: wgpu::Buffer,
    stats: wgpu::Buffer,
    readback: wgpu::Buffer,
    size_px: u32,
}

const STATS_BYTES: u64 = 9 * 4;

/// Where the top view's depth starts in the readback buffer: after labels and sums,
/// aligned for a texture copy.
fn depth_offset(size_px: u32) -> u64 {
    let label_bytes = (size_px as u64) * (size_px as u64) * 4;
    (label_bytes + STATS_BYTES).div_ceil(256) * 256
}

/// The segmentation's compute pipeline and its bind group layout (the parameters, the top
/// view's colour, the labels and the label sums).
fn segment_pipeline(device: &wgpu::Device) -> (wgpu::BindGroupLayout, wgpu::ComputePipeline) {
    let module = device.create_shader_module(wgpu::include_wgsl!("../../shaders/segment.wgsl"));
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("segment"),
        entries: &[
            buffer_entry(
                0,
                wgpu::ShaderStages::COMPUTE,
                wgpu::BufferBindingType::Uniform,
                false,
                std::mem::size_of::<SegmentParams>() as u64,
            ),
            loaded_texture_entry(1, wgpu::ShaderStages::COMPUTE),
            buffer_entry(
                2,
                wgpu::ShaderStages::COMPUTE,
                wgpu::BufferBindingType::Storage { read_only: false },
                false,
                4,
            ),
            buffer_entry(
                3,
                wgpu::ShaderStages::COMPUTE,
                wgpu::BufferBindingType::Storage { read_only: false },
                false,
                STATS_BYTES,
            ),
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("segment"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("segment"),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("cs_segment"),
        compilation_options: Default::default(),
        cache: None,
    });
    (layout, pipeline)
}

impl Perceiver {
    /// Builds the renderer and the segmentation pipeline for `size_px` top views.
    pub fn new(
        ctx: &GpuContext,
        size_px: u32,
        lighting: Lighting,
        thresholds: Thresholds,
    ) -> Result<Perceiver, VisionError> {
        thresholds.check()?;
        let renderer = Renderer::new(ctx, size_px, lighting)?;
        let top = Renderer::top_only(ctx, size_px, lighting)?;
        let built = ctx.scoped("creating the segmentation pipeline", || {
            let device = &ctx.device;
            let (layout, pipeline) = segment_pipeline(device);
            let params = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("segment params"),
                size: std::mem::size_of::<SegmentParams>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let label_bytes = (size_px as u64) * (size_px as u64) * 4;
            let labels = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("labels"),
                size: label_bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let stats = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("label sums"),
                size: STATS_BYTES,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let depth_layout = crate::gpu::readback::Texture2DBufferInfo::new(size_px, size_px, 4);
            let readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("labels readback"),
                size: depth_offset(size_px) + depth_layout.buffer_size_padded(),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("segment"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(top.colour_view()),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: labels.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: stats.as_entire_binding(),
                    },
                ],
            });
            (pipeline, bind_group, params, labels, stats, readback)
        })?;
        let (pipeline, bind_group, params, labels, stats, readback) = built;
        let mut perceiver = Perceiver {
            renderer,
            top,
            thresholds,
            pipeline,
            bind_group,
            params,
            labels,
            stats,
            readback,
            size_px,
        };
        perceiver.set_thresholds(ctx, thresholds)?;
        Ok(perceiver)
    }

    /// Changes the thresholds for the following frames.
    pub(crate) fn set_thresholds(
        &mut self,
        ctx: &GpuContext,
        t: Thresholds,
    ) -> Result<(), VisionError> {
        t.check()?;
        // The top camera draws into the atlas quadrant at (0, 0).
        let (origin_x, origin_y) = crate::render::atlas_origin_px(0, self.size_px);
        let p = SegmentParams {
            interest_hue_lo: t.interest_hue_deg[0],
            interest_hue_hi: t.interest_hue_deg[1],
            noise_hue_lo: t.noise_hue_deg[0],
            noise_hue_hi: t.noise_hue_deg[1],
            saturation_min: t.saturation_min_255() as u32,
            value_min: t.value_min_255() as u32,
            size_px: self.size_px,
            origin_x,
            origin_y,
            _pad: [0; 3],
        };
        ctx.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&p));
        self.thresholds = t;
        Ok(())
    }

    /// The thresholds in use.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// Sets the appearance of both renderers, the four views' and the top view's the
    /// planner sees (`None`: the plain look); each starts its frame count again.
    pub fn set_appearance(&mut self, appearance: Option<crate::render::Appearance>) {
        self.top.set_appearance(appearance.clone());
        self.renderer.set_appearance(appearance);
    }

    /// The four-view renderer inside (to draw the evaluation views with the same GPU
    /// objects). Its lighting, set through it, is also the lighting perception renders with.
    pub fn renderer_mut(&mut self) -> &mut Renderer {
        &mut self.renderer
    }

    /// The top camera for an effective workspace.
    pub fn top_camera(&self, workspace: &Rect) -> Camera {
        camera::rig(workspace, self.size_px).swap_remove(0)
    }

    /// Renders the top view of `snapshot`, segments it on the GPU and finds the regions.
    pub fn perceive(
        &mut self,
        ctx: &GpuContext,
        snapshot: &Snapshot,
    ) -> Result<(Perception, LabelImage), VisionError> {
        let ws = snapshot.workspace_m();
        let top = self.top_camera(&ws);
        let labels = self.segment_gpu(ctx, snapshot, &top)?;
        Ok((regions_of(&labels, &top, snapshot), labels))
    }

    /// The perception of a top view already rendered (by [`crate::render::Renderer`], with
    /// this perceiver's size, lighting and the snapshot's top camera): segmented on the CPU,
    /// which labels every pixel as the GPU path does (a test holds them equal), so a caller
    /// that renders the four views anyway perceives without drawing the top view again.
    pub fn perceive_view(
        &self,
        top: &crate::render::View,
        snapshot: &Snapshot,
    ) -> Result<(Perception, LabelImage), VisionError> {
        let ws = snapshot.workspace_m();
        let camera = self.top_camera(&ws);
        if top.camera != camera {
            return Err(VisionError::Mismatch(format!(
                "the view given is from camera {:?} at {} px, not this perceiver's top camera at {} px",
                top.camera.name, top.camera.width_px, camera.width_px
            )));
        }
        let labels = segment_cpu(&top.colour_rgba8, camera.width_px, &self.thresholds)
            .with_depth(&top.depth_m, camera.eye_in_world().z);
        Ok((regions_of(&labels, &camera, snapshot), labels))
    }

    /// The GPU labels of the top view (render, segment, read back; one submission).
    pub fn segment_gpu(
        &mut self,
        ctx: &GpuContext,
        snapshot: &Snapshot,
        top: &Camera,
    ) -> Result<LabelImage, VisionError> {
        let size = self.size_px;
        ctx.scoped("rendering and segmenting the top view", || {
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("perceive"),
                });
            encoder.clear_buffer(&self.stats, 0, None);
            self.top.set_lighting(*self.renderer.lighting());
            self.top
                .encode(ctx, &mut encoder, snapshot, std::slice::from_ref(top));
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("segment"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.bind_group, &[]);
                // Each invocation labels a run of 8 pixels (RUN_PX in the shader).
                pass.dispatch_workgroups(size.div_ceil(8 * 8), size.div_ceil(8), 1);
            }
            let label_bytes = (size as u64) * (size as u64) * 4;
            encoder.copy_buffer_to_buffer(&self.labels, 0, &self.readback, 0, label_bytes);
            encoder.copy_buffer_to_buffer(&self.stats, 0, &self.readback, label_bytes, STATS_BYTES);
            let (x0, y0) = crate::render::atlas_origin_px(0, size);
            let depth_layout = crate::gpu::readback::Texture2DBufferInfo::new(size, size, 4);
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: self.top.depth_texture(),
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: x0, y: y0, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.readback,
                    layout: depth_layout.layout(depth_offset(size)),
                },
                wgpu::Extent3d {
                    width: size,
                    height: size,
                    depth_or_array_layers: 1,
                },
            );
            ctx.queue.submit(Some(encoder.finish()));
        })?;
        let n = (size * size) as usize;
        let image = map_and_read(&ctx.device, &self.readback, |bytes| {
            // Labels and sums are words from the start of the (aligned) mapping.
            let words: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes[..4 * (n + 9)]);
            let labels = words[..n].iter().map(|&w| Label::from_u32(w)).collect();
            let s = &words[n..];
            let depth_layout = crate::gpu::readback::Texture2DBufferInfo::new(size, size, 4);
            let start = depth_offset(size) as usize;
            let padded = &bytes[start..start + depth_layout.buffer_size_padded() as usize];
            let depth: Vec<f32> =
                bytemuck::pod_collect_to_vec(&depth_layout.remove_padding(padded));
            let image = LabelImage {
                size_px: size,
                labels,
                counts: [s[0], s[3], s[6]],
                sum_x: [s[1], s[4], s[7]],
                sum_y: [s[2], s[5], s[8]],
                height_m: Vec::new(),
            };
            image.with_depth(&depth, top.eye_in_world().z)
        })?;
        Ok(image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_colours_classify_as_their_roles() {
        let t = Thresholds::default();
        let enc = |c: [f64; 3], shade: f64| {
            c.map(|v| ((v * shade).min(1.0).sqrt() * 255.0).round() as u8)
        };
        for shade in [0.35, 0.6, 1.0, 1.1] {
            assert_eq!(
                classify_rgb(
                    enc(crate::scene::Role::Interest.default_colour(), shade),
                    &t
                ),
                Label::Interest,
                "{shade}"
            );
            assert_eq!(
                classify_rgb(enc(crate::scene::Role::Noise.default_colour(), shade), &t),
                Label::Noise,
                "{shade}"
            );
            assert_eq!(
                classify_rgb(enc([0.62, 0.58, 0.52], shade), &t),
                Label::Background,
                "{shade}"
            );
        }
        assert_eq!(classify_rgb([0, 0, 0], &t), Label::Background);
        assert_eq!(classify_rgb([128, 128, 128], &t), Label::Background);
    }

    #[test]
    fn distractor_colours_are_neither_interest_nor_noise() {
        let t = Thresholds::default();
        let enc = |c: [f64; 3], shade: f64| {
            c.map(|v| ((v * shade).min(1.0).sqrt() * 255.0).round() as u8)
        };
        for (name, c) in crate::scene::DISTRACTOR_COLOURS {
            for shade in [0.35, 0.6, 1.0, 1.1] {
                assert_eq!(
                    classify_rgb(enc(c, shade), &t),
                    Label::Background,
                    "{name} {shade}"
                );
            }
        }
    }

    #[test]
    fn wrapping_hue_ranges() {
        let t = Thresholds {
            interest_hue_deg: [350, 10],
            ..Thresholds::default()
        };
        assert_eq!(classify_rgb([200, 20, 30], &t), Label::Interest);
        assert_eq!(classify_rgb([200, 30, 20], &t), Label::Interest);
    }

    #[test]
    fn bad_thresholds_are_refused() {
        let t = Thresholds {
            noise_hue_deg: [185, 400],
            ..Thresholds::default()
        };
        assert!(t.check().is_err());
        let t = Thresholds {
            saturation_min: 1.5,
            ..Thresholds::default()
        };
        assert!(t.check().is_err());
    }

    #[test]
    fn params_struct_matches_the_shader() {
        assert_eq!(std::mem::size_of::<SegmentParams>(), 48);
    }

    #[test]
    fn cpu_sums_match_labels() {
        let rgba = [
            0u8, 200, 0, 255, 0, 0, 200, 255, 9, 9, 9, 255, 0, 200, 0, 255,
        ];
        let l = segment_cpu(&rgba, 2, &Thresholds::default());
        assert_eq!(l.counts, [1, 2, 1]);
        assert_eq!(l.sum_x[1], 1);
        assert_eq!(l.sum_y[1], 1);
    }
}
