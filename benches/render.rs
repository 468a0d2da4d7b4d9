//! Renderer speed: `cargo bench --bench render [-- --quick]`.
//!
//! ms/frame per stage on the Cornell box (CPU stages by wall clock, GPU
//! passes by timestamp queries where the adapter has them), for each image
//! size and VPL count, and the indirect pass's throughput in shadowed VPL
//! evaluations per second next to the same pass with shadows off (the
//! device's raw VPL-sum roof), counted over the pixels that see a surface. Prints Markdown tables; the device is named.
//! `--sizes 1920x1080 --vpls 1024` picks other points.

use bounce::render::{Renderer, Settings};

fn arg_list(name: &str) -> Option<Vec<String>> {
    let args: Vec<String> = std::env::args().collect();
    let i = args.iter().position(|a| a == name)?;
    Some(args.get(i + 1)?.split(',').map(str::to_owned).collect())
}

fn main() -> anyhow::Result<()> {
    let quick = std::env::args().any(|a| a == "--quick");
    let sizes: Vec<(u32, u32)> = arg_list("--sizes")
        .map(|v| {
            v.iter()
                .filter_map(|s| bounce::frame::parse_size(s).ok())
                .collect()
        })
        .unwrap_or_else(|| {
            if quick {
                vec![(128, 128)]
            } else {
                vec![(256, 256), (640, 360)]
            }
        });
    let vpls: Vec<usize> = arg_list("--vpls")
        .map(|v| v.iter().filter_map(|s| s.parse().ok()).collect())
        .unwrap_or_else(|| if quick { vec![64] } else { vec![64, 256, 1024] });
    let frames = if quick { 2 } else { 4 };
    let scene = bounce::scene::open("cornell_box")?;
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let bvh = bounce::trace::Bvh::build(&world.triangles);
    // Pixels that see a surface (the others skip the VPL loop).
    let covered = |w: u32, h: u32| {
        let mut n = 0u64;
        for y in 0..h {
            for x in 0..w {
                let d = cam.direction(x as f32 + 0.5, y as f32 + 0.5, w, h);
                n += bvh
                    .intersect(&bounce::trace::Ray::new(cam.position, d), f32::INFINITY)
                    .is_some() as u64;
            }
        }
        n as f64
    };
    let mut device = String::new();
    let mut rows = Vec::new();
    for &(w, h) in &sizes {
        for &n in &vpls {
            let mut per = Vec::new();
            // Default (exact edge rays), the shadow map alone, no shadows.
            for (shadows, exact_edges) in [(true, true), (true, false), (false, false)] {
                let gpu = bounce::gpu::Gpu::new()?;
                device = gpu.describe();
                let s = Settings {
                    width: w,
                    height: h,
                    vpls: n,
                    shadows,
                    exact_edges,
                    ..Settings::default()
                };
                let mut r = Renderer::new(gpu, &scene, &world, s)?;
                r.render(&world, &cam)?; // warm-up: pipelines, allocations
                let mut sum = bounce::render::StageTimes::default();
                for _ in 0..frames {
                    sum.add(&r.render(&world, &cam)?.stats);
                }
                per.push(sum);
            }
            let get = |i: usize, k: &str| per[i].mean(k);
            let evals = covered(w, h) * n as f64;
            rows.push(format!(
                "| {w}x{h} | {n} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2e} | {:.2e} |",
                get(0, "total"),
                get(0, "photons") + get(0, "importance") + get(0, "selection"),
                get(0, "gbuffer") + get(0, "resolve"),
                get(0, "shadow"),
                get(0, "direct"),
                get(0, "indirect") + get(0, "edges"),
                get(1, "indirect") + get(1, "edges"),
                get(2, "indirect"),
                get(0, "gpu + readback"),
                evals / ((get(0, "indirect") + get(0, "edges")) * 1e-3),
                evals / (get(2, "indirect") * 1e-3),
            ));
        }
    }
    println!("device: {device}\n");
    println!(
        "| size | VPLs | total ms | CPU photons+importance+selection ms | G-buffer ms | shadow ms | direct ms | indirect + edge rays ms | indirect, map only (no edge rays) ms | indirect, no shadows ms | GPU + readback wall ms | shadowed evals/s | unshadowed evals/s (roof) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
    Ok(())
}
