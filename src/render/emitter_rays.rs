//! Rays to the emitters (`--emitters rays`): each pixel's estimate of the
//! emitters' direct light, by [`EMITTER_SAMPLES`](super::settings::EMITTER_SAMPLES)
//! shadow rays (one while accumulating,
//! [`EMITTER_SAMPLES_ACCUMULATING`](super::settings::EMITTER_SAMPLES_ACCUMULATING))
//! to points on them (chosen by power and by their light at the pixel),
//! added to the VPL sum
//! before the interleaving filter (`shaders/emitter_rays.wgsl`). The
//! bounce-0 VPLs it replaces are left out of the photons.

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/emitters.wgsl"),
    include_str!("../../shaders/emitter_rays.wgsl")
);

pub struct EmitterRaysPass(Kernel);

impl Pass for EmitterRaysPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        let own = slots(&[Slot::Read, Slot::Write]);
        Ok(Self(Kernel::new(
            gpu,
            "emitter rays",
            (SOURCE, MAIN),
            (&[c.lookup], &own),
            &[],
        )?))
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if f.plan.emitter_rays.is_none() {
            return;
        }
        let t = f.targets;
        let (pipeline, own) = self
            .0
            .bind(f.gpu, &[Res::Buf(&t.gbuf), Res::Buf(&t.irradiance)]);
        let groups = [f.lookup, own];
        image_pass(
            encoder,
            f.timer,
            "emitter rays",
            (pipeline, &groups),
            &[],
            t.size,
        );
    }
}
