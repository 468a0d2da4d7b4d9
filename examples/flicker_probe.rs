//! Developer tool: TE and relMSE of both samplers on the four flicker cases.
//! `cargo run --release --example flicker_probe -- [SIZE] [FRAMES] [VPLS] [REF_SPP]`
mod common;

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::generate::{Motion, cornell_box_moving};
use bounce::vpl::SamplerKind;
use glam::Vec3;

fn main() -> anyhow::Result<()> {
    let [size, frames, vpls, spp] = common::size_frames_vpls_spp([48, 12, 128, 256])?;
    let vpls = vpls as usize;
    let fps = 30.0;
    let cases = [
        (
            "static",
            Motion {
                light: false,
                block: false,
            },
            false,
        ),
        (
            "camera",
            Motion {
                light: false,
                block: false,
            },
            true,
        ),
        (
            "light",
            Motion {
                light: true,
                block: false,
            },
            false,
        ),
        (
            "block",
            Motion {
                light: false,
                block: true,
            },
            false,
        ),
    ];
    println!("| case | sampler | TE | relMSE | accepted | kept |");
    for (name, motion, cam_moves) in cases {
        let text = cornell_box_moving(motion, false);
        let scene = common::scene(&text, name)?;
        let setup = |i: u32| {
            let w = scene.world(i as f32 / fps);
            let mut c = w.camera(None);
            if cam_moves {
                c.position += Vec3::new(0.004, 0.002, 0.0) * i as f32;
            }
            (w, c)
        };
        let mut refs = Vec::new();
        for i in 0..frames {
            let (w, c) = setup(i);
            let mut w2 = w.clone();
            w2.cameras = vec![c];
            refs.push(common::reference(&w2, size, spp, 1, false)?);
        }
        for kind in [SamplerKind::Cdf, SamplerKind::Stratified, SamplerKind::Mh] {
            let (w0, _) = setup(0);
            let vp = std::env::var("PROBE_VP")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(256);
            let s = Settings {
                width: size,
                height: size,
                vpls,
                sampler: kind,
                view_points: vp,
                ..Settings::default()
            };
            let mut r = Renderer::new(bounce::gpu::Gpu::new()?, &scene, &w0, s)?;
            let mut out: Vec<Frame> = Vec::new();
            let (mut acc, mut kept) = (0.0, 0.0);
            for i in 0..frames {
                let (w, c) = setup(i);
                let o = r.render(&w, &c)?;
                if i > 0 {
                    acc += o.stats.acceptance;
                    kept += o.stats.kept;
                }
                out.push(o.image);
            }
            if std::env::var_os("PROBE_DUMP").is_some() {
                out[frames as usize - 1].write_exr(
                    std::path::Path::new(&format!("/tmp/probe_{name}_{}.exr", kind.name())),
                    true,
                )?;
                refs[frames as usize - 1].write_exr(
                    std::path::Path::new(&format!("/tmp/probe_{name}_ref.exr")),
                    true,
                )?;
            }
            let (te, rel) = common::te_and_relmse(&out, &refs)?;
            let n = (frames - 1) as f64;
            println!(
                "| {name} | {} | {te:.5} | {rel:.5} | {:.2} | {:.2} |",
                kind.name(),
                acc / n,
                kept / n
            );
        }
    }
    Ok(())
}
