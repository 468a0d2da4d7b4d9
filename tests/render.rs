//! The GPU renderer, headless, on whatever adapter wgpu picks (lavapipe in CI).
//! Tests run one at a time: the software device uses every core.

mod common;

use bounce::frame::Frame;
use bounce::metrics;
use bounce::render::Settings;
use bounce::render::settings::Visibility;
use bounce::scene::generate::Builder;
use bounce::scene::{Scene, World, open};
use common::*;
use glam::{Quat, Vec3};
use serde_json::json;
use std::path::{Path, PathBuf};

fn reference(scene: &Scene, size: u32, spp: u32) -> Frame {
    reference_square(scene, size, spp, 4242)
}

/// Settings for Keller accumulation at `w`×`h`: clamp off, `vpls` VPLs,
/// every pixel gathering every VPL (K = 1: these tests are about light
/// transport and visibility; `interleaved_vpls_converge_to_the_reference`
/// is about interleaving).
fn accumulating((w, h): (u32, u32), vpls: usize) -> Settings {
    Settings {
        width: w,
        height: h,
        vpls,
        clamp: 0.0,
        accumulate: true,
        interleave: 1,
        ..Settings::default()
    }
}

/// Accumulates `frames` frames (clamp off, K×K interleaving) and returns
/// the images after each frame count in `checkpoints`.
fn accumulate(
    scene: &Scene,
    size: u32,
    (vpls, interleave): (usize, u32),
    checkpoints: &[u32],
) -> Vec<Frame> {
    let world = scene.world(0.0);
    let s = Settings {
        // Keller accumulation with stratified inverse-CDF draws: the test is
        // about the renderer's physics, and the thresholds were measured with it.
        sampler: bounce::vpl::SamplerKind::Stratified,
        interleave,
        ..accumulating((size, size), vpls)
    };
    let mut r = renderer(scene, &world, s);
    let cam = world.camera(None);
    let mut out = Vec::new();
    for i in 1..=*checkpoints.last().unwrap() {
        let img = r.render(&world, &cam).unwrap().image;
        assert!(img.is_finite(), "NaN or Inf in frame {i}");
        if checkpoints.contains(&i) {
            out.push(img);
        }
    }
    out
}

/// The pixels of the default view at `size`² whose centre ray hits a
/// surface that emits nothing.
fn reflecting_pixels(scene: &Scene, size: u32) -> Vec<bool> {
    let (world, bvh) = world_and_bvh(scene, 0.0);
    let cam = world.camera(None);
    (0..size * size)
        .map(|i| {
            let d = cam
                .direction((i % size) as f32 + 0.5, (i / size) as f32 + 0.5, size, size)
                .normalize();
            bvh.intersect(&bounce::trace::Ray::new(cam.position, d), f32::INFINITY)
                .is_some_and(|h| world.material(h.tri as usize).emission == Vec3::ZERO)
        })
        .collect()
}

/// Mean over the pixels where the reference is in its darkest tenth (of the
/// pixels that see something): the shadowed floor behind and between the
/// blocks, and the contact lines where blocks meet the floor.
fn dark_region_ratio(img: &Frame, truth: &Frame) -> f64 {
    let lum = |p: Vec3| (p.x + p.y + p.z) as f64;
    let mut v: Vec<(f64, usize)> = truth
        .pixels
        .iter()
        .enumerate()
        .filter(|(_, p)| lum(**p) > 0.0)
        .map(|(i, p)| (lum(*p), i))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let dark = &v[..v.len() / 10];
    let s_img: f64 = dark.iter().map(|&(_, i)| lum(img.pixels[i])).sum();
    let s_ref: f64 = dark.iter().map(|&(l, _)| l).sum();
    s_img / s_ref
}

/// Keller's accumulation with clamping off converges to the reference path
/// tracer. Measured on lavapipe at 32×32, 256 VPLs per frame (see docs/renderer.md, Convergence):
/// SMAPE 0.086, 0.049, 0.030 and relMSE 0.036, 0.016, 0.008 after 4, 16 and
/// 64 frames, image mean within 1 % of the reference, dark-region mean within
/// 10 %. Unclamped VPLs have heavy-tailed noise (corner singularities), so
/// the thresholds leave a margin of about 2× over the measured values; they
/// stay far tighter than the errors a physics bug makes: a 5 % flux error
/// moves the mean ratio past 3 %, the missing third and later bounces cost
/// 11 %, and shadows that leak brighten the dark region several times.
#[test]
fn accumulated_vpls_converge_to_the_reference() {
    converges_to_the_reference(1, &[4, 16, 64]);
}

/// The same test with 4×4 interleaving: each pixel gathers one of 16
/// subsets per frame (16 of the 256 VPLs, weighted 16), the subsets turn
/// every frame, and the filter's weight fades as K²/(K² + f), so the mean
/// converges to the unfiltered per-pixel estimate, which is unbiased. It
/// gathers 1/16 of the VPLs per pixel and frame; it runs 4× the frames of
/// K = 1 (16, 64, 256), a quarter of K = 1's VPL evaluations per pixel, and
/// is held to the same bounds. Measured on lavapipe: SMAPE 0.076, 0.051,
/// 0.034, relMSE 0.038, 0.019, 0.0055, mean ratio 1.004, reflected-light
/// ratio 1.004, dark-region ratio 1.075. Mutation checks: a subset weight
/// of 15 instead of N/n_s = 16 (`prepare::gpu_vpls`) puts the reflected-light
/// ratio at 0.948 and fails; the filter at full weight in every frame
/// (`neighbours` 1 while accumulating) stalls SMAPE at 0.065, 0.059 (its
/// blur stays in the mean) and fails the convergence check.
#[test]
fn interleaved_vpls_converge_to_the_reference() {
    converges_to_the_reference(4, &[16, 64, 256]);
}

