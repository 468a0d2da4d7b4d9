//! What real-world glTF files need (issue 15): sky and sun light, alpha
//! cutouts and vertex colours, in the reference and on the GPU.
//!
//! Mutation checks, run by hand (each makes a test here fail):
//! - the reference without the sky on escaping rays: both furnaces;
//! - the GPU's sky lights weighted by `L/K` instead of `L/(K p)`: both
//!   furnaces;
//! - the sky photons' disk at half the radius (`disk_beyond`), or their
//!   directions weighted as if drawn uniformly (no cosine lobe): the window
//!   room;
//! - the mask ignored (`is_hole` always false, on the CPU and in
//!   `shaders/material.wgsl`): the checkerboard;
//! - COLOR_0 ignored: the vertex-coloured quad.

mod common;

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::generate::Builder;
use bounce::scene::lighting::Request;
use bounce::scene::{Scene, Sky, Sun};
use common::*;
use glam::{Quat, Vec3};
use serde_json::json;
use std::f32::consts::{FRAC_PI_2, PI};

fn lit(text: &str, sky: Option<Sky>, sun: Option<Sun>) -> Scene {
    let mut s = scene_from(text);
    let note = s.apply_lighting(&Request {
        sky,
        sun,
        no_default: true,
    });
    assert!(note.is_none());
    s
}

fn reference(scene: &Scene, size: u32, spp: u32) -> Frame {
    reference_square(scene, size, spp, 7)
}

/// The GPU's running mean over `frames` accumulated frames.
fn accumulate(scene: &Scene, size: u32, vpls: usize, paths: usize, frames: u32) -> Frame {
    let world = scene.world(0.0);
    let s = Settings {
        width: size,
        height: size,
        vpls,
        paths: Some(paths),
        accumulate: true,
        ..Settings::default()
    };
    let mut r = Renderer::new(gpu(), scene, &world, s).expect("renderer");
    let cam = world.camera(None);
    last_frame(&mut r, &world, &cam, frames)
}

fn channel_means(f: &Frame) -> Vec3 {
    f.pixels.iter().copied().sum::<Vec3>() / f.pixels.len() as f32
}

/// A 2 m square of albedo `rho` (in the plane through the origin with
/// normal `n`, +Y or +X) and a camera 1.5 m out along `n` that sees only it.
fn plane(rho: f32, n: Vec3) -> String {
    let mut b = Builder::default();
    let m = b.material("plane", Vec3::splat(rho), Vec3::ZERO);
    let (u, v) = if n.y > 0.5 {
        (Vec3::X, Vec3::Z)
    } else {
        (Vec3::Y, Vec3::Z)
    };
    b.quad([-u - v, u - v, u + v, -u + v], n);
    let mesh = b.finish_mesh(m);
    let node = b.node(json!({ "mesh": mesh }));
    let rot = if n.y > 0.5 {
        Quat::from_rotation_x(-FRAC_PI_2)
    } else {
        Quat::from_rotation_y(FRAC_PI_2)
    };
    let cam = b.camera(30f32.to_radians(), n * 1.5, rot);
    b.finish(&[node, cam])
}

/// Sky furnace: a lone horizontal plane of albedo ρ under a uniform sky L
/// receives πL from above, so it reflects ρL; the reference has no variance
/// here (every continuation escapes into L).
#[test]
fn a_plane_under_a_uniform_sky_reflects_rho_l() {
    let l = Vec3::new(0.8, 0.5, 0.3);
    let scene = lit(&plane(0.5, Vec3::Y), Some(Sky::uniform(l)), None);
    let want = 0.5 * l;
    let r = channel_means(&reference(&scene, 8, 16));
    assert!(
        (r - want).abs().max_element() < 1e-4 * want.max_element(),
        "reference {r} ≠ {want}"
    );
    let g = channel_means(&accumulate(&scene, 16, 32, 256, 4));
    let err = ((g - want) / want).abs().max_element();
    assert!(err < 0.01, "GPU {g} ≠ {want} ({err})");
}

