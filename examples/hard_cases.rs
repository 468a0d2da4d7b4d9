//! Developer tool: the hard cases of issue 11 (docs/visibility.md, "Hard cases"), GPU
//! renderer against the reference path tracer. Prints one table row per
//! case: thin-wall leak into a dark room, the thin wall lit from both sides,
//! the Cornell box at the origin and 2·10⁴ m away (baked into its vertices),
//! and the error in a band where the blocks meet the floor.
//! `cargo run --release --example hard_cases -- [FRAMES] [VPLS] [REF_SPP] [WIDTH] [HEIGHT]`
//! (defaults 256 256 1024 128 96; accumulated, clamp 0, like the issue).
//! `BOUNCE_CASES_EXACT=off` turns the exact edge rays off;
//! `BOUNCE_CASES_INTERLEAVE=K` sets the interleaving (default: the
//! renderer's default).

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::{Scene, World, generate};
use glam::Vec3;
use std::path::Path;

fn load(text: &str) -> anyhow::Result<Scene> {
    Ok(bounce::scene::load_bytes(
        text.as_bytes(),
        Path::new("case.gltf"),
        Path::new("."),
        "case".into(),
    )?)
}

struct Run {
    frames: u32,
    vpls: usize,
    spp: u32,
    w: u32,
    h: u32,
}

