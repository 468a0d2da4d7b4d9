//! The reference path tracer against analytic answers. Each test fails if the
//! tracer is off by a constant factor or drops (or adds) a bounce.

mod common;

use bounce::frame::Frame;
use bounce::reference::{self, Estimator, Settings};
use bounce::scene::generate::{self, Builder};
use bounce::scene::{Scene, open};
use common::*;
use glam::{Quat, Vec3};
use serde_json::json;
use std::f32::consts::PI;

fn render(scene: &Scene, s: &Settings) -> Frame {
    let (w, bvh) = world_and_bvh(scene, 0.0);
    let img = reference::render(&w, &bvh, s, &|| {}).unwrap();
    assert!(img.is_finite(), "the image has NaN or Inf");
    img
}

fn settings(size: u32, spp: u32, seed: u64) -> Settings {
    Settings {
        width: size,
        height: size,
        spp,
        seed,
        ..Settings::default()
    }
}

/// Every pixel of the furnace sees radiance E / (1 − ρ).
#[test]
fn furnace_matches_the_analytic_answer() {
    for rho in [0.5f32, 0.9] {
        let scene = scene_from(&generate::furnace(rho, 1.0));
        let img = render(&scene, &settings(32, 128, 1));
        let expected = 1.0 / (1.0 - rho as f64);
        let rel = (img.mean() - expected).abs() / expected;
        assert!(
            rel < 0.01,
            "ρ = {rho}: mean {} against {expected} ({:.2}% off)",
            img.mean(),
            rel * 100.0
        );
    }
}

/// Truncated at k bounces the furnace gives Σ_{i ≤ k} ρⁱ: a dropped or an
/// extra bounce shows at once.
#[test]
fn furnace_bounce_count_is_exact() {
    let rho = 0.5f32;
    let scene = scene_from(&generate::furnace(rho, 1.0));
    for k in 0..4u32 {
        let s = Settings {
            max_bounces: Some(k),
            ..settings(16, 64, 2)
        };
        let img = render(&scene, &s);
        let expected: f64 = (0..=k).map(|i| (rho as f64).powi(i as i32)).sum();
        let rel = (img.mean() - expected).abs() / expected;
        assert!(
            rel < 0.005,
            "{k} bounces: mean {} against {expected}",
            img.mean()
        );
    }
}

/// The furnace moved 10⁴ units from the origin still gives E / (1 − ρ).
#[test]
fn furnace_far_from_the_origin() {
    let text = generate::furnace(0.5, 1.0);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let shift = [1.0e4f32, -2.0e4, 3.0e4];
    for node in v["nodes"].as_array_mut().unwrap() {
        let t = node
            .get("translation")
            .and_then(|t| serde_json::from_value::<[f32; 3]>(t.clone()).ok())
            .unwrap_or([0.0; 3]);
        node["translation"] = json!([t[0] + shift[0], t[1] + shift[1], t[2] + shift[2]]);
    }
    let scene = scene_from(&v.to_string());
    let img = render(&scene, &settings(16, 128, 3));
    assert!((img.mean() - 2.0).abs() / 2.0 < 0.01, "mean {}", img.mean());
}

