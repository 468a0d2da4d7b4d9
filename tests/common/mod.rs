//! Helpers shared by the integration tests.
#![allow(dead_code)]

use bounce::scene::{Scene, World, load_bytes};
use bounce::trace::Bvh;
use std::path::{Path, PathBuf};

/// The Khronos sample files beside the checkout (`../shared/gltf-samples`).
pub fn samples_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/gltf-samples");
    assert!(
        dir.is_dir(),
        "the glTF samples are missing: expected them in {}",
        dir.display()
    );
    dir
}

/// The GPU adapter the GPU tests run on (lavapipe on a CI machine).
pub fn gpu() -> bounce::gpu::Gpu {
    bounce::gpu::Gpu::new().unwrap_or_else(|e| {
        panic!("these tests need a GPU adapter (apt-get install mesa-vulkan-drivers): {e}")
    })
}

/// The reference image of `scene` at t = 0 from its first camera,
/// `size`² at `spp`, box-filtered, seeded.
pub fn reference_square(scene: &Scene, size: u32, spp: u32, seed: u64) -> bounce::frame::Frame {
    let (w, bvh) = world_and_bvh(scene, 0.0);
    let s = bounce::reference::Settings {
        width: size,
        height: size,
        spp,
        seed,
        ..Default::default()
    };
    bounce::reference::render(&w, &bvh, &s, &|| {}).unwrap()
}

/// Loads glTF text made in a test.
pub fn scene_from(text: &str) -> Scene {
    load_bytes(
        text.as_bytes(),
        Path::new("<test>"),
        Path::new("."),
        "test".into(),
    )
    .expect("test scene loads")
}

pub fn world_and_bvh(scene: &Scene, t: f32) -> (World, Bvh) {
    let w = scene.world(t);
    let b = Bvh::for_world(&w);
    (w, b)
}

/// A fresh, empty temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bounce-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