/// A lone vertical plane (normal +X) under a zenith-to-horizon gradient sky
/// Z:H receives E = πH + (Z − H)·∫ max(ω_y, 0) max(ω_x, 0) dω = πH +
/// (Z − H)·2/3, and reflects ρE/π.
#[test]
fn a_wall_under_a_gradient_sky_matches_the_analytic_irradiance() {
    let (z, h) = (Vec3::splat(1.0), Vec3::splat(0.2));
    let sky = Sky {
        zenith: z,
        horizon: h,
    };
    let scene = lit(&plane(0.6, Vec3::X), Some(sky), None);
    let want = 0.6 * (PI * h + (z - h) * (2.0 / 3.0)) / PI;
    let r = channel_means(&reference(&scene, 16, 256));
    let err = ((r - want) / want).abs().max_element();
    assert!(err < 0.005, "reference {r} ≠ {want} ({err})");
    let g = channel_means(&accumulate(&scene, 16, 32, 256, 16));
    let err = ((g - want) / want).abs().max_element();
    assert!(err < 0.015, "GPU {g} ≠ {want} ({err})");
}

/// A closed 2 m room with a 0.8 m skylight, lit only by the sky through
/// it; the camera inside looks down at the floor and walls.
fn skylit_room() -> String {
    let mut b = Builder::default();
    let m = b.material("walls", Vec3::splat(0.7), Vec3::ZERO);
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let inside = c(0.0, 1.0, 0.0);
    b.quad(
        [
            c(-1., 0., -1.),
            c(1., 0., -1.),
            c(1., 0., 1.),
            c(-1., 0., 1.),
        ],
        inside,
    );
    for (a, bb) in [
        (c(-1., 0., -1.), c(1., 0., -1.)),
        (c(1., 0., -1.), c(1., 0., 1.)),
        (c(1., 0., 1.), c(-1., 0., 1.)),
        (c(-1., 0., 1.), c(-1., 0., -1.)),
    ] {
        b.quad([a, bb, bb + c(0., 2., 0.), a + c(0., 2., 0.)], inside);
    }
    // The ceiling at y = 2 around a hole |x|, |z| < 0.4.
    let h = 0.4;
    for q in [
        [
            c(-1., 2., -1.),
            c(1., 2., -1.),
            c(1., 2., -h),
            c(-1., 2., -h),
        ],
        [c(-1., 2., h), c(1., 2., h), c(1., 2., 1.), c(-1., 2., 1.)],
        [c(-1., 2., -h), c(-h, 2., -h), c(-h, 2., h), c(-1., 2., h)],
        [c(h, 2., -h), c(1., 2., -h), c(1., 2., h), c(h, 2., h)],
    ] {
        b.quad(q, inside);
    }
    let mesh = b.finish_mesh(m);
    let node = b.node(json!({ "mesh": mesh }));
    let look = Quat::from_rotation_y(0.3) * Quat::from_rotation_x(-0.6);
    let cam = b.camera(70f32.to_radians(), c(0.3, 1.5, 0.9), look);
    b.finish(&[node, cam])
}

/// The sky's photons carry the right power: the accumulated GPU image of a
/// room lit by the sky through a skylight (direct from the sky's lights,
/// the rest from sky-photon VPLs) converges to the reference.
#[test]
fn a_skylit_room_converges_to_the_reference() {
    // A gradient, so the photons' directions mix both lobes of the sky's
    // density (a uniform sky draws from the sphere alone).
    let sky = Sky {
        zenith: Vec3::splat(1.2),
        horizon: Vec3::splat(0.3),
    };
    let scene = lit(&skylit_room(), Some(sky), None);
    // At 512 spp the reference alone is 0.015 relMSE from one at 2048.
    let r = reference(&scene, 24, 2048);
    let g = accumulate(&scene, 24, 128, 8192, 24);
    let (rm, gm) = (r.mean(), g.mean());
    // Direct light alone (one bounce) is well below the full solution, so a
    // wrong photon power shows in the mean.
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let direct = bounce::reference::render(
        &w,
        &bvh,
        &bounce::reference::Settings {
            width: 24,
            height: 24,
            spp: 256,
            max_bounces: Some(1),
            ..Default::default()
        },
        &|| {},
    )
    .unwrap()
    .mean();
    assert!(
        direct < 0.8 * rm,
        "direct {direct} of {rm}: the test needs indirect light"
    );
    let ratio = gm / rm;
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "GPU mean {gm} vs reference {rm} ({ratio})"
    );
    let e = bounce::metrics::relmse(&g, &r).unwrap();
    eprintln!(
        "skylit room: GPU/reference mean {ratio:.4}, relMSE {e:.4}, direct share {:.3}",
        direct / rm
    );
    // Measured: mean 0.990, relMSE 0.013, direct 40 % of the light; the
    // half-radius disk gives 2.05, uniform-weighted directions 1.46.
    assert!(e < 0.02, "relMSE {e}");
}

