//! Scalable visibility: `cargo bench --bench visibility [-- --quick]
//! [--only cost|stages|error|targets] [--out DIR] [--force]`.
//!
//! 1. **cost**: shadow-stage ms (hemicube raster + ISM splat + pull-push,
//!    run again alone and waited for: lavapipe's timestamps miss most of
//!    the splat) and whole-frame ms (wall clock), frames 2–3, for
//!    `--shadows exact` (every map drawn each frame, and kept maps: the
//!    steady state of a still view), `rays`, `ism`, `hybrid`, and what
//!    `auto` picks, at N ∈ {256, 1024, 4096} VPLs, 256², on `cornell_box`
//!    (32 triangles), `hall_coarse` (832), `hall` (100 380) and `terrain`
//!    (999 700); with the shadow stage's GPU memory. Exact hemicubes on the
//!    large scenes at large N take minutes a frame on lavapipe: those rows
//!    are extrapolated from N = 256 (cost ∝ N) and marked "est.".
//! 2. **stages**: the rest of the frame per scene size: load + BVH build,
//!    photons, importance, G-buffer, and the per-frame geometry update.
//! 3. **error**: relMSE and energy against `bounce reference` (1024 spp,
//!    64²) for each mode, one frame and accumulated, on the Cornell box
//!    (1024 VPLs, 32 frames) and the hall (256 VPLs, 16 frames; exact one
//!    frame only, 12 s a frame there).
//!
//! 4. **targets**: issue 28's targets at the defaults (128×96, 1024 VPLs,
//!    `auto`): the 10⁵-triangle `hall` (lit through louvres) against the
//!    40-triangle `cornell_room` held still, first frame, steady frames
//!    9–16, and the camera moving 1 % of the scene's diagonal a frame; the
//!    Cornell room's shadow stage in the steady state with kept maps and
//!    with every map drawn; and the hall's one-frame error against the
//!    reference (128×96, 1024 spp at pixel centres) for auto and exact
//!    hemicubes (a minute a frame on lavapipe; skipped with `--quick`).
//!
//! Prints Markdown tables and writes them to `DIR/report.md` (default
//! `out/bench-visibility`, kept unless `--force`; written atomically).

use bounce::frame::Frame;
use bounce::render::settings::Visibility;
use bounce::render::{Renderer, Settings};
use bounce::scene::{World, open};
use std::fmt::Write;
use std::time::Instant;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    let i = args.iter().position(|a| a == name)?;
    args.get(i + 1).cloned()
}

struct Timing {
    shadow_ms: f64,
    frame_ms: f64,
    memory_mb: f64,
}

/// Renders `frames` frames; the last two frames' mean shadow-stage and
/// whole-frame ms.
fn time(world: &World, scene: &bounce::scene::Scene, s: Settings, frames: usize) -> Timing {
    let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
    let mut r = Renderer::new(gpu, scene, world, s).expect("renderer");
    let cam = world.camera(None);
    let (mut shadow, mut total, mut n) = (0.0, 0.0, 0);
    for f in 0..frames {
        let t = Instant::now();
        let out = r.render(world, &cam).expect("frame");
        let wall = t.elapsed().as_secs_f64() * 1e3;
        if f + 2 >= frames {
            drop(out);
            shadow += r.time_shadow_stage().expect("shadow stage");
            total += wall;
            n += 1;
        }
    }
    Timing {
        shadow_ms: shadow / n as f64,
        frame_ms: total / n as f64,
        memory_mb: r.shadow_memory() as f64 / 1048576.0,
    }
}

fn settings(size: u32, vpls: usize, v: Visibility) -> Settings {
    Settings {
        width: size,
        height: size,
        vpls,
        visibility: v,
        ..Default::default()
    }
}

/// The modes of the cost table: (label, shadows, keep maps).
const MODES: [(&str, Visibility, bool); 5] = [
    ("exact, every map drawn", Visibility::Exact, false),
    ("exact, kept maps", Visibility::Exact, true),
    ("rays", Visibility::Rays, true),
    ("ism", Visibility::Ism, true),
    ("hybrid", Visibility::Hybrid, true),
];

