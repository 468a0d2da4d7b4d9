//! Imperfect shadow maps (`render/ism.rs`, `--shadows ism|hybrid`): the
//! point set is uniform by area and follows animated nodes, and ISM
//! visibility accumulates close to the reference on the Cornell box.
//!
//! Thresholds were measured on lavapipe (figures in each test's comment)
//! and checked by mutation: each test fails with the part it guards broken.

mod common;

use bounce::frame::Frame;
use bounce::metrics;
use bounce::render::Settings;
use bounce::render::ism::{point_set_size, sample_points};
use bounce::render::settings::Visibility;
use bounce::scene::{Scene, open};
use common::*;
use glam::Vec3;

/// Two quads of 1 m² and 4 m², two triangles each: the share of points on
/// the large one is 0.8 (measured 0.7998 of 200 000; standard error 0.0009).
/// Mutation check: choosing triangles uniformly instead of by area gives
/// 0.5, and the bound ±0.005 (5.6 standard errors) fails it.
#[test]
fn points_are_sampled_by_area() {
    let quad = |o: Vec3, s: f32| {
        let (a, b, c, d) = (
            o,
            o + Vec3::X * s,
            o + Vec3::new(s, 0.0, s),
            o + Vec3::Z * s,
        );
        [[a, b, c], [a, c, d]]
    };
    let tris: Vec<[Vec3; 3]> =
        [quad(Vec3::ZERO, 1.0), quad(Vec3::new(5.0, 0.0, 0.0), 2.0)].concat();
    let pts = sample_points(&tris, 200_000, 3, &|_, _| false);
    assert_eq!(pts.len(), 200_000);
    let large = pts.iter().filter(|p| p.tri >= 2).count() as f64 / pts.len() as f64;
    eprintln!("share on the 4 m² quad: {large:.4}");
    assert!(
        (large - 0.8).abs() < 0.005,
        "share on the large quad {large:.4}, not 0.8"
    );
    // Every point lies on its triangle.
    for p in &pts[..1000] {
        assert!(p.b.x >= 0.0 && p.b.y >= 0.0 && p.b.x + p.b.y <= 1.0 + 1e-6);
    }
}

/// The animated Cornell box (its light and short block move): after a
/// frame at t = 0 and one at t = 2 s, the GPU's point positions equal the
/// CPU's from each time's triangles (to 10⁻⁵ m), and the points on the
/// moving block and light moved (1280 of 16 384). Mutation check: not
/// re-placing the points when the geometry moves (`geometry_moved` a no-op)
/// leaves the t = 0 positions, up to 0.09 m off at t = 2, and this fails.
#[test]
fn animated_nodes_move_their_points() {
    let _g = device();
    let scene = open("cornell_box_animated").unwrap();
    let s = Settings {
        width: 32,
        height: 24,
        vpls: 16,
        ism_points: 256,
        visibility: Visibility::Ism,
        ..Settings::default()
    };
    let mut r = renderer(&scene, &scene.world(0.0), s.clone());
    let mut moved = 0;
    let mut before: Option<Vec<Vec3>> = None;
    for t in [0.0, 2.0] {
        let world = scene.world(t);
        r.render(&world, &world.camera(None)).unwrap();
        let gpu = r.ism_points().unwrap();
        let cpu: Vec<Vec3> =
            sample_points(&world.triangles, point_set_size(256), s.seed, &|_, _| false)
                .iter()
                .map(|p| p.position(&world.triangles))
                .collect();
        assert_eq!(gpu.len(), cpu.len());
        let worst = gpu
            .iter()
            .zip(&cpu)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 1e-5,
            "at t = {t}: GPU points up to {worst} m off the CPU's"
        );
        if let Some(b) = &before {
            moved = gpu
                .iter()
                .zip(b)
                .filter(|(a, b)| a.distance(**b) > 1e-3)
                .count();
        }
        before = Some(gpu);
    }
    eprintln!("points moved: {moved}");
    assert!(
        moved > 100,
        "only {moved} points moved with the animated nodes"
    );
}

fn accumulated(scene: &Scene, v: Visibility, points: u32, size: (u32, u32)) -> Frame {
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let mut r = renderer(
        scene,
        &world,
        Settings {
            width: size.0,
            height: size.1,
            vpls: 256,
            accumulate: true,
            visibility: v,
            ism_points: points,
            ..Settings::default()
        },
    );
    last_frame(&mut r, &world, &cam, 64)
}