fn converges_to_the_reference(interleave: u32, checkpoints: &[u32]) {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let truth = reference(&scene, 32, 2048);
    let imgs = accumulate(&scene, 32, (256, interleave), checkpoints);
    let smape: Vec<f64> = imgs
        .iter()
        .map(|i| metrics::smape(i, &truth).unwrap())
        .collect();
    let relmse: Vec<f64> = imgs
        .iter()
        .map(|i| metrics::relmse(i, &truth).unwrap())
        .collect();
    eprintln!("SMAPE {smape:?} relMSE {relmse:?}");
    assert!(
        smape[0] > smape[1] && smape[1] > smape[2],
        "SMAPE must keep falling: {smape:?}"
    );
    assert!(relmse[0] > relmse[2], "relMSE must fall: {relmse:?}");
    // Four times the frames: noise falls by half, and a bias (a filter
    // that never lets go) would stall it at its floor.
    assert!(
        smape[2] < 0.8 * smape[1],
        "SMAPE stalls between the last two checkpoints: {smape:?}"
    );
    assert!(smape[2] < 0.06, "SMAPE after 64 frames {}", smape[2]);
    assert!(relmse[2] < 0.02, "relMSE after 64 frames {}", relmse[2]);
    let last = &imgs[2];
    let ratio = last.mean() / truth.mean();
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "image mean ratio {ratio:.4} (flux or a bounce is off)"
    );
    // The emitter's pixels are a third of the image mean and owe nothing
    // to the VPLs: the mean over the rest sees a VPL weight that is off.
    let mask = reflecting_pixels(&scene, 32);
    let masked = |f: &Frame| -> f64 {
        f.pixels
            .iter()
            .zip(&mask)
            .filter(|(_, m)| **m)
            .map(|(p, _)| (p.x + p.y + p.z) as f64)
            .sum()
    };
    let reflected = masked(last) / masked(&truth);
    eprintln!("reflected-light mean ratio {reflected:.4}");
    assert!(
        (reflected - 1.0).abs() < 0.03,
        "mean ratio {reflected:.4} over the pixels that see no emitter"
    );
    let dark = dark_region_ratio(last, &truth);
    eprintln!("mean ratio {ratio:.4}, dark-region ratio {dark:.3}");
    assert!(
        (0.8..1.25).contains(&dark),
        "dark-region ratio {dark:.3} (shadows leak or are too dark)"
    );
}

