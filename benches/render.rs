//! Renderer speed: `cargo bench --bench render [-- --quick] [--layouts] [--roof]`.
//!
//! ms/frame per stage on the Cornell box (CPU stages by wall clock, GPU
//! passes by timestamp queries where the adapter has them), for each image
//! size, VPL count and interleaving factor K, with the gather (indirect pass
//! and edge rays) and the frame relative to K = 1. `--layouts` also times the
//! deinterleaved layout for each K > 1; `--roof` the K = 1 gather with the
//! shadow map alone and with no shadows, and its throughput in VPL
//! evaluations per second over the pixels that see a surface (the device's
//! raw VPL-sum roof). Prints Markdown tables; the device is named.
//! `--sizes 1920x1080 --vpls 1024 --interleave 1,4` picks other points.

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
        .unwrap_or_else(|| {
            if quick {
                vec![64]
            } else {
                vec![256, 1024, 4096]
            }
        });
    let frames = if quick { 2 } else { 4 };
    let scene = bounce::scene::open("cornell_box")?;
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let bvh = world.bvh();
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
    let ks: Vec<u32> = arg_list("--interleave")
        .map(|v| v.iter().filter_map(|s| s.parse().ok()).collect())
        .unwrap_or_else(|| if quick { vec![1, 4] } else { vec![1, 2, 4, 8] });
    let layouts = std::env::args().any(|a| a == "--layouts");
    let roof = std::env::args().any(|a| a == "--roof");
    let mut device = String::new();
    // Mean stage times of `frames` frames after a warm-up (pipelines,
    // allocations) with settings `s`.
    let mut measure = |s: Settings| -> anyhow::Result<bounce::render::StageTimes> {
        let gpu = bounce::gpu::Gpu::new()?;
        device = gpu.describe();
        let mut r = Renderer::new(gpu, &scene, &world, s)?;
        r.render(&world, &cam)?;
        let mut sum = bounce::render::StageTimes::default();
        for _ in 0..frames {
            sum.add(&r.render(&world, &cam)?.stats);
        }
        Ok(sum)
    };
    let mut sweep = Vec::new();
    let mut layout_rows = Vec::new();
    let mut roof_rows = Vec::new();
    for &(w, h) in &sizes {
        for &n in &vpls {
            let at = |interleave: u32| Settings {
                width: w,
                height: h,
                vpls: n,
                interleave,
                ..Settings::default()
            };
            // The interleaving sweep, default passes (exact edge rays on).
            let mut base: Option<(f64, f64)> = None;
            for &k in &ks {
                let t = measure(at(k))?;
                let gather = t.mean("indirect") + t.mean("edges");
                let (g1, f1) = *base.get_or_insert((gather, t.mean("total")));
                sweep.push(format!(
                    "| {w}x{h} | {n} | {k} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} | {:.3} |",
                    t.mean("total"),
                    t.mean("photons") + t.mean("importance") + t.mean("selection"),
                    t.mean("gbuffer") + t.mean("resolve") + t.mean("direct"),
                    t.mean("shadow"),
                    t.mean("indirect"),
                    t.mean("edges"),
                    t.mean("filter"),
                    t.mean("gpu + readback"),
                    gather / g1,
                    t.mean("total") / f1,
                ));
                if layouts && k > 1 {
                    let d = measure(Settings {
                        deinterleave: true,
                        ..at(k)
                    })?;
                    layout_rows.push(format!(
                        "| {w}x{h} | {n} | {k} | {:.1} | {:.1} + {:.1} | {:.1} | {:.1} | {:.3} |",
                        t.mean("indirect"),
                        d.mean("split"),
                        d.mean("indirect"),
                        t.mean("gpu + readback"),
                        d.mean("gpu + readback"),
                        d.mean("gpu + readback") / t.mean("gpu + readback"),
                    ));
                }
            }
            if roof {
                // K = 1: the shadow map alone, and no shadows (the roof).
                let map = measure(Settings {
                    exact_edges: false,
                    ..at(1)
                })?;
                let none = measure(Settings {
                    shadows: false,
                    exact_edges: false,
                    ..at(1)
                })?;
                let evals = covered(w, h) * n as f64;
                roof_rows.push(format!(
                    "| {w}x{h} | {n} | {:.1} | {:.1} | {:.2e} |",
                    map.mean("indirect"),
                    none.mean("indirect"),
                    evals / (none.mean("indirect") * 1e-3),
                ));
            }
        }
    }
    println!("device: {device}\n");
    println!(
        "| size | VPLs | K | total ms | CPU photons+importance+selection ms | G-buffer + direct ms | shadow ms | gather (indirect) ms | edge rays ms | filter ms | GPU + readback wall ms | gather + edge rays vs K=1 | frame vs K=1 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in sweep {
        println!("{r}");
    }
    if layouts {
        println!(
            "\n| size | VPLs | K | gather, in place (every K-th pixel) ms | deinterleaved: split + gather ms | GPU + readback wall, in place ms | GPU + readback wall, deinterleaved ms | deinterleaved vs in place (wall) |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for r in layout_rows {
            println!("{r}");
        }
    }
    if roof {
        println!(
            "\n| size | VPLs | gather, K=1, map only (no edge rays) ms | gather, K=1, no shadows ms | unshadowed evals/s (roof) |"
        );
        println!("|---|---|---|---|---|");
        for r in roof_rows {
            println!("{r}");
        }
    }
    Ok(())
}
