//! The `bounce` command line.

mod bench;

use crate::frame::{self, Frame};
use crate::reference::{self, Settings};
use crate::scene::{self, Scene, World};
use crate::trace::Bvh;
use anyhow::{Context as _, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const DEFAULT_SCENE: &str = "cornell_box";

#[derive(Parser, Debug)]
#[command(
    name = "bounce",
    version,
    about = "Instant-radiosity renderer (virtual point lights) with an unbiased CPU reference.",
    long_about = "Instant-radiosity renderer (virtual point lights) with an unbiased CPU reference.\n\n\
        SCENE is a .gltf/.glb file or the name of a built-in scene: cornell_box, \
        cornell_box_animated, furnace.\n\n\
        With no command, bounce opens the window on the built-in Cornell box when a display \
        is present (DISPLAY or WAYLAND_DISPLAY set; the same as `bounce view`), and otherwise \
        renders it headless (the same as `bounce render`)."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render frames headless with the GPU instant-radiosity renderer (EXR + PNG).
    Render(RenderArgs),
    /// Open a window: fly through the scene with live VPL controls and statistics.
    View(ViewArgs),
    /// Render the unbiased reference image with the CPU path tracer.
    Reference(ReferenceArgs),
    /// Print error metrics (RMSE, relMSE, SMAPE, FLIP) of TEST against REFERENCE.
    Compare {
        /// The image being judged (linear EXR).
        test: PathBuf,
        /// The ground truth (linear EXR).
        reference: PathBuf,
    },
    /// Temporal error (flicker) and per-frame error of a frame set.
    Flicker {
        /// Folder of frame_NNNN.exr files (from `bounce render`).
        dir: PathBuf,
        /// Reference frame set of the same sequence (from `bounce reference --frames`);
        /// without it the view is taken as static (the reference constant).
        #[arg(long)]
        reference: Option<PathBuf>,
    },
    /// Speed against error: sweep sampler × VPL count over an animated sequence
    /// (ms/frame per stage, relMSE against the reference, TE); CSV, Markdown, PNG.
    Bench(bench::BenchArgs),
    /// Describe a scene: geometry, lights, cameras, animation and what the loader ignored.
    Info {
        /// A .gltf/.glb file or a built-in scene name.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: String,
    },
}

#[derive(Args, Debug)]
struct ReferenceArgs {
    /// A .gltf/.glb file or a built-in scene name.
    #[arg(default_value = DEFAULT_SCENE)]
    scene: String,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    spp: u32,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = frame::parse_size)]
    size: (u32, u32),
    /// Output EXR (linear radiance); a tonemapped PNG is written beside it.
    /// Default: out/<scene>-reference.exr.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Largest number of diffuse bounces (0 = emitters only, 1 = direct light).
    /// Default: unlimited, ended by Russian roulette.
    #[arg(long)]
    max_bounces: Option<u32>,
    /// Seed of every random choice; the same seed gives the same image.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Index of the scene camera to use (default: the first; a framing camera if the file has none).
    #[arg(long)]
    camera: Option<usize>,
    /// Animation time in seconds (of the first frame).
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// Render a frame sequence (times TIME + i/FPS) into the folder --out,
    /// as frame_NNNN.exr/.png: the reference for `bounce flicker --reference`.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    /// Frames per second of scene time, with --frames.
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Sample every pixel at its centre instead of box-filtering it, to match
    /// renders that point-sample (`bounce render` without --accumulate).
    #[arg(long)]
    pixel_centers: bool,
    /// Exposure in stops for the PNG only; the EXR is never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
