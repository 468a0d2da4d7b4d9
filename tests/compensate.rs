//! Bias compensation (`render/compensate.rs`): the clamped real-time image
//! keeps the light the clamp removes, accumulation with the default clamp
//! converges at the Monte Carlo rate, and nothing turns NaN or Inf.
//!
//! Every threshold below was measured on lavapipe (the figures are in each
//! test's comment) and checked by mutation: with compensation off, and with
//! each part of the estimator broken, the test fails.

mod common;

use bounce::frame::Frame;
use bounce::metrics;
use bounce::render::Settings;
use bounce::scene::{Scene, open};
use common::*;

/// The last of `frames` frames (the running mean when accumulating).
fn render(scene: &Scene, s: Settings, frames: u32, checkpoints: &[u32]) -> Vec<Frame> {
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let mut r = renderer(scene, &scene.world(0.0), s);
    let mut out = Vec::new();
    for i in 1..=frames {
        let img = r.render(&world, &cam).unwrap().image;
        assert!(img.is_finite(), "NaN or Inf in frame {i}");
        if checkpoints.contains(&i) {
            out.push(img);
        }
    }
    out
}

/// `tiny_lamp` and its reference at 96×72 (1024 spp).
fn tiny_lamp() -> (Scene, Frame) {
    let scene = open("tiny_lamp").unwrap();
    let truth = reference_image(&scene, (96, 72), 1024, 77);
    (scene, truth)
}

/// `tiny_lamp`'s energy: one real-time frame at the reference's size for
/// each of seeds 0–11 under `settings` (size and seed set here), each
/// frame's mean over the reference's.
fn tiny_lamp_ratios((scene, truth): &(Scene, Frame), settings: Settings) -> Vec<f64> {
    let size = (truth.width, truth.height);
    (0..12)
        .map(|seed| {
            let s = Settings {
                width: size.0,
                height: size.1,
                seed,
                ..settings.clone()
            };
            render(scene, s, 1, &[1])[0].mean() / truth.mean()
        })
        .collect()
}

/// `tiny_lamp` (a 2 × 2 cm emitter of radiance 20 000 30 cm above the
/// floor, by a block in a corner): one real-time frame at the defaults
/// (clamp 100, compensation, K = 4, MH, 256 VPLs) at 96×72, mean over
/// twelve seeds, against the reference. Measured: compensation on 0.981
/// (seeds 0.958 to 1.006: one compensation ray per pixel on a fixed
/// pattern is most of the spread; standard error of the mean 0.005); off
/// 0.736 — the clamp drops a quarter of the light. Mutations: compensation
/// off 0.736; no emitted (next-event) residual 0.803; no reflected steps
/// (`STEPS` = 0) 0.880. The bound ±4 % is four standard errors from the
/// measured mean and excludes every mutation.
#[test]
fn compensation_keeps_the_light_of_a_tiny_bright_lamp() {
    let _g = device();
    let lamp = tiny_lamp();
    let ratio = |compensate: bool| -> f64 {
        let ratios = tiny_lamp_ratios(
            &lamp,
            Settings {
                compensate,
                ..Settings::default()
            },
        );
        eprintln!("compensate {compensate}: ratios {ratios:?}");
        ratios.iter().sum::<f64>() / ratios.len() as f64
    };
    let on = ratio(true);
    let off = ratio(false);
    eprintln!("energy ratio: compensation on {on:.4}, off {off:.4}");
    assert!(
        (on - 1.0).abs() < 0.04,
        "compensated energy ratio {on:.4}: the clamp's light is not put back"
    );
    // The scene is one where compensation matters: without it, the
    // bound fails (this is the test's own mutation, run every time).
    assert!(
        off < 0.9,
        "uncompensated ratio {off:.4}: the scene no longer tests the clamp"
    );
}

/// The emitters' light by rays (`--emitters rays`, the default while
/// accumulating) on `tiny_lamp`, real time as above (12 seeds, 96×72): the
/// direct pass's rays with the clamped term, the compensation's first step
/// putting back what the clamp leaves out, and its later points taking the
/// emitters' whole light, with the bounce-0 VPLs left out of the photons.
/// Measured: 0.982 (seeds 0.945 to 1.038; VPLs 0.981). Mutations: the
/// bounce-0 VPLs kept as well 1.18; no residual at the first step 0.84;
/// the later points taking only the residual 0.951; each fails the ±4 %
/// bound.
#[test]
fn the_emitters_light_by_rays_keeps_the_energy() {
    use bounce::render::settings::EmitterLight;
    let _g = device();
    let ratios = tiny_lamp_ratios(
        &tiny_lamp(),
        Settings {
            emitters: EmitterLight::Rays,
            ..Settings::default()
        },
    );
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    eprintln!("emitters by rays: energy ratio {mean:.4}, seeds {ratios:?}");
    assert!((mean - 1.0).abs() < 0.04, "energy ratio {mean:.4}");
}

