//! Direct pass: emission seen by the camera plus punctual lights, each
//! through its own shadow views.

use super::Targets;
use super::shadow::ShadowPass;
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError, Res, bind_group, compute_pipeline};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/direct.wgsl")
);

pub struct DirectPass {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: Option<(u64, wgpu::BindGroup)>,
}

impl DirectPass {
    pub fn new(gpu: &Gpu) -> Result<Self, GpuError> {
        let (pipeline, bgl) = compute_pipeline(
            gpu,
            "direct",
            SOURCE,
            &[
                uniform(0, false, S::COMPUTE),
                storage(1, true, S::COMPUTE),
                storage(2, true, S::COMPUTE),
                texture(
                    3,
                    wgpu::TextureSampleType::Depth,
                    wgpu::TextureViewDimension::D2,
                    S::COMPUTE,
                ),
                sampler(4, wgpu::SamplerBindingType::Comparison, S::COMPUTE),
                storage(5, true, S::COMPUTE),
                storage(6, false, S::COMPUTE),
            ],
        )?;
        Ok(Self {
            pipeline,
            bgl,
            bind_group: None,
        })
    }

    pub fn encode(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        t: &Targets,
        shadow: &ShadowPass,
        timer: &mut Timer,
    ) {
        let key = shadow.generation ^ (t.generation << 32);
        if self.bind_group.as_ref().is_none_or(|(k, _)| *k != key) {
            let bg = bind_group(
                gpu,
                "direct",
                &self.bgl,
                &[
                    Res::Buf(&t.shading),
                    Res::Buf(&t.gbuf),
                    Res::Buf(&shadow.views),
                    Res::View(&shadow.atlas_view),
                    Res::Sampler(&shadow.sampler),
                    Res::Buf(&t.lights),
                    Res::Buf(&t.direct),
                ],
            );
            self.bind_group = Some((key, bg));
        }
        let Some((_, bg)) = &self.bind_group else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("direct"),
            timestamp_writes: timer.compute("direct"),
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bg, &[]);
        pass.dispatch_workgroups(t.size.0.div_ceil(8), t.size.1.div_ceil(8), 1);
    }
}
