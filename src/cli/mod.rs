//! The `bounce` command line.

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
        With no command, bounce renders the reference image of the built-in Cornell box \
        (the same as `bounce reference`)."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render the unbiased reference image with the CPU path tracer.
    Reference(ReferenceArgs),
    /// Print error metrics (RMSE, relMSE, SMAPE, FLIP) of TEST against REFERENCE.
    Compare {
        /// The image being judged (linear EXR).
        test: PathBuf,
        /// The ground truth (linear EXR).
        reference: PathBuf,
    },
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
    /// Animation time in seconds.
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// Exposure in stops for the PNG only; the EXR is never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => reference_cmd(ReferenceArgs::parse_default()),
        Some(Command::Reference(a)) => reference_cmd(a),
        Some(Command::Compare { test, reference }) => compare_cmd(&test, &reference),
        Some(Command::Info { scene }) => info_cmd(&scene),
    }
}

impl ReferenceArgs {
    fn parse_default() -> Self {
        #[derive(Parser)]
        struct Wrap {
            #[command(flatten)]
            a: ReferenceArgs,
        }
        Wrap::parse_from(["bounce"]).a
    }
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
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = Path::new(&a.scene)
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from("out").join(format!("{stem}-reference.exr"))
    });
    if out
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("exr"))
    {
        bail!(
            "--out '{}' must name an .exr file (linear HDR); the PNG is written beside it",
            out.display()
        );
    }
    let png = png_beside(&out);
    // Refuse before spending minutes on the render.
    frame::check_overwrite(&out, a.force)?;
    frame::check_overwrite(&png, a.force)?;

    let scene = load_scene(&a.scene)?;
    if !a.time.is_finite() {
        bail!("--time must be a finite number of seconds");
    }
    let world = scene.world(a.time);
    warn_if_dark(&scene, &world);
    if let Some(c) = a.camera
        && c >= world.cameras.len()
    {
        bail!(
            "--camera {c}: the scene has {} perspective camera(s)",
            world.cameras.len()
        );
    }
    let bvh = Bvh::build(&world.triangles);
    let (width, height) = a.size;
    let settings = Settings {
        width,
        height,
        spp: a.spp,
        max_bounces: a.max_bounces,
        seed: a.seed,
        camera: a.camera,
        ..Settings::default()
    };
    let pb = progress_bar(
        height as u64,
        &format!(
            "reference {} {}x{} {} spp",
            scene.name, width, height, a.spp
        ),
    );
    let start = std::time::Instant::now();
    let img = reference::render(&world, &bvh, &settings, &|| pb.inc(1))?;
    pb.finish_and_clear();
    img.write_exr(&out, a.force)?;
    img.write_png(&png, a.exposure, a.force)?;
    eprintln!(
        "wrote {} and {} ({:.2} s, {} triangles)",
        out.display(),
        png.display(),
        start.elapsed().as_secs_f64(),
        world.triangles.len()
    );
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
