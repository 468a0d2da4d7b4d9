//! Filter pass: the reconstruction of interleaved sampling, and the
//! composition of the frame.
//!
//! With K×K interleaving (`Settings::interleave`) each pixel of a K×K tile
//! summed one of K² VPL subsets, weighted N/n_s (K² for equal subsets; `prepare::gpu_vpls`), so a
//! tile's mean is the full sum. This pass takes that mean where the
//! geometry allows: a separable K-wide box (horizontal, then vertical),
//! each neighbour weighted by how much it lies on the same surface (normal
//! and tangent-plane distance, `geometry_weight` in `shaders/filter.wgsl`).
//! Across an edge the weights vanish and the pixel keeps what its own side
//! of the tile holds, down to its own subset: light does not bleed.
//!
//! It filters the VPL sum before albedo, so textures stay sharp, and not the
//! direct pass (emission and punctual lights). Then it multiplies by
//! albedo / π, adds the direct light and blends the running mean. With
//! K = 1 it only composes.
//!
//! When accumulating, frame f weighs its neighbours K²/(K² + f): half
//! weight after K² frames (one full turn of the subsets, which turn every
//! frame: `Renderer::upload`), fading as K²/f after that, so the filtered
//! share of the running mean falls as K² ln F / F and accumulation
//! converges to the unfiltered, per-pixel unbiased mean. (Fading as
//! 1/(f + 1) converged too, with more noise: relMSE 0.024 against 0.019
//! after 64 frames in `interleaved_vpls_converge_to_the_reference`.)

use super::prepare::Targets;
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{CachedBindGroup, Gpu, GpuError, Res, bind_group, compute_pipeline_with};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/filter.wgsl")
);

pub struct FilterPass {
    horizontal: wgpu::ComputePipeline,
    compose: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    /// Horizontal: irradiance → filtered.
    interleaved: CachedBindGroup,
    /// Vertical and compose: filtered → frame.
    vertical: CachedBindGroup,
    /// K = 1, compose only: irradiance → frame.
    plain: CachedBindGroup,
}

fn layout() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![
        uniform(0, false, S::COMPUTE),
        storage(1, true, S::COMPUTE),
        storage(2, true, S::COMPUTE),
        storage(3, false, S::COMPUTE),
        storage(4, true, S::COMPUTE),
        storage(5, false, S::COMPUTE),
    ]
}

impl FilterPass {
    pub fn new(gpu: &Gpu) -> Result<Self, GpuError> {
        let pipeline = |compose: bool| {
            let flag = |b: bool| if b { 1.0 } else { 0.0 };
            compute_pipeline_with(
                gpu,
                if compose { "compose" } else { "filter" },
                SOURCE,
                &layout(),
                &[("COMPOSE", flag(compose)), ("VERTICAL", flag(compose))],
            )
        };
        let (horizontal, _) = pipeline(false)?;
        let (compose, bgl) = pipeline(true)?;
        Ok(Self {
            horizontal,
            compose,
            bgl,
            interleaved: CachedBindGroup::default(),
            vertical: CachedBindGroup::default(),
            plain: CachedBindGroup::default(),
        })
    }

    /// Encodes the filter (K > 1) and the composition, one compute pass.
    pub fn encode(
        &mut self,
        gpu: &Gpu,
        t: &Targets,
        interleave: u32,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut Timer,
    ) {
        let bgl = &self.bgl;
        let group = |src, dst| {
            bind_group(
                gpu,
                "filter",
                bgl,
                &[
                    Res::Buf(&t.shading),
                    Res::Buf(&t.gbuf),
                    Res::Buf(src),
                    Res::Buf(dst),
                    Res::Buf(&t.direct),
                    Res::Buf(&t.accum),
                ],
            )
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("filter"),
            timestamp_writes: timer.compute("filter"),
        });
        let groups = (
            t.size.0.div_ceil(crate::gpu::IMAGE_WORKGROUP),
            t.size.1.div_ceil(crate::gpu::IMAGE_WORKGROUP),
        );
        // K > 1: horizontal (irradiance → filtered), then vertical and
        // compose (filtered → frame); K = 1: compose only.
        let steps: [(&wgpu::ComputePipeline, &wgpu::BindGroup); 2];
        let steps: &[_] = if interleave > 1 {
            let h = self
                .interleaved
                .get(t.generation, || group(&t.irradiance, &t.filtered));
            let v = self
                .vertical
                .get(t.generation, || group(&t.filtered, &t.frame));
            steps = [(&self.horizontal, h), (&self.compose, v)];
            &steps
        } else {
            let c = self
                .plain
                .get(t.generation, || group(&t.irradiance, &t.frame));
            &[(&self.compose, c)][..]
        };
        for (pipeline, bg) in steps {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, *bg, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
    }
}
