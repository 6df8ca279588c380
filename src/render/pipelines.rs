//! Making a renderer: its shaders, pipelines, meshes, render targets and buffers.

use super::atlas::{atlas_size_px, atlas_texture};
use super::{
    appearance, frame_bind_group, geometry, mesh, FrameUniform, Lighting, Renderer, Targets,
    COLOUR_FORMAT, DEPTH_M_FORMAT, ID_FORMAT, N_VIEWS, SHADOW_SIZE_PX, UNIFORM_SLOT_BYTES,
    Z_FORMAT,
};
use crate::gpu::readback::Texture2DBufferInfo;
use crate::gpu::{buffer_entry, GpuContext};
use crate::scene::camera::CameraRig;

/// The bind group layout of the frame uniforms (a dynamic offset per camera), which every
/// pass over the scene's geometry reads.
pub(super) fn frame_uniform_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[buffer_entry(
            0,
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            wgpu::BufferBindingType::Uniform,
            true,
            std::mem::size_of::<FrameUniform>() as u64,
        )],
    })
}

/// What a pipeline over the scene's geometry (the frame's vertex buffer of
/// [`geometry::SceneVertex`]) varies in: the camera passes, the shadow map, the amodal
/// masks. Everything else (the vertex layout, the depth format, no multisampling) they share,
/// so that the same triangles cover the same pixels in every pass.
pub(super) struct SceneGeometryPipeline<'a> {
    pub label: &'a str,
    pub layout: &'a wgpu::PipelineLayout,
    pub shader: &'a wgpu::ShaderModule,
    pub(crate) vertex_entry: &'a str,
    /// `None`: depth only.
    pub(crate) fragment_entry: Option<&'a str>,
    pub(crate) targets: &'a [Option<wgpu::ColorTargetState>],
    pub(crate) cull: Option<wgpu::Face>,
    pub(crate) depth_write: bool,
    pub(crate) depth_compare: wgpu::CompareFunction,
    pub(crate) bias: wgpu::DepthBiasState,
    /// The shader's pipeline-overridable constants.
    pub(crate) constants: &'a [(&'a str, f64)],
}

/// Builds a pipeline over the scene's geometry.
pub(super) fn scene_pipeline(
    device: &wgpu::Device,
    p: &SceneGeometryPipeline<'_>,
) -> wgpu::RenderPipeline {
    let vertex_layouts = [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<geometry::SceneVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &geometry::SceneVertex::ATTRIBUTES,
    })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(p.label),
        layout: Some(p.layout),
        vertex: wgpu::VertexState {
            module: p.shader,
            entry_point: Some(p.vertex_entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: p.constants,
                ..Default::default()
            },
            buffers: &vertex_layouts,
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: p.cull,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: Z_FORMAT,
            depth_write_enabled: Some(p.depth_write),
            depth_compare: Some(p.depth_compare),
            stencil: Default::default(),
            bias: p.bias,
        }),
        multisample: Default::default(),
        fragment: p.fragment_entry.map(|entry| wgpu::FragmentState {
            module: p.shader,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: p.constants,
                ..Default::default()
            },
            targets: p.targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The camera pass's pipelines: the plain look's, or (`randomised`) those of an
/// [`appearance::Appearance`], compiled with `shaders/scene.wgsl`'s `RANDOMISED` override so
/// that each look's fragments carry only their own code (the plain look's shaders are what
/// they were before appearances existed).
pub(super) fn camera_pipelines(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    randomised: bool,
) -> CameraPipelines {
    let constants = [("RANDOMISED", if randomised { 1.0 } else { 0.0 })];
    let camera_targets = [
        Some(COLOUR_FORMAT.into()),
        Some(ID_FORMAT.into()),
        Some(DEPTH_M_FORMAT.into()),
    ];
    let cull = Some(wgpu::Face::Back);
    let pipeline = |label: &str, vs: &str, fs: &str, depth_write: bool| {
        scene_pipeline(
            device,
            &SceneGeometryPipeline {
                label,
                layout,
                shader,
                vertex_entry: vs,
                fragment_entry: Some(fs),
                targets: &camera_targets,
                cull,
                depth_write,
                depth_compare: wgpu::CompareFunction::Less,
                bias: Default::default(),
                constants: &constants,
            },
        )
    };
    CameraPipelines {
        scene: pipeline("scene", "vs_main", "fs_main", true),
        table_top: pipeline("table top", "vs_main", "fs_unshadowed", true),
        stud: pipeline("studs", "vs_stud", "fs_vertex_lit", true),
        // Projected along the light onto the table and seen from above it, a face turned
        // towards the light keeps its winding and a face turned away reverses it, so back
        // face culling keeps the lit faces, whose shadows tile the body's shadow once.
        // Shadows write no depth: lifted above the table top they would hide the bottom
        // strip of the bricks' sides drawn after them (and those bricks' visible pixels
        // would fall short of their amodal masks); tested against the table top's depth,
        // the bricks win there as they should.
        planar_shadow: pipeline(
            "planar shadows",
            "vs_planar_shadow",
            "fs_planar_shadow",
            false,
        ),
    }
}

/// The four pipelines of the camera pass.
pub(super) struct CameraPipelines {
    pub scene: wgpu::RenderPipeline,
    pub(crate) table_top: wgpu::RenderPipeline,
    pub(crate) planar_shadow: wgpu::RenderPipeline,
    pub stud: wgpu::RenderPipeline,
}

impl Renderer {
    pub(super) fn build(
        ctx: &GpuContext,
        size_px: u32,
        lighting: Lighting,
        views: usize,
    ) -> Renderer {
        let atlas_px = atlas_size_px(views, size_px);
        let device = &ctx.device;
        let shader = device.create_shader_module(wgpu::include_wgsl!("../../shaders/scene.wgsl"));
        let frame_layout = frame_uniform_layout(device, "frame uniforms");
        let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: UNIFORM_SLOT_BYTES * (N_VIEWS as u64 + 1),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = frame_bind_group(device, &frame_layout, &uniform_buffer);
        let (shadow_layout, shadow_view, shadow_bind_group) = shadow_map(device);
        let (looks_layout, looks_buffer, looks_bind_group) = looks(device);
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[
                Some(&frame_layout),
                Some(&shadow_layout),
                Some(&looks_layout),
            ],
            immediate_size: 0,
        });
        let primitive = wgpu::PrimitiveState {
            cull_mode: Some(wgpu::Face::Back),
            ..Default::default()
        };
        let camera = camera_pipelines(device, &shader, &scene_layout, false);
        let shadow_pipeline = shadow_pipeline(device, &shader, &frame_layout, primitive.cull_mode);
        let geometry = geometry::Geometry::new(device, mesh::stud_segments(size_px));
        let targets = targets(device, atlas_px);
        let layout = Texture2DBufferInfo::new(atlas_px.0, atlas_px.1, 4);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: layout.buffer_size_padded() * 3,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Renderer {
            rig: CameraRig::Standard,
            size_px,
            views,
            lighting,
            appearance: None,
            looks_stale: false,
            looks_buffer,
            looks_bind_group,
            frames_since_appearance: 0,
            response: None,
            camera,
            randomised_camera: None,
            shader,
            scene_layout,
            shadow_pipeline,
            uniform_buffer,
            frame_bind_group,
            shadow_bind_group,
            shadow_view,
            geometry,
            targets,
            layout,
            readback,
            amodal: None,
        }
    }
}