#[command(after_help = concat!("Keys: ", crate::keys_help!(), ".\n\n\
The window accumulates while nothing moves (any change of camera, time or setting restarts it); \
exposure and the VPL overlay are display-only."))]
struct ViewArgs {
    /// A .gltf/.glb file or a built-in scene name.
    #[arg(default_value = DEFAULT_SCENE)]
    scene: String,
    /// Window size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x540", value_parser = frame::parse_size)]
    size: (u32, u32),
    /// Render size as a fraction of the window (nearest-neighbour upscaled).
    /// Default: 0.5 on a software (CPU) device, 1 on a GPU.
    #[arg(long)]
    scale: Option<f32>,
    #[command(flatten)]
    r: RendererArgs,
    /// Index of the scene camera to start from (default: the first; a framing camera if the file has none).
    #[arg(long)]
    camera: Option<usize>,
    /// Scene time to start at, in seconds.
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// Start with the animation playing (default: paused, so the image converges).
    #[arg(long)]
    play: bool,
    /// Exposure in stops (display and screenshot PNGs; the EXR is never scaled).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Close after this many rendered frames (for scripts and tests).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    frames: Option<u64>,
    /// With --frames: save the last frame to this PNG, and its linear EXR beside it.
    #[arg(long, requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Folder for screenshots taken with P/F12 or the panel's button
    /// (numbered, never overwritten).
    #[arg(long, default_value = "out/screenshots")]
    screenshot_dir: PathBuf,
    /// Still frames averaged before the renderer idles.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..))]
    accumulate_limit: u64,
    /// Overwrite an existing --screenshot.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct RenderArgs {
    /// A .gltf/.glb file or a built-in scene name.
    #[arg(default_value = DEFAULT_SCENE)]
    scene: String,
    /// Number of frames.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    /// Frames per second of scene time (frame i shows time START + i/FPS).
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Scene time of the first frame, in seconds.
    #[arg(long, default_value_t = 0.0)]
    start: f32,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = frame::parse_size)]
    size: (u32, u32),
    #[command(flatten)]
    r: RendererArgs,
    /// Average the frames (Keller's accumulation buffer): new photons, VPLs and
    /// sub-pixel jitter every frame. Frame i is the mean of frames 0..=i.
    #[arg(long)]
    accumulate: bool,
    /// Index of the scene camera (default: the first; a framing camera if the file has none).
    #[arg(long)]
    camera: Option<usize>,
    /// Exposure in stops for the PNGs only; the EXRs are never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Output folder for frame_NNNN.exr and frame_NNNN.png. Default: out/<scene>/.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print per-pass GPU timings (where timestamp queries exist) and CPU timings.
    #[arg(long)]
    stats: bool,
    /// Overwrite an existing frame set.
    #[arg(long)]
    force: bool,
}

/// Renderer flags shared by `render` and `view`.
#[derive(Args, Debug, Clone)]
struct RendererArgs {
    /// VPLs per frame (N).
    #[arg(long, default_value_t = 256)]
    vpls: usize,
    /// Light paths shot per frame (M). Default: 4 × VPLS.
    #[arg(long)]
    paths: Option<usize>,
    /// How VPLs are chosen each frame.
    #[arg(long, value_enum, default_value_t = crate::vpl::SamplerKind::Mh)]
    sampler: crate::vpl::SamplerKind,
    /// MH only: probability that a chain proposes a move each frame (lower: steadier, slower to adapt).
    #[arg(long, default_value_t = crate::vpl::mh::DEFAULT_RATE)]
    mh_rate: f64,
    /// Geometry-term clamp, in units of 1/diagonal² of the scene bounds; 0 = off (unbiased).
    #[arg(long, default_value_t = 100.0)]
    clamp: f32,
    /// Hemicube face size of each VPL's shadow map, in texels.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(4..=4096))]
    shadow_res: u32,
    /// Receiver offset along the normal before each shadow lookup, in shadow-map texels.
    #[arg(long, default_value_t = 1.0)]
    normal_offset: f32,
    /// Seed of every random choice; the same seed gives the same frames on the same device.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

impl RendererArgs {
    /// Checks the values and makes the renderer's settings.
    fn settings(&self, (width, height): (u32, u32)) -> Result<crate::render::Settings> {
        if !(0.0..=1.0).contains(&self.mh_rate) {
            bail!("--mh-rate must be between 0 and 1");
        }
        if !(self.clamp.is_finite() && self.clamp >= 0.0) {
            bail!("--clamp must be 0 (off) or positive");
        }
        if self.vpls == 0 {
            bail!("--vpls must be at least 1");
        }
        Ok(crate::render::Settings {
            width,
            height,
            vpls: self.vpls,
            paths: self.paths,
            clamp: self.clamp,
            vpl_shadow_res: self.shadow_res,
            normal_offset: self.normal_offset,
            sampler: self.sampler,
            mh_rate: self.mh_rate,
            seed: self.seed,
            ..crate::render::Settings::default()
        })
    }
}

pub fn main() -> ExitCode {
    ensure_runtime_dir();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each cause only if the message so far does not
/// already say it (library errors often include their source's text).
fn error_chain(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}

/// Vulkan and windowing libraries expect `XDG_RUNTIME_DIR`; without it they
/// print errors. If it is unset, point it at a private folder (0700).
fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("bounce-runtime-{}", process_uid()));
    if std::fs::create_dir_all(&dir).is_ok() {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        // SAFETY: called first thing in main, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn process_uid() -> u32 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(0)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None if display_present() => view_cmd(default_args::<ViewArgs>()),
        None => render_cmd(default_args::<RenderArgs>()),
        Some(Command::View(a)) => view_cmd(a),
        Some(Command::Render(a)) => render_cmd(a),
        Some(Command::Reference(a)) => reference_cmd(a),
        Some(Command::Compare { test, reference }) => compare_cmd(&test, &reference),
        Some(Command::Info { scene }) => info_cmd(&scene),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::Flicker { dir, reference }) => flicker_cmd(&dir, reference.as_deref()),
    }
}

