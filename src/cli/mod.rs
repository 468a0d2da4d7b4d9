//! The `bounce` command line: the argument structs in `args.rs`, one file
//! per command group (`render.rs`, `view.rs`, `reference.rs`, `radiosity.rs`, `inspect.rs`
//! for info/compare/flicker, `bench.rs`), and here what they share: scene
//! opening, progress bars and the one `error:` line.

mod args;
mod bench;
mod costs;
pub use bench::plot_font;
mod inspect;
mod radiosity;
mod reference;
mod render;
mod view;

use crate::scene::{self, Scene, World};
use anyhow::{Result, bail};
use args::{Cli, Command, RenderArgs, ViewArgs};
use clap::{Args, Parser};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub use render::frame_paths;

const DEFAULT_SCENE: &str = "cornell_box";

pub fn main() -> ExitCode {
    quiet_on_closed_stdout();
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

/// A closed standard output (`bounce compare a.exr b.exr | head -1`) ends
/// the process quietly with 141, as SIGPIPE ends a C tool, instead of the
/// panic `println!` raises there. Every other panic keeps the default hook.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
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
        None if display_present() => view::run(default_args::<ViewArgs>()),
        None => render::run(default_args::<RenderArgs>()),
        Some(Command::View(a)) => view::run(a),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::Reference(a)) => reference::run(a),
        Some(Command::Radiosity(a)) => radiosity::run(a),
        Some(Command::Compare { test, reference }) => inspect::compare(&test, &reference),
        Some(Command::Info { scene, light }) => inspect::info(&scene, &light),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::Calibrate) => costs::calibrate(),
        Some(Command::Flicker { dir, reference }) => inspect::flicker(&dir, reference.as_deref()),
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

/// Loads a scene and adds the light `--sky`, `--sun` and the default ask
/// for, printing the note if a default was added.
pub fn load_lit(spec: &str, light: &args::LightArgs) -> Result<Scene> {
    let mut scene = load_scene(spec)?;
    if let Some(note) = scene.apply_lighting(&light.request()) {
        eprintln!("note: {}: {note}", scene.name);
    }
    Ok(scene)
}

/// Loads a scene with its light, instances it at time `t` and checks
/// `--camera`.
fn open_at(
    spec: &str,
    light: &args::LightArgs,
    t: f32,
    camera: Option<usize>,
) -> Result<(Scene, World)> {
    if !t.is_finite() {
        bail!("the scene time must be a finite number of seconds");
    }
    let scene = load_lit(spec, light)?;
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
            "warning: {}: the scene has no light (no emissive surface, no punctual light, no sky or sun); it renders black",
            scene.name
        );
    }
}

/// A progress bar over `len` units (rows, frames, runs) with ETA.
fn progress_bar(len: u64, what: &str, unit: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    // Its elapsed time keeps moving through long steps that report
    // nothing (the hierarchy's refinement of a large scene).
    pb.enable_steady_tick(std::time::Duration::from_millis(500));
    pb
}

/// Refuses an `--out` that does not name an .exr file.
fn check_exr_out(out: &Path) -> Result<()> {
    if out
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("exr"))
    {
        bail!(
            "--out '{}' must name an .exr file (linear HDR); the PNG is written beside it",
            out.display()
        );
    }
    Ok(())
}

fn png_beside(exr: &Path) -> PathBuf {
    exr.with_extension("png")
}

/// The `note:` line that says where VPL shadows come from, `auto` resolved.
pub fn shadows_note(
    r: &crate::render::Renderer,
    triangles: usize,
    costs: Option<&costs::Source>,
) -> String {
    use crate::render::settings::Visibility;
    let rays = if r.ray_queries() {
        "hardware ray queries"
    } else {
        "the software BVH"
    };
    let used = format!("{}, rays by {rays}", r.visibility().name());
    match r.settings().visibility {
        Visibility::Auto => format!(
            "note: shadows: {used} (--shadows auto: exact, kept hemicubes or rays by the cost model; this scene has {triangles} triangles; the device's costs: {})",
            costs.map_or_else(|| "lavapipe's built-in ones".to_string(), |c| c.to_string())
        ),
        v if !v.is_exact() => format!(
            "note: shadows: {used} is approximate: light can leak through walls and occluders thinner than its points' spacing; --shadows auto is exact"
        ),
        _ => format!("note: shadows: {used}"),
    }
}
