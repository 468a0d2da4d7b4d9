//! Direct pass: emission seen by the camera plus punctual lights, each
//! through its own shadow views.

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/punctual.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/direct.wgsl")
);

pub struct DirectPass(Kernel);

impl Pass for DirectPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        let own = slots(&[Slot::Read, Slot::Write]);
        Ok(Self(Kernel::new(
            gpu,
            "direct",
            (SOURCE, MAIN),
            (&[c.lookup], &own),
            &[],
        )?))
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        let t = f.targets;
        let (pipeline, own) = self
            .0
            .bind(f.gpu, &[Res::Buf(&t.gbuf), Res::Buf(&t.direct)]);
        let groups = [f.lookup, own];
        image_pass(encoder, f.timer, "direct", (pipeline, &groups), &[], t.size);
    }
}