/// A scene lit only by a spot light and a directional light, with a block
/// casting shadows: the punctual lights' cube and orthographic shadow maps,
/// and their indirect light through VPLs, match the reference.
#[test]
fn punctual_lights_match_the_reference() {
    let _g = device();
    let mut b = Builder::default();
    let grey = b.material("grey", Vec3::splat(0.6), Vec3::ZERO);
    let s = 2.0;
    b.square(s, 0.0, Vec3::Y);
    b.quad(
        [
            Vec3::new(-s, 0.0, -s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(s, 2.0, -s),
            Vec3::new(-s, 2.0, -s),
        ],
        Vec3::ZERO,
    );
    let c = |x: f32, z: f32, y: f32| Vec3::new(x, y, z);
    b.block(
        [
            c(-0.4, -0.4, 0.0),
            c(0.4, -0.4, 0.0),
            c(0.4, 0.4, 0.0),
            c(-0.4, 0.4, 0.0),
        ],
        [
            c(-0.4, -0.4, 0.8),
            c(0.4, -0.4, 0.8),
            c(0.4, 0.4, 0.8),
            c(-0.4, 0.4, 0.8),
        ],
    );
    let mesh = b.finish_mesh(grey);
    let geo = b.node(json!({ "mesh": mesh }));
    let spot = b.light(json!({ "type": "spot", "intensity": 6.0, "spot": { "innerConeAngle": 0.5, "outerConeAngle": 0.9 } }));
    let down = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let sn = b.node(
        json!({ "extensions": { "KHR_lights_punctual": { "light": spot } },
                            "translation": [0.6, 2.0, 0.5], "rotation": down.to_array() }),
    );
    let sun = b.light(json!({ "type": "directional", "intensity": 0.8, "color": [1.0, 0.9, 0.7] }));
    let tilt = Quat::from_rotation_x(-1.0) * Quat::from_rotation_y(0.5);
    let dn = b.node(json!({ "extensions": { "KHR_lights_punctual": { "light": sun } }, "rotation": tilt.to_array() }));
    let cam = b.camera(0.9, Vec3::new(0.0, 2.2, 3.2), Quat::from_rotation_x(-0.55));
    let scene = scene_from(&b.finish(&[geo, sn, dn, cam]));

    let truth = reference(&scene, 32, 1024);
    let imgs = accumulate(&scene, 32, (128, 1), &[32]);
    let img = &imgs[0];
    let ratio = img.mean() / truth.mean();
    assert!((ratio - 1.0).abs() < 0.03, "mean ratio {ratio:.4}");
    let dark = dark_region_ratio(img, &truth);
    assert!((0.75..1.33).contains(&dark), "dark-region ratio {dark:.3}");
    let sm = metrics::smape(img, &truth).unwrap();
    eprintln!("punctual: mean ratio {ratio:.4}, dark-region ratio {dark:.3}, SMAPE {sm:.4}");
    assert!(sm < 0.06, "SMAPE {sm}");
}

#[test]
fn frames_are_deterministic_per_seed() {
    let _g = device();
    let (scene, world, cam) = at_rest("cornell_box");
    let s = Settings {
        width: 24,
        height: 24,
        vpls: 32,
        ..Settings::default()
    };
    let a = one_frame(&scene, &world, &cam, s.clone());
    let b = one_frame(&scene, &world, &cam, s.clone());
    let c = one_frame(&scene, &world, &cam, Settings { seed: 5, ..s });
    assert_eq!(a, b, "same seed, same device: bit-identical frames");
    assert_ne!(a, c);
}

#[test]
fn a_scene_without_light_renders_black() {
    let _g = device();
    let scene = bounce::scene::load_file(&samples_dir().join("Duck.gltf")).unwrap();
    let world = scene.world(0.0);
    let mut r = renderer(
        &scene,
        &world,
        Settings {
            width: 16,
            height: 16,
            vpls: 8,
            ..Settings::default()
        },
    );
    let out = r.render(&world, &world.camera(None)).unwrap();
    assert!(out.image.pixels.iter().all(|p| *p == Vec3::ZERO));
    assert_eq!(out.stats.vpls, 0);
}

#[test]
fn animated_scene_follows_its_animation() {
    let _g = device();
    let scene = open("cornell_box_animated").unwrap();
    let w0 = scene.world(0.0);
    let mut r = renderer(
        &scene,
        &w0,
        Settings {
            width: 24,
            height: 24,
            vpls: 32,
            ..Settings::default()
        },
    );
    let mut frames = Vec::new();
    for t in [0.0f32, 1.0, 2.0] {
        let w = scene.world(t);
        frames.push(r.render(&w, &w.camera(None)).unwrap().image);
    }
    assert_ne!(frames[0], frames[1]);
    assert_ne!(frames[1], frames[2]);
    // Back at t = 0 the frame is the first one again.
    let w = scene.world(0.0);
    r.reset();
    assert_eq!(r.render(&w, &w.camera(None)).unwrap().image, frames[0]);
}

// ---- golden image ------------------------------------------------------------

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Compares with a committed golden PNG by mean FLIP. On failure writes
/// NAME-actual.png and NAME-difference.png (the FLIP map) to
/// target/golden/. `BOUNCE_UPDATE_GOLDEN=1` rewrites the golden file.
fn check_golden(name: &str, img: &Frame, tolerance: f64) {
    let path = golden_dir().join(format!("{name}.png"));
    let actual = img.to_srgb8(0.0);
    if std::env::var_os("BOUNCE_UPDATE_GOLDEN").is_some() {
        img.write_png(&path, 0.0, true).unwrap();
        return;
    }
    let golden = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (BOUNCE_UPDATE_GOLDEN=1 creates it)",
                path.display()
            )
        })
        .to_rgb8();
    assert_eq!(golden.dimensions(), (img.width, img.height), "golden size");
    let g = nv_flip::FlipImageRgb8::with_data(img.width, img.height, golden.as_raw());
    let a = nv_flip::FlipImageRgb8::with_data(img.width, img.height, &actual);
    let map = nv_flip::flip(g, a, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mean = nv_flip::FlipPool::from_image(&map).mean() as f64;
    if mean > tolerance {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden");
        std::fs::create_dir_all(&out).unwrap();
        img.write_png(&out.join(format!("{name}-actual.png")), 0.0, true)
            .unwrap();
        let diff = map.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(img.width, img.height, diff.to_vec())
            .unwrap()
            .save(out.join(format!("{name}-difference.png")))
            .unwrap();
        panic!(
            "{name}: mean FLIP {mean:.4} > {tolerance}; see {}",
            out.display()
        );
    }
}

/// The default renderer settings on the Cornell box (seeded, so the frame is
/// deterministic) against the committed golden image. Tolerance: mean FLIP
/// 0.02. Re-rendering with another seed (a different VPL set, same
/// settings) measured 0.17, and 255 instead of 256 VPLs 0.16, so the test
/// catches any change to what the renderer draws, while leaving room for
/// other devices' rounding.
#[test]
fn golden_cornell_box() {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let world = scene.world(0.0);
    let mut r = renderer(
        &scene,
        &world,
        Settings {
            width: 64,
            height: 64,
            ..Settings::default()
        },
    );
    let img = r.render(&world, &world.camera(None)).unwrap().image;
    check_golden("cornell_box_64", &img, 0.02);
}

