//! Developer tool: classical radiosity against the path tracer and
//! instant radiosity, speed against error, on one scene.
//! `cargo run --release --example radiosity_error -- SCENE SIZE REF_SPP MAX_UNSHOT SOLVES...`
//! (e.g. `cornell_box 128 1024 0.001 500 2000 8000 2000@4 2000#1e-5`). A
//! solve is an element count N (progressive shooting to MAX_UNSHOT), N@M
//! (the stochastic solver with M million particles) or N#E (the
//! hierarchical solver, finest level N's, --link-error E), each on a
//! uniform mesh, or with /d on a discontinuity mesh, /a an adaptive one
//! (`1060/d`, `1060@4/d`); `--only-solves` skips IR and the path tracer. For each: the solve's time,
//! steps and relMSE against the reference (pixel centres, as the radiosity
//! display samples), and its display time. Then
//! instant radiosity at its defaults (one frame, and accumulated until the
//! slowest solve's time) and the path tracer at the spp that takes the
//! same time, each against the reference of its own pixel filter (the
//! accumulating renderer jitters, so it is box-filtered). References are
//! cached in /tmp.
use bounce::frame::Frame;
use bounce::radiosity::{self, Options, display::Display};
use bounce::render::{Renderer, Settings};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 5,
        "usage: SCENE SIZE REF_SPP MAX_UNSHOT SOLVES... (N: shooting; N@M: stochastic, M million particles)"
    );
    let size: u32 = args[1].parse()?;
    let ref_spp: u32 = args[2].parse()?;
    let max_unshot: f64 = args[3].parse()?;
    let only = args.iter().any(|a| a == "--only-solves");
    let solves: Vec<(usize, radiosity::Solver, f64, radiosity::MeshKind)> = args[4..]
        .iter()
        .filter(|a| *a != "--only-solves")
        .map(|s| -> anyhow::Result<_> {
            let (s, mesh) = match s.split_once('/') {
                Some((s, "d")) => (s, radiosity::MeshKind::Discontinuity),
                Some((s, "a")) => (s, radiosity::MeshKind::Adaptive),
                Some((_, m)) => anyhow::bail!("mesh /{m}: /d (discontinuity) or /a (adaptive)"),
                None => (s.as_str(), radiosity::MeshKind::Uniform),
            };
            let (n, solver, x) = if let Some((n, m)) = s.split_once('@') {
                (n.parse()?, radiosity::Solver::Stochastic, m.parse()?)
            } else if let Some((n, e)) = s.split_once('#') {
                (n.parse()?, radiosity::Solver::Hierarchical, e.parse()?)
            } else {
                (s.parse()?, radiosity::Solver::Shoot, 0.0)
            };
            Ok((n, solver, x, mesh))
        })
        .collect::<Result<_, _>>()?;
    let scene = bounce::scene::open(&args[0])?;
    let world = scene.world(0.0);
    let bvh = world.bvh();
    let camera = world.camera(None);
    let reference = |box_filter: bool| -> anyhow::Result<Frame> {
        let path = format!(
            "/tmp/radref_{}_{size}_{ref_spp}_{box_filter}.exr",
            scene.name
        );
        let path = std::path::Path::new(&path);
        if path.exists() {
            return Ok(Frame::read_exr(path)?);
        }
        let rs = bounce::reference::Settings {
            width: size,
            height: size,
            spp: ref_spp,
            seed: 1,
            box_filter,
            ..Default::default()
        };
        let f = bounce::reference::render(&world, &bvh, &rs, &|| {})?;
        f.write_exr(path, true)?;
        Ok(f)
    };
    let centres = reference(false)?;
    let gpu = bounce::gpu::Gpu::new()?;
    println!("device: {}", gpu.describe());
    println!("| solver | elements | steps | solve s | relMSE | display ms |");
    println!("|---|---|---|---|---|---|");
    let mut slowest = 0.0f64;
    for &(n, solver, x, mesh) in &solves {
        let mut o = Options {
            elements: n,
            max_unshot,
            solver,
            mesh,
            ..Options::default()
        };
        match solver {
            radiosity::Solver::Stochastic => o.particles = (x * 1e6) as u64,
            radiosity::Solver::Hierarchical => o.link_error = x,
            _ => {}
        }
        let t = Instant::now();
        let solved = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {})?;
        let solve_s = t.elapsed().as_secs_f64();
        slowest = slowest.max(solve_s);
        let mut display = Display::new(&gpu, &scene, &world, &solved)?;
        display.render(&gpu, &camera, (size, size))?; // warm-up
        let t = Instant::now();
        let reps = 10;
        let mut img = None;
        for _ in 0..reps {
            img = Some(display.render(&gpu, &camera, (size, size))?);
        }
        let show_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let err = bounce::metrics::relmse(&img.unwrap(), &centres)?;
        println!(
            "| {}{} | {} | {} | {solve_s:.2} | {err:.3e} | {show_ms:.1} |",
            format!("{solver:?}").to_lowercase(),
            match mesh {
                radiosity::MeshKind::Uniform => "",
                radiosity::MeshKind::Adaptive => ", adaptive",
                radiosity::MeshKind::Discontinuity => ", discontinuity",
            },
            solved.mesh.elements.len(),
            solved.solution.steps
        );
    }
    if only {
        return Ok(());
    }
    // Instant radiosity at its defaults.
    let boxed = reference(true)?;
    let settings = Settings {
        width: size,
        height: size,
        ..Settings::default()
    };
    let gpu2 = bounce::gpu::Gpu::new()?;
    let mut r = Renderer::new(gpu2, &scene, &world, settings.clone())?;
    r.render(&world, &camera)?; // warm-up
    r.reset();
    let t = Instant::now();
    let one = r.render(&world, &camera)?;
    let frame_ms = t.elapsed().as_secs_f64() * 1e3;
    let one_err = bounce::metrics::relmse(&one.image, &centres)?;
    println!("IR, one frame (defaults): {frame_ms:.0} ms, relMSE {one_err:.4}");
    r.apply(&Settings {
        accumulate: true,
        ..settings
    })?;
    r.reset();
    let t = Instant::now();
    let mut frames = 0;
    let mut last = None;
    while t.elapsed().as_secs_f64() < slowest || frames == 0 {
        last = Some(r.render(&world, &camera)?);
        frames += 1;
    }
    let ir_s = t.elapsed().as_secs_f64();
    let ir_err = bounce::metrics::relmse(&last.unwrap().image, &boxed)?;
    println!("IR, {frames} frames accumulated in {ir_s:.2} s: relMSE {ir_err:.4}");
    // The path tracer at the spp that takes the slowest solve's time.
    let pt = |spp: u32| -> anyhow::Result<(Frame, f64)> {
        let rs = bounce::reference::Settings {
            width: size,
            height: size,
            spp,
            seed: 7,
            box_filter: false,
            ..Default::default()
        };
        let t = Instant::now();
        let f = bounce::reference::render(&world, &bvh, &rs, &|| {})?;
        Ok((f, t.elapsed().as_secs_f64()))
    };
    let (_, probe) = pt(4)?;
    let spp = ((slowest / probe * 4.0) as u32).max(1);
    let (img, pt_s) = pt(spp)?;
    let pt_err = bounce::metrics::relmse(&img, &centres)?;
    println!("path tracer, {spp} spp in {pt_s:.2} s: relMSE {pt_err:.4}");
    Ok(())
}
