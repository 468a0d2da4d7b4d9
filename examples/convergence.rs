//! Developer tool: how accumulated instant radiosity (clamp off) converges to
//! the reference on the Cornell box. Prints relMSE, a 4×4-block relMSE and
//! the mean ratio after 1, 2, 4, … frames.
//! `cargo run --release --example convergence -- [SIZE] [FRAMES] [VPLS] [REF_SPP]`
mod common;

use bounce::render::{Renderer, Settings};

fn block(f: &bounce::frame::Frame, k: u32) -> bounce::frame::Frame {
    let (w, h) = (f.width / k, f.height / k);
    let mut px = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut s = glam::Vec3::ZERO;
            for j in 0..k {
                for i in 0..k {
                    s += f.get(x * k + i, y * k + j);
                }
            }
            px.push(s / (k * k) as f32);
        }
    }
    bounce::frame::Frame::from_pixels(w, h, px)
}

fn main() -> anyhow::Result<()> {
    let [size, frames, vpls, spp] = common::size_frames_vpls_spp([48, 64, 256, 2048])?;
    let vpls = vpls as usize;
    let scene = bounce::scene::open("cornell_box")?;
    let world = scene.world(0.0);
    let truth = common::reference(&world, size, spp, 77, true)?;
    let settings = Settings {
        width: size,
        height: size,
        vpls,
        clamp: 0.0,
        accumulate: true,
        ..Settings::default()
    };
    let mut r = Renderer::new(bounce::gpu::Gpu::new()?, &scene, &world, settings)?;
    let cam = world.camera(None);
    println!("| frames | relMSE | relMSE 4x4 blocks | SMAPE | mean ratio |");
    println!("|---|---|---|---|---|");
    for i in 1..=frames {
        let out = r.render(&world, &cam)?;
        if i.is_power_of_two() {
            let e = bounce::metrics::relmse(&out.image, &truth)?;
            let eb = bounce::metrics::relmse(&block(&out.image, 4), &block(&truth, 4))?;
            let sm = bounce::metrics::smape(&out.image, &truth)?;
            println!(
                "| {i} | {e:.4} | {eb:.4} | {sm:.4} | {:.4} |",
                out.image.mean() / truth.mean()
            );
        }
    }
    Ok(())
}
