//! Developer tool: flicker (TE) of each sampler while the sun moves, as the
//! window's sun sliders move it. A courtyard (floor, two walls, a block)
//! under the default sky and a sun whose azimuth turns `DEG` degrees a frame.
//! `cargo run --release --example sun_flicker -- [SIZE] [FRAMES] [VPLS] [REF_SPP]`
//! (`SUN_DEG=2` sets the step).
mod common;

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::generate::Builder;
use bounce::scene::lighting::{DEFAULT_SKY, DEFAULT_SUN, Request};
use bounce::vpl::SamplerKind;
use glam::{Quat, Vec3};

fn courtyard() -> String {
    let mut b = Builder::default();
    let m = b.material("plaster", Vec3::splat(0.7), Vec3::ZERO);
    let c = Vec3::new;
    b.square(2.0, 0.0, c(0., 1., 0.));
    b.quad(
        [
            c(-2., 0., -2.),
            c(2., 0., -2.),
            c(2., 2., -2.),
            c(-2., 2., -2.),
        ],
        c(0., 1., 0.),
    );
    b.quad(
        [
            c(-2., 0., -2.),
            c(-2., 0., 2.),
            c(-2., 2., 2.),
            c(-2., 2., -2.),
        ],
        c(0., 1., 0.),
    );
    b.block(
        [
            c(-0.5, 0., -0.5),
            c(0.3, 0., -0.5),
            c(0.3, 0., 0.3),
            c(-0.5, 0., 0.3),
        ],
        [
            c(-0.5, 1., -0.5),
            c(0.3, 1., -0.5),
            c(0.3, 1., 0.3),
            c(-0.5, 1., 0.3),
        ],
    );
    let mesh = b.finish_mesh(m);
    let node = b.node(serde_json::json!({ "mesh": mesh }));
    let look = Quat::from_rotation_y(0.7) * Quat::from_rotation_x(-0.4);
    let cam = b.camera(60f32.to_radians(), c(2.5, 2.2, 3.0), look);
    b.finish(&[node, cam])
}

fn main() -> anyhow::Result<()> {
    let [size, frames, vpls, spp] = common::size_frames_vpls_spp([48, 12, 128, 256])?;
    let step: f32 = std::env::var("SUN_DEG")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2.0);
    let text = courtyard();
    let mut scene = common::scene(&text, "courtyard")?;
    scene.apply_lighting(&Request {
        sky: Some(DEFAULT_SKY),
        sun: Some(DEFAULT_SUN),
        no_default: true,
    });
    let world_at = |i: u32| {
        let mut w = scene.world(0.0);
        let mut sun = DEFAULT_SUN;
        sun.azimuth += step * i as f32;
        *w.lights.last_mut().expect("the sun") = sun.light();
        w
    };
    let mut refs = Vec::new();
    for i in 0..frames {
        refs.push(common::reference(&world_at(i), size, spp, 1, false)?);
    }
    println!("sun azimuth {step}°/frame, {size}², {vpls} VPLs, {frames} frames");
    println!("| sampler | TE | relMSE |");
    for kind in [SamplerKind::Cdf, SamplerKind::Stratified, SamplerKind::Mh] {
        let w0 = world_at(0);
        let s = Settings {
            width: size,
            height: size,
            vpls: vpls as usize,
            sampler: kind,
            ..Settings::default()
        };
        let mut r = Renderer::new(bounce::gpu::Gpu::new()?, &scene, &w0, s)?;
        let mut out: Vec<Frame> = Vec::new();
        for i in 0..frames {
            let w = world_at(i);
            out.push(r.render(&w, &w.camera(None))?.image);
        }
        let (te, rel) = common::te_and_relmse(&out, &refs)?;
        println!("| {} | {te:.5} | {rel:.5} |", kind.name());
    }
    Ok(())
}