/// Hard cases for both samplers: the only emitter out of view (everything
/// seen is indirect) and a tiny, very bright emitter. No NaN or Inf, and
/// light arrives.
#[test]
fn hard_cases_render_finite_images() {
    let _g = device();
    // Cornell box seen from below the light, looking down at the floor.
    let text = bounce::scene::generate::cornell_box(false, false);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for node in v["nodes"].as_array_mut().unwrap() {
        if node.get("camera").is_some() {
            node["translation"] = json!([0.278, 0.45, 0.28]);
            node["rotation"] =
                json!(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2).to_array());
        }
    }
    let hidden = scene_from(&v.to_string());
    // A 1 mm² emitter of radiance 10⁶ over a plane.
    let mut b = Builder::default();
    let m = b.material("plane", Vec3::splat(0.5), Vec3::ZERO);
    let s = 1.0;
    b.square(s, 0.0, Vec3::Y);
    let pm = b.finish_mesh(m);
    let lm = b.material("lamp", Vec3::ZERO, Vec3::splat(1.0e6));
    let h = 0.0005;
    b.square(h, 0.5, Vec3::ZERO);
    let lmesh = b.finish_mesh(lm);
    let n1 = b.node(json!({ "mesh": pm }));
    let n2 = b.node(json!({ "mesh": lmesh }));
    let cam = b.camera(1.0, Vec3::new(0.0, 1.0, 1.5), Quat::from_rotation_x(-0.6));
    let tiny = scene_from(&b.finish(&[n1, n2, cam]));
    for scene in [&hidden, &tiny] {
        let world = scene.world(0.0);
        assert!(!world.camera(None).forward.is_nan());
        for kind in [
            bounce::vpl::SamplerKind::Mh,
            bounce::vpl::SamplerKind::Cdf,
            bounce::vpl::SamplerKind::Stratified,
        ] {
            let s = Settings {
                width: 24,
                height: 24,
                vpls: 32,
                sampler: kind,
                ..Settings::default()
            };
            let mut r = renderer(scene, &world, s);
            for _ in 0..3 {
                let out = r.render(&world, &world.camera(None)).unwrap();
                assert!(out.image.is_finite(), "{kind:?}: NaN or Inf");
                assert!(out.image.mean() > 0.0, "{kind:?}: no light arrived");
            }
        }
    }
}

// ---- hard cases: thin walls and contact ----------------------------------------

/// `frames` accumulated frames (clamp off) of camera `camera`, `w`×`h`,
/// with the default shadows.
fn accumulate_view(
    scene: &Scene,
    camera: usize,
    size: (u32, u32),
    vpls: usize,
    frames: u32,
) -> Frame {
    accumulate_view_with(scene, camera, size, vpls, frames, Visibility::Auto)
}

/// [`accumulate_view`] with VPL shadows from `shadows`.
fn accumulate_view_with(
    scene: &Scene,
    camera: usize,
    (w, h): (u32, u32),
    vpls: usize,
    frames: u32,
    shadows: Visibility,
) -> Frame {
    let world = scene.world(0.0);
    let s = Settings {
        visibility: shadows,
        ..accumulating((w, h), vpls)
    };
    let mut r = renderer(scene, &world, s);
    let cam = world.camera(Some(camera));
    last_frame(&mut r, &world, &cam, frames)
}

fn reference_view(scene: &Scene, camera: usize, size: (u32, u32), spp: u32) -> Frame {
    common::reference_view(scene, camera, size, spp, 4243)
}

/// The Cornell box moved `offset` metres along x and −z (its camera and light
/// with it): by a parent node's translation, or `baked` into the vertices
/// and the camera's and light's translations, as an exporter writes a
/// building far from the origin. Baked coordinates are first rounded to
/// 2⁻⁹ m (f32's spacing at 2·10⁴ m), at every offset, so that the moved
/// scene is the same geometry exactly.
fn cornell_moved(offset: f64, baked: bool) -> Scene {
    let text = bounce::scene::generate::builtin("cornell_box").unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    if !baked {
        let scene = v["scene"].as_u64().unwrap_or(0) as usize;
        let roots = v["scenes"][scene]["nodes"].clone();
        let nodes = v["nodes"].as_array_mut().unwrap();
        nodes.push(json!({ "translation": [offset, 0.0, -offset], "children": roots }));
        let parent = nodes.len() - 1;
        v["scenes"][scene]["nodes"] = json!([parent]);
    }
    let mut scene = bounce::scene::load_bytes(
        v.to_string().as_bytes(),
        Path::new("moved.gltf"),
        Path::new("."),
        "moved".into(),
    )
    .unwrap();
    if baked {
        let grid = |p: Vec3| (p * 512.0).round() / 512.0;
        let shift = Vec3::new(offset as f32, 0.0, -offset as f32);
        for prim in scene.meshes.iter_mut().flatten() {
            for p in &mut prim.positions {
                *p = grid(*p) + shift;
            }
        }
        for node in &mut scene.nodes {
            if let bounce::scene::Local::Trs(trs) = &mut node.local
                && node.mesh.is_none()
            {
                trs.translation = grid(trs.translation) + shift;
            }
        }
        scene.anchor = scene.bounds_centre();
    }
    scene
}

/// Precision does not depend on where a scene sits: the Cornell box moved
/// 2·10⁴ m and 10⁶ m from the origin by a node, or 2·10⁴ m in its vertices,
/// gives the same world (positions are composed in f64 and taken relative
/// to the scene's anchor before they become f32) and so bit-identical GPU
/// frames and reference images. The f64 sums are exact for these offsets;
/// a rotated node can differ by one f32 ulp of the anchor-relative
/// coordinate. (10⁶ m is not baked: f32 vertices there are 6 cm apart, so
/// a file cannot hold the box at all.) Mutation check: without the anchor
/// the GPU frame at 2·10⁴ m differs from the origin's by relMSE 5.4e-2, so
/// this test fails.
#[test]
fn far_from_the_origin_renders_the_same_image() {
    let _g = device();
    let render = |scene: &Scene| -> (Frame, Frame) {
        (
            accumulate_view(scene, 0, (32, 32), 64, 4),
            reference(scene, 16, 4),
        )
    };
    for (baked, offsets) in [(false, &[2e4, 1e6][..]), (true, &[2e4][..])] {
        let origin = cornell_moved(0.0, baked);
        let (gpu0, ref0) = render(&origin);
        assert!(gpu0.mean() > 0.0 && ref0.mean() > 0.0);
        for &offset in offsets {
            let scene = cornell_moved(offset, baked);
            assert_eq!(scene.anchor.x - offset, origin.anchor.x);
            let (gpu, reference) = render(&scene);
            assert!(
                gpu == gpu0,
                "GPU frame at {offset} m (baked: {baked}) differs from the origin's (relMSE {:.3e})",
                metrics::relmse(&gpu, &gpu0).unwrap()
            );
            assert!(
                reference == ref0,
                "reference at {offset} m (baked: {baked}) differs from the origin's (relMSE {:.3e})",
                metrics::relmse(&reference, &ref0).unwrap()
            );
        }
    }
}