/// The pixels of `a` (and `b`, the same view) away from the image border,
/// emitters and edges: no pixel within one of it sees an emitter (radiance
/// above 1) and the 3×3 neighbourhood's brightest pixel is less than twice
/// its darkest. At silhouettes and the emitter's rim, accumulated frames
/// sample coverage with one random sub-pixel jitter per frame, shared by
/// all pixels, against the reference's box filter: a bright rim's error
/// there outweighs the light transport this test is about.
fn interior(a: &Frame, b: &Frame) -> Vec<bool> {
    let (w, h) = (a.width as i32, a.height as i32);
    let lum = |i: usize| (a.pixels[i] + b.pixels[i]).element_sum() as f64;
    let hot = |i: usize| a.pixels[i].max_element().max(b.pixels[i].max_element()) > 1.0;
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                return false;
            }
            let around =
                (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| ((y + dy) * w + x + dx) as usize));
            let (lo, hi) = around.clone().fold((f64::INFINITY, 0f64), |(lo, hi), j| {
                (lo.min(lum(j)), hi.max(lum(j)))
            });
            !around.clone().any(hot) && hi < 2.0 * lo
        })
        .collect()
}

/// Accumulation with the clamp on and compensation converges to the
/// reference at the Monte Carlo rate: relMSE ∝ frames^s with s ≤ −0.7
/// between 16 and 256 frames. Cornell box, 48×36, 256 VPLs, K = 1, the
/// clamp at 10 (ten times the default's strength, so that the bias it
/// leaves without compensation stands far above 256 frames' noise; at the
/// default it costs the Cornell box 0.5 %). relMSE is over the interior
/// pixels, against the mean of two 1024-spp references, less that mean's
/// own noise (a quarter of the two references' relMSE to each other,
/// 3·10⁻⁴, larger than the error left after 256 frames). Measured: s =
/// −0.81 (relMSE 2.1·10⁻³ → 2.2·10⁻⁴). With compensation off, s = −0.04:
/// the clamp's bias floors it at 0.010, and the test fails (run here
/// every time). Mutation: the compensation's random numbers frozen across
/// accumulated frames (as in real time) give s = +0.01 at relMSE 0.020.
#[test]
fn accumulation_with_compensation_converges_at_the_monte_carlo_rate() {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let size = (48, 36);
    let (a, b) = (
        reference_image(&scene, size, 1024, 1),
        reference_image(&scene, size, 1024, 2),
    );
    let mask = interior(&a, &b);
    let truth = Frame::from_pixels(
        size.0,
        size.1,
        a.pixels
            .iter()
            .zip(&b.pixels)
            .map(|(x, y)| 0.5 * (*x + *y))
            .collect(),
    );
    let noise = metrics::relmse_masked(&a, &b, &mask).unwrap() / 4.0;
    eprintln!(
        "{} interior pixels; the reference's own relMSE {noise:.3e}",
        mask.iter().filter(|m| **m).count()
    );
    let slope = |compensate: bool| -> (f64, Vec<f64>) {
        let s = Settings {
            width: size.0,
            height: size.1,
            vpls: 256,
            clamp: 10.0,
            accumulate: true,
            interleave: 1,
            compensate,
            ..Settings::default()
        };
        let imgs = render(&scene, s, 256, &[16, 256]);
        let e: Vec<f64> = imgs
            .iter()
            .map(|i| metrics::relmse_masked(i, &truth, &mask).unwrap() - noise)
            .collect();
        ((e[1].max(1e-12) / e[0]).ln() / 16f64.ln(), e)
    };
    let (on, e_on) = slope(true);
    eprintln!("compensation on: relMSE {e_on:?}, slope {on:.3}");
    assert!(
        on <= -0.7,
        "relMSE slope {on:.3} between 16 and 256 frames ({e_on:?}): a bias floors it"
    );
    let (off, e_off) = slope(false);
    eprintln!("compensation off: relMSE {e_off:?}, slope {off:.3}");
    assert!(
        off > -0.7,
        "the fixed clamp's bias no longer shows: slope {off:.3}"
    );
}

