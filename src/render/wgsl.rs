//! The size of every Rust struct mirrored in WGSL, which
//! `tests/shaders.rs` checks against naga's layout of the WGSL (the
//! shaders themselves are listed by [`super::shaders`]).

use super::{chunks, compensate, ism, present, shadow, targets};
use crate::gpu::{camera, scene};

/// Every Rust struct mirrored in WGSL: (shader, WGSL struct, Rust size in
/// bytes). `tests/shaders.rs` checks each against naga's layout of the WGSL.
pub const LAYOUTS: &[(&str, &str, usize)] = &[
    ("direct", "Camera", camera::CAMERA_SIZE),
    ("direct", "Shading", targets::SHADING_SIZE),
    ("direct", "Light", targets::LIGHT_SIZE),
    ("direct", "GPixel", targets::GPIXEL_SIZE as usize),
    ("direct", "View", shadow::VIEW_SIZE),
    ("indirect", "Vpl", chunks::VPL_SIZE),
    (
        "indirect",
        "Chunk",
        chunks::chunk_size(chunks::DEFAULT_CHUNK),
    ),
    ("edges", "BvhNode", scene::BVH_NODE_SIZE),
    ("ism", "Ism", ism::UNIFORM_SIZE),
    ("ism", "IsmVpl", ism::VPL_SIZE),
    ("compensate", "Compensation", compensate::UNIFORM_SIZE),
    ("compensate", "Light", targets::LIGHT_SIZE),
    ("resolve", "Material", scene::MATERIAL_SIZE),
    ("present", "Present", present::PARAMS_SIZE),
];