/// Two closed rooms share a 1 mm wall; only room A has a light, and the
/// camera stands in room B, whose true image is exactly 0 (the reference
/// gives exactly 0). The accumulated GPU image must be 0 within float noise:
/// mean ≤ 10⁻⁴ and every pixel ≤ 10⁻³ of the lit room's mean (camera 1).
/// Measured here: 0 and 0. Mutation check: the shadow map alone
/// (`exact_edges: false`: reversed Z, no edge rays) gives 4.6·10⁻⁴ and
/// 3.3·10⁻², and the standard-Z map with its depth bias (before issue 11)
/// 5.4·10⁻³ and 0.31 at 128×96 (`examples/hard_cases.rs`): both fail.
/// The dark room's bounds per shadow mode: (mode, mean, max), as fractions
/// of the lit room's mean. Exact hemicubes and rays hold a 1 mm wall
/// (rays: a shadow ray per pair, measured 0 and 0); the
/// imperfect maps' bounds are their measured leaks with a margin, so that
/// they cannot grow unnoticed: ism 4.1·10⁻² and 0.67 (the wall's sparse
/// points let room B's points show through, and within the depth bias
/// behind the wall a receiver is lit); hybrid 7.6·10⁻³ and 0.51 (its
/// undecided lookups' exact rays close most gaps). Mutation check: hybrid
/// without those rays leaks 3.0·10⁻² and fails its bound.
const LEAK_BOUNDS: [(Visibility, f64, f64); 4] = [
    (Visibility::Exact, 1e-4, 1e-3),
    (Visibility::Rays, 1e-4, 1e-3),
    (Visibility::Hybrid, 1.2e-2, 0.8),
    (Visibility::Ism, 6e-2, 0.9),
];

#[test]
fn a_thin_wall_keeps_the_dark_room_dark() {
    let _g = device();
    let scene = scene_from(&bounce::scene::generate::two_rooms(0.001, false));
    let lit = reference_view(&scene, 1, (32, 24), 32).mean();
    assert!(lit > 0.01, "the lit room is dark: {lit}");
    for (shadows, max_mean, max_max) in LEAK_BOUNDS {
        let img = accumulate_view_with(&scene, 0, (64, 48), 128, 8, shadows);
        let (mean, max) = (img.mean() / lit, brightest(&img) / lit);
        eprintln!("{}: mean {mean:.2e}, max {max:.2e}", shadows.name());
        assert!(
            mean <= max_mean && max <= max_max,
            "{}: light leaks through the 1 mm wall: mean {mean:.2e}, max {max:.2e} of the lit room's mean",
            shadows.name()
        );
    }
}

/// The same two rooms, room B lit too by a dim window: against the
/// reference within the plain Cornell box test's tolerances
/// (`accumulated_vpls_converge_to_the_reference`: SMAPE < 0.06, relMSE <
/// 0.02, mean within 3 %), and the red channel within 3 % (light leaking
/// off room A's red face of the wall tints it: the issue measured +14 %).
/// Measured here (32×24, 256 VPLs, 64 frames): SMAPE 0.023, relMSE 0.0048,
/// mean and red ratios 0.991. Mutation check: with VPL shadows off, room
/// A's light floods room B (mean ratio 1.53, red 1.62) and this fails. The
/// map alone passes here: its seam leak is below this view's resolution
/// next to B's own light; the dark-room test above is the one that
/// catches it. Per `--shadows` mode (mode, ratio tolerance, SMAPE, relMSE):
/// exact and rays as above; hybrid measured 1.038 and red 1.049 (SMAPE 0.031,
/// relMSE 0.010), within 6 %; ism leaks, 1.153 and red 1.189 (SMAPE
/// 0.079, relMSE 0.048): its bounds are those figures with a margin.
#[test]
fn a_thin_wall_lit_from_both_sides_matches_the_reference() {
    let _g = device();
    let scene = scene_from(&bounce::scene::generate::two_rooms(0.001, true));
    let size = (32, 24);
    let truth = reference_view(&scene, 0, size, 2048);
    for (shadows, tolerance, max_smape, max_relmse) in [
        (Visibility::Exact, 0.03, 0.06, 0.02),
        (Visibility::Rays, 0.03, 0.06, 0.02),
        (Visibility::Hybrid, 0.06, 0.06, 0.02),
        (Visibility::Ism, 0.25, 0.12, 0.07),
    ] {
        let img = accumulate_view_with(&scene, 0, size, 256, 64, shadows);
        let red = |f: &Frame| f.pixels.iter().map(|p| p.x as f64).sum::<f64>();
        let (sm, e) = (
            metrics::smape(&img, &truth).unwrap(),
            metrics::relmse(&img, &truth).unwrap(),
        );
        let (ratio, red_ratio) = (img.mean() / truth.mean(), red(&img) / red(&truth));
        let m = shadows.name();
        eprintln!(
            "{m}: SMAPE {sm:.4}, relMSE {e:.4}, mean ratio {ratio:.4}, red ratio {red_ratio:.4}"
        );
        assert!(
            sm < max_smape && e < max_relmse,
            "{m}: SMAPE {sm:.4}, relMSE {e:.4}"
        );
        assert!(
            (ratio - 1.0).abs() < tolerance,
            "{m}: mean ratio {ratio:.4}"
        );
        assert!(
            (red_ratio - 1.0).abs() < tolerance,
            "{m}: red-channel ratio {red_ratio:.4} (leak off the red wall)"
        );
    }
}

