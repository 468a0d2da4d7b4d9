//! Direct pass: emission seen by the camera plus punctual lights, each
//! through its own shadow views.

use super::shadow::{Lookup, lookup_layout, lookup_resources};
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{CachedBindGroup, Gpu, GpuError, Res, bind_group, compute_pipeline, image_pass};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/punctual.wgsl"),
    include_str!("../../shaders/direct.wgsl")
);

pub struct DirectPass {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: CachedBindGroup,
}

impl DirectPass {
    pub fn new(gpu: &Gpu) -> Result<Self, GpuError> {
        let (pipeline, bgl) = compute_pipeline(
            gpu,
            "direct",
            SOURCE,
            &[
                lookup_layout(),
                vec![storage(5, true, S::COMPUTE), storage(6, false, S::COMPUTE)],
            ]
            .concat(),
        )?;
        Ok(Self {
            pipeline,
            bgl,
            bind_group: CachedBindGroup::default(),
        })
    }

    pub fn encode(&mut self, l: &Lookup, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        let (gpu, t, shadow) = (l.gpu, l.targets, l.shadow);
        let key = shadow.generation ^ (t.generation << 32);
        let bgl = &self.bgl;
        let bg = self.bind_group.get(key, || {
            let mut res = lookup_resources(t, shadow);
            res.extend([Res::Buf(&t.lights), Res::Buf(&t.direct)]);
            bind_group(gpu, "direct", bgl, &res)
        });
        image_pass(encoder, timer, "direct", (&self.pipeline, bg), &[], t.size);
    }
}
