//! Copying a drawn page from the GPU into memory.

use super::{RenderError, RgbaImage};

/// Submits `encoder` (after egui's own command buffers `user`) with a copy of
/// `target` into a mapped buffer, waits for it, and returns the pixels.
pub(super) fn read(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    user: Vec<wgpu::CommandBuffer>,
    mut encoder: wgpu::CommandEncoder,
    target: &wgpu::Texture,
) -> Result<RgbaImage, RenderError> {
    let (w, h) = (target.width(), target.height());
    // Rows of a texture-to-buffer copy are padded to 256 bytes.
    let row = w * 4;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("page readback"),
        size: u64::from(padded) * u64::from(h),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    queue.submit(user.into_iter().chain([encoder.finish()]));
    let pixels = map_rows(device, &buffer, row, padded, h)?;
    Ok(RgbaImage {
        width: w,
        height: h,
        pixels,
    })
}

/// Waits for `buffer` to map and drops each row's padding.
fn map_rows(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    row: u32,
    padded: u32,
    h: u32,
) -> Result<Vec<u8>, RenderError> {
    let err = |e: &dyn std::fmt::Display| RenderError::Readback(e.to_string());
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| err(&e))?;
    rx.recv().map_err(|e| err(&e))?.map_err(|e| err(&e))?;
    let mut pixels = Vec::with_capacity((row * h) as usize);
    {
        let data = slice.get_mapped_range().map_err(|e| err(&e))?;
        for y in 0..h as usize {
            let start = y * padded as usize;
            pixels.extend_from_slice(&data[start..start + row as usize]);
        }
    }
    buffer.unmap();
    Ok(pixels)
}