/// Contact shadows stay tight: on the Cornell box, the error in the band of
/// floor within 2 cm of the blocks and walls (`metrics::contact_band`, 85
/// pixels at 64²), 32 accumulated frames of 256 VPLs, seeds 0–2.
///
/// The band's relMSE is heavy-tailed over seeds (seeds 0–5 read 0.011 to
/// 0.107 with exact rays; with the jitter before R2, seed 1 read 1.07), so
/// one seed's figure says little. Every mode sees the same VPLs on the
/// same seed, though, and differs only in visibility: so each map mode is
/// bounded by exact rays' error on the same seeds (summed over seeds).
/// Measured: hemicubes (`exact`) 1.00–1.09× rays, hybrid 1.00–1.09×, ism
/// 1.25–2.56×. Bounds: exact and hybrid 1.15×, ism 4× (its depth bias of a
/// texel footprint or a point spacing hides contact). Rays themselves: the
/// median seed ≤ 0.03 (measured 0.0227; the same with the old jitter).
/// Mutation checks: a receiver offset of 8 texels instead of 1 lifts
/// receivers over the blocks' feet (peter-panning): hemicubes' band error
/// is then 0.285–0.379, 6.5× rays', and this test fails; hybrid without its exact rays at undecided lookups
/// measured 0.031 against exact's 0.0133 and fails.
#[test]
fn contact_shadows_stay_tight() {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let world = scene.world(0.0);
    let size = (64, 64);
    let truth = reference_view(&scene, 0, size, 1024);
    let band = metrics::contact_band(&world, &world.camera(None), size, 0.02);
    let pixels = band.iter().filter(|&&b| b).count();
    assert!(pixels > 50, "the band has {pixels} pixels");
    let band_error = |shadows: Visibility| -> Vec<f64> {
        (0..3)
            .map(|seed| {
                let s = Settings {
                    visibility: shadows,
                    seed,
                    ..accumulating(size, 256)
                };
                let mut r = renderer(&scene, &world, s);
                let img = last_frame(&mut r, &world, &world.camera(Some(0)), 32);
                metrics::relmse_masked(&img, &truth, &band).unwrap()
            })
            .collect()
    };
    let rays = band_error(Visibility::Rays);
    let mut sorted = rays.clone();
    sorted.sort_by(f64::total_cmp);
    eprintln!("rays: contact band: {pixels} pixels, relMSE {rays:.4?}");
    assert!(
        sorted[1] <= 0.03,
        "rays: median relMSE {:.4} in the contact band",
        sorted[1]
    );
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    for (shadows, bound) in [
        (Visibility::Exact, 1.15),
        (Visibility::Hybrid, 1.15),
        (Visibility::Ism, 4.0),
    ] {
        let e = band_error(shadows);
        let ratio = sum(&e) / sum(&rays);
        eprintln!(
            "{}: contact band relMSE {e:.4?}, {ratio:.3}x rays'",
            shadows.name()
        );
        assert!(
            ratio <= bound,
            "{}: contact band relMSE {ratio:.3}x exact rays', above {bound}",
            shadows.name()
        );
    }
}

// ---- interleaving -----------------------------------------------------------

/// For each pixel of `camera`'s view at `w`×`h` (centre rays): the dark side
/// of a geometric edge. The pixel sees a surface, and within `r` pixels
/// (either axis) is a pixel on another surface (normals more than 25°
/// apart, or the step between them more than 17° off the pixel's tangent
/// plane) that `lit` shows at least twice as bright.
fn dark_edge_pixels(
    world: &World,
    camera: &bounce::scene::Camera,
    (w, h): (u32, u32),
    r: i32,
    lit: &Frame,
) -> Vec<bool> {
    use bounce::trace::{Ray, geometric_normal};
    let bvh = world.bvh();
    let hits: Vec<Option<(Vec3, Vec3)>> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let d = camera
                .direction(x as f32 + 0.5, y as f32 + 0.5, w, h)
                .normalize();
            let hit = bvh.intersect(&Ray::new(camera.position, d), f32::INFINITY)?;
            let n = geometric_normal(&world.triangles[hit.tri as usize]);
            Some((
                camera.position + d * hit.t,
                if n.dot(d) > 0.0 { -n } else { n },
            ))
        })
        .collect();
    let lum = |i: usize| {
        let p = lit.pixels[i];
        p.x + p.y + p.z
    };
    (0..(w * h) as usize)
        .map(|i| {
            let Some((xp, np)) = hits[i] else {
                return false;
            };
            let (x, y) = ((i as u32 % w) as i32, (i as u32 / w) as i32);
            (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (qx, qy) = (x + dx, y + dy);
                    if qx < 0 || qy < 0 || qx >= w as i32 || qy >= h as i32 {
                        return false;
                    }
                    let j = (qy as u32 * w + qx as u32) as usize;
                    let Some((xq, nq)) = hits[j] else {
                        return false;
                    };
                    let step = xq - xp;
                    let other =
                        np.dot(nq) < 0.9 || np.dot(step).abs() > 0.3 * step.length().max(1e-9);
                    other && lum(j) >= 2.0 * lum(i)
                })
            })
        })
        .collect()
}

