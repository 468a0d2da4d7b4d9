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

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/vpl_slots.wgsl"),
    include_str!("../../shaders/segment.wgsl"),
    include_str!("../../shaders/edges.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

pub struct EdgesPass(Kernel);

impl Pass for EdgesPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        use Slot::*;
        let own = slots(&[Read, Read, Read, Write, Read]);
        let chunk = [("CHUNK", c.chunk as f64)];
        Ok(Self(Kernel::new(
            gpu,
            "edges",
            (SOURCE, MAIN),
            (&[c.lookup], &own),
            &chunk,
        )?))
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if !(f.settings.exact_edges && f.settings.shadows) {
            return;
        }
        let t = f.targets;
        let (pipeline, own) = self.0.bind(
            f.gpu,
            &[
                Res::Buf(&t.gbuf),
                Res::Buf(f.vpls.buffer()),
                Res::Buf(&t.edges),
                Res::Buf(&t.irradiance),
                Res::Buf(f.vpls.subsets()),
            ],
        );
        let groups = [f.lookup, own];
        image_pass(encoder, f.timer, "edges", (pipeline, &groups), &[], t.size);
    }
}
