//! `bounce radiosity`: the classical radiosity solve and its Gouraud image.

use super::args::RadiosityArgs;
use super::{check_exr_out, open_at, png_beside, progress_bar, scene_stem};
use crate::frame;
use crate::radiosity::{self, Progress, Solved, display::Display};
use crate::scene::{Scene, World};
use anyhow::Result;
use std::path::PathBuf;

pub fn run(a: RadiosityArgs) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(format!("{}-radiosity.exr", scene_stem(&a.scene)))
    });
    check_exr_out(&out)?;
    frame::check_overwrite(&out, a.force)?;
    frame::check_overwrite(&png_beside(&out), a.force)?;
    let options = a.solve.options()?;
    let (scene, world) = open_at(&a.scene, &a.light, a.time, a.camera)?;
    let gpu = crate::gpu::Gpu::new()?;
    eprintln!("device: {}", gpu.describe());
    let start = std::time::Instant::now();
    let solved = solve_with_bar(&gpu, &scene, &world, &options)?;
    let solve_s = start.elapsed().as_secs_f64();
    let shown = std::time::Instant::now();
    let mut display = Display::new(&gpu, &scene, &world, &solved)?;
    let camera = world.camera(a.camera);
    let img = display.render(&gpu, &camera, a.size)?;
    let show_ms = shown.elapsed().as_secs_f64() * 1e3;
    // A view as the window draws it: on the GPU, no read-back.
    const VIEWS: u32 = 10;
    let drawn = std::time::Instant::now();
    for _ in 0..VIEWS {
        display.draw(&gpu, &camera, a.size)?;
    }
    let view_ms = drawn.elapsed().as_secs_f64() * 1e3 / VIEWS as f64;
    img.write_exr(&out, a.force)?;
    if a.edges {
        let mut shown = img.clone();
        let bvh = world.bvh();
        radiosity::display::draw_edges(
            &mut shown,
            &solved.mesh,
            &bvh,
            &camera,
            glam::Vec3::new(0.0, 0.6, 1.0),
        );
        shown.write_png(&png_beside(&out), a.exposure, a.force)?;
    } else {
        img.write_png(&png_beside(&out), a.exposure, a.force)?;
    }
    eprintln!("{}", solved.summary(solve_s));
    eprintln!(
        "wrote {} and {} (display {show_ms:.1} ms with the read-back; {view_ms:.2} ms a view on the GPU, mean of {VIEWS})",
        out.display(),
        png_beside(&out).display()
    );
    Ok(())
}

/// Solves with a progress bar over the unshot share (log scale, from 1 down
/// to --max-unshot), for Jacobi the sweeps' change, and for the stochastic
/// solver its batches (with the standard error so far).
pub fn solve_with_bar(
    gpu: &crate::gpu::Gpu,
    scene: &Scene,
    world: &World,
    options: &radiosity::Options,
) -> Result<Solved> {
    let bvh = world.bvh();
    let steps = 1000u64;
    let pb = progress_bar(steps, &format!("radiosity {}", scene.name), "");
    let floor = options.max_unshot.max(1e-9).ln();
    let mut report = |p: Progress| {
        pb.set_message(format!(
            "radiosity {} {}",
            scene.name,
            p.line(options.solver)
        ));
        if let Some(done) = p.done {
            pb.set_position((done.clamp(0.0, 1.0) * steps as f64) as u64);
        } else if p.residual > 0.0 {
            let done = (p.residual.ln() / floor).clamp(0.0, 1.0);
            pb.set_position((done * steps as f64) as u64);
        }
    };
    let solved = radiosity::solve(gpu, world, &bvh, options, &mut report)?;
    pb.finish_and_clear();
    Ok(solved)
}
