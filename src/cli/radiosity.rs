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
    let img = display.render(&gpu, &world.camera(a.camera), a.size)?;
    let show_ms = shown.elapsed().as_secs_f64() * 1e3;
    img.write_exr(&out, a.force)?;
    img.write_png(&png_beside(&out), a.exposure, a.force)?;
    eprintln!("{}", summary(&solved, solve_s));
    eprintln!(
        "wrote {} and {} (display {show_ms:.1} ms)",
        out.display(),
        png_beside(&out).display()
    );
    Ok(())
}

/// Solves with a progress bar over the unshot share (log scale, from 1 down
/// to --max-unshot) or, for Jacobi, the sweeps.
pub fn solve_with_bar(
    gpu: &crate::gpu::Gpu,
    scene: &Scene,
    world: &World,
    options: &radiosity::Options,
) -> Result<Solved> {
    let bvh = world.bvh();
    let jacobi = options.solver == radiosity::Solver::Jacobi;
    let steps = 1000u64;
    let pb = progress_bar(steps, &format!("radiosity {}", scene.name), "");
    let floor = options.max_unshot.max(1e-9).ln();
    let mut report = |p: Progress| {
        pb.set_message(format!(
            "radiosity {} pass {} · {} elements · {} {:.2e}",
            scene.name,
            p.pass,
            p.elements,
            if jacobi { "change" } else { "unshot" },
            p.residual
        ));
        if p.residual > 0.0 {
            let done = (p.residual.ln() / floor).clamp(0.0, 1.0);
            pb.set_position((done * steps as f64) as u64);
        }
    };
    let solved = radiosity::solve(gpu, world, &bvh, options, &mut report)?;
    pb.finish_and_clear();
    Ok(solved)
}

/// One line: mesh passes, steps, what is left, the power books.
pub fn summary(s: &Solved, seconds: f64) -> String {
    let p: Vec<String> = s.passes.iter().map(|n| n.to_string()).collect();
    let sol = &s.solution;
    let books = if sol.injected > 0.0 {
        format!(
            ", absorbed {:.4} + escaped {:.4} + unshot {:.4} of the injected power",
            sol.absorbed / sol.injected,
            sol.escaped / sol.injected,
            sol.left / sol.injected
        )
    } else {
        String::new()
    };
    format!(
        "radiosity: {} elements ({} pass(es): {}), {} steps in {seconds:.2} s{books}",
        s.mesh.elements.len(),
        s.passes.len(),
        p.join(" → "),
        sol.steps
    )
}