/// The reference does not depend on where the scene's coordinates put it:
/// the Cornell box (x, y, z ≥ 0 in its file) moved so that every coordinate
/// plane cuts it, renders the same image with the same seed: relMSE 5e-11
/// against the unmoved box, the rounding of the moved coordinates (bound
/// 1e-6). Mutation check: with the previous ray-origin offset
/// (per-component, 128× larger within 1/32 of zero) the blocks' slanted
/// faces started rays behind themselves where x ≈ 0, a dark line through
/// the image: relMSE 5.0e-3 here (and a mean 0.6 % low at 256 spp), so this
/// test failed.
#[test]
fn reference_does_not_depend_on_where_the_scene_sits() {
    let world = open("cornell_box").unwrap().world(0.0);
    let moved = |o: Vec3| {
        let mut w = world.clone();
        for t in &mut w.triangles {
            *t = t.map(|v| v + o);
        }
        for l in &mut w.lights {
            l.position += o;
        }
        for c in &mut w.cameras {
            c.position += o;
        }
        w.bounds = (w.bounds.0 + o, w.bounds.1 + o);
        w
    };
    let image = |w: &bounce::scene::World| {
        let bvh = w.bvh();
        reference::render(w, &bvh, &settings(32, 32, 12), &|| {}).unwrap()
    };
    let at_rest = image(&world);
    let centre = world.bounding_sphere().0;
    for o in [-centre, Vec3::new(-centre.x, 0.0, 0.0)] {
        let img = image(&moved(o));
        let e = bounce::metrics::relmse(&img, &at_rest).unwrap();
        let ratio = img.mean() / at_rest.mean();
        assert!(
            e < 1e-6 && (ratio - 1.0).abs() < 1e-4,
            "moved by {o}: relMSE {e:.2e} against the unmoved box, mean ratio {ratio:.4}"
        );
    }
}

/// A 20 m × 20 m plane of albedo ρ under `light` (a node JSON), seen from
/// straight above by a narrow camera.
fn plane_scene(rho: f32, light: serde_json::Value, light_node: serde_json::Value) -> Scene {
    let mut b = Builder::default();
    let m = b.material("plane", Vec3::splat(rho), Vec3::ZERO);
    let s = 10.0;
    b.square(s, 0.0, Vec3::Y);
    let mesh = b.finish_mesh(m);
    let plane = b.node(json!({ "mesh": mesh }));
    let l = b.light(light);
    let mut ln = light_node;
    ln["extensions"] = json!({ "KHR_lights_punctual": { "light": l } });
    let ln = b.node(ln);
    let down = Quat::from_rotation_x(-PI / 2.0);
    let cam = b.camera(60f32.to_radians(), Vec3::new(0.0, 3.0, 0.0), down);
    scene_from(&b.finish(&[plane, ln, cam]))
}

/// The analytic image: for each pixel, the mean over an 8×8 grid of film
/// points of `f(point on the plane y = 0)`, and the spread (max − min) of
/// those 64 values. `f` takes the file's coordinates; the world is relative
/// to the scene's anchor, so the plane and the points are shifted by it.
fn analytic(scene: &Scene, size: u32, f: impl Fn(Vec3) -> f32) -> Vec<(f32, f32)> {
    let cam = scene.world(0.0).camera(None);
    let anchor = scene.anchor.as_vec3();
    let mut out = Vec::new();
    for y in 0..size {
        for x in 0..size {
            let (mut sum, mut lo, mut hi) = (0.0, f32::INFINITY, 0.0f32);
            for j in 0..64 {
                let (u, v) = ((j % 8) as f32 + 0.5, (j / 8) as f32 + 0.5);
                let d = cam.direction(x as f32 + u / 8.0, y as f32 + v / 8.0, size, size);
                let t = (-anchor.y - cam.position.y) / d.y;
                let v = f(cam.position + d * t + anchor);
                sum += v;
                lo = lo.min(v);
                hi = hi.max(v);
            }
            out.push((sum / 64.0, hi - lo));
        }
    }
    out
}