/// A floor under a plane with a checkerboard of holes (alpha 0 or 1 by
/// texture, MASK at 0.5), lit by a sun straight overhead; the camera sits
/// between them and sees only the floor, where the sun casts the
/// checkerboard.
fn checker_scene() -> String {
    let mut b = Builder::default();
    let floor = b.material("floor", Vec3::splat(0.5), Vec3::ZERO);
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.square(3.0, 0.0, c(0., 1., 0.));
    let floor_mesh = b.finish_mesh(floor);
    let img = image::RgbaImage::from_fn(8, 8, |x, y| {
        let a = if (x + y) % 2 == 0 { 255 } else { 0 };
        image::Rgba([200, 200, 200, a])
    });
    let tex = b.png_texture(&img, true);
    let mask = b.raw_material(json!({
        "name": "fence",
        "pbrMetallicRoughness": { "baseColorFactor": [0.5, 0.5, 0.5, 1.0],
            "baseColorTexture": { "index": tex }, "metallicFactor": 0.0 },
        "alphaMode": "MASK",
        "doubleSided": true,
    }));
    let q = [
        c(-2., 2., -2.),
        c(2., 2., -2.),
        c(2., 2., 2.),
        c(-2., 2., 2.),
    ];
    let white = [[1.0; 4]; 4];
    b.quad_with(
        q,
        c(0., 0., 0.),
        [[0., 0.], [1., 0.], [1., 1.], [0., 1.]],
        white,
    );
    let mask_mesh = b.finish_mesh(mask);
    let n1 = b.node(json!({ "mesh": floor_mesh }));
    let n2 = b.node(json!({ "mesh": mask_mesh }));
    let cam = b.camera(
        60f32.to_radians(),
        c(0.0, 1.5, 0.0),
        Quat::from_rotation_x(-FRAC_PI_2),
    );
    b.finish(&[n1, n2, cam])
}

/// Whether floor point (x, z) lies under an opaque cell, or `None` within
/// 5 cm of a cell edge. Texel (i, j) covers x ∈ −2 + 0.5 i.., z ∈ −2 + 0.5 j..
/// (u along +x, v along +z).
fn under_opaque(x: f32, z: f32) -> Option<bool> {
    let (u, v) = ((x + 2.0) / 0.5, (z + 2.0) / 0.5);
    let near_edge = |t: f32| (t - t.round()).abs() < 0.1;
    if near_edge(u) || near_edge(v) {
        return None;
    }
    Some((u.floor() as i32 + v.floor() as i32) % 2 == 0)
}

/// Mean of the lit and the shadowed floor pixels.
fn lit_and_shadowed(f: &Frame, scene: &Scene) -> (f32, f32) {
    // World space is relative to the scene's anchor (the bounds' centre).
    let w = scene.world(0.0);
    let cam = w.camera(None);
    let (floor, anchor) = (w.bounds.0.y, scene.anchor.as_vec3());
    let (mut lit, mut dark) = ((0.0, 0), (0.0, 0));
    for y in 0..f.height {
        for x in 0..f.width {
            let d = cam.direction(x as f32 + 0.5, y as f32 + 0.5, f.width, f.height);
            let t = (floor - cam.position.y) / d.y;
            let p = cam.position + d * t + anchor;
            let l = f.pixels[(y * f.width + x) as usize].y;
            match under_opaque(p.x, p.z) {
                Some(true) => dark = (dark.0 + l, dark.1 + 1),
                Some(false) => lit = (lit.0 + l, lit.1 + 1),
                None => {}
            }
        }
    }
    (lit.0 / lit.1 as f32, dark.0 / dark.1 as f32)
}

