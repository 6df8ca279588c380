//! Four-view sets drawn and read back: alone or several renderers' in one submission, the
//! cameras checked first, the atlases copied into the staging buffer and cut into views.

use bytemuck::{Pod, Zeroable};

use super::{atlas_origin_px, Renderer, View, ViewSet, N_VIEWS};
use crate::gpu::readback::{map_and_read, Texture2DBufferInfo};
use crate::gpu::{GpuContext, GpuError};
use crate::scene::camera::Camera;
use crate::scene::snapshot::Snapshot;

impl Renderer {
    /// Copies the three atlases (colour, IDs, depth) into the staging buffer.
    pub(super) fn encode_copies(&self, encoder: &mut wgpu::CommandEncoder) {
        let t = &self.targets;
        let per_image = self.layout.buffer_size_padded();
        for (k, texture) in [&t.colour, &t.ids, &t.depth_m].into_iter().enumerate() {
            encoder.copy_texture_to_buffer(
                texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.readback,
                    layout: self.layout.layout(per_image * k as u64),
                },
                wgpu::Extent3d {
                    width: self.layout.width_px,
                    height: self.layout.height_px,
                    depth_or_array_layers: 1,
                },
            );
        }
    }

    /// Renders the four views of `snapshot` by the rig's cameras and reads them back: one
    /// encoder, one submit, one map.
    pub fn render(&mut self, ctx: &GpuContext, snapshot: &Snapshot) -> Result<ViewSet, GpuError> {
        let ws = snapshot.workspace_m();
        let cameras = self.cameras(&ws);
        self.render_with_cameras(ctx, snapshot, &cameras)
    }

    /// As [`Renderer::render`], once with other cameras than the rig's (those of views
    /// drawn before, say).
    pub(crate) fn render_with_cameras(
        &mut self,
        ctx: &GpuContext,
        snapshot: &Snapshot,
        cameras: &[Camera],
    ) -> Result<ViewSet, GpuError> {
        let mut sets = Self::render_sets(
            ctx,
            "rendering the four views",
            &mut [(self, snapshot, cameras)],
        )?;
        Ok(sets.remove(0))
    }

    /// Renders the four views of every snapshot, each with its own renderer, in one
    /// submission (one encoder, one submit; then each renderer's readback is mapped): what
    /// several worlds stepped together need instead of a submission each. Every set is the
    /// one [`Renderer::render`] draws for its snapshot alone, pixel for pixel.
    pub fn render_batch(
        ctx: &GpuContext,
        batch: &mut [(&mut Renderer, &Snapshot)],
    ) -> Result<Vec<ViewSet>, GpuError> {
        let cameras: Vec<Vec<Camera>> = batch
            .iter()
            .map(|(r, snapshot)| r.cameras(&snapshot.workspace_m()))
            .collect();
        let mut sets: Vec<(&mut Renderer, &Snapshot, &[Camera])> = batch
            .iter_mut()
            .zip(&cameras)
            .map(|((r, snapshot), c)| (&mut **r, *snapshot, c.as_slice()))
            .collect();
        Self::render_sets(ctx, "rendering a batch of four-view sets", &mut sets)
    }

    /// The one way four-view sets are drawn, alone or in a batch: every renderer's cameras
    /// checked, then all their passes and copies in one encoder and one submission (`what`
    /// names it in a GPU error), then each renderer's readback mapped.
    #[inline(never)] // scripts/instructions.py names it
    fn render_sets(
        ctx: &GpuContext,
        what: &'static str,
        sets: &mut [(&mut Renderer, &Snapshot, &[Camera])],
    ) -> Result<Vec<ViewSet>, GpuError> {
        for (r, _, cameras) in sets.iter() {
            r.check_cameras(cameras)?;
        }
        ctx.scoped(what, || {
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(what) });
            for (r, snapshot, cameras) in sets.iter_mut() {
                r.encode(ctx, &mut encoder, snapshot, cameras);
                r.encode_copies(&mut encoder);
            }
            ctx.queue.submit(Some(encoder.finish()));
        })?;
        sets.iter()
            .map(|(r, _, cameras)| r.read_views(ctx, cameras))
            .collect()
    }

    /// Refuses cameras a four-view set of this renderer cannot draw.
    pub(super) fn check_cameras(&self, cameras: &[Camera]) -> Result<(), GpuError> {
        if cameras.len() != N_VIEWS || self.views != N_VIEWS {
            return Err(GpuError::Cameras(format!(
                "a four-view set needs 4 cameras and a four-view renderer; got {} cameras \
                 for a renderer of {} views",
                cameras.len(),
                self.views
            )));
        }
        if let Some(c) = cameras
            .iter()
            .find(|c| c.width_px != self.size_px || c.height_px != self.size_px)
        {
            return Err(GpuError::Cameras(format!(
                "camera {} is {} x {} px; this renderer draws {} x {}",
                c.name, c.width_px, c.height_px, self.size_px, self.size_px
            )));
        }
        Ok(())
    }

    /// Maps the readback buffer (after a submission that filled it) and cuts the atlases
    /// into the four views.
    pub(super) fn read_views(
        &self,
        ctx: &GpuContext,
        cameras: &[Camera],
    ) -> Result<ViewSet, GpuError> {
        let layout = self.layout;
        let s = self.size_px as usize;
        map_and_read(&ctx.device, &self.readback, |bytes| {
            // The quadrant of camera `view` in atlas `k`, as tight rows of 4-byte texels,
            // copied row by row straight into `out`'s bytes.
            fn quadrant<T: Pod + Zeroable>(
                bytes: &[u8],
                layout: &Texture2DBufferInfo,
                k: usize,
                view: usize,
                s: usize,
            ) -> Vec<T> {
                let per_image = layout.buffer_size_padded() as usize;
                let (x0, y0) = atlas_origin_px(view, s as u32);
                let atlas = &bytes[per_image * k..per_image * (k + 1)];
                let row_bytes = layout.bytes_per_row_padded as usize;
                let mut out = vec![T::zeroed(); s * s * 4 / std::mem::size_of::<T>()];
                for (y, row) in bytemuck::cast_slice_mut::<T, u8>(&mut out)
                    .chunks_exact_mut(s * 4)
                    .enumerate()
                {
                    let start = (y0 as usize + y) * row_bytes + x0 as usize * 4;
                    row.copy_from_slice(&atlas[start..start + s * 4]);
                }
                out
            }
            let views = (0..N_VIEWS)
                .map(|view| View {
                    camera: cameras[view].clone(),
                    colour_rgba8: quadrant::<u8>(bytes, &layout, 0, view, s),
                    ids: quadrant::<u32>(bytes, &layout, 1, view, s),
                    depth_m: quadrant::<f32>(bytes, &layout, 2, view, s),
                })
                .collect();
            ViewSet { views }
        })
    }
}