impl Run {
    fn gpu(&self, scene: &Scene, camera: usize) -> anyhow::Result<(Frame, f64)> {
        let world = scene.world(0.0);
        let s = Settings {
            width: self.w,
            height: self.h,
            vpls: self.vpls,
            clamp: 0.0,
            accumulate: true,
            exact_edges: std::env::var("BOUNCE_CASES_EXACT").map_or(true, |v| v != "off"),
            interleave: std::env::var("BOUNCE_CASES_INTERLEAVE")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(Settings::default().interleave),
            ..Settings::default()
        };
        let mut r = Renderer::new(bounce::gpu::Gpu::new()?, scene, &world, s)?;
        let cam = world.camera(Some(camera));
        let mut img = None;
        let start = std::time::Instant::now();
        for _ in 0..self.frames {
            img = Some(r.render(&world, &cam)?.image);
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / self.frames.max(1) as f64;
        Ok((img.expect("at least one frame"), ms))
    }

    fn reference(&self, world: &World, camera: usize) -> anyhow::Result<Frame> {
        let bvh = world.bvh();
        let rs = bounce::reference::Settings {
            width: self.w,
            height: self.h,
            spp: self.spp,
            seed: 5,
            camera: Some(camera),
            ..Default::default()
        };
        Ok(bounce::reference::render(world, &bvh, &rs, &|| {})?)
    }
}

/// With `BOUNCE_CASES_OUT=DIR`, writes `DIR/NAME.exr` and `.png` (GPU and reference).
fn dump(name: &str, img: &Frame, truth: &Frame, ev: f32) -> anyhow::Result<()> {
    if let Some(dir) = std::env::var_os("BOUNCE_CASES_OUT") {
        let dir = Path::new(&dir);
        std::fs::create_dir_all(dir)?;
        for (f, tag) in [(img, "gpu"), (truth, "reference")] {
            f.write_exr(&dir.join(format!("{name}_{tag}.exr")), true)?;
            f.write_png(&dir.join(format!("{name}_{tag}.png")), ev, true)?;
        }
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let a: Vec<u32> = std::env::args()
        .skip(1)
        .map(|s| {
            s.parse()
                .map_err(|_| anyhow::anyhow!("'{s}' is not a whole number"))
        })
        .collect::<anyhow::Result<_>>()?;
    let get = |i: usize, d: u32| a.get(i).copied().unwrap_or(d);
    let run = Run {
        frames: get(0, 256),
        vpls: get(1, 256) as usize,
        spp: get(2, 1024),
        w: get(3, 128),
        h: get(4, 96),
    };
    println!(
        "{}×{}, {} VPLs, {} accumulated frames, clamp 0; reference {} spp",
        run.w, run.h, run.vpls, run.frames, run.spp
    );
    println!("| case | measure | value | ms/frame |");
    println!("|---|---|---|---|");

    // Thin wall, dark room: the true image in room B is exactly 0.
    let dark = load(&generate::two_rooms(0.001, false))?;
    let lit_view = run.reference(&dark.world(0.0), 1)?.mean();
    let (img, ms) = run.gpu(&dark, 0)?;
    let truth = run.reference(&dark.world(0.0), 0)?;
    dump("dark_room", &img, &truth, 4.0)?;
    let max = img
        .pixels
        .iter()
        .map(|p| p.max_element())
        .fold(0.0f32, f32::max) as f64;
    println!(
        "| 1 mm wall, dark room | mean, max (share of the lit room's mean {lit_view:.4}); reference mean | {:.2e}, {:.2e}; {:.1e} | {ms:.0} |",
        img.mean() / lit_view,
        max / lit_view,
        truth.mean()
    );

    // Thin wall, both rooms lit.
    let both = load(&generate::two_rooms(0.001, true))?;
    let (img, ms) = run.gpu(&both, 0)?;
    let truth = run.reference(&both.world(0.0), 0)?;
    dump("both_lit", &img, &truth, 0.0)?;
    let red = |f: &Frame| f.pixels.iter().map(|p| p.x as f64).sum::<f64>();
    println!(
        "| 1 mm wall, both rooms lit | relMSE; red mean ratio | {:.4}; {:.3} | {ms:.0} |",
        bounce::metrics::relmse(&img, &truth)?,
        red(&img) / red(&truth)
    );

    // The Cornell box at the origin, 2·10⁴ m away, and its contact band.
    let cornell = bounce::scene::open("cornell_box")?;
    let (img, ms) = run.gpu(&cornell, 0)?;
    let world = cornell.world(0.0);
    let truth = run.reference(&world, 0)?;
    println!(
        "| Cornell box | relMSE | {:.4} | {ms:.0} |",
        bounce::metrics::relmse(&img, &truth)?
    );
    dump("cornell", &img, &truth, 0.0)?;
    let band = bounce::metrics::contact_band(&world, &world.camera(None), (run.w, run.h), 0.02);
    println!(
        "| Cornell box, floor within 2 cm of blocks and walls ({} px) | relMSE | {:.4} | |",
        band.iter().filter(|&&m| m).count(),
        bounce::metrics::relmse_masked(&img, &truth, &band)?
    );
    // The box on f32's grid at 2·10⁴ m (2⁻⁹ m), its light lowered to two
    // grid steps (3.9 mm) below the ceiling so that it stays apart from it,
    // at the origin and 2·10⁴ m away, baked into the vertices.
    for (offset, label) in [(0.0, "at the origin"), (2e4, "2·10⁴ m away")] {
        let mut far = cornell.clone();
        let shift = Vec3::new(offset, 0.0, -offset);
        let grid = |p: Vec3| (p * 512.0).round() / 512.0;
        let ceiling = grid(Vec3::splat(0.5488)).y;
        for prims in far.meshes.iter_mut() {
            for prim in prims {
                let lamp = far.materials[prim.material].is_emissive();
                for p in &mut prim.positions {
                    *p = grid(*p);
                    if lamp {
                        p.y = ceiling - 2.0 / 512.0;
                    }
                    *p += shift;
                }
            }
        }
        for node in &mut far.nodes {
            if let bounce::scene::Local::Trs(trs) = &mut node.local
                && node.mesh.is_none()
            {
                trs.translation = grid(trs.translation) + shift;
            }
        }
        far.anchor = far.bounds_centre();
        let (img, ms) = run.gpu(&far, 0)?;
        let truth = run.reference(&far.world(0.0), 0)?;
        println!(
            "| Cornell box on a 2⁻⁹ m grid, {label} (in its vertices) | relMSE | {:.4} | {ms:.0} |",
            bounce::metrics::relmse(&img, &truth)?
        );
    }
    Ok(())
}