/// The alpha-masked plane casts its checkerboard on the floor, in the
/// reference and on the GPU; with the mask ignored the floor is all shadow.
#[test]
fn an_alpha_masked_plane_casts_its_checkerboard() {
    let sun = Sun {
        azimuth: 0.0,
        elevation: 90.0,
        irradiance: 3.0,
        color: Vec3::ONE,
    };
    let scene = lit(&checker_scene(), None, Some(sun));
    let direct = 0.5 / PI * 3.0;
    let r = reference(&scene, 32, 64);
    let g = accumulate(&scene, 32, 64, 1024, 4);
    for (name, f) in [("reference", &r), ("GPU", &g)] {
        let (l, d) = lit_and_shadowed(f, &scene);
        assert!(l > 5.0 * d, "{name}: lit {l}, shadowed {d}");
        assert!(
            (l - d - direct).abs() < 0.05 * direct,
            "{name}: lit − shadowed {} ≠ {direct}",
            l - d
        );
    }
    let (rl, rd) = lit_and_shadowed(&r, &scene);
    let (gl, gd) = lit_and_shadowed(&g, &scene);
    assert!(
        (gl / rl - 1.0).abs() < 0.03,
        "lit: GPU {gl}, reference {rl}"
    );
    assert!(
        (gd / rd - 1.0).abs() < 0.25,
        "shadowed: GPU {gd}, reference {rd}"
    );
}

/// COLOR_0 multiplies the base colour: a quad whose vertices are coloured
/// (1, 0.5, 0.25) under a uniform white sky reflects ρ × that colour.
#[test]
fn vertex_colours_multiply_the_base_colour() {
    let mut b = Builder::default();
    let m = b.material("coloured", Vec3::splat(0.8), Vec3::ZERO);
    let c = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    let col = [[1.0, 0.5, 0.25, 1.0]; 4];
    b.quad_with(
        [c(-1., -1.), c(1., -1.), c(1., 1.), c(-1., 1.)],
        Vec3::Y,
        [[0.0; 2]; 4],
        col,
    );
    let mesh = b.finish_mesh(m);
    let node = b.node(json!({ "mesh": mesh }));
    let cam = b.camera(
        30f32.to_radians(),
        Vec3::Y * 1.5,
        Quat::from_rotation_x(-FRAC_PI_2),
    );
    let scene = lit(&b.finish(&[node, cam]), Some(Sky::uniform(Vec3::ONE)), None);
    // 8-bit vertex colours: 0.5 and 0.25 are stored as 128/255 and 64/255.
    let want = 0.8 * Vec3::new(1.0, 128.0 / 255.0, 64.0 / 255.0);
    let r = channel_means(&reference(&scene, 8, 16));
    assert!(
        (r - want).abs().max_element() < 1e-3,
        "reference {r} ≠ {want}"
    );
    let g = channel_means(&accumulate(&scene, 16, 16, 128, 2));
    assert!(
        ((g - want) / want).abs().max_element() < 0.01,
        "GPU {g} ≠ {want}"
    );
}

