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
/// to --max-unshot), for Jacobi the sweeps' change, and for the stochastic
/// solver its batches (with the standard error so far).
pub fn solve_with_bar(
    gpu: &crate::gpu::Gpu,
    scene: &Scene,
    world: &World,
    options: &radiosity::Options,
) -> Result<Solved> {
    let bvh = world.bvh();
    let what = match options.solver {
        radiosity::Solver::Shoot => "unshot",
        radiosity::Solver::Jacobi | radiosity::Solver::Hierarchical => "change",
        radiosity::Solver::Stochastic => "std. error",
    };
    let steps = 1000u64;
    let pb = progress_bar(steps, &format!("radiosity {}", scene.name), "");
    let floor = options.max_unshot.max(1e-9).ln();
    let mut report = |p: Progress| {
        // The hierarchy's element count is known only once it is built.
        let elements = if p.elements > 0 {
            format!(" · {} elements", p.elements)
        } else {
            String::new()
        };
        pb.set_message(format!(
            "radiosity {} pass {}{elements} · {} {:.2e}",
            scene.name, p.pass, what, p.residual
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

/// One line: mesh passes, steps, what is left, the power books.
pub fn summary(s: &Solved, seconds: f64) -> String {
    let p: Vec<String> = s.passes.iter().map(|n| n.to_string()).collect();
    let sol = &s.solution;
    // What `left` is: unshot power (shooting), walks whose hit found no
    // element (stochastic), or what the books do not balance by before
    // the last sweep (hierarchical).
    let left = if sol.links > 0 {
        "unconverged"
    } else if !sol.std_error.is_empty() {
        "lost"
    } else {
        "unshot"
    };
    let books = if sol.injected > 0.0 {
        format!(
            ", absorbed {:.4} + escaped {:.4} + {left} {:.4} of the injected power",
            sol.absorbed / sol.injected,
            sol.escaped / sol.injected,
            sol.left / sol.injected
        )
    } else {
        String::new()
    };
    let noise = match noise(s) {
        Some((mean, worst)) => format!(
            "; standard error of B {:.2} % (area-weighted RMS over the lit elements), largest {:.1} %",
            100.0 * mean,
            100.0 * worst
        ),
        None => String::new(),
    };
    let links = if sol.links > 0 {
        format!(", {} links", sol.links)
    } else {
        String::new()
    };
    format!(
        "radiosity: {} elements ({} pass(es): {}){links}, {} {} in {seconds:.2} s{books}{noise}",
        s.mesh.elements.len(),
        s.passes.len(),
        p.join(" → "),
        sol.steps,
        if sol.std_error.is_empty() {
            "steps"
        } else {
            "particles"
        }
    )
}

/// A stochastic solution's relative standard error of B: the area-weighted
/// RMS over the elements with light, relative to their mean B, and the
/// largest relative error of an element with at least 1 % of the mean
/// (σ and B summed over the channels).
pub fn noise(s: &Solved) -> Option<(f64, f64)> {
    let sol = &s.solution;
    if sol.std_error.is_empty() {
        return None;
    }
    let sum = |v: glam::Vec3| (v.x + v.y + v.z) as f64;
    let (mut var, mut level, mut area) = (0.0, 0.0, 0.0);
    for (j, e) in s.mesh.elements.iter().enumerate() {
        let b = sum(sol.radiosity[j]);
        if b > 0.0 {
            let a = e.area as f64;
            var += sum(sol.std_error[j]).powi(2) * a;
            level += b * a;
            area += a;
        }
    }
    if level <= 0.0 {
        return Some((0.0, 0.0));
    }
    let mean_b = level / area;
    let worst = s
        .mesh
        .elements
        .iter()
        .enumerate()
        .filter(|(j, _)| sum(sol.radiosity[*j]) > 0.01 * mean_b)
        .map(|(j, _)| sum(sol.std_error[j]).abs() / sum(sol.radiosity[j]))
        .fold(0.0, f64::max);
    Some(((var / area).sqrt() / mean_b, worst))
}
