//! Helpers shared by the integration tests.
#![allow(dead_code)]

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::{Camera, Scene, World, load_bytes};
use bounce::trace::Bvh;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The device lock of a test binary: each GPU test holds it, so that two
/// tests never share lavapipe's cores (their timings and memory stay
/// those of one test).
static DEVICE: Mutex<()> = Mutex::new(());

/// Takes the device lock (a test that panicked while holding it does not
/// poison it for the rest).
pub fn device() -> MutexGuard<'static, ()> {
    DEVICE.lock().unwrap_or_else(|e| e.into_inner())
}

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

/// A renderer for `scene`, made with `world`'s geometry.
pub fn renderer(scene: &Scene, world: &World, s: Settings) -> Renderer {
    Renderer::new(gpu(), scene, world, s).expect("renderer")
}

/// The last of `n` frames of `r` seen from `cam` (the running mean when
/// accumulating).
pub fn last_frame(r: &mut Renderer, world: &World, cam: &Camera, n: u32) -> Frame {
    let mut img = None;
    for _ in 0..n {
        img = Some(r.render(world, cam).unwrap().image);
    }
    img.expect("at least one frame")
}

/// The first frame of a new renderer for `scene`, seen from `cam`.
pub fn one_frame(scene: &Scene, world: &World, cam: &Camera, s: Settings) -> Frame {
    last_frame(&mut renderer(scene, world, s), world, cam, 1)
}

/// The reference image of `scene` at t = 0 from its first camera,
/// `w`×`h` at `spp`, box-filtered, seeded.
pub fn reference_image(scene: &Scene, size: (u32, u32), spp: u32, seed: u64) -> Frame {
    reference_from(scene, None, size, spp, seed)
}

/// The reference image of `scene` at t = 0 from camera `camera`, `w`×`h`
/// at `spp`, box-filtered, seeded.
pub fn reference_view(
    scene: &Scene,
    camera: usize,
    size: (u32, u32),
    spp: u32,
    seed: u64,
) -> Frame {
    reference_from(scene, Some(camera), size, spp, seed)
}

fn reference_from(
    scene: &Scene,
    camera: Option<usize>,
    (width, height): (u32, u32),
    spp: u32,
    seed: u64,
) -> Frame {
    let (w, bvh) = world_and_bvh(scene, 0.0);
    let s = bounce::reference::Settings {
        width,
        height,
        spp,
        seed,
        camera,
        ..Default::default()
    };
    bounce::reference::render(&w, &bvh, &s, &|| {}).unwrap()
}

/// The path tracer at pixel centres from the first camera, `size`², at
/// `spp`, seeded: what point-sampled images (the radiosity display) are
/// compared against.
pub fn reference_centres(world: &World, bvh: &Bvh, size: u32, spp: u32, seed: u64) -> Frame {
    let s = bounce::reference::Settings {
        width: size,
        height: size,
        spp,
        seed,
        box_filter: false,
        ..Default::default()
    };
    bounce::reference::render(world, bvh, &s, &|| {}).unwrap()
}

/// The largest channel of any pixel of `img`.
pub fn brightest(img: &Frame) -> f64 {
    img.pixels
        .iter()
        .map(|p| p.max_element())
        .fold(0.0f32, f32::max) as f64
}

/// [`reference_image`], `size`².
pub fn reference_square(scene: &Scene, size: u32, spp: u32, seed: u64) -> Frame {
    reference_image(scene, (size, size), spp, seed)
}

/// A built-in scene, its world at t = 0 and its first camera.
pub fn at_rest(name: &str) -> (Scene, World, Camera) {
    let scene = bounce::scene::open(name).unwrap();
    let world = scene.world(0.0);
    let cam = world.camera(None);
    (scene, world, cam)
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
    let b = w.bvh();
    (w, b)
}

/// A fresh, empty temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bounce-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Ratio of sums Σb/Σa over seeds and its 5–95 % bootstrap interval
/// (resampling seeds; fixed generator, so the interval is reproducible).
pub fn ratio_interval(pairs: &[(f64, f64)]) -> (f64, f64, f64) {
    let ratio = |ix: &mut dyn Iterator<Item = usize>| {
        let (mut a, mut b) = (0.0, 0.0);
        for i in ix {
            a += pairs[i].0;
            b += pairs[i].1;
        }
        b / a
    };
    let r = ratio(&mut (0..pairs.len()));
    let mut state = 0x853c_49e6_748f_ea9bu64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as usize % pairs.len()
    };
    let mut rs: Vec<f64> = (0..2000)
        .map(|_| ratio(&mut (0..pairs.len()).map(|_| next())))
        .collect();
    rs.sort_by(f64::total_cmp);
    (r, rs[rs.len() / 20], rs[rs.len() * 19 / 20])
}

/// Mean per-frame relMSE of `frames` against `refs`.
pub fn mean_relmse(frames: &[Frame], refs: &[Frame]) -> f64 {
    frames
        .iter()
        .zip(refs)
        .map(|(f, r)| bounce::metrics::relmse(f, r).unwrap())
        .sum::<f64>()
        / frames.len() as f64
}
