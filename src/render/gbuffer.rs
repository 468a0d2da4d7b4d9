//! G-buffer pass: rasterise a visibility buffer (triangle id + barycentrics),
//! then resolve it into position, shading normal, albedo and emission.
//! Resolving from barycentrics keeps positions as exact as the CPU tracer's,
//! also far from the origin.
//!
//! Accumulating in a scene with emitters, a second visibility buffer at
//! twice the width and height box-filters the emission the camera sees
//! (`shaders/emission.wgsl`): the light's edge is the largest share of a
//! first frame's error against the box-filtered truth, and one centre
//! sample gets it all or nothing. Its camera is shifted by half the
//! frame's jitter, so each of a pixel's four samples sweeps its own
//! quarter as the jitter sweeps the pixel: the running mean converges to
//! the box filter, as the centre sample's does.

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::camera::{CAMERA_SIZE, camera_uniform};
use crate::gpu::layout::*;
use crate::gpu::scene::raster_layout;
use crate::gpu::{
    BindGroupCache, Gpu, GpuError, Kernel, MAIN, Res, image_pass, position_pipeline, texture_2d,
};
use crate::scene::{Camera, World};
use glam::Vec2;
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
pub const EMISSION_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/emission.wgsl"),
    include_str!("../../shaders/scene_bindings.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

/// Samples per pixel side of the box-filtered emission. Must match `FINE`
/// in shaders/emission.wgsl.
const FINE: u32 = 2;

const VIS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The visibility and depth targets, made for one image size.
struct Raster {
    size: (u32, u32),
    vis_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

impl Raster {
    /// The targets in `slot`, made anew unless they have `size` already.
    fn sized<'a>(slot: &'a mut Option<Self>, gpu: &Gpu, size: (u32, u32)) -> &'a Self {
        if slot.as_ref().is_none_or(|r| r.size != size) {
            *slot = Some(Self::new(gpu, size));
        }
        slot.as_ref().expect("made above")
    }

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
    /// The 2×2 visibility buffer of the box-filtered emission, its camera
    /// and the kernel that averages it.
    fine: Option<Raster>,
    fine_bg: BindGroupCache,
    fine_camera: wgpu::Buffer,
    emission: Kernel,
}

/// A kernel over the visibility buffer: `resolve.wgsl`'s bindings.
fn resolve_kernel(
    gpu: &Gpu,
    label: &'static str,
    source: &'static str,
) -> Result<Kernel, GpuError> {
    Kernel::new(
        gpu,
        label,
        (source, MAIN),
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
    )
}

impl GBufferPass {
    /// Whether this frame box-filters the emission (accumulating, and
    /// `world` has an emitter); if so, uploads the fine raster's camera:
    /// twice the size, so `jitter` (in pixels) shifts it by half a pixel's.
    pub fn upload_fine(
        &self,
        gpu: &Gpu,
        world: &World,
        camera: &Camera,
        (w, h): (u32, u32),
        jitter: Vec2,
    ) -> bool {
        if !world.materials.iter().any(|m| m.is_emissive()) {
            return false;
        }
        let cam = camera_uniform(camera, (FINE * w, FINE * h), jitter, world.sky);
        gpu.queue
            .write_buffer(&self.fine_camera, 0, bytemuck::bytes_of(&cam));
        true
    }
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
        let resolve = resolve_kernel(gpu, "gbuffer resolve", RESOLVE_SOURCE)?;
        let emission = resolve_kernel(gpu, "gbuffer emission", EMISSION_SOURCE)?;
        Ok(Self {
            raster: (raster, bgl),
            raster_bg: BindGroupCache::default(),
            resolve,
            targets: None,
            fine: None,
            fine_bg: BindGroupCache::default(),
            fine_camera: gpu.buffer(
                "fine camera",
                CAMERA_SIZE as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            emission,
        })
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if !f.plan.gbuffer {
            return;
        }
        let (gpu, t, scene) = (f.gpu, f.targets, f.scene);
        let r = Raster::sized(&mut self.targets, gpu, t.size);
        let raster = (&self.raster.0, &self.raster.1);
        draw(
            encoder,
            f,
            raster,
            (&mut self.raster_bg, &t.camera),
            r,
            "gbuffer",
        );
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
        if !f.plan.fine_emission {
            return;
        }
        let fine = Raster::sized(&mut self.fine, gpu, (FINE * t.size.0, FINE * t.size.1));
        let camera = (&mut self.fine_bg, &self.fine_camera);
        draw(encoder, f, raster, camera, fine, "gbuffer fine");
        let mut emission_res = resolve_res;
        emission_res[0] = Res::View(&fine.vis_view);
        let (pipeline, bg) = self.emission.bind(gpu, &emission_res);
        image_pass(encoder, f.timer, "emission", (pipeline, &[bg]), &[], t.size);
    }
}

/// Rasterises the scene's visibility buffer into `r`, seen by the camera
/// uniform `camera` (its bind group kept in `cache`).
fn draw(
    encoder: &mut wgpu::CommandEncoder,
    f: &Frame,
    (pipeline, bgl): (&wgpu::RenderPipeline, &wgpu::BindGroupLayout),
    (cache, camera): (&mut BindGroupCache, &wgpu::Buffer),
    r: &Raster,
    label: &'static str,
) {
    let mut res = vec![Res::Buf(camera)];
    res.extend(f.scene.material_resources());
    let bg = cache.get(f.gpu, label, bgl, &res);
    let mut pass = crate::gpu::color_depth_pass(
        encoder,
        label,
        (&r.vis_view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)),
        (
            &r.depth_view,
            wgpu::LoadOp::Clear(1.0),
            wgpu::StoreOp::Discard,
        ),
        f.timer.render(label),
    );
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bg, &[]);
    pass.set_vertex_buffer(0, f.scene.vertices.slice(..));
    pass.draw(0..f.scene.triangle_count * 3, 0..1);
}