/// Compares a rendered image with the analytic one. The image mean must
/// match to 0.5 %. Each pixel where the light varies by less than 20 % across
/// the pixel must match to 3 %: the renderer box-filters with random film
/// positions, so its noise there is below 0.2/√12/√spp (0.4 % at 256 spp) and
/// 3 % is a margin of seven standard deviations. Where the analytic value is 0
/// the image must be black.
fn assert_matches(img: &Frame, expected: &[(f32, f32)], channel_scale: Vec3, what: &str) {
    let mut worst = 0.0f32;
    let mut checked = 0;
    let (mut sum_img, mut sum_exp) = (0.0f64, 0.0f64);
    let peak = expected.iter().map(|e| e.0).fold(0.0, f32::max);
    for (p, &(e, spread)) in img.pixels.iter().zip(expected) {
        let e3 = channel_scale * e;
        sum_img += (p.x + p.y + p.z) as f64;
        sum_exp += (e3.x + e3.y + e3.z) as f64;
        if e > 0.0 && spread < 0.2 * e {
            worst = worst.max(((*p - e3).abs() / e3).max_element());
            checked += 1;
        } else if e == 0.0 {
            assert!(
                p.max_element() < 1e-3 * peak,
                "{what}: light where none should be"
            );
        }
    }
    let mean_rel = ((sum_img - sum_exp) / sum_exp).abs();
    assert!(
        mean_rel < 0.005,
        "{what}: image mean is {:.3}% off",
        mean_rel * 100.0
    );
    assert!(checked >= 200, "{what}: too few smooth pixels ({checked})");
    assert!(
        worst < 0.03,
        "{what}: worst pixel is {:.2}% off",
        worst * 100.0
    );
}

#[test]
fn point_light_over_a_plane() {
    let (rho, i, h) = (0.5f32, Vec3::new(4.0, 2.0, 1.0), 1.0f32);
    let scene = plane_scene(
        rho,
        json!({ "type": "point", "color": [1.0, 0.5, 0.25], "intensity": 4.0 }),
        json!({ "translation": [0.3, h, -0.2] }),
    );
    let img = render(&scene, &settings(64, 256, 4));
    let lp = Vec3::new(0.3, h, -0.2);
    // L = ρ/π · I cos θ / d², cos θ = h / d.
    let expected = analytic(&scene, 64, |p| {
        let d2 = (lp - p).length_squared();
        rho / PI * h / d2.sqrt() / d2
    });
    assert_matches(&img, &expected, i, "point light");
}