/// The filter does not bleed light across an edge. On the Cornell box at
/// 128×128 with 1024 VPLs (MH, the same VPLs either way), the pixels on the
/// dark side of a geometric edge (the blocks' shadowed faces against the
/// lit floor and walls and their top faces, the walls' corners) keep the
/// brightness of the K = 1 image at K = 4. Measured on lavapipe: 1041
/// pixels at 1.058 of K = 1's (Mesa 22.3); on Mesa 25.0.7, 1165 pixels at
/// 1.098, the same before and after issue 28 (exact hemicubes both). What is left is blur within a surface: the
/// darkest line of a room's corner, next to brighter pixels of its own
/// wall. The block's front face under its lit top, across the edge, is
/// 0.0033 against K = 1's 0.0040 (column 80). Bound: 1.10. Mutation check:
/// with the geometry weights off (`geometry_weight` in shaders/filter.wgsl
/// returning 1), the dark side reads 1.43 (that front face: 0.071, 18×),
/// so this test fails.
#[test]
fn the_filter_does_not_bleed_across_edges() {
    let _g = device();
    let (scene, world, cam) = at_rest("cornell_box");
    let size = (128, 128);
    let image = |interleave: u32| {
        let s = Settings {
            width: size.0,
            height: size.1,
            vpls: 1024,
            interleave,
            // One visibility for both: `auto` may trace rays for some VPLs
            // at K = 4 (the map budget) and none at K = 1, and at the
            // dark side of an edge a ray's answer differs from the map's
            // offset lookup by up to 10 %; this test is about the filter.
            visibility: Visibility::Exact,
            ..Settings::default()
        };
        one_frame(&scene, &world, &cam, s)
    };
    let (full, interleaved) = (image(1), image(4));
    let mask = dark_edge_pixels(&world, &cam, size, 2, &full);
    let pixels = mask.iter().filter(|&&m| m).count();
    let lum = |f: &Frame| -> f64 {
        f.pixels
            .iter()
            .zip(&mask)
            .filter(|(_, m)| **m)
            .map(|(p, _)| (p.x + p.y + p.z) as f64)
            .sum()
    };
    let ratio = lum(&interleaved) / lum(&full);
    let whole = interleaved.mean() / full.mean();
    eprintln!("dark side of edges: {pixels} pixels, K=4 / K=1 {ratio:.4}; whole image {whole:.4}");
    assert!(pixels > 200, "only {pixels} dark-side pixels");
    assert!(
        (ratio - 1.0).abs() < 0.10,
        "the dark side of edges at K=4 is {ratio:.4} of K=1's"
    );
    assert!((whole - 1.0).abs() < 0.02, "image mean ratio {whole:.4}");
}

/// The deinterleaved layout (benchmark only) gathers the same VPLs for the
/// same pixels in the same order as the in-place one, so the frames are
/// bit-identical, also where K divides neither side (its sub-images then
/// hold more pixels than the image: a copy sized W × H reads past its end
/// and fails this test).
#[test]
fn the_deinterleaved_layout_renders_the_same_image() {
    let _g = device();
    let (scene, world, cam) = at_rest("cornell_box");
    for (k, (w, h)) in [(3, (50, 37)), (4, (33, 30))] {
        let image = |deinterleave: bool| {
            let s = Settings {
                width: w,
                height: h,
                vpls: 64,
                interleave: k,
                deinterleave,
                ..Settings::default()
            };
            one_frame(&scene, &world, &cam, s)
        };
        let (a, b) = (image(false), image(true));
        assert!(a.mean() > 0.0);
        assert_eq!(a, b, "K = {k}, {w}x{h}");
    }
}

/// Settings changed in place (the window's switches) give the frames a new
/// renderer gives: exact edge rays off and on again rebuild the indirect
/// pass, and the edges pass must rebind to it (a bind group kept from the
/// old pass read its stale VPLs, and this test failed).
#[test]
fn settings_applied_in_place_match_a_new_renderer() {
    let _g = device();
    let (scene, world, cam) = at_rest("cornell_box");
    let s = Settings {
        width: 40,
        height: 30,
        vpls: 64,
        ..Settings::default()
    };
    let fresh = one_frame(&scene, &world, &cam, s.clone());
    let mut r = renderer(&scene, &world, s.clone());
    // Another view first, so that the passes' buffers hold other VPLs.
    let mut other = cam;
    other.position += Vec3::new(0.1, -0.05, 0.0);
    r.render(&world, &other).unwrap();
    for exact_edges in [false, true] {
        r.apply(&Settings {
            exact_edges,
            ..s.clone()
        })
        .unwrap();
        r.render(&world, &cam).unwrap();
    }
    r.reset();
    assert_eq!(r.render(&world, &cam).unwrap().image, fresh);
}