/// `--shadows ism` accumulated (64 frames of 256 VPLs, 48×36, the default
/// clamp with compensation) against the reference (2048 spp), beside exact
/// hemicubes. Measured with the default 8192 points a map: relMSE exact
/// 0.0054, ism 0.0056 (1.02×), mean ratio ism 0.980 (exact 0.989). With
/// 2048 points, where a map has holes for pull-push to fill: relMSE 0.0101
/// (1.86×), and in the darkest fifth of the reference's lit pixels (the
/// shadows behind and beside the blocks) 1.18 of the reference's light
/// (exact 1.15: its own contact leak, see docs/visibility.md). Bounds: at 8192 points
/// relMSE ≤ 1.5 × exact's and the mean within 2.5 %; at 2048 relMSE ≤
/// 2.2 × exact's and the dark region ≤ 1.25. Mutation checks: the depth
/// bias removed (`bias = 0` in `vpl_term`: acne) darkens the mean to 0.965;
/// pull-push off (no `push` dispatches: holes read as lit) gives relMSE
/// 2.67 × exact's and a dark region of 1.32 at 2048 points. Both fail.
#[test]
fn ism_accumulates_close_to_the_reference() {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let size = (48, 36);
    let (world, bvh) = world_and_bvh(&scene, 0.0);
    let rs = bounce::reference::Settings {
        width: size.0,
        height: size.1,
        spp: 2048,
        seed: 91,
        ..Default::default()
    };
    let truth = bounce::reference::render(&world, &bvh, &rs, &|| {}).unwrap();
    let exact = accumulated(&scene, Visibility::Exact, 8192, size);
    let e_exact = metrics::relmse(&exact, &truth).unwrap();
    // The darkest fifth of the pixels that reflect light (the emitter's
    // pixels are the brightest, never among them).
    let mut lum: Vec<(f32, usize)> = truth
        .pixels
        .iter()
        .enumerate()
        .filter(|(_, p)| p.max_element() > 0.0)
        .map(|(i, p)| (p.x + p.y + p.z, i))
        .collect();
    lum.sort_by(|a, b| a.0.total_cmp(&b.0));
    let dark: Vec<usize> = lum[..lum.len() / 5].iter().map(|&(_, i)| i).collect();
    let sum = |f: &Frame| {
        dark.iter()
            .map(|&i| f.pixels[i].element_sum() as f64)
            .sum::<f64>()
    };
    for (points, max_rel, max_dark) in [(8192, 1.5, f64::INFINITY), (2048, 2.2, 1.25)] {
        let ism = accumulated(&scene, Visibility::Ism, points, size);
        let e = metrics::relmse(&ism, &truth).unwrap();
        let ratio = ism.mean() / truth.mean();
        let dark_ratio = sum(&ism) / sum(&truth);
        eprintln!(
            "{points} points: relMSE ism {e:.4}, exact {e_exact:.4} ({:.2}×); mean ratio {ratio:.3} (exact {:.3}); dark region {dark_ratio:.3} (exact {:.3})",
            e / e_exact,
            exact.mean() / truth.mean(),
            sum(&exact) / sum(&truth)
        );
        assert!(
            e <= max_rel * e_exact,
            "{points} points: relMSE {e:.4}, exact {e_exact:.4}"
        );
        assert!(
            dark_ratio <= max_dark,
            "{points} points: dark region {dark_ratio:.3}"
        );
        if points == 8192 {
            assert!((ratio - 1.0).abs() < 0.025, "mean ratio {ratio:.3}");
        }
    }
}

/// Resources replaced between frames are bound afresh by every pass that
/// reads them. A renderer that draws a frame with exact hemicubes for all
/// 511 VPLs and is then switched to `hybrid` (its imperfect maps grow from
/// nothing to 447 while the VPL chunks, the atlas and the targets stay)
/// draws the same frame, bit for bit, as one made for `hybrid` from the
/// start. K = 1, so that pixels by the blocks overflow their edge slots and
/// the edges pass re-gathers them through the imperfect maps. Kept maps
/// off: kept, the first frame's hemicubes would stay in their places in
/// the atlas, and their lookups round differently in the last bit.
///
/// Before bind groups were keyed by the resources they bind, the edges
/// pass's key shifted the ISM generation out of its u64 and kept a bind
/// group on the replaced maps: on e861288's code this test fails, with
/// 1 435 of 4 096 pixels different at 64² (measured on lavapipe).
#[test]
fn replaced_resources_are_never_read_stale() {
    let _g = device();
    let (scene, world, camera) = at_rest("cornell_box");
    let s = |visibility| Settings {
        width: 64,
        height: 64,
        vpls: 511,
        interleave: 1,
        visibility,
        keep_maps: false,
        ..Settings::default()
    };
    let mut switched = renderer(&scene, &world, s(Visibility::Exact));
    switched.render(&world, &camera).unwrap();
    switched.apply(&s(Visibility::Hybrid)).unwrap();
    let a = switched.render(&world, &camera).unwrap();
    let b = renderer(&scene, &world, s(Visibility::Hybrid))
        .render(&world, &camera)
        .unwrap();
    assert_eq!((a.stats.sources.ism, b.stats.sources.ism), (447, 447));
    let differ = a
        .image
        .pixels
        .iter()
        .zip(&b.image.pixels)
        .filter(|(p, q)| p != q)
        .count();
    assert_eq!(
        differ, 0,
        "{differ} pixels differ after the maps were replaced"
    );
}
