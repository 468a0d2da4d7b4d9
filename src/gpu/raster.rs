//! Raster passes: pipelines over the scene's positions, render passes
//! over a colour and a depth target, per-tile draws, off-screen draws read
//! back, and 2D textures.

use super::{Gpu, GpuError};

/// A raster pipeline over the scene's position-only vertex buffer with a
/// depth test (`compare`, no depth bias), one bind group layout, and an
/// optional colour target (entry points `vs` and, with a target, `fs`;
/// with `masked`, `vs_masked` and `fs_masked`, the alpha-testing pair).
pub fn position_pipeline(
    gpu: &Gpu,
    label: &str,
    (module, masked): (&wgpu::ShaderModule, bool),
    bgl: &wgpu::BindGroupLayout,
    depth: wgpu::TextureFormat,
    compare: wgpu::CompareFunction,
    color: Option<wgpu::TextureFormat>,
) -> wgpu::RenderPipeline {
    let entries = if masked {
        ("vs_masked", "fs_masked")
    } else {
        ("vs", "fs")
    };
    let vertices = wgpu::VertexBufferLayout {
        array_stride: 12,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3],
    };
    raster_pipeline(
        gpu,
        label,
        (module, entries),
        bgl,
        vertices,
        (depth, compare),
        color,
    )
}

/// A raster pipeline without culling: `vertices` into entry point
/// `entries.0`, a depth test (`compare`, no depth bias, depth written), one
/// bind group layout, and with a colour target the fragment entry
/// `entries.1` writing it unblended.
pub fn raster_pipeline(
    gpu: &Gpu,
    label: &str,
    (module, (vs, fs)): (&wgpu::ShaderModule, (&str, &str)),
    bgl: &wgpu::BindGroupLayout,
    vertices: wgpu::VertexBufferLayout<'_>,
    (depth, compare): (wgpu::TextureFormat, wgpu::CompareFunction),
    color: Option<wgpu::TextureFormat>,
) -> wgpu::RenderPipeline {
    let layout = gpu
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(bgl)],
            immediate_size: 0,
        });
    let targets = [color.map(|format| wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[Some(vertices)],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth,
                depth_write_enabled: Some(true),
                depth_compare: Some(compare),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: color.map(|_| wgpu::FragmentState {
                module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// A render pass over one colour target loaded by `load` and a depth
/// target loaded by `depth_load` (kept after the pass only with
/// `depth_store` Store).
pub fn color_depth_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    (color, load): (&wgpu::TextureView, wgpu::LoadOp<wgpu::Color>),
    (depth, depth_load, depth_store): (&wgpu::TextureView, wgpu::LoadOp<f32>, wgpu::StoreOp),
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: depth_load,
                store: depth_store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Draws `count` vertices of `vertices` once per tile of `rects` (view i;
/// x, y, width, height in pixels), each with `bind_group` at dynamic
/// offset i × `stride`: one shadow view or hemicube face per draw, on any
/// backend.
pub fn draw_tiles(
    pass: &mut wgpu::RenderPass<'_>,
    bind_group: &wgpu::BindGroup,
    (vertices, count): (&wgpu::Buffer, u32),
    rects: &[(u32, [u32; 4])],
    stride: u64,
) {
    pass.set_vertex_buffer(0, vertices.slice(..));
    for &(i, r) in rects {
        pass.set_bind_group(0, bind_group, &[(i as u64 * stride) as u32]);
        pass.set_viewport(r[0] as f32, r[1] as f32, r[2] as f32, r[3] as f32, 0.0, 1.0);
        pass.set_scissor_rect(r[0], r[1], r[2], r[3]);
        pass.draw(0..count, 0..1);
    }
}

/// Renders off screen and reads the result back: `draw` records into a
/// render pass over the colour target `color` (cleared to `clear`) and the
/// depth target `depth` (cleared to `depth_clear`, discarded after), then
/// the colour texture is copied to `readback` (rows `row` bytes apart), the
/// work submitted, and the bytes returned.
pub fn draw_and_read(
    gpu: &Gpu,
    label: &str,
    (color, clear): (&wgpu::TextureView, wgpu::Color),
    (depth, depth_clear): (&wgpu::TextureView, f32),
    (texture, readback, row): (&wgpu::Texture, &wgpu::Buffer, u32),
    draw: impl FnOnce(&mut wgpu::RenderPass<'_>),
) -> Result<Vec<u8>, GpuError> {
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    {
        let mut pass = color_depth_pass(
            &mut enc,
            label,
            (color, wgpu::LoadOp::Clear(clear)),
            (
                depth,
                wgpu::LoadOp::Clear(depth_clear),
                wgpu::StoreOp::Discard,
            ),
            None,
        );
        draw(&mut pass);
    }
    copy_texture(&mut enc, texture, readback, row);
    gpu.queue.submit([enc.finish()]);
    gpu.read_buffer(readback)
}

/// Copies the whole of a single-level 2D texture into `buffer`, rows
/// `bytes_per_row` apart (a multiple of `COPY_BYTES_PER_ROW_ALIGNMENT`).
pub fn copy_texture(
    enc: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    bytes_per_row: u32,
) {
    let size = texture.size();
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bytes_per_row),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
}

/// A single-level, single-sample 2D texture.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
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
    })
}
