//! Bias compensation against the clamp: `cargo bench --bench compensate
//! [-- --quick] [--only realtime|cost|accumulation] [--out DIR] [--force]`.
//!
//! 1. **Real time** (128×96, one frame at the defaults, mean over seeds):
//!    energy ratio and relMSE against the path-traced reference, with
//!    compensation off and on, 256 and 1024 VPLs, on the Cornell box, the
//!    indirect-only `corridor` and the 2 cm `tiny_lamp`. Pixels that see an
//!    emitter's front anywhere in their area are left out of both (they owe
//!    nothing to the VPLs, and point sampling differs from the reference's
//!    box filter there).
//! 2. **Cost** (640×360 Cornell box, 256 and 1024 VPLs): ms/frame per GPU
//!    pass, off and on, and compensation's share of the frame.
//! 3. **Accumulation** (Cornell box, 128×96): relMSE after 1, 2, 4, …, 1024
//!    frames with the default estimator (clamp 100 and compensation),
//!    unclamped (clamp 0, the estimator before compensation), and `bounce
//!    reference` at 1, 2, 4, … spp, each against wall-clock time; the
//!    log-log slopes; writes `DIR/accumulation.png` and `.csv`.
//!
//! Prints Markdown tables; the device is named. Default DIR:
//! `out/bench-compensate`; an existing report there is kept unless
//! `--force` is given (files are written atomically).

mod common;

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::{World, open};
use bounce::trace::Bvh;
use common::{Curve, accumulate, arg, gpu, reference};

/// Pixels none of whose 4×4 sub-pixel rays sees the front of an emitter
/// (the reference box-filters the pixel; the real-time frame samples its
/// centre, so a pixel on an emitter's rim differs for that alone).
fn reflecting(world: &World, bvh: &Bvh, (w, h): (u32, u32)) -> Vec<bool> {
    let cam = world.camera(None);
    (0..w * h)
        .map(|i| {
            (0..16).all(|k| {
                let x = (i % w) as f32 + ((k % 4) as f32 + 0.5) / 4.0;
                let y = (i / w) as f32 + ((k / 4) as f32 + 0.5) / 4.0;
                let d = cam.direction(x, y, w, h).normalize();
                bvh.intersect(&bounce::trace::Ray::new(cam.position, d), f32::INFINITY)
                    .is_none_or(|hit| {
                        let t = &world.triangles[hit.tri as usize];
                        let front = (t[1] - t[0]).cross(t[2] - t[0]).dot(d) < 0.0;
                        !front || world.material(hit.tri as usize).emission == glam::Vec3::ZERO
                    })
            })
        })
        .collect()
}

fn masked_mean(f: &Frame, mask: &[bool]) -> f64 {
    let s: f64 = f
        .pixels
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .map(|(p, _)| p.element_sum() as f64)
        .sum();
    s / mask.iter().filter(|m| **m).count().max(1) as f64
}

fn realtime(quick: bool) -> anyhow::Result<()> {
    let size = (128, 96);
    let seeds = if quick { 2 } else { 6 };
    let spp = if quick { 256 } else { 2048 };
    println!(
        "\n### Real time: one frame at the defaults, {}x{}, mean over {seeds} seeds (pixel-centre reference, {spp} spp)\n",
        size.0, size.1
    );
    println!("| scene | VPLs | compensation | energy ratio | spread | relMSE |");
    println!("|---|---|---|---|---|---|");
    for name in ["cornell_box", "corridor", "tiny_lamp"] {
        let scene = open(name)?;
        let world = scene.world(0.0);
        let bvh = world.bvh();
        let truth = reference(&world, &bvh, size, spp, 99, false);
        let mask = reflecting(&world, &bvh, size);
        let cam = world.camera(None);
        for vpls in [256, 1024] {
            for compensate in [false, true] {
                let mut ratios = Vec::new();
                let mut errors = Vec::new();
                for seed in 0..seeds {
                    let s = Settings {
                        width: size.0,
                        height: size.1,
                        vpls,
                        seed,
                        compensate,
                        ..Settings::default()
                    };
                    let mut r = Renderer::new(gpu(), &scene, &world, s)?;
                    let img = r.render(&world, &cam)?.image;
                    ratios.push(masked_mean(&img, &mask) / masked_mean(&truth, &mask));
                    errors.push(bounce::metrics::relmse_masked(&img, &truth, &mask)?);
                }
                let n = ratios.len() as f64;
                let mean = ratios.iter().sum::<f64>() / n;
                let (lo, hi) = ratios
                    .iter()
                    .fold((f64::INFINITY, 0f64), |(a, b), &r| (a.min(r), b.max(r)));
                println!(
                    "| {name} | {vpls} | {} | {mean:.3} | {lo:.3}–{hi:.3} | {:.4} |",
                    if compensate { "on" } else { "off" },
                    errors.iter().sum::<f64>() / n
                );
            }
        }
    }
    Ok(())
}

/// Mean ms per GPU pass over `frames` frames after one warm-up (passes
/// that run several times a frame are summed).
fn pass_times(
    r: &mut Renderer,
    world: &World,
    frames: usize,
) -> anyhow::Result<Vec<(String, f64)>> {
    let cam = world.camera(None);
    r.render(world, &cam)?;
    let mut sums: Vec<(String, f64)> = Vec::new();
    for _ in 0..frames {
        let out = r.render(world, &cam)?;
        for (label, ms) in out
            .stats
            .gpu_ms
            .iter()
            .map(|(l, m)| (l.to_string(), *m))
            .chain([("total".to_string(), out.stats.total_ms)])
        {
            match sums.iter_mut().find(|(l, _)| *l == label) {
                Some(e) => e.1 += ms,
                None => sums.push((label, ms)),
            }
        }
    }
    Ok(sums
        .into_iter()
        .map(|(l, s)| (l, s / frames as f64))
        .collect())
}

