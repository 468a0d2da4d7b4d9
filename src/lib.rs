//! bounce: real-time instant radiosity (virtual point lights) on wgpu.
//!
//! The modules follow the data flow of a frame:
//! `scene` (glTF, animation) → `trace` (BVH, rays) → `reference` (the CPU path
//! tracer every accuracy claim is measured against) → `metrics` (image error).
//! `frame` holds the linear HDR image type and its EXR/PNG files; `sampling`
//! the small Monte Carlo helpers shared by the tracer and the photon shooter.

pub mod app;
pub mod cli;
pub mod frame;
pub mod gpu;
pub mod metrics;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod trace;
pub mod vpl;