/// No NaN or Inf, real time and accumulating, at K = 1 and 4: receivers
/// on an emitter that lies in a wall's plane (the bounce-0 VPLs and the
/// next-event points sit on the receivers, at distance 0 up to the ray
/// offset), and a floor of albedo 0. A robustness check, not an accuracy
/// one, and not shown to fail by mutation: with the shader's explicit
/// guards removed (the finite() filter, the d² > 0 tests, the G > g_max
/// test before the weight) it still passed, because every value that could
/// be NaN there meets a comparison that rejects it first.
#[test]
fn compensation_stays_finite_at_singular_receivers() {
    let _g = device();
    use bounce::scene::generate::Builder;
    use glam::{Quat, Vec3};
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.8), Vec3::ZERO);
    let black = b.material("black", Vec3::ZERO, Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::splat(0.8), Vec3::splat(5000.0));
    let c = Vec3::new(1.0, 1.0, 1.0);
    let v = Vec3::new;
    // Walls and ceiling, the floor black, and a 10 cm emitter in the
    // plane of the back wall (z = 0), overlapping it; each quad faces c.
    let mut mesh = |quads: &[[[f32; 3]; 4]], material| {
        for q in quads {
            b.quad(q.map(Vec3::from), c);
        }
        b.finish_mesh(material)
    };
    let (o, t) = (0.0, 2.0);
    let walls = mesh(
        &[
            [[o, o, o], [t, o, o], [t, t, o], [o, t, o]],
            [[o, o, o], [o, t, o], [o, t, t], [o, o, t]],
            [[t, o, o], [t, t, o], [t, t, t], [t, o, t]],
            [[o, t, o], [t, t, o], [t, t, t], [o, t, t]],
        ],
        white,
    );
    let floor = mesh(&[[[o, o, o], [t, o, o], [t, o, t], [o, o, t]]], black);
    let e = 0.1;
    let light = mesh(&[[[o, o, o], [e, o, o], [e, e, o], [o, e, o]]], lamp);
    let roots = vec![
        b.node(serde_json::json!({ "mesh": walls })),
        b.node(serde_json::json!({ "mesh": floor })),
        b.node(serde_json::json!({ "mesh": light })),
        b.camera(1.2, v(0.5, 0.6, 1.5), Quat::from_rotation_x(-0.3)),
    ];
    let scene = scene_from(&b.finish(&roots));
    for (accumulate, interleave) in [(false, 1), (false, 4), (true, 1), (true, 4)] {
        let s = Settings {
            width: 40,
            height: 32,
            vpls: 64,
            accumulate,
            interleave,
            ..Settings::default()
        };
        let img = &render(&scene, s, 4, &[4])[0];
        assert!(img.mean() > 0.0, "the scene renders black");
    }
}

/// The furnace (a closed cube whose walls all emit 1 and reflect ρ, so
/// that every pixel sees 1 / (1 − ρ)) at the defaults, 32×24: the mean of
/// one real-time frame over seeds 0–15, and 256 accumulated frames. Every
/// wall is in the near field of its neighbours (the clamp's reach is 0.35
/// of the cube's 2 m), so the clamp removes 2–3 % of the image and the
/// compensation must put it back; at ρ = 0.9 a tenth of the light arrives
/// after 21 reflections or more, so a light path cut short shows too.
///
/// Measured (lavapipe, Mesa 25.0.7): ρ = 0.5 one frame 1.0004, accumulated
/// 0.9937; ρ = 0.9 0.9990 and 0.9990 (one frame's own spread is 2.5 %).
/// Mutations: photon paths capped at 32 vertices (the old `MAX_BOUNCES`)
/// read 0.973 and 0.970 at ρ = 0.9; the compensation off (no steps in the
/// frame plan) reads 0.983 and 0.979 at ρ = 0.5. Each fails.
#[test]
fn the_renderer_solves_the_furnace_at_the_defaults() {
    for rho in [0.5f32, 0.9] {
        let scene = scene_from(&bounce::scene::generate::furnace(rho, 1.0));
        let want = 1.0 / (1.0 - rho as f64);
        let base = Settings {
            width: 32,
            height: 24,
            ..Settings::default()
        };
        let one = (0..16)
            .map(|seed| {
                let s = Settings {
                    seed,
                    ..base.clone()
                };
                render(&scene, s, 1, &[1])[0].mean() / want
            })
            .sum::<f64>()
            / 16.0;
        let s = Settings {
            accumulate: true,
            ..base.clone()
        };
        let acc = render(&scene, s, 256, &[256])[0].mean() / want;
        println!("furnace ρ = {rho}: one frame {one:.4} (16 seeds), 256 accumulated {acc:.4}");
        assert!(
            (one - 1.0).abs() < 0.02,
            "ρ = {rho}: one real-time frame reads {one:.4} of 1 / (1 − ρ)"
        );
        assert!(
            (acc - 1.0).abs() < 0.015,
            "ρ = {rho}: 256 accumulated frames read {acc:.4} of 1 / (1 − ρ)"
        );
    }
}