/// A command's arguments with every default, as if given alone.
fn default_args<A: Args + clap::FromArgMatches>() -> A {
    #[derive(Parser)]
    struct Wrap<A: Args> {
        #[command(flatten)]
        a: A,
    }
    Wrap::<A>::parse_from(["bounce"]).a
}

/// A window system to open a window on.
fn display_present() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

fn view_cmd(a: ViewArgs) -> Result<()> {
    if let Some(s) = a.scale
        && !(s.is_finite() && s > 0.0 && s <= 4.0)
    {
        bail!("--scale must be in (0, 4]");
    }
    if !a.time.is_finite() {
        bail!("--time must be a finite number of seconds");
    }
    if let Some(p) = &a.screenshot
        && p.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png"))
    {
        bail!(
            "--screenshot '{}' must name a .png file; the linear EXR is written beside it",
            p.display()
        );
    }
    let settings = a.r.settings(a.size)?;
    if settings.vpls > crate::app::MAX_VPLS {
        bail!(
            "--vpls {}: the window offers at most {} VPLs (bounce render takes more)",
            settings.vpls,
            crate::app::MAX_VPLS
        );
    }
    let (scene, world) = open_at(&a.scene, a.time, a.camera)?;
    let opts = crate::app::Options {
        size: a.size,
        scale: a.scale,
        settings,
        camera: a.camera,
        time: a.time,
        play: a.play,
        exposure: a.exposure,
        frames: a.frames,
        screenshot: a.screenshot,
        screenshot_dir: a.screenshot_dir,
        force: a.force,
        accumulate_limit: a.accumulate_limit,
    };
    crate::app::run(scene, world, opts)?;
    Ok(())
}

fn scene_stem(spec: &str) -> String {
    Path::new(spec)
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
}

/// Loads a scene and prints what the loader reported, once.
pub fn load_scene(spec: &str) -> Result<Scene> {
    let scene = scene::open(spec)?;
    for n in &scene.report.notes {
        eprintln!("note: {}: {n}", scene.name);
    }
    if let Some(line) = scene.report.ignored_line() {
        eprintln!("note: {}: {line}", scene.name);
    }
    if scene.report.degenerate_triangles > 0 {
        eprintln!(
            "warning: {}: skipped {} degenerate (zero-area) triangles",
            scene.name, scene.report.degenerate_triangles
        );
    }
    Ok(scene)
}

/// Loads a scene, instances it at time `t` and checks `--camera`.
fn open_at(spec: &str, t: f32, camera: Option<usize>) -> Result<(Scene, World)> {
    if !t.is_finite() {
        bail!("the scene time must be a finite number of seconds");
    }
    let scene = load_scene(spec)?;
    let world = scene.world(t);
    warn_if_dark(&scene, &world);
    if let Some(c) = camera
        && c >= world.cameras.len()
    {
        bail!(
            "--camera {c}: the scene has {} perspective camera(s)",
            world.cameras.len()
        );
    }
    Ok((scene, world))
}

fn warn_if_dark(scene: &Scene, world: &World) {
    if !world.has_light() {
        eprintln!(
            "warning: {}: the scene has no light (no emissive surface, no punctual light); it renders black",
            scene.name
        );
    }
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} rows, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn png_beside(exr: &Path) -> PathBuf {
    exr.with_extension("png")
}

