//! bounce: real-time instant radiosity (virtual point lights) on wgpu.
//!
//! The modules follow the data flow of a frame, lowest floor first:
//! - `sampling`: seeded random streams and Monte Carlo helpers;
//! - `trace`: triangles, the BVH and rays;
//! - `scene`: glTF loading, the scene model, animation and emitters;
//! - `frame`: the linear HDR image and its EXR/PNG files;
//! - `reference`: the CPU path tracer every accuracy claim is measured against;
//! - `vpl`: photons, importance and the VPL samplers (the CPU half of a frame);
//! - `gpu`: the device, shared GPU helpers and timestamp timers;
//! - `render`: settings, the per-frame upload and one file per GPU pass;
//! - `radiosity`: classical radiosity over patches (form factors so far);
//! - `metrics`: image error and flicker;
//! - `app`: the real-time window; `cli`: the command line.

pub mod app;
pub mod cli;
pub mod frame;
pub mod gpu;
pub mod metrics;
pub mod radiosity;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod trace;
pub mod vpl;