fn cost(quick: bool) -> anyhow::Result<()> {
    let size = if quick { (256, 144) } else { (640, 360) };
    let scene = open("cornell_box")?;
    let world = scene.world(0.0);
    println!(
        "\n### Cost: Cornell box, {}x{}, mean of 4 frames after a warm-up\n",
        size.0, size.1
    );
    println!(
        "| VPLs | compensation | total ms | shadow | gather | edge rays | compensation steps | compensation gathers | filter | compensation share |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for vpls in [256, 1024] {
        for compensate in [false, true] {
            let s = Settings {
                width: size.0,
                height: size.1,
                vpls,
                compensate,
                ..Settings::default()
            };
            let mut r = Renderer::new(gpu(), &scene, &world, s)?;
            let t = pass_times(&mut r, &world, 4)?;
            let get = |l: &str| t.iter().find(|(k, _)| k == l).map_or(0.0, |e| e.1);
            let comp = get("compensate") + get("compensate gather");
            println!(
                "| {vpls} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} % |",
                if compensate { "on" } else { "off" },
                get("total"),
                get("shadow"),
                get("indirect"),
                get("edges"),
                get("compensate"),
                get("compensate gather"),
                get("filter"),
                100.0 * comp / get("total").max(1e-9)
            );
        }
    }
    Ok(())
}

fn slope(c: &Curve, from: u32, to: u32) -> f64 {
    let at = |n: u32| {
        c.points
            .iter()
            .find(|p| p.2 == n)
            .map(|p| (p.2 as f64, p.1))
    };
    match (at(from), at(to)) {
        (Some(a), Some(b)) => (b.1 / a.1).ln() / (b.0 / a.0).ln(),
        _ => f64::NAN,
    }
}

fn accumulation(quick: bool, dir: &std::path::Path) -> anyhow::Result<()> {
    let size = (128, 96);
    let last = if quick { 64 } else { 1024 };
    let scene = open("cornell_box")?;
    let world = scene.world(0.0);
    let bvh = world.bvh();
    let truth_spp = if quick { 1024 } else { 8192 };
    let truth = reference(&world, &bvh, size, truth_spp, 12345, true);
    let base = Settings {
        width: size.0,
        height: size.1,
        accumulate: true,
        ..Settings::default()
    };
    let variants = [
        ("default (clamp 100, compensation, K = 4)", base.clone()),
        (
            "clamp 100, compensation, K = 1",
            Settings {
                interleave: 1,
                ..base.clone()
            },
        ),
        (
            "unclamped (clamp 0, K = 4)",
            Settings {
                clamp: 0.0,
                ..base.clone()
            },
        ),
    ];
    let mut curves = variants
        .into_iter()
        .map(|(name, s)| accumulate(&scene, &world, &truth, s, (last, f64::INFINITY), name))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let max_spp = if quick { 64 } else { 512 };
    curves.push(common::reference_curve(
        &world,
        &bvh,
        size,
        &truth,
        (max_spp, f64::INFINITY),
        7,
    )?);
    println!(
        "\n### Accumulation: Cornell box {}x{}, relMSE against a {truth_spp}-spp reference\n",
        size.0, size.1
    );
    println!("| estimator | frames or spp | seconds | relMSE |");
    println!("|---|---|---|---|");
    for c in &curves {
        for p in &c.points {
            println!("| {} | {} | {:.2} | {:.5} |", c.name, p.2, p.0, p.1);
        }
    }
    println!("\n| estimator | slope 1→16 | slope 16→{last} |");
    println!("|---|---|---|");
    for c in &curves[..3] {
        println!(
            "| {} | {:.2} | {:.2} |",
            c.name,
            slope(c, 1, 16),
            slope(c, 16, last)
        );
    }
    std::fs::create_dir_all(dir)?;
    let force = common::flag("--force");
    common::write_text(&dir.join("accumulation.csv"), force, &common::csv(&curves))?;
    common::plot(
        &dir.join("accumulation.png"),
        "relMSE against time, Cornell box 128x96",
        &curves,
        force,
    )?;
    println!("\nwrote {}", dir.join("accumulation.png").display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let quick = std::env::args().any(|a| a == "--quick");
    let dir = std::path::PathBuf::from(arg("--out").unwrap_or("out/bench-compensate".into()));
    let only = arg("--only");
    let force = std::env::args().any(|a| a == "--force");
    for f in ["accumulation.csv", "accumulation.png"] {
        if !force && dir.join(f).exists() && only.as_deref().is_none_or(|o| o == "accumulation") {
            anyhow::bail!(
                "'{}' exists (add --force to overwrite)",
                dir.join(f).display()
            );
        }
    }
    println!("device: {}", gpu().describe());
    if only.as_deref().is_none_or(|o| o == "realtime") {
        realtime(quick)?;
    }
    if only.as_deref().is_none_or(|o| o == "cost") {
        cost(quick)?;
    }
    if only.as_deref().is_none_or(|o| o == "accumulation") {
        accumulation(quick, &dir)?;
    }
    Ok(())
}