/// A sun's beams aimed at a focus (`photons::Focus`) keep the flux they
/// carry: a 1 m cube on a 10 m ground under a sun 60° up, irradiance 2, no
/// sky; its top receives 2 · sin 60° = 1.732 W, which the first hits there
/// estimate as Σ π P / ρ over the paths. Unfocused, 0.55 % of the paths
/// land there; aimed at a sphere of 1.5 m around the cube, 9 %, and the
/// estimate keeps its mean. Measured: 1.749 (400 000 paths, 2 216 hits) and
/// 1.711 (100 000 aimed paths, 9 214 hits; 1 600 000 of them: 1.734).
/// Mutation: the beams' flux not divided by the mixture's density (the
/// whole disk's area kept) reads 29.1 and fails.
#[test]
fn aimed_beams_keep_their_flux() {
    use bounce::scene::emitters::Emitters;
    use bounce::vpl::photons::{self, Focus};
    let mut b = Builder::default();
    let m = b.material("grey", Vec3::splat(0.5), Vec3::ZERO);
    let v = Vec3::new;
    b.quad(
        [
            v(-5.0, 0.0, -5.0),
            v(5.0, 0.0, -5.0),
            v(5.0, 0.0, 5.0),
            v(-5.0, 0.0, 5.0),
        ],
        Vec3::Y,
    );
    let (lo, hi) = (-0.5f32, 0.5f32);
    b.block(
        [
            v(lo, 0.0, lo),
            v(hi, 0.0, lo),
            v(hi, 0.0, hi),
            v(lo, 0.0, hi),
        ],
        [
            v(lo, 1.0, lo),
            v(hi, 1.0, lo),
            v(hi, 1.0, hi),
            v(lo, 1.0, hi),
        ],
    );
    let mesh = b.finish_mesh(m);
    let node = b.node(json!({ "mesh": mesh }));
    let cam = b.camera(0.8, v(0.0, 3.0, 6.0), Quat::from_rotation_x(-0.4));
    let sun = Sun {
        azimuth: 20.0,
        elevation: 60.0,
        irradiance: 2.0,
        color: Vec3::ONE,
    };
    let scene = lit(&b.finish(&[node, cam]), None, Some(sun));
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let e = Emitters::new(&w);
    let want = 2.0 * 60f64.to_radians().sin();
    // The world is anchored at the centre of the bounds: the cube's centre.
    let focus = Focus {
        centre: Vec3::ZERO,
        radius: 1.5,
    };
    for (paths, f) in [(400_000, None), (100_000, Some(focus))] {
        let pool = photons::shoot_focused(&w, &bvh, &e, (paths, f), 11, 0);
        let top: Vec<_> = pool
            .candidates
            .iter()
            .filter(|c| c.bounce == 1 && (c.pos.y - 0.5).abs() < 1e-3 && c.normal.y > 0.9)
            .collect();
        let flux = top
            .iter()
            .map(|c| PI as f64 * c.power.x as f64 / 0.5)
            .sum::<f64>()
            / paths as f64;
        let sd = want / (top.len() as f64).sqrt();
        println!(
            "focus {f:?}: {} hits of {paths} paths, flux {flux:.4} (want {want:.4} ± {sd:.4})",
            top.len()
        );
        assert!(
            (flux - want).abs() < 4.0 * sd,
            "focus {f:?}: the cube's top receives {flux:.4} W against {want:.4}"
        );
        if f.is_some() {
            assert!(
                top.len() * 40 > paths,
                "aimed: only {} hits of {paths}",
                top.len()
            );
        }
    }
}

/// `sunlit_room` (the default sky and sun through a window with blinds;
/// most light paths land outside) at the defaults: one real-time frame's
/// energy over seeds 0–11 against the reference, with the automatic path
/// count, and with the paths fixed at their base (4 × N); the sky's and
/// sun's beams are aimed at the view (`photons::Focus`) in both. Measured at
/// 64 × 48: mean 0.988, spread (sd) 0.029, against 0.980 and 0.063 fixed:
/// the spread 0.46 ×. Mutation: the factor held at 1 makes both the same
/// (1 ×) and fails; with the focus off too (the code before both), both
/// read sd 0.43, one frame at 2.38.
#[test]
fn a_room_lit_through_a_window_gets_the_paths_it_needs() {
    let mut scene = bounce::scene::open("sunlit_room").unwrap();
    let _ = scene.apply_lighting(&Request {
        sky: None,
        sun: None,
        no_default: false,
    });
    let size = (64, 48);
    let truth = reference_image(&scene, size, 1024, 5).mean();
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let energy = |paths: Option<usize>| -> (f64, f64) {
        let r: Vec<f64> = (0..12)
            .map(|seed| {
                let s = Settings {
                    width: size.0,
                    height: size.1,
                    paths,
                    seed,
                    ..Settings::default()
                };
                let mut r = Renderer::new(gpu(), &scene, &world, s).expect("renderer");
                last_frame(&mut r, &world, &cam, 1).mean() / truth
            })
            .collect();
        let mean = r.iter().sum::<f64>() / 12.0;
        let sd = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 12.0).sqrt();
        println!("paths {paths:?}: energy {r:.3?}, mean {mean:.3}, sd {sd:.3}");
        (mean, sd)
    };
    let (mean, sd) = energy(None);
    let (_, sd_fixed) = energy(Some(4 * Settings::default().vpls));
    assert!(
        sd < 0.6 * sd_fixed,
        "one frame's energy spreads {sd:.3} (fixed paths: {sd_fixed:.3})"
    );
    assert!(
        (mean - 1.0).abs() < 0.08,
        "one frame's energy reads {mean:.3} of the reference"
    );
}
