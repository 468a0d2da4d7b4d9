//! Every WGSL module the passes compile ([`shaders`]) and the size of every
//! Rust struct mirrored in WGSL ([`LAYOUTS`]), which `tests/shaders.rs`
//! validates with naga and checks against naga's layout of the WGSL.

use super::{
    census, chunks, compensate, direct, edges, emitter_rays, filter, gbuffer, indirect, ism,
    present, shadow, targets,
};
use crate::gpu::{camera, scene};

/// Every WGSL module as the passes compile it, for validation by naga
/// (`tests/shaders.rs`): one line per pass, beside `Renderer::encode`'s encoder list.
pub fn shaders() -> Vec<(&'static str, String)> {
    vec![
        ("gbuffer", gbuffer::RASTER_SOURCE.to_string()),
        ("resolve", gbuffer::RESOLVE_SOURCE.to_string()),
        ("emission", gbuffer::EMISSION_SOURCE.to_string()),
        ("shadow", shadow::SOURCE.to_string()),
        ("ism", ism::SOURCE.to_string()),
        ("direct", direct::SOURCE.to_string()),
        (
            "indirect",
            indirect::source(chunks::DEFAULT_CHUNK, false).expect("the indirect shader composes"),
        ),
        (
            "indirect (ray queries)",
            indirect::source(chunks::DEFAULT_CHUNK, true).expect("the indirect shader composes"),
        ),
        ("split", indirect::SPLIT_SOURCE.to_string()),
        ("edges", edges::SOURCE.to_string()),
        ("emitter rays", emitter_rays::SOURCE.to_string()),
        ("census", census::SOURCE.to_string()),
        ("compensate", compensate::SOURCE.to_string()),
        (
            "compensate gather",
            compensate::secondary_source(false).expect("the secondary gather composes"),
        ),
        (
            "compensate gather (ray queries)",
            compensate::secondary_source(true).expect("the secondary gather composes"),
        ),
        ("filter", filter::SOURCE.to_string()),
        ("present", present::SOURCE.to_string()),
    ]
}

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
