//! Edges pass: exact shadow rays for the (pixel, VPL) pairs the indirect
//! pass found undecided, added to the pixel's VPL sum before the filter.
//!
//! The indirect pass sums every VPL through its shadow map and, where the
//! map cannot decide (`vpl_shadow` in `shaders/indirect.wgsl`: another
//! surface within the receiver's depth band), leaves the VPL out of its sum
//! and records it in the pixel's slots. This pass traces those rays through
//! the scene's BVH (`shaders/bvh.wgsl`) and adds the VPLs they reach.
//! Tracing in a pass of its own keeps the traversal out of the gather loop:
//! on lavapipe the loop ran 2× slower with the ray code merely present.
//! A pixel with more undecided VPLs than slots (a seam that every VPL of
//! the next room sees) is re-gathered here: every VPL's lookup again, and a
//! ray for each undecided one past the slots. With `--exact-edges off` the
//! pass is not run.

use super::indirect::IndirectPass;
use super::shadow::{Lookup, hemicube_layout, hemicube_resources};
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{CachedBindGroup, GpuError, Res, bind_group, compute_pipeline_with, image_pass};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/edges.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

/// Bytes the edge buffer may take: 64 MiB.
pub const EDGE_BUDGET: u64 = 64 << 20;

/// u32 per pixel in the edge buffer (the count, then the VPLs) for an image
/// of `pixels`: as many as [`EDGE_BUDGET`] allows, 8 to 64 (64 at 640×360,
/// 8 at 1920×1080). Undecided VPLs past a pixel's slots keep the map's
/// answer (`Shading.edge_slots` in `shaders/common.wgsl`).
pub fn slots(pixels: u64) -> u32 {
    (EDGE_BUDGET / (4 * pixels.max(1))).clamp(8, 64) as u32
}

pub struct EdgesPass {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: CachedBindGroup,
}

impl EdgesPass {
    /// `chunk` is the indirect pass's VPLs per chunk.
    pub fn new(gpu: &crate::gpu::Gpu, chunk: usize) -> Result<Self, GpuError> {
        let (pipeline, bgl) = compute_pipeline_with(
            gpu,
            "edges",
            SOURCE,
            &[
                uniform(0, false, S::COMPUTE),
                storage(1, true, S::COMPUTE),
                storage(2, true, S::COMPUTE),
                storage(3, true, S::COMPUTE),
                storage(4, false, S::COMPUTE),
                storage(5, true, S::COMPUTE),
                storage(6, true, S::COMPUTE),
                storage(7, true, S::COMPUTE),
                texture(
                    8,
                    wgpu::TextureSampleType::Depth,
                    wgpu::TextureViewDimension::D2,
                    S::COMPUTE,
                ),
            ]
            .into_iter()
            .chain(hemicube_layout(9))
            .chain([storage(12, true, S::COMPUTE)])
            .chain(super::scene::material_layout(13, S::COMPUTE, S::COMPUTE))
            .collect::<Vec<_>>(),
            &[("CHUNK", chunk as f64)],
        )?;
        Ok(Self {
            pipeline,
            bgl,
            bind_group: CachedBindGroup::default(),
        })
    }

    pub fn encode(
        &mut self,
        l: &Lookup,
        indirect: &IndirectPass,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
    ) {
        let (gpu, t, shadow) = (l.gpu, l.targets, l.shadow);
        let key = t.generation ^ (indirect.generation() << 24) ^ (l.generation() << 48);
        let bgl = &self.bgl;
        let bg = self.bind_group.get(key, || {
            let mut res = vec![
                Res::Buf(&t.shading),
                Res::Buf(&t.gbuf),
                Res::Buf(indirect.chunks()),
                Res::Buf(&t.edges),
                Res::Buf(&t.irradiance),
                Res::Buf(indirect.subsets()),
                Res::Buf(&l.bvh.nodes),
                Res::Buf(&l.bvh.tris),
                Res::View(&shadow.atlas_view),
            ];
            res.extend(hemicube_resources(l));
            res.push(Res::Buf(&l.ism.maps));
            res.extend(l.scene.material_resources());
            bind_group(gpu, "edges", bgl, &res)
        });
        image_pass(encoder, timer, "edges", (&self.pipeline, bg), &[], t.size);
    }
}
