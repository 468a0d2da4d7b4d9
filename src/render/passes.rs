//! The passes a frame encodes, made together (`Renderer::new`).

use super::pass::{Pass, PassConfig};
use super::shadow::ShadowPass;
use super::{compensate, direct, edges, emitter_rays, filter, gbuffer, indirect, ism};
use crate::gpu::{Gpu, GpuError};

/// The passes a frame encodes, in order (`Renderer::encode`).
pub(super) struct Passes {
    pub gbuffer: gbuffer::GBufferPass,
    pub shadow: ShadowPass,
    pub ism: ism::IsmPass,
    pub direct: direct::DirectPass,
    pub indirect: indirect::IndirectPass,
    pub edges: edges::EdgesPass,
    pub emitter_rays: emitter_rays::EmitterRaysPass,
    pub compensate: compensate::CompensatePass,
    pub filter: filter::FilterPass,
}

impl Passes {
    pub fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        Ok(Self {
            gbuffer: Pass::new(gpu, c)?,
            shadow: Pass::new(gpu, c)?,
            ism: Pass::new(gpu, c)?,
            direct: Pass::new(gpu, c)?,
            indirect: Pass::new(gpu, c)?,
            edges: Pass::new(gpu, c)?,
            emitter_rays: Pass::new(gpu, c)?,
            compensate: Pass::new(gpu, c)?,
            filter: Pass::new(gpu, c)?,
        })
    }
}
