//! The one shape of a GPU pass.
//!
//! Every pass is made by [`Pass::new`] from the device and a
//! [`PassConfig`] (the settings, the scene, the lookup set's layout), and
//! records its work by [`Pass::encode`] from a [`Frame`], the frame's
//! context: the settings, the targets, the lookup set's bind group, the VPL
//! chunks, the scene, the [`FramePlan`] and the timer. A pass that must be told more
//! each frame than the plan says (where the shadow views landed, which VPLs
//! get imperfect maps) has an `upload` method that only writes its own
//! buffers; the renderer's upload phase calls it before encoding.
//!
//! Bind groups are cached by the identity of what they bind
//! ([`crate::gpu::BindGroupCache`]), so a pass never says when a resource
//! was replaced, and cannot forget to.
//!
//! ## Adding a pass
//! 1. `src/render/NAME.rs`: a struct with `impl Pass`, its compute work a
//!    `crate::gpu::Kernel::new(gpu, "NAME", (SOURCE, MAIN), (&[c.lookup], &own), …)`
//!    if it reads the lookup set (its own bindings, `slots(&[…])`, are then
//!    group 1; `(&[], &own)` otherwise);
//! 2. `shaders/NAME.wgsl`: its entry point and its `@group(1)` bindings,
//!    composed after [`super::lookup::PRELUDE`] if it reads the lookup set;
//! 3. `src/render/mod.rs`: `pub mod NAME;` and its line in
//!    `Renderer::encode`; `passes.rs`: its field in `Passes` and its `new`;
//!    its shader in `wgsl.rs`'s `shaders()` (which naga validates in `tests/shaders.rs`).
//!    A struct it mirrors in WGSL is a `gpu_struct!` in its file and a row
//!    of `wgsl.rs`'s `LAYOUTS`.
//!
//! An option adds a field to `Settings` (with its flag in `cli/args.rs` and
//! its control in `app/panel.rs`, as every option does); if the pass must
//! be remade when it changes, `Settings::changes` names it.

use super::chunks::VplChunks;
use super::plan::FramePlan;
use super::settings::Settings;
use super::targets::Targets;
use crate::gpu::scene::GpuScene;
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError};

/// What a pass is made from.
pub struct PassConfig<'a> {
    pub settings: &'a Settings,
    pub scene: &'a GpuScene,
    /// Group 0 of the shading passes (`lookup.rs`).
    pub lookup: &'a wgpu::BindGroupLayout,
    /// VPLs per chunk on this adapter (`chunks.rs`).
    pub chunk: usize,
}

/// The frame's context, the same for every pass.
pub struct Frame<'a> {
    pub gpu: &'a Gpu,
    pub settings: &'a Settings,
    pub targets: &'a Targets,
    pub scene: &'a GpuScene,
    /// This frame's lookup set (group 0 of the shading passes).
    pub lookup: &'a wgpu::BindGroup,
    pub vpls: &'a VplChunks,
    pub plan: &'a FramePlan,
    pub timer: &'a Timer,
}

/// A GPU pass.
pub trait Pass: Sized {
    fn new(gpu: &Gpu, config: &PassConfig) -> Result<Self, GpuError>;

    /// Records this frame's work (nothing where the settings or the plan
    /// say the pass does not run).
    fn encode(&mut self, frame: &Frame, encoder: &mut wgpu::CommandEncoder);
}
