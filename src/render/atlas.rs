//! The render targets: one 2x2 atlas of the four views (1x1 for the top view alone).

/// Width and height of the atlas holding `views` (1 to 4) views of `size_px`: 1 x 1,
/// 2 x 1 or 2 x 2 of them.
pub(super) fn atlas_size_px(views: usize, size_px: u32) -> (u32, u32) {
    match views {
        0 | 1 => (size_px, size_px),
        2 => (2 * size_px, size_px),
        _ => (2 * size_px, 2 * size_px),
    }
}

/// An atlas of `views` views of `size_px`: camera `i` draws into the quadrant at
/// `atlas_origin_px(i, size_px)`. One render pass for all four cameras costs lavapipe a
/// quarter of the per-pass overhead of four passes.
pub(super) fn atlas_texture(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some(label),
        ..Default::default()
    });
    (texture, view)
}

/// Top-left pixel of camera `index`'s quadrant in the 2 x 2 atlas.
pub(crate) fn atlas_origin_px(index: usize, size_px: u32) -> (u32, u32) {
    ((index as u32 % 2) * size_px, (index as u32 / 2) * size_px)
}