/// A still frame re-uses exact work (the G-buffer, the photons and their
/// importance) and is the same bit for bit as recomputing it: a renderer
/// that re-uses and one told to forget before every frame
/// (`Renderer::forget_reuse`) render the same images through a still view,
/// a camera move and back, and the short block of the Cornell box moving
/// and stopping. And re-use happens: the still frames draw no G-buffer.
/// Mutation checks: with the G-buffer kept across a camera move (its key
/// without the camera bytes) the frame after the move differs; with the
/// photons kept across moved geometry (`shot` not cleared in `render`), the
/// frames after the block moves differ; each fails here.
#[test]
fn still_frames_reuse_exact_work_bit_for_bit() {
    let _g = device();
    let scene = bounce::scene::load_bytes(
        bounce::scene::generate::cornell_box_moving(
            bounce::scene::generate::Motion {
                light: false,
                block: true,
            },
            false,
        )
        .as_bytes(),
        Path::new("<moving block>"),
        Path::new("."),
        "moving block".into(),
    )
    .unwrap();
    let world0 = scene.world(0.0);
    let s = Settings {
        width: 48,
        height: 36,
        vpls: 64,
        ..Settings::default()
    };
    let mut reuse = renderer(&scene, &world0, s.clone());
    let mut fresh = renderer(&scene, &world0, s);
    let cam = world0.camera(None);
    let mut moved = cam;
    moved.position += 0.05 * moved.right;
    // (scene time, camera): still, moved, back, still; then the block
    // moves for two frames and stops.
    let steps = [
        (0.0, cam),
        (0.0, cam),
        (0.0, moved),
        (0.0, cam),
        (0.0, cam),
        (0.3, cam),
        (0.6, cam),
        (0.6, cam),
        (0.6, cam),
    ];
    let timed = reuse.gpu().caps.timestamps;
    for (f, (t, c)) in steps.iter().enumerate() {
        let world = scene.world(*t);
        let a = reuse.render(&world, c).unwrap();
        fresh.forget_reuse();
        let b = fresh.render(&world, c).unwrap();
        assert!(
            a.image.pixels == b.image.pixels,
            "frame {f}: re-using differs from recomputing"
        );
        let drew = a.stats.gpu_ms.iter().any(|(k, _)| *k == "gbuffer");
        let still = f > 0 && steps[f - 1] == steps[f];
        if timed {
            assert_eq!(drew, !still, "frame {f}: G-buffer drawn {drew}");
        }
    }
}

/// A dark room (albedo 0 everywhere, so the image is the emission the camera
/// sees and nothing else) with a lamp tilted in the image plane, whose edges
/// cross pixels at every coverage.
fn tilted_lamp() -> Scene {
    let mut b = Builder::default();
    let black = b.material("black", Vec3::ZERO, Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::ZERO, Vec3::splat(4.0));
    let v = Vec3::new;
    let eye = v(0.0, 0.0, 3.0);
    b.quad(
        [
            v(-3., -3., 0.),
            v(3., -3., 0.),
            v(3., 3., 0.),
            v(-3., 3., 0.),
        ],
        eye,
    );
    let back = b.finish_mesh(black);
    let turn = Quat::from_rotation_z(0.3);
    let corner = |x: f32, y: f32| turn * v(x, y, 0.5);
    b.quad(
        [
            corner(-0.7, -0.5),
            corner(0.7, -0.5),
            corner(0.7, 0.5),
            corner(-0.7, 0.5),
        ],
        eye,
    );
    let light = b.finish_mesh(lamp);
    let roots = [
        b.node(json!({ "mesh": back })),
        b.node(json!({ "mesh": light })),
        b.camera(0.9, eye, Quat::IDENTITY),
    ];
    scene_from(&b.finish(&roots))
}

/// Accumulating, the emission the camera sees is box-filtered from a 2×2
/// raster whose samples sweep their quarters of the pixel as the jitter
/// sweeps it (src/render/gbuffer.rs), so that the light's edge, which one
/// centre sample gets all or nothing, converges like the rest. On
/// [`tilted_lamp`] at 32² against the path tracer's box-filtered image: the
/// mean squared error of the lamp's coverage over the pixels its edge
/// crosses (measured: 0.0071 after one frame, 0.00029 after 32). Mutations:
/// the centre sample's emission (the emission kernel skipped) reads 0.078
/// and 0.0014, and fails the first bound; the fine raster without its
/// jitter (fixed quarter centres, which never converge) 0.0071 and 0.0071,
/// and fails the second.
#[test]
fn accumulation_box_filters_the_emission_it_sees() {
    let _g = device();
    let scene = tilted_lamp();
    let world = scene.world(0.0);
    let truth = reference(&scene, 32, 4096);
    // The lamp's coverage of each pixel (its radiance is 4).
    let coverage =
        |img: &Frame| -> Vec<f64> { img.pixels.iter().map(|p| p.x as f64 / 4.0).collect() };
    let reference = coverage(&truth);
    let edge: Vec<usize> = (0..reference.len())
        .filter(|&i| (0.02..0.98).contains(&reference[i]))
        .collect();
    assert!(
        edge.len() > 20,
        "the lamp's edge crosses {} pixels",
        edge.len()
    );
    let s = Settings {
        width: 32,
        height: 32,
        accumulate: true,
        ..Settings::default()
    };
    let mut r = renderer(&scene, &world, s);
    let cam = world.camera(None);
    let mut errors = Vec::new();
    for i in 1..=32 {
        let img = r.render(&world, &cam).unwrap().image;
        if i == 1 || i == 32 {
            let c = coverage(&img);
            let e = edge
                .iter()
                .map(|&k| (c[k] - reference[k]).powi(2))
                .sum::<f64>();
            errors.push(e / edge.len() as f64);
        }
    }
    eprintln!(
        "{} edge pixels; coverage MSE after 1 and 32 frames: {errors:?}",
        edge.len()
    );
    assert!(errors[0] < 0.03, "one frame: {}", errors[0]);
    assert!(errors[1] < 0.0007, "32 frames: {}", errors[1]);
}
