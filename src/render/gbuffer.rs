//! G-buffer pass: rasterise a visibility buffer (triangle id + barycentrics),
//! then resolve it into position, shading normal, albedo and emission.
//! Resolving from barycentrics keeps positions as exact as the CPU tracer's,
//! also far from the origin.

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::layout::*;
use crate::gpu::scene::raster_layout;
use crate::gpu::{
    BindGroupCache, Gpu, GpuError, Kernel, MAIN, Res, image_pass, position_pipeline, texture_2d,
};
use wgpu::ShaderStages as S;

pub const RASTER_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/gbuffer.wgsl"),
    include_str!("../../shaders/scene_bindings.wgsl"),
    include_str!("../../shaders/material.wgsl")
);
pub const RESOLVE_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/resolve.wgsl"),
    include_str!("../../shaders/scene_bindings.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

const VIS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The visibility and depth targets, made for one image size.
struct Raster {
    size: (u32, u32),
    vis_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

impl Raster {
    fn new(gpu: &Gpu, size: (u32, u32)) -> Self {
        let tex = |label, format, usage| texture_2d(&gpu.device, label, size, format, usage);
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
        Self {
            size,
            vis_view: vis.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
        }
    }
}

pub struct GBufferPass {
    raster: (wgpu::RenderPipeline, wgpu::BindGroupLayout),
    raster_bg: BindGroupCache,
    resolve: Kernel,
    targets: Option<Raster>,
}

impl Pass for GBufferPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        let module = gpu.shader("gbuffer raster", RASTER_SOURCE)?;
        let bgl = raster_layout(gpu, "gbuffer raster", uniform(0, false, S::VERTEX), true);
        let raster = position_pipeline(
            gpu,
            "gbuffer raster",
            (&module, c.scene.masked),
            &bgl,
            DEPTH_FORMAT,
            wgpu::CompareFunction::Less,
            Some(VIS_FORMAT),
        );
        let resolve = Kernel::new(
            gpu,
            "gbuffer resolve",
            (RESOLVE_SOURCE, MAIN),
            (
                &[],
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
            ),
            &[],
        )?;
        Ok(Self {
            raster: (raster, bgl),
            raster_bg: BindGroupCache::default(),
            resolve,
            targets: None,
        })
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if !f.plan.gbuffer {
            return;
        }
        let (gpu, t, scene) = (f.gpu, f.targets, f.scene);
        if self.targets.as_ref().is_none_or(|r| r.size != t.size) {
            self.targets = Some(Raster::new(gpu, t.size));
        }
        let r = self.targets.as_ref().expect("made above");
        let mut raster_res = vec![Res::Buf(&t.camera)];
        raster_res.extend(scene.material_resources());
        let raster_bg = self
            .raster_bg
            .get(gpu, "gbuffer raster", &self.raster.1, &raster_res);
        {
            let mut pass = crate::gpu::color_depth_pass(
                encoder,
                "gbuffer raster",
                (&r.vis_view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)),
                (
                    &r.depth_view,
                    wgpu::LoadOp::Clear(1.0),
                    wgpu::StoreOp::Discard,
                ),
                f.timer.render("gbuffer"),
            );
            pass.set_pipeline(&self.raster.0);
            pass.set_bind_group(0, raster_bg, &[]);
            pass.set_vertex_buffer(0, scene.vertices.slice(..));
            pass.draw(0..scene.triangle_count * 3, 0..1);
        }
        let resolve_res = [
            Res::View(&r.vis_view),
            Res::Buf(&scene.triangles),
            Res::Buf(&scene.materials),
            Res::View(&scene.texture_view),
            Res::Sampler(&scene.sampler),
            Res::Buf(&t.gbuf),
            Res::Buf(&t.camera),
        ];
        let (pipeline, bg) = self.resolve.bind(gpu, &resolve_res);
        image_pass(encoder, f.timer, "resolve", (pipeline, &[bg]), &[], t.size);
    }
}
