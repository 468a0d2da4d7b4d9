//! G-buffer pass: rasterise a visibility buffer (triangle id + barycentrics),
//! then resolve it into position, shading normal, albedo and emission.
//! Resolving from barycentrics keeps positions as exact as the CPU tracer's,
//! also far from the origin.

use super::Targets;
use super::scene::GpuScene;
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError, Res, bind_group, compute_pipeline, position_pipeline, texture_2d};
use wgpu::ShaderStages as S;

pub const RASTER_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/gbuffer.wgsl"),
    include_str!("../../shaders/material.wgsl")
);
pub const RESOLVE_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/resolve.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

const VIS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub struct GBufferPass {
    raster: wgpu::RenderPipeline,
    raster_bg: wgpu::BindGroup,
    resolve: wgpu::ComputePipeline,
    resolve_bg: wgpu::BindGroup,
    vis_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    size: (u32, u32),
}

impl GBufferPass {
    pub fn new(gpu: &Gpu, scene: &GpuScene, targets: &Targets) -> Result<Self, GpuError> {
        let (w, h) = targets.size;
        let tex = |label, format, usage| texture_2d(&gpu.device, label, (w, h), format, usage);
        let vis = tex(
            "visibility",
            VIS_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = tex(
            "depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let vis_view = vis.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());

        let module = gpu.shader("gbuffer raster", RASTER_SOURCE)?;
        let bgl = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("gbuffer raster"),
                entries: &[
                    &[uniform(0, false, S::VERTEX)][..],
                    &super::scene::material_layout(1, S::VERTEX_FRAGMENT, S::FRAGMENT)[..],
                ]
                .concat(),
            });
        let raster = position_pipeline(
            gpu,
            "gbuffer raster",
            (&module, scene.masked),
            &bgl,
            DEPTH_FORMAT,
            wgpu::CompareFunction::Less,
            Some(VIS_FORMAT),
        );
        let mut raster_res = vec![Res::Buf(&targets.camera)];
        raster_res.extend(scene.material_resources());
        let raster_bg = bind_group(gpu, "gbuffer raster", &bgl, &raster_res);

        let (resolve, rbgl) = compute_pipeline(
            gpu,
            "gbuffer resolve",
            RESOLVE_SOURCE,
            &[
                texture(
                    0,
                    wgpu::TextureSampleType::Uint,
                    wgpu::TextureViewDimension::D2,
                    S::COMPUTE,
                ),
                storage(1, true, S::COMPUTE),
                storage(2, true, S::COMPUTE),
                texture(
                    3,
                    wgpu::TextureSampleType::Float { filterable: true },
                    wgpu::TextureViewDimension::D2Array,
                    S::COMPUTE,
                ),
                sampler(4, wgpu::SamplerBindingType::Filtering, S::COMPUTE),
                storage(5, false, S::COMPUTE),
                uniform(6, false, S::COMPUTE),
            ],
        )?;
        let resolve_bg = bind_group(
            gpu,
            "gbuffer resolve",
            &rbgl,
            &[
                Res::View(&vis_view),
                Res::Buf(&scene.triangles),
                Res::Buf(&scene.materials),
                Res::View(&scene.texture_view),
                Res::Sampler(&scene.sampler),
                Res::Buf(&targets.gbuf),
                Res::Buf(&targets.camera),
            ],
        );
        Ok(Self {
            raster,
            raster_bg,
            resolve,
            resolve_bg,
            vis_view,
            depth_view,
            size: (w, h),
        })
    }

    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, scene: &GpuScene, timer: &mut Timer) {
        {
            let mut pass = crate::gpu::color_depth_pass(
                encoder,
                "gbuffer raster",
                (&self.vis_view, wgpu::Color::TRANSPARENT),
                (&self.depth_view, 1.0, wgpu::StoreOp::Discard),
                timer.render("gbuffer"),
            );
            pass.set_pipeline(&self.raster);
            pass.set_bind_group(0, &self.raster_bg, &[]);
            pass.set_vertex_buffer(0, scene.vertices.slice(..));
            pass.draw(0..scene.triangle_count * 3, 0..1);
        }
        let resolve = (&self.resolve, &self.resolve_bg);
        crate::gpu::image_pass(encoder, timer, "resolve", resolve, &[], self.size);
    }
}
