//! Texture-to-buffer readback: the row-padding arithmetic in one place, and the call order
//! of wgpu's own `tests/src/image.rs` (copy, submit, map, poll, receive, copy out, unmap).

use std::borrow::Cow;

use super::GpuError;

/// Layout of one 2D texture (or array layer) copied into a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Texture2DBufferInfo {
    /// Width in texels.
    pub width_px: u32,
    /// Height in texels.
    pub height_px: u32,
    /// Bytes of one row of texels.
    pub(crate) bytes_per_row_unpadded: u32,
    /// Bytes of one row in the buffer: rounded up to `COPY_BYTES_PER_ROW_ALIGNMENT` (256).
    pub(crate) bytes_per_row_padded: u32,
}

impl Texture2DBufferInfo {
    /// The layout for a texture of `width_px` x `height_px` with `bytes_per_texel`.
    pub(crate) fn new(width_px: u32, height_px: u32, bytes_per_texel: u32) -> Self {
        let unpadded = width_px * bytes_per_texel;
        Self {
            width_px,
            height_px,
            bytes_per_row_unpadded: unpadded,
            bytes_per_row_padded: wgpu::util::align_to(
                unpadded,
                wgpu::COPY_BYTES_PER_ROW_ALIGNMENT,
            ),
        }
    }

    /// Bytes the padded image takes in the buffer.
    pub(crate) fn buffer_size_padded(&self) -> u64 {
        self.bytes_per_row_padded as u64 * self.height_px as u64
    }

    /// Bytes of the image without padding.
    pub(crate) fn buffer_size_unpadded(&self) -> u64 {
        self.bytes_per_row_unpadded as u64 * self.height_px as u64
    }

    /// The buffer layout to give `copy_texture_to_buffer`, at byte `offset`.
    pub(crate) fn layout(&self, offset: u64) -> wgpu::TexelCopyBufferLayout {
        wgpu::TexelCopyBufferLayout {
            offset,
            bytes_per_row: Some(self.bytes_per_row_padded),
            rows_per_image: Some(self.height_px),
        }
    }

    /// The tight rows of an image from its padded bytes; borrows when there is no padding.
    pub(crate) fn remove_padding<'a>(&self, padded: &'a [u8]) -> Cow<'a, [u8]> {
        let size = self.buffer_size_unpadded() as usize;
        if self.bytes_per_row_padded == self.bytes_per_row_unpadded {
            return Cow::Borrowed(&padded[..size.min(padded.len())]);
        }
        let mut out = Vec::with_capacity(size);
        for row in 0..self.height_px as usize {
            let start = row * self.bytes_per_row_padded as usize;
            out.extend_from_slice(&padded[start..start + self.bytes_per_row_unpadded as usize]);
        }
        Cow::Owned(out)
    }
}

/// Maps `buffer` (whose copies were submitted), waits, and hands its bytes to `read`.
/// The mapping is dropped and the buffer unmapped before returning.
pub(crate) fn map_and_read<T>(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    read: impl FnOnce(&[u8]) -> T,
) -> Result<T, GpuError> {
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely())?;
    rx.recv().map_err(|_| GpuError::ReadbackAbandoned)??;
    let value = {
        let view = slice.get_mapped_range().map_err(|e| GpuError::Scope {
            context: "mapping the readback buffer",
            message: e.to_string(),
        })?;
        read(&view)
    };
    buffer.unmap();
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_padded_to_256_bytes() {
        let i = Texture2DBufferInfo::new(128, 128, 4);
        assert_eq!(
            (i.bytes_per_row_unpadded, i.bytes_per_row_padded),
            (512, 512)
        );
        let i = Texture2DBufferInfo::new(33, 2, 4);
        assert_eq!(
            (i.bytes_per_row_unpadded, i.bytes_per_row_padded),
            (132, 256)
        );
        assert_eq!(i.buffer_size_padded(), 512);
    }

    #[test]
    fn padding_is_stripped_and_tight_rows_are_borrowed() {
        let i = Texture2DBufferInfo::new(1, 2, 4);
        let mut padded = vec![0u8; 512];
        padded[..4].copy_from_slice(&[1, 2, 3, 4]);
        padded[256..260].copy_from_slice(&[5, 6, 7, 8]);
        assert_eq!(&*i.remove_padding(&padded), &[1, 2, 3, 4, 5, 6, 7, 8]);
        let tight = Texture2DBufferInfo::new(64, 1, 4);
        assert!(matches!(
            tight.remove_padding(&[0u8; 256]),
            Cow::Borrowed(_)
        ));
    }
}