#[test]
fn spot_light_over_a_plane() {
    let (rho, h) = (0.8f32, 1.5f32);
    let (inner, outer) = (0.3f32, 0.6f32);
    let down = Quat::from_rotation_x(-PI / 2.0);
    let scene = plane_scene(
        rho,
        json!({ "type": "spot", "color": [1.0, 1.0, 1.0], "intensity": 3.0,
                "spot": { "innerConeAngle": inner, "outerConeAngle": outer } }),
        json!({ "translation": [0.0, h, 0.0], "rotation": down.to_array() }),
    );
    let img = render(&scene, &settings(64, 256, 5));
    let expected = analytic(&scene, 64, |p| {
        let d = Vec3::new(0.0, h, 0.0) - p;
        let dist = d.length();
        let cos = h / dist;
        let t = ((cos - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0);
        rho / PI * 3.0 * t * t * cos / (dist * dist)
    });
    assert_matches(&img, &expected, Vec3::ONE, "spot light");
}

/// Directional light at grazing incidence (85° from the normal).
#[test]
fn grazing_directional_light() {
    let rho = 0.7f32;
    let theta = 85f32.to_radians();
    // The light points along its node's −Z; tilt it to hit the plane at θ.
    let rot = Quat::from_rotation_x(-(PI / 2.0 - theta));
    let scene = plane_scene(
        rho,
        json!({ "type": "directional", "intensity": 2.0 }),
        json!({ "rotation": rot.to_array() }),
    );
    let w = scene.world(0.0);
    assert!((w.lights[0].direction.dot(Vec3::NEG_Y) - theta.cos()).abs() < 1e-5);
    let img = render(&scene, &settings(16, 16, 6));
    let expected = analytic(&scene, 16, |_| rho / PI * 2.0 * theta.cos());
    assert_matches(&img, &expected, Vec3::ONE, "grazing directional light");
}

/// A 1 mm² emitter of radiance 10⁶ behaves like a point light of intensity
/// L·A (to within the small-source approximation), with no NaN or Inf.
#[test]
fn tiny_bright_emitter() {
    let (rho, h, half, le) = (0.5f32, 1.0f32, 0.0005f32, 1.0e6f32);
    let mut b = Builder::default();
    let m = b.material("plane", Vec3::splat(rho), Vec3::ZERO);
    let s = 10.0;
    b.square(s, 0.0, Vec3::Y);
    let plane_mesh = b.finish_mesh(m);
    let lm = b.material("lamp", Vec3::ZERO, Vec3::splat(le));
    b.square(half, h, Vec3::ZERO);
    let lamp_mesh = b.finish_mesh(lm);
    let plane = b.node(json!({ "mesh": plane_mesh }));
    let lamp = b.node(json!({ "mesh": lamp_mesh }));
    let cam = b.camera(
        60f32.to_radians(),
        Vec3::new(0.0, 3.0, 0.0),
        Quat::from_rotation_x(-PI / 2.0),
    );
    let scene = scene_from(&b.finish(&[plane, lamp, cam]));
    let img = render(&scene, &settings(64, 256, 7));
    let area = (2.0 * half) * (2.0 * half);
    // E = L A cos θ_l cos θ_s / d² = L A h² / d⁴ for a downward-facing lamp.
    let expected = analytic(&scene, 64, |p| {
        let d2 = (Vec3::new(0.0, h, 0.0) - p).length_squared();
        rho / PI * le * area * h * h / (d2 * d2)
    });
    // The camera also sees the lamp itself in one pixel; leave that pixel out.
    let mut img = img;
    let mut exp = expected;
    for (p, e) in img.pixels.iter_mut().zip(exp.iter_mut()) {
        if p.x > 1e3 {
            *p = Vec3::ZERO;
            *e = (0.0, 0.0);
        }
    }
    assert_matches(&img, &exp, Vec3::ONE, "tiny emitter");
}

/// A single-sided wall between a light and the camera lets no light through.
#[test]
fn thin_walls_do_not_leak() {
    let scene = plane_scene(
        0.5,
        json!({ "type": "point", "intensity": 10.0 }),
        json!({ "translation": [0.0, -1.0, 0.0] }),
    );
    // The light is below the plane, the camera above it.
    let img = render(&scene, &settings(16, 8, 8));
    assert!(
        img.pixels.iter().all(|p| *p == Vec3::ZERO),
        "light leaked through the plane"
    );
}

#[test]
fn a_scene_without_light_renders_black() {
    let scene = bounce::scene::load_file(&samples_dir().join("Box.gltf")).unwrap();
    let img = render(&scene, &settings(8, 4, 9));
    assert!(img.pixels.iter().all(|p| *p == Vec3::ZERO));
}

#[test]
fn rendering_is_deterministic_per_seed() {
    let scene = open("cornell_box").unwrap();
    let a = render(&scene, &settings(16, 4, 10));
    let b = render(&scene, &settings(16, 4, 10));
    let c = render(&scene, &settings(16, 4, 11));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

/// NEE with MIS and plain BSDF sampling are two estimators of the same
/// integral: they agree only if light sampling's density, the MIS weights and
/// the emitter's units are right.
#[test]
fn mis_agrees_with_bsdf_sampling_on_the_cornell_box() {
    let scene = open("cornell_box").unwrap();
    // (bounces, MIS spp and seed, BSDF-only spp and seed): all light, then
    // direct light alone (one bounce), where a wrong NEE weight shows most.
    let means = |(bounces, (spp, seed), (bsdf_spp, bsdf_seed)): (Option<u32>, _, _)| {
        let mis = render(
            &scene,
            &Settings {
                max_bounces: bounces,
                ..settings(32, spp, seed)
            },
        );
        let bsdf = render(
            &scene,
            &Settings {
                max_bounces: bounces,
                estimator: Estimator::BsdfOnly,
                ..settings(32, bsdf_spp, bsdf_seed)
            },
        );
        let rel = (mis.mean() - bsdf.mean()).abs() / bsdf.mean();
        assert!(
            rel < 0.02,
            "{bounces:?} bounces: MIS mean {} against BSDF-only mean {}",
            mis.mean(),
            bsdf.mean()
        );
        mis
    };
    let mis = means((None, (256, 12), (1024, 13)));
    let d_mis = means((Some(1), (64, 14), (1024, 15)));
    // Indirect light is a real share of the image: 27 % on top of direct light
    // as measured here, so a tracer that drops every bounce after the first fails.
    assert!(
        mis.mean() > 1.15 * d_mis.mean(),
        "{} vs {}",
        mis.mean(),
        d_mis.mean()
    );
}

/// The error against a long run falls as 1/√spp: ×4 samples halve it.
/// The error is √relMSE: plain RMSE is dominated by the few pixels on the
/// light's edge, which makes it too noisy a statistic to show a rate (over six
/// seeds its ×4 ratios ranged from 1.2 to 4.8; √relMSE's from 1.8 to 2.2).
#[test]
fn cornell_box_error_falls_at_the_monte_carlo_rate() {
    let scene = open("cornell_box").unwrap();
    let size = 32;
    let truth = render(&scene, &settings(size, 4096, 100));
    let errs: Vec<f64> = [32u32, 128, 512]
        .iter()
        .enumerate()
        .map(|(i, &spp)| {
            bounce::metrics::relmse(
                &render(&scene, &settings(size, spp, 200 + i as u64)),
                &truth,
            )
            .unwrap()
            .sqrt()
        })
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        // Expected 1.98 and 1.92 once the reference's own noise is counted.
        assert!(
            (1.6..2.4).contains(&ratio),
            "errors {errs:?}: ratio {ratio:.3}"
        );
    }
    let ratio = errs[0] / errs[2];
    assert!(
        (3.3..4.6).contains(&ratio),
        "errors {errs:?}: 16× the samples gave ratio {ratio:.3}, expected 3.8"
    );
}

/// A reference sequence's noise stays put where the frames' paths do: each
/// sample draws its own stream, keyed by pixel and index (common random
/// numbers), so the flicker tests' references add little TE of their own.
/// Two sequences of `family:1` with its camera moving (seeds 1 and 2):
/// the noise of the frame-to-frame change, mean |ΔA − ΔB|, against one
/// frame's, mean |A − B|. Independent noise every frame would give about
/// √2. Measured: 0.414. Mutation: one stream per pixel, shared by its
/// samples (the samples after a path whose length changed draw shifted
/// numbers, as before 2026-12-24), gives 0.557, and fails.
#[test]
fn a_reference_sequence_keeps_its_noise_still() {
    let scene = open("family:1:camera").unwrap();
    let frames = |seed: u64| -> Vec<Frame> {
        (0..3)
            .map(|i| {
                let (w, bvh) = world_and_bvh(&scene, i as f32 / 12.0);
                let s = Settings {
                    width: 48,
                    height: 36,
                    box_filter: false,
                    ..settings(48, 64, seed)
                };
                reference::render(&w, &bvh, &s, &|| {}).unwrap()
            })
            .collect()
    };
    let (a, b) = (frames(1), frames(2));
    // The change's noise is B's TE against A (`metrics::flicker`); one
    // frame's is the same sum of |A_t − B_t| over the same steps and pixels.
    let change = bounce::metrics::flicker::temporal_error(&b, Some(&a)).unwrap();
    let mean_a = a.iter().map(|f| f.mean()).sum::<f64>() / a.len() as f64;
    let frame = (1..a.len())
        .map(|t| {
            let d: f64 = (a[t].pixels.iter().zip(&b[t].pixels))
                .map(|(x, y)| (*x - *y).abs().element_sum() as f64)
                .sum();
            d / (3 * a[t].pixels.len()) as f64 / mean_a
        })
        .sum::<f64>()
        / (a.len() - 1) as f64;
    let r = change / frame;
    eprintln!("the change's noise over one frame's: {r:.3}");
    assert!(
        r < 0.48,
        "a reference sequence's noise moves from frame to frame: {r:.3}"
    );
}