fn reference_cmd(a: ReferenceArgs) -> Result<()> {
    let sequence = a.frames > 1;
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = scene_stem(&a.scene);
        PathBuf::from("out").join(if sequence {
            format!("{stem}-reference")
        } else {
            format!("{stem}-reference.exr")
        })
    });
    let targets: Vec<(PathBuf, PathBuf, f32)> = if sequence {
        if !(a.fps.is_finite() && a.fps > 0.0) {
            bail!("--fps must be a positive number");
        }
        (0..a.frames)
            .map(|i| {
                let (e, p) = frame_paths(&out, i);
                (e, p, a.time + i as f32 / a.fps)
            })
            .collect()
    } else {
        if out
            .extension()
            .is_none_or(|e| !e.eq_ignore_ascii_case("exr"))
        {
            bail!(
                "--out '{}' must name an .exr file (linear HDR); the PNG is written beside it",
                out.display()
            );
        }
        vec![(out.clone(), png_beside(&out), a.time)]
    };
    // Refuse before spending minutes on the render.
    for (e, p, _) in &targets {
        frame::check_overwrite(e, a.force)?;
        frame::check_overwrite(p, a.force)?;
    }
    let (scene, world0) = open_at(&a.scene, a.time, a.camera)?;
    let (width, height) = a.size;
    let settings = Settings {
        width,
        height,
        spp: a.spp,
        max_bounces: a.max_bounces,
        seed: a.seed,
        camera: a.camera,
        box_filter: !a.pixel_centers,
        ..Settings::default()
    };
    let pb = progress_bar(
        height as u64 * targets.len() as u64,
        &format!(
            "reference {} {}x{} {} spp",
            scene.name, width, height, a.spp
        ),
    );
    let start = std::time::Instant::now();
    let mut triangles = 0;
    for (exr, png, t) in &targets {
        let world = if *t == a.time {
            world0.clone()
        } else {
            scene.world(*t)
        };
        triangles = world.triangles.len();
        let bvh = Bvh::build(&world.triangles);
        let img = reference::render(&world, &bvh, &settings, &|| pb.inc(1))?;
        img.write_exr(exr, a.force)?;
        img.write_png(png, a.exposure, a.force)?;
    }
    pb.finish_and_clear();
    let what = if sequence {
        format!("{} frames to {}", targets.len(), out.display())
    } else {
        format!("{} and {}", out.display(), png_beside(&out).display())
    };
    eprintln!(
        "wrote {what} ({:.2} s, {triangles} triangles)",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Frame file names in a frame-set folder.
pub fn frame_paths(dir: &Path, i: u32) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("frame_{i:04}.exr")),
        dir.join(format!("frame_{i:04}.png")),
    )
}