fn cost(report: &mut String, quick: bool) {
    let scenes = ["cornell_box", "hall_coarse", "hall", "terrain"];
    let ns: &[usize] = if quick { &[256] } else { &[256, 1024, 4096] };
    writeln!(
        report,
        "\n### Shadow stage and frame, 256², ms (GPU memory of the shadow stage, MB), frames 2–3\n"
    )
    .unwrap();
    let heads: Vec<String> = MODES
        .iter()
        .map(|(l, _, _)| format!("{l} shadow / frame"))
        .collect();
    writeln!(
        report,
        "| scene | triangles | N | auto → | {} |",
        heads.join(" | ")
    )
    .unwrap();
    writeln!(report, "|---|---|---|---|{}", "---|".repeat(MODES.len())).unwrap();
    for name in scenes {
        let scene = open(name).expect("built-in scene");
        let world = scene.world(0.0);
        let tris = world.triangles.len();
        let mut base: Vec<Option<Timing>> = (0..MODES.len()).map(|_| None).collect();
        for &n in ns {
            let mut cells = Vec::new();
            for (m, &(label, mode, keep)) in MODES.iter().enumerate() {
                // Hemicubes over 10⁵+ triangles: every map drawn is
                // extrapolated past N = 256 (cost ∝ N); kept maps' first
                // frame draws them all (minutes), measured at N = 256 only.
                let maps = matches!(mode, Visibility::Exact | Visibility::Hybrid);
                let slow = maps && tris > 50_000;
                let cell = if slow && (n > 256 || tris > 500_000) {
                    match &base[m] {
                        Some(b) if !keep || mode == Visibility::Hybrid => format!(
                            "{:.0} / {:.0} (est.)",
                            b.shadow_ms * n as f64 / 256.0,
                            b.frame_ms * n as f64 / 256.0
                        ),
                        _ => "— (minutes a frame)".into(),
                    }
                } else {
                    let s = Settings {
                        keep_maps: keep,
                        ..settings(256, n, mode)
                    };
                    let t = time(&world, &scene, s, 3);
                    let c = format!(
                        "{:.0} / {:.0} ({:.0})",
                        t.shadow_ms, t.frame_ms, t.memory_mb
                    );
                    if n == 256 {
                        base[m] = Some(t);
                    }
                    c
                };
                eprintln!("{name} N={n} {label}: {cell}");
                cells.push(cell);
            }
            let scale = bounce::render::cost::Scale {
                triangles: tris,
                vpls: n,
                pixels: 256 * 256,
                interleave: bounce::render::settings::DEFAULT_INTERLEAVE,
                accumulate: false,
                survival: None,
                costs: Default::default(),
            };
            let auto = Visibility::Auto.resolve(&scale).name();
            writeln!(
                report,
                "| {name} | {tris} | {n} | {auto} | {} |",
                cells.join(" | ")
            )
            .unwrap();
        }
    }
}

fn stages(report: &mut String) {
    writeln!(
        report,
        "\n### The rest of the frame by scene size (256², 1024 VPLs, ism), ms\n"
    )
    .unwrap();
    writeln!(report, "| scene | triangles | load | BVH build | photons | importance | G-buffer | geometry update, 1 % moved | GPU memory: scene + shadows, MB |").unwrap();
    writeln!(report, "|---|---|---|---|---|---|---|---|---|").unwrap();
    for name in ["hall_coarse", "hall", "terrain"] {
        let t = Instant::now();
        let scene = open(name).expect("built-in scene");
        let world = scene.world(0.0);
        let load = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let bvh = world.bvh();
        let build = t.elapsed().as_secs_f64() * 1e3;
        drop(bvh);
        let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
        let mut r = Renderer::new(gpu, &scene, &world, settings(256, 1024, Visibility::Ism))
            .expect("renderer");
        let cam = world.camera(None);
        let mut last = None;
        for _ in 0..3 {
            last = Some(r.render(&world, &cam).expect("frame").stats);
        }
        let s = last.expect("three frames");
        let get = |list: &[(&str, f64)], keys: &[&str]| -> f64 {
            list.iter()
                .filter(|(k, _)| keys.contains(k))
                .map(|(_, v)| v)
                .sum()
        };
        // A moved world: 1 % of the triangles shifted, as an animated
        // node's would be.
        let mut moved = world.clone();
        let n = moved.triangles.len();
        for t in &mut moved.triangles[..n / 100] {
            for v in t.iter_mut() {
                v.x += 1e-3;
            }
        }
        let t = Instant::now();
        r.render(&moved, &cam).expect("frame");
        let update = t.elapsed().as_secs_f64() * 1e3 - s.total_ms;
        writeln!(
            report,
            "| {name} | {} | {load:.0} | {build:.0} | {:.1} | {:.1} | {:.1} | {update:.0} | {:.0} + {:.0} |",
            world.triangles.len(),
            get(&s.cpu_ms, &["photons"]),
            get(&s.cpu_ms, &["importance"]),
            get(&s.gpu_ms, &["gbuffer", "resolve"]),
            r.scene_memory() as f64 / 1048576.0,
            r.shadow_memory() as f64 / 1048576.0,
        )
        .unwrap();
        eprintln!("{name}: stages done");
    }
}

