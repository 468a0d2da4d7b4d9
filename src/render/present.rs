//! Present pass: draws a finished linear frame to a window's surface with
//! the exposure, tonemap and sRGB encoding of the PNG files.

use crate::frame::Frame;
use crate::gpu::layout::*;
use crate::gpu::texture_2d;
use wgpu::ShaderStages as S;

pub const SOURCE: &str = include_str!("../../shaders/present.wgsl");

crate::gpu_struct! {
    /// Must match `Present` in `shaders/present.wgsl`.
    struct PresentU [pub PARAMS_SIZE = 16] {
        params: [f32; 4],
    }
}

const IMAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

pub struct PresentPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    /// The frame drawn, its size and bind group: a texture of the pass's
    /// own that `upload` fills, or one drawn on the GPU (`show`).
    image: Option<((u32, u32), wgpu::Texture, wgpu::BindGroup)>,
    /// `image` is the pass's own upload texture.
    owned: bool,
    /// The target format does the sRGB encoding itself.
    target_srgb: bool,
    /// RGBA texels of the last upload, reused from frame to frame.
    staging: Vec<[f32; 4]>,
}

impl PresentPass {
    /// A pass that draws into `format` targets. The device is passed bare
    /// (not [`crate::gpu::Gpu`]) because the window thread holds only a
    /// handle to the device the render thread owns.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("present"),
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("present"),
            entries: &[
                texture(
                    0,
                    wgpu::TextureSampleType::Float { filterable: false },
                    wgpu::TextureViewDimension::D2,
                    S::FRAGMENT,
                ),
                uniform(1, false, S::FRAGMENT),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("present"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("present"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("present params"),
            size: PARAMS_SIZE as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            pipeline,
            layout,
            params,
            image: None,
            owned: false,
            target_srgb: format.is_srgb(),
            staging: Vec::new(),
        }
    }

    /// Draws `tex` from now on.
    fn bind(&mut self, device: &wgpu::Device, tex: wgpu::Texture, owned: bool) {
        let view = tex.create_view(&Default::default());
        let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("present"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.params.as_entire_binding(),
                },
            ],
        });
        self.image = Some(((tex.width(), tex.height()), tex, bg));
        self.owned = owned;
    }

    /// Draws an image already on the GPU (RGBA32F, linear, sampled as it
    /// is: no copy); a new bind group only when the texture changes.
    pub fn show(&mut self, device: &wgpu::Device, tex: &wgpu::Texture) {
        if self.image.as_ref().is_none_or(|(_, t, _)| t != tex) {
            self.bind(device, tex.clone(), false);
        }
    }

    /// Uploads a frame to draw.
    pub fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, frame: &Frame) {
        let size = (frame.width, frame.height);
        if !self.owned || self.image.as_ref().is_none_or(|(s, _, _)| *s != size) {
            let tex = texture_2d(
                device,
                "present image",
                size,
                IMAGE_FORMAT,
                wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            );
            self.bind(device, tex, true);
        }
        self.staging.clear();
        self.staging
            .extend(frame.pixels.iter().map(|p| [p.x, p.y, p.z, 1.0]));
        let Some((_, tex, _)) = &self.image else {
            return;
        };
        queue.write_texture(
            tex.as_image_copy(),
            bytemuck::cast_slice(&self.staging),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(frame.width * 16),
                rows_per_image: Some(frame.height),
            },
            wgpu::Extent3d {
                width: frame.width,
                height: frame.height,
                depth_or_array_layers: 1,
            },
        );
    }

    /// Draws the uploaded frame (black before the first) over `target`.
    pub fn encode(
        &self,
        queue: &wgpu::Queue,
        enc: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        target_size: (u32, u32),
        exposure_ev: f32,
    ) {
        let params = PresentU {
            params: [
                exposure_ev.exp2(),
                if self.target_srgb { 0.0 } else { 1.0 },
                target_size.0 as f32,
                target_size.1 as f32,
            ],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("present"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some((_, _, bg)) = &self.image {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