fn render_cmd(a: RenderArgs) -> Result<()> {
    use crate::render::{Renderer, Settings};
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(scene_stem(&a.scene)));
    if dir.exists() && !dir.is_dir() {
        bail!("--out '{}' exists and is not a folder", dir.display());
    }
    // Refuse before any work if a frame set is already there.
    if !a.force && dir.is_dir() {
        let existing = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read '{}'", dir.display()))?
            .filter_map(|e| e.ok())
            .any(|e| e.file_name().to_string_lossy().starts_with("frame_"));
        if existing {
            bail!(
                "'{}' already holds a frame set; pass --force to overwrite it",
                dir.display()
            );
        }
    }
    if !(a.fps.is_finite() && a.fps > 0.0 && a.start.is_finite()) {
        bail!("--fps must be a positive number and --start a finite time");
    }
    let settings = Settings {
        accumulate: a.accumulate,
        ..a.r.settings(a.size)?
    };
    let (scene, world0) = open_at(&a.scene, a.start, a.camera)?;
    if a.accumulate && scene.is_animated() && a.frames > 1 {
        eprintln!(
            "warning: --accumulate averages frames; the scene's animation is held at --start"
        );
    }
    let gpu = crate::gpu::Gpu::new()?;
    eprintln!("device: {}", gpu.describe());
    let mut renderer = Renderer::new(gpu, &scene, &world0, settings)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create '{}'", dir.display()))?;
    let pb = ProgressBar::new(a.frames as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "render [{bar:40}] {pos}/{len} frames, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let mut totals = crate::render::StageTimes::default();
    let start = std::time::Instant::now();
    for i in 0..a.frames {
        let t = if a.accumulate {
            a.start
        } else {
            a.start + i as f32 / a.fps
        };
        let world = if scene.is_animated() && t != a.start {
            scene.world(t)
        } else {
            world0.clone()
        };
        let camera = world.camera(a.camera);
        let out = renderer.render(&world, &camera)?;
        let (exr, png) = frame_paths(&dir, i);
        out.image.write_exr(&exr, true)?;
        out.image.write_png(&png, a.exposure, true)?;
        if a.stats {
            let s = &out.stats;
            let cpu: Vec<String> = s
                .cpu_ms
                .iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect();
            let gpu: Vec<String> = s
                .gpu_ms
                .iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect();
            let line = format!(
                "frame {i}: {:.1} ms | cpu ms: {} | gpu ms: {} | {} candidates, {} vpls, accepted {:.2}, kept {:.2}",
                s.total_ms,
                cpu.join(", "),
                if gpu.is_empty() {
                    "n/a (no timestamp queries)".into()
                } else {
                    gpu.join(", ")
                },
                s.candidates,
                s.vpls,
                s.acceptance,
                s.kept
            );
            // A hidden bar (no terminal) swallows println; print directly then.
            if pb.is_hidden() {
                eprintln!("{line}");
            } else {
                pb.println(line);
            }
            totals.add(s);
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    if a.stats {
        let mean: Vec<String> = totals
            .means()
            .iter()
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect();
        eprintln!("mean ms/frame: {}", mean.join(", "));
    }
    eprintln!(
        "wrote {} frame(s) to {} ({:.2} s)",
        a.frames,
        dir.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn flicker_cmd(dir: &Path, reference: Option<&Path>) -> Result<()> {
    use crate::metrics::flicker;
    let frames = frame::read_sequence(dir)?;
    let refs = reference.map(frame::read_sequence).transpose()?;
    if let Some(r) = &refs
        && r.len() != frames.len()
    {
        bail!(
            "'{}' has {} frames but the reference has {}",
            dir.display(),
            frames.len(),
            r.len()
        );
    }
    if frames.len() < 2 {
        bail!(
            "'{}' has one frame; flicker needs at least two",
            dir.display()
        );
    }
    let te = flicker::temporal_errors(&frames, refs.as_deref())?;
    let mean = te.iter().sum::<f64>() / te.len() as f64;
    println!("frames {}", frames.len());
    println!(
        "TE     {mean:.6e}{}",
        if refs.is_none() {
            " (static view: no reference given)"
        } else {
            ""
        }
    );
    if let Some([lo, med, p90, hi]) = flicker::distribution(&te) {
        println!("TE per step: min {lo:.4e}, median {med:.4e}, p90 {p90:.4e}, max {hi:.4e}");
    }
    if let Some(r) = &refs {
        let rel: Vec<f64> = frames
            .iter()
            .zip(r)
            .map(|(f, r)| crate::metrics::relmse(f, r))
            .collect::<Result<_, _>>()?;
        let m = rel.iter().sum::<f64>() / rel.len() as f64;
        println!("relMSE {m:.6e} (mean over frames)");
        if let Some([lo, med, p90, hi]) = flicker::distribution(&rel) {
            println!(
                "relMSE per frame: min {lo:.4e}, median {med:.4e}, p90 {p90:.4e}, max {hi:.4e}"
            );
        }
    }
    Ok(())
}

fn compare_cmd(test: &Path, reference: &Path) -> Result<()> {
    let t = Frame::read_exr(test)?;
    let r = Frame::read_exr(reference)?;
    let e = crate::metrics::all(&t, &r).with_context(|| {
        format!(
            "cannot compare '{}' with '{}'",
            test.display(),
            reference.display()
        )
    })?;
    println!("rmse   {:.6e}", e.rmse);
    println!("relmse {:.6e}", e.relmse);
    println!("smape  {:.6e}", e.smape);
    println!("flip   {:.6e}", e.flip);
    println!(
        "mean   {:.6e} (reference {:.6e}, ratio {:.4})",
        t.mean(),
        r.mean(),
        t.mean() / r.mean()
    );
    Ok(())
}

fn info_cmd(spec: &str) -> Result<()> {
    let scene = load_scene(spec)?;
    let world = scene.world(0.0);
    let emitters = scene::emitters::Emitters::new(&world);
    println!("scene      {}", scene.name);
    println!("triangles  {}", world.triangles.len());
    println!("materials  {}", scene.materials.len());
    println!("textures   {}", scene.textures.len());
    println!(
        "emissive   {} triangles, {:.4} W emitted",
        emitters.count(),
        emitters.power()
    );
    println!("lights     {} punctual", world.lights.len());
    println!("cameras    {} perspective", world.cameras.len());
    println!("animation  {:.3} s", scene.duration());
    let (lo, hi) = world.bounds;
    println!("bounds     {lo} .. {hi}");
    warn_if_dark(&scene, &world);
    Ok(())
}
