//! The README's gallery, rendered by bounce itself:
//!
//! ```sh
//! cargo run --release --example gallery [-- --force] [--out docs/gallery]
//! ```
//!
//! One real-time frame at the defaults (256 VPLs, MH, K = 4, compensation
//! on) of the Cornell box, the two rooms, the generated `hall_coarse` and
//! the Khronos Duck under the default sky and sun; and the Cornell box as
//! classical radiosity (default solve), as instant radiosity (64
//! accumulated frames) and path-traced (256 spp), side by side; and its
//! uniform and discontinuity meshes (4 000 elements, 384×384, edges drawn).
//! 192×192 PNGs; an existing picture is kept unless `--force` is given.

use anyhow::{Context, Result, bail};
use bounce::frame::Frame;
use bounce::gpu::Gpu;
use bounce::render::{Renderer, Settings};
use bounce::scene::{Scene, lighting::Request, open};
use std::path::{Path, PathBuf};

const SIZE: u32 = 192;

fn main() -> Result<()> {
    let mut force = false;
    let mut out = PathBuf::from("docs/gallery");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--force" => force = true,
            "--out" => out = args.next().context("--out needs a folder")?.into(),
            _ => bail!("unknown argument '{a}' (use --force, --out DIR)"),
        }
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/gltf-samples/Duck.gltf");
    let duck = samples.to_string_lossy().into_owned();
    for (file, spec) in [
        ("cornell_box", "cornell_box"),
        ("two_rooms", "two_rooms"),
        ("hall", "hall_coarse"),
        ("duck", duck.as_str()),
    ] {
        let scene = lit(spec)?;
        let img = frames(&scene, 1, false)?;
        save(&img, &out.join(format!("{file}.png")), force)?;
    }
    let scene = lit("cornell_box")?;
    let world = scene.world(0.0);
    let gpu = Gpu::new()?;
    let bvh = world.bvh();
    let options = bounce::radiosity::Options::default();
    let solved = bounce::radiosity::solve(&gpu, &world, &bvh, &options, &mut |_| {})?;
    let mut display = bounce::radiosity::display::Display::new(&gpu, &scene, &world, &solved)?;
    let img = display.render(&gpu, &world.camera(None), (SIZE, SIZE))?;
    save(&img, &out.join("radiosity.png"), force)?;
    // The uniform and the discontinuity mesh (default count), their element
    // edges drawn over the solution.
    for (file, mesh) in [
        ("mesh_uniform", bounce::radiosity::MeshKind::Uniform),
        (
            "mesh_discontinuity",
            bounce::radiosity::MeshKind::Discontinuity,
        ),
    ] {
        let o = bounce::radiosity::Options { mesh, ..options };
        let solved = bounce::radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {})?;
        let mut display = bounce::radiosity::display::Display::new(&gpu, &scene, &world, &solved)?;
        let camera = world.camera(None);
        let mut img = display.render(&gpu, &camera, (2 * SIZE, 2 * SIZE))?;
        let blue = glam::Vec3::new(0.0, 0.6, 1.0);
        bounce::radiosity::display::draw_edges(&mut img, &solved.mesh, &bvh, &camera, blue);
        save(&img, &out.join(format!("{file}.png")), force)?;
    }
    save(&frames(&scene, 64, true)?, &out.join("ir.png"), force)?;
    let rs = bounce::reference::Settings {
        width: SIZE,
        height: SIZE,
        spp: 256,
        ..Default::default()
    };
    let img = bounce::reference::render(&world, &bvh, &rs, &|| {})?;
    save(&img, &out.join("reference.png"), force)?;
    Ok(())
}

/// `spec` loaded, with the default light where the file has none.
fn lit(spec: &str) -> Result<Scene> {
    let mut scene = open(spec).with_context(|| format!("loading {spec}"))?;
    scene.apply_lighting(&Request::default());
    Ok(scene)
}

/// The last of `n` frames at the defaults (the running mean when
/// accumulating).
fn frames(scene: &Scene, n: u32, accumulate: bool) -> Result<Frame> {
    let world = scene.world(0.0);
    let s = Settings {
        width: SIZE,
        height: SIZE,
        accumulate,
        ..Settings::default()
    };
    let mut r = Renderer::new(Gpu::new()?, scene, &world, s)?;
    let camera = world.camera(None);
    let mut last = None;
    for _ in 0..n {
        last = Some(r.render(&world, &camera)?.image);
    }
    last.context("no frame")
}

fn save(img: &Frame, path: &Path, force: bool) -> Result<()> {
    img.write_png(path, 0.0, force)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