fn rel_mse(a: &Frame, r: &Frame) -> (f64, f64) {
    let l = |p: glam::Vec3| (p.x + p.y + p.z) as f64 / 3.0;
    let (mut e, mut sa, mut sr) = (0.0, 0.0, 0.0);
    for (p, q) in a.pixels.iter().zip(&r.pixels) {
        let (x, y) = (l(*p), l(*q));
        e += (x - y) * (x - y) / (y * y + 1e-2);
        sa += x;
        sr += y;
    }
    (e / a.pixels.len() as f64, sa / sr)
}

fn error(report: &mut String, quick: bool) {
    writeln!(
        report,
        "\n### Error against the reference (64², 1024 spp): relMSE (energy ratio)\n"
    )
    .unwrap();
    writeln!(report, "| scene | VPLs | mode | one frame | accumulated |").unwrap();
    writeln!(report, "|---|---|---|---|---|").unwrap();
    // (scene, VPLs, accumulated frames, modes with accumulation): exact
    // hemicubes over the hall's 10⁵ triangles take 12 s a frame at 256
    // VPLs, so it is measured on one frame only.
    let frames = if quick { 8 } else { 32 };
    let runs = [
        (
            "cornell_box",
            1024,
            frames,
            &[Visibility::Exact, Visibility::Ism, Visibility::Hybrid][..],
        ),
        (
            "hall",
            256,
            frames / 2,
            &[Visibility::Ism, Visibility::Hybrid][..],
        ),
    ];
    for (name, vpls, frames, accumulated) in runs {
        let scene = open(name).expect("built-in scene");
        let world = scene.world(0.0);
        let bvh = world.bvh();
        let rs = bounce::reference::Settings {
            width: 64,
            height: 64,
            spp: if quick { 256 } else { 1024 },
            ..Default::default()
        };
        let reference = bounce::reference::render(&world, &bvh, &rs, &|| {}).expect("reference");
        for mode in [Visibility::Exact, Visibility::Ism, Visibility::Hybrid] {
            let mut cells = Vec::new();
            for acc in [false, true] {
                if acc && !accumulated.contains(&mode) {
                    cells.push("—".to_string());
                    continue;
                }
                let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
                let s = Settings {
                    accumulate: acc,
                    ..settings(64, vpls, mode)
                };
                let mut r = Renderer::new(gpu, &scene, &world, s).expect("renderer");
                let cam = world.camera(None);
                let mut img = None;
                for _ in 0..if acc { frames } else { 1 } {
                    img = Some(r.render(&world, &cam).expect("frame").image);
                }
                let (e, ratio) = rel_mse(&img.expect("a frame"), &reference);
                cells.push(format!("{e:.4} ({ratio:.3})"));
            }
            eprintln!("{name} {}: {cells:?}", mode.name());
            writeln!(
                report,
                "| {name} | {vpls} | {} | {} | {} ({frames} frames) |",
                mode.name(),
                cells[0],
                cells[1]
            )
            .unwrap();
        }
    }
}

