//! Developer tool: GPU TE and relMSE of the three samplers on `cornell_room`
//! (4.4 m, light at 0.53 m/s, 12 fps), over seeds, with the renderer's
//! defaults. The reference frames are cached in /tmp (by size, frames, spp).
//! `cargo run --release --example room_flicker -- [SEEDS] [FRAMES] [VPLS] [REF_SPP]`
//! (`MH_RATE` sets the MH rate; `ROOM_SIZE=WxH`, default 128x96).
mod common;

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::vpl::SamplerKind;

fn main() -> anyhow::Result<()> {
    let [seeds, frames, vpls, spp] = common::size_frames_vpls_spp([4, 13, 256, 256])?;
    let (w, h) =
        bounce::frame::parse_size(&std::env::var("ROOM_SIZE").unwrap_or_else(|_| "128x96".into()))
            .map_err(anyhow::Error::msg)?;
    let fps = 12.0;
    let text = bounce::scene::generate::cornell_room();
    let scene = common::scene(&text, "room")?;
    let mut refs = Vec::new();
    for i in 0..frames {
        let path = std::path::PathBuf::from(format!("/tmp/roomref_{w}x{h}_{spp}_{i}.exr"));
        let world = scene.world(i as f32 / fps);
        let f = if path.exists() {
            Frame::read_exr(&path)?
        } else {
            let bvh = world.bvh();
            let rs = bounce::reference::Settings {
                width: w,
                height: h,
                spp,
                seed: 1,
                box_filter: false,
                ..Default::default()
            };
            let f = bounce::reference::render(&world, &bvh, &rs, &|| {})?;
            f.write_exr(&path, true)?;
            f
        };
        refs.push(f);
    }
    let rate = std::env::var("MH_RATE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(bounce::vpl::mh::DEFAULT_RATE);
    let kinds = [SamplerKind::Cdf, SamplerKind::Stratified, SamplerKind::Mh];
    let mut sums = [[0.0f64; 2]; 3];
    let mut ms = 0.0;
    for seed in 0..seeds as u64 {
        for (k, kind) in kinds.into_iter().enumerate() {
            let w0 = scene.world(0.0);
            let s = Settings {
                width: w,
                height: h,
                vpls: vpls as usize,
                sampler: kind,
                seed,
                mh_rate: rate,
                ..Settings::default()
            };
            let mut r = Renderer::new(bounce::gpu::Gpu::new()?, &scene, &w0, s)?;
            let mut out = Vec::new();
            for i in 0..frames {
                let world = scene.world(i as f32 / fps);
                let o = r.render(&world, &world.camera(None))?;
                ms += o.stats.total_ms;
                out.push(o.image);
            }
            let (te, rel) = common::te_and_relmse(&out, &refs)?;
            sums[k][0] += te;
            sums[k][1] += rel;
        }
    }
    let n = seeds as f64;
    for (k, kind) in kinds.iter().enumerate() {
        println!(
            "{}: TE {:.5} relMSE {:.5}",
            kind.name(),
            sums[k][0] / n,
            sums[k][1] / n
        );
    }
    println!(
        "mh/cdf TE {:.3} relMSE {:.3}; mh/stratified TE {:.3} relMSE {:.3}; {:.0} ms/frame ({seeds} seeds, rate {rate})",
        sums[2][0] / sums[0][0],
        sums[2][1] / sums[0][1],
        sums[2][0] / sums[1][0],
        sums[2][1] / sums[1][1],
        ms / (n * 3.0 * frames as f64)
    );
    Ok(())
}
