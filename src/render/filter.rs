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

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/filter.wgsl")
);

pub struct FilterPass {
    /// Irradiance → filtered (K > 1).
    horizontal: Kernel,
    /// Vertical and compose; its bind groups: 0 filtered → frame (K > 1),
    /// 1 irradiance → frame (K = 1, compose only).
    compose: Kernel,
}

impl Pass for FilterPass {
    fn new(gpu: &Gpu, _: &PassConfig) -> Result<Self, GpuError> {
        use Slot::*;
        let own = slots(&[Uniform, Read, Read, Write, Read, Write]);
        let kernel = |label, compose: bool| {
            let flag = if compose { 1.0 } else { 0.0 };
            let constants = [("COMPOSE", flag), ("VERTICAL", flag)];
            Kernel::new(gpu, label, (SOURCE, MAIN), (&[], &own), &constants)
        };
        Ok(Self {
            horizontal: kernel("filter", false)?,
            compose: kernel("compose", true)?,
        })
    }

    /// Encodes the filter (K > 1) and the composition, one compute pass.
    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        let (gpu, t) = (f.gpu, f.targets);
        let res = |src, dst| {
            [
                Res::Buf(&t.shading),
                Res::Buf(&t.gbuf),
                Res::Buf(src),
                Res::Buf(dst),
                Res::Buf(&t.direct),
                Res::Buf(&t.accum),
            ]
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("filter"),
            timestamp_writes: f.timer.compute("filter"),
        });
        let groups = (
            t.size.0.div_ceil(crate::gpu::IMAGE_WORKGROUP),
            t.size.1.div_ceil(crate::gpu::IMAGE_WORKGROUP),
        );
        // K > 1: horizontal (irradiance → filtered), then vertical and
        // compose (filtered → frame); K = 1: compose only.
        let steps: [(&wgpu::ComputePipeline, &wgpu::BindGroup); 2];
        let steps: &[_] = if f.plan.interleave > 1 {
            let h = self.horizontal.bind(gpu, &res(&t.irradiance, &t.filtered));
            let v = self.compose.bind_nth(gpu, 0, &res(&t.filtered, &t.frame));
            steps = [h, v];
            &steps
        } else {
            &[self.compose.bind_nth(gpu, 1, &res(&t.irradiance, &t.frame))][..]
        };
        for (pipeline, bg) in steps {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, *bg, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
    }
}