/// Per-frame wall ms and GPU shadow-stage ms of `frames` frames of `name`
/// at the defaults (128×96, 1024 VPLs, `auto` unless `v`), the scene held
/// at t = 0 and the camera moved `step` × the diagonal a frame along its
/// right vector.
fn run_frames(
    name: &str,
    v: Visibility,
    keep: bool,
    frames: usize,
    step: f32,
) -> (Vec<f64>, Vec<f64>, String) {
    let scene = open(name).expect("built-in scene");
    let world = scene.world(0.0);
    let s = Settings {
        width: 128,
        height: 96,
        vpls: 1024,
        visibility: v,
        keep_maps: keep,
        ..Default::default()
    };
    let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
    let mut r = Renderer::new(gpu, &scene, &world, s).expect("renderer");
    let used = r.visibility().name().to_string();
    let cam0 = world.camera(None);
    let (mut wall, mut shadow) = (Vec::new(), Vec::new());
    for f in 0..frames {
        let mut cam = cam0;
        cam.position += cam.right * (step * world.diagonal() * f as f32);
        let t = Instant::now();
        let out = r.render(&world, &cam).expect("frame");
        wall.push(t.elapsed().as_secs_f64() * 1e3);
        let sh: f64 = out
            .stats
            .gpu_ms
            .iter()
            .filter(|(k, _)| *k == "shadow")
            .map(|(_, v)| v)
            .sum();
        shadow.push(sh);
    }
    (wall, shadow, used)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn targets(report: &mut String, quick: bool) {
    writeln!(
        report,
        "\n### Issue 28's targets at the defaults (128×96, 1024 VPLs, auto), wall ms a frame\n"
    )
    .unwrap();
    writeln!(
        report,
        "| scene | auto → | first frame | steady (frames 9–16), still | camera moving 1 % a frame (frames 9–16) |"
    )
    .unwrap();
    writeln!(report, "|---|---|---|---|---|").unwrap();
    let mut rows = Vec::new();
    for name in ["cornell_room", "hall"] {
        let (still, _, used) = run_frames(name, Visibility::Auto, true, 16, 0.0);
        let (moving, _, _) = run_frames(name, Visibility::Auto, true, 16, 0.01);
        let row = (still[0], mean(&still[8..]), mean(&moving[8..]));
        eprintln!("{name}: {row:?}");
        writeln!(
            report,
            "| {name} | {used} | {:.0} | {:.0} | {:.0} |",
            row.0, row.1, row.2
        )
        .unwrap();
        rows.push(row);
    }
    let (room, hall) = (rows[0], rows[1]);
    writeln!(
        report,
        "| hall ÷ room | | {:.2}× (target ≤ 10×) | {:.2}× (≤ 3×) | {:.2}× (≤ 4×) |",
        hall.0 / room.0,
        hall.1 / room.1,
        hall.2 / room.2
    )
    .unwrap();
    let (_, kept, _) = run_frames("cornell_room", Visibility::Exact, true, 16, 0.0);
    let (_, drawn, _) = run_frames("cornell_room", Visibility::Exact, false, 16, 0.0);
    let (k, d) = (mean(&kept[8..]), mean(&drawn[8..]));
    writeln!(
        report,
        "\nStill `cornell_room`, exact hemicubes, shadow stage (GPU ms, frames 9–16): kept maps {k:.1}, every map drawn {d:.1}: {:.1} % (target ≤ 15 %).",
        100.0 * k / d
    )
    .unwrap();
    if quick {
        return;
    }
    let scene = open("hall").expect("built-in scene");
    let world = scene.world(0.0);
    let bvh = world.bvh();
    let rs = bounce::reference::Settings {
        width: 128,
        height: 96,
        spp: 1024,
        box_filter: false,
        ..Default::default()
    };
    let reference = bounce::reference::render(&world, &bvh, &rs, &|| {}).expect("reference");
    writeln!(
        report,
        "\n`hall`, one frame at the defaults against the reference (128×96, 1024 spp at pixel centres):\n\n| mode | relMSE | energy |\n|---|---|---|"
    )
    .unwrap();
    for v in [Visibility::Auto, Visibility::Exact, Visibility::Ism] {
        let s = Settings {
            width: 128,
            height: 96,
            vpls: 1024,
            visibility: v,
            ..Default::default()
        };
        let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
        let mut r = Renderer::new(gpu, &scene, &world, s).expect("renderer");
        let img = r.render(&world, &world.camera(None)).expect("frame").image;
        let e = bounce::metrics::relmse(&img, &reference).expect("sizes");
        let ratio = img.mean() / reference.mean();
        eprintln!("hall {}: relMSE {e:.4}, energy {ratio:.4}", v.name());
        writeln!(report, "| {} | {e:.4} | {ratio:.4} |", v.name()).unwrap();
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let force = std::env::args().any(|a| a == "--force");
    let only = arg("--only");
    let dir = std::path::PathBuf::from(arg("--out").unwrap_or("out/bench-visibility".into()));
    let path = dir.join("report.md");
    if path.exists() && !force {
        eprintln!(
            "error: {} exists; give --force to overwrite it",
            path.display()
        );
        std::process::exit(1);
    }
    let gpu = bounce::gpu::Gpu::new().expect("a GPU adapter");
    let mut report = format!("## Scalable visibility on {}\n", gpu.describe());
    drop(gpu);
    let run = |part: &str| only.as_deref().is_none_or(|o| o == part);
    if run("cost") {
        cost(&mut report, quick);
    }
    if run("stages") {
        stages(&mut report);
    }
    if run("error") {
        error(&mut report, quick);
    }
    if run("targets") {
        targets(&mut report, quick);
    }
    println!("{report}");
    std::fs::create_dir_all(&dir).expect("output folder");
    let tmp = dir.join(".report.md.tmp");
    std::fs::write(&tmp, &report).expect("write report");
    std::fs::rename(&tmp, &path).expect("move report into place");
    eprintln!("wrote {}", path.display());
}