/// The shadow map: its bind group's layout (the depth texture and its comparison sampler,
/// read by vertices for studs and by fragments for everything else), its view (the shadow
/// pass's target) and its bind group.
fn shadow_map(
    device: &wgpu::Device,
) -> (wgpu::BindGroupLayout, wgpu::TextureView, wgpu::BindGroup) {
    let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("shadow map"),
        entries: &[
            // Studs look the shadow map up per vertex, everything else per fragment.
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                count: None,
            },
        ],
    });
    let shadow_texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("shadow map"),
        size: wgpu::Extent3d {
            width: SHADOW_SIZE_PX,
            height: SHADOW_SIZE_PX,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: Z_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let shadow_view = shadow_texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("shadow map"),
        ..Default::default()
    });
    let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("shadow comparison"),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    });
    let shadow_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("shadow map"),
        layout: &shadow_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&shadow_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&shadow_sampler),
            },
        ],
    });

    (shadow_layout, shadow_view, shadow_bind_group)
}

/// The looks uniform (the appearance's materials, lights and camera response): its bind
/// group's layout, its buffer and its bind group.
fn looks(device: &wgpu::Device) -> (wgpu::BindGroupLayout, wgpu::Buffer, wgpu::BindGroup) {
    let looks_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("looks"),
        entries: &[buffer_entry(
            0,
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            wgpu::BufferBindingType::Uniform,
            false,
            std::mem::size_of::<appearance::LooksUniform>() as u64,
        )],
    });
    // Zeroed at creation: the plain look until an appearance is set.
    let looks_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("looks"),
        size: std::mem::size_of::<appearance::LooksUniform>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let looks_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("looks"),
        layout: &looks_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: looks_buffer.as_entire_binding(),
        }],
    });
    (looks_layout, looks_buffer, looks_bind_group)
}

/// The pipeline drawing the shadow map (depth only, biased), culling `cull`.
fn shadow_pipeline(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    frame_layout: &wgpu::BindGroupLayout,
    cull: Option<wgpu::Face>,
) -> wgpu::RenderPipeline {
    let shadow_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("shadow"),
        bind_group_layouts: &[Some(frame_layout)],
        immediate_size: 0,
    });
    self::scene_pipeline(
        device,
        &SceneGeometryPipeline {
            label: "shadow",
            layout: &shadow_pipeline_layout,
            shader,
            vertex_entry: "vs_shadow",
            fragment_entry: None,
            targets: &[],
            cull,
            depth_write: true,
            depth_compare: wgpu::CompareFunction::Less,
            bias: wgpu::DepthBiasState {
                constant: 2,
                slope_scale: 2.0,
                clamp: 0.0,
            },
            // vs_shadow reads no override; RANDOMISED keeps its default.
            constants: &[],
        },
    )
}

/// The camera pass's targets over an atlas of `atlas_px`: colour, instance IDs, depth in
/// metres (each copied out after a frame) and the z buffer.
fn targets(device: &wgpu::Device, atlas_px: (u32, u32)) -> Targets {
    let attach = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let (colour, colour_view) = atlas_texture(
        device,
        "colour",
        atlas_px,
        COLOUR_FORMAT,
        // Bound by the segmentation and the camera response, whose result is copied
        // back over it.
        attach | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    );
    let (ids, id_view) = atlas_texture(device, "instance ids", atlas_px, ID_FORMAT, attach);
    let (depth_m, depth_m_view) =
        atlas_texture(device, "depth (m)", atlas_px, DEPTH_M_FORMAT, attach);
    let (z, z_view) = atlas_texture(
        device,
        "z buffer",
        atlas_px,
        Z_FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    Targets {
        colour,
        ids,
        depth_m,
        colour_view,
        id_view,
        depth_m_view,
        z_view,
        _z: z,
    }
}
