//! The lookup set: what every shading pass (direct, indirect, edges, the
//! compensation's steps and gathers) reads besides its own buffers, bound
//! once a frame as their group 0. Declared once in WGSL
//! (`shaders/bindings.wgsl`) and once here ([`entries`], [`LookupSet::bind`]):
//! the shading uniform, the shadow views, the depth and id atlases with
//! their samplers, the surface planes, the imperfect maps, the punctual
//! lights, the BVH, the scene's triangles, materials and textures, and the
//! emitter table.

use super::ism::IsmPass;
use super::shadow::ShadowPass;
use super::targets::Targets;
use crate::gpu::layout::*;
use crate::gpu::scene::{GpuBvh, GpuScene, material_layout};
use crate::gpu::{BindGroupCache, Gpu, Res};
use wgpu::ShaderStages as S;

/// WGSL composed in front of every shading pass: the shared types and the
/// lookup set's bindings.
pub const PRELUDE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl")
);

/// The layout of `shaders/bindings.wgsl`, binding for binding.
fn entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    let c = S::COMPUTE;
    let mut e = vec![
        uniform(0, false, c),
        storage(1, true, c),
        texture(
            2,
            wgpu::TextureSampleType::Depth,
            wgpu::TextureViewDimension::D2,
            c,
        ),
        sampler(3, wgpu::SamplerBindingType::Comparison, c),
        texture(
            4,
            wgpu::TextureSampleType::Uint,
            wgpu::TextureViewDimension::D2,
            c,
        ),
        sampler(5, wgpu::SamplerBindingType::NonFiltering, c),
        storage(6, true, c),
        storage(7, true, c),
        storage(8, true, c),
        storage(9, true, c),
        storage(10, true, c),
    ];
    e.extend(material_layout(11, c, c));
    e.push(storage(15, true, c));
    e
}

/// The lookup set's layout and this frame's bind group.
pub struct LookupSet {
    layout: wgpu::BindGroupLayout,
    group: BindGroupCache,
}

impl LookupSet {
    pub fn new(gpu: &Gpu) -> Self {
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("lookup set"),
                entries: &entries(),
            });
        Self {
            layout,
            group: BindGroupCache::default(),
        }
    }

    /// Group 0 of every shading pipeline.
    pub fn layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }

    /// This frame's group, in the order of `shaders/bindings.wgsl`. Made
    /// anew whenever any of these resources was replaced (a new atlas, new
    /// maps, new targets, a new BVH), since the cache is keyed by them.
    pub fn bind(
        &mut self,
        gpu: &Gpu,
        (t, shadow, ism): (&Targets, &ShadowPass, &IsmPass),
        (scene, bvh, emitters): (&GpuScene, &GpuBvh, &wgpu::Buffer),
    ) -> &wgpu::BindGroup {
        let mut res = vec![
            Res::Buf(&t.shading),
            Res::Buf(&shadow.views),
            Res::View(&shadow.atlas_view),
            Res::Sampler(&shadow.sampler),
            Res::View(&shadow.ids_view),
            Res::Sampler(&shadow.gather),
            Res::Buf(&scene.planes),
            Res::Buf(&ism.maps),
            Res::Buf(&t.lights),
            Res::Buf(&bvh.nodes),
            Res::Buf(&bvh.tris),
        ];
        res.extend(scene.material_resources());
        res.push(Res::Buf(emitters));
        self.group.get(gpu, "lookup set", &self.layout, &res)
    }
}
