//! The command-line arguments. Renderer options are checked by
//! [`crate::render::Settings::validate`], not here, so their ranges live in
//! one place.

use super::DEFAULT_SCENE;
use crate::frame;
use crate::render::Settings;
use crate::vpl::SamplerKind;
use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "bounce",
    version,
    about = "Instant-radiosity renderer (virtual point lights) with an unbiased CPU reference.",
    long_about = "Instant-radiosity renderer (virtual point lights) with an unbiased CPU reference.\n\n\
        SCENE is a .gltf/.glb file or the name of a built-in scene: cornell_box, \
        cornell_box_animated, cornell_room, furnace, two_rooms, corridor, tiny_lamp, louvres (a room lit \
        through 2 mm louvre slats), sunlit_room (the default sky and sun through a window with \
        blinds), cove_room (lit only by an LED strip hidden in a cove, facing the wall), and the large hall_coarse (832 triangles), hall (100 380) and \
        terrain (999 700), generated when loaded.\n\n\
        With no command, bounce opens the window on the built-in Cornell box when a display \
        is present (DISPLAY or WAYLAND_DISPLAY set; the same as `bounce view`), and otherwise \
        renders it headless (the same as `bounce render`)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render frames headless with the GPU instant-radiosity renderer (EXR + PNG).
    Render(RenderArgs),
    /// Open a window: fly through the scene with live VPL controls and statistics.
    View(ViewArgs),
    /// Classical radiosity: mesh, hemicube form factors on the GPU, progressive
    /// shooting, and a Gouraud-shaded image from the scene camera (EXR + PNG).
    Radiosity(RadiosityArgs),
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
    Bench(BenchArgs),
    /// Measure this device's visibility costs for `--shadows auto` (hemicubes,
    /// lookups, shadow rays; about 10 s on a software device) and keep them
    /// in the cost cache ($XDG_CACHE_HOME/bounce/costs.tsv), replacing this
    /// device's line. `render`, `view` and `bench` measure once by themselves
    /// on a device with no line and none built in.
    Calibrate,
    /// Describe a scene: geometry, lights, cameras, animation and what the loader ignored.
    Info {
        /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
        #[arg(default_value = DEFAULT_SCENE)]
        scene: String,
        #[command(flatten)]
        light: LightArgs,
    },
}

/// Light from outside the file (docs/scenes.md, Sky, sun and the default light).
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct LightArgs {
    /// Sky light, added to the file's lights: a uniform radiance R,G,B, or
    /// ZENITH:HORIZON as R,G,B:R,G,B (a gradient up from the horizon; the
    /// horizon's colour below it), in W·sr⁻¹·m⁻² like emission. A
    /// horizontal surface under a uniform sky L receives πL W/m².
    #[arg(long, value_name = "R,G,B[:R,G,B]")]
    pub sky: Option<crate::scene::Sky>,
    /// Sun, a directional light added to the file's lights: AZIMUTH
    /// (degrees from +Z towards +X), ELEVATION (degrees above the horizon),
    /// IRRADIANCE (W/m² on a surface facing it), optional colour R,G,B.
    #[arg(long, value_name = "AZ,EL,IRR[,R,G,B]", allow_hyphen_values = true)]
    pub sun: Option<crate::scene::Sun>,
    /// Do not light a file that has no light of its own (it gets a default
    /// sky and sun otherwise, printed as a note).
    #[arg(long)]
    pub no_default_light: bool,
}

impl LightArgs {
    pub fn request(&self) -> crate::scene::lighting::Request {
        crate::scene::lighting::Request {
            sky: self.sky,
            sun: self.sun,
            no_default: self.no_default_light,
        }
    }
}

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    #[command(flatten)]
    pub light: LightArgs,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=MAX_SPP))]
    pub spp: u32,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = frame::parse_size)]
    pub size: (u32, u32),
    /// Output EXR (linear radiance); a tonemapped PNG is written beside it.
    /// Default: out/<scene>-reference.exr.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Largest number of diffuse bounces (0 = emitters only, 1 = direct light).
    /// Default: unlimited, ended by Russian roulette.
    #[arg(long)]
    pub max_bounces: Option<u32>,
    /// Seed of every random choice; the same seed gives the same image.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Index of the scene camera to use (default: the first; a framing camera if the file has none).
    #[arg(long)]
    pub camera: Option<usize>,
    /// Animation time in seconds (of the first frame).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
    pub time: f32,
    /// Render a frame sequence (times TIME + i/FPS) into the folder --out,
    /// as frame_NNNN.exr/.png: the reference for `bounce flicker --reference`.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES))]
    pub frames: u32,
    /// Frames per second of scene time, with --frames.
    #[arg(long, default_value_t = 30.0, value_parser = positive)]
    pub fps: f32,
    /// Sample every pixel at its centre instead of box-filtering it, to match
    /// renders that point-sample (`bounce render` without --accumulate).
    #[arg(long)]
    pub pixel_centers: bool,
    /// Exposure in stops for the PNG only; the EXR is never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = exposure)]
    pub exposure: f32,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args, Debug)]
#[command(after_help = concat!("Keys: ", crate::keys_help!(), ".\n\n\
The window accumulates while nothing moves (any change of camera, time or setting restarts it); \
exposure and the VPL overlay are display-only."))]
pub struct ViewArgs {
    /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    #[command(flatten)]
    pub light: LightArgs,
    /// Window size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x540", value_parser = frame::parse_size)]
    pub size: (u32, u32),
    /// Render size as a fraction of the window (nearest-neighbour upscaled).
    /// Default: 0.5 on a software (CPU) device, 1 on a GPU.
    #[arg(long)]
    pub scale: Option<f32>,
    #[command(flatten)]
    pub r: RendererArgs,
    /// Index of the scene camera to start from (default: the first; a framing camera if the file has none).
    #[arg(long)]
    pub camera: Option<usize>,
    /// Scene time to start at, in seconds.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
    pub time: f32,
    /// Start with the animation playing (default: paused, so the image converges).
    #[arg(long)]
    pub play: bool,
    /// Exposure in stops (display and screenshot PNGs; the EXR is never scaled).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = exposure)]
    pub exposure: f32,
    /// Close after this many rendered frames (for scripts and tests).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub frames: Option<u64>,
    /// With --frames: save the last frame to this PNG, and its linear EXR beside it.
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Folder for screenshots taken with P/F12 or the panel's button
    /// (numbered, never overwritten).
    #[arg(long, default_value = "out/screenshots")]
    pub screenshot_dir: PathBuf,
    /// Still frames averaged before the renderer idles.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..))]
    pub accumulate_limit: u64,
    /// Overwrite an existing --screenshot.
    #[arg(long)]
    pub force: bool,
    /// Solve the scene by classical radiosity (at --time; the solution does
    /// not follow the animation) while the window is open, and show the
    /// solution as it converges, the solve's progress on the panel; the
    /// panel toggles it against live IR. With --frames, the frames counted
    /// are those of the final solution.
    #[arg(long)]
    pub radiosity: bool,
    #[command(flatten)]
    pub solve: SolveArgs,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    #[command(flatten)]
    pub light: LightArgs,
    /// Number of frames.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES))]
    pub frames: u32,
    /// Frames per second of scene time (frame i shows time START + i/FPS).
    #[arg(long, default_value_t = 30.0, value_parser = positive)]
    pub fps: f32,
    /// Scene time of the first frame, in seconds.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
    pub start: f32,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = frame::parse_size)]
    pub size: (u32, u32),
    #[command(flatten)]
    pub r: RendererArgs,
    /// Average the frames (Keller's accumulation buffer): new photons, VPLs and
    /// sub-pixel jitter every frame. Frame i is the mean of frames 0..=i.
    #[arg(long)]
    pub accumulate: bool,
    /// Index of the scene camera (default: the first; a framing camera if the file has none).
    #[arg(long)]
    pub camera: Option<usize>,
    /// Exposure in stops for the PNGs only; the EXRs are never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = exposure)]
    pub exposure: f32,
    /// Output folder for frame_NNNN.exr and frame_NNNN.png. Default: out/<scene>/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print per-pass GPU timings (where timestamp queries exist), CPU timings and the pair census: each frame's (pixel, VPL) pairs by visibility route (map, ray, exact edge ray, re-gathered) and why maps were undecided, counted after the frame, outside its time.
    #[arg(long)]
    pub stats: bool,
    /// Overwrite an existing frame set.
    #[arg(long)]
    pub force: bool,
}

/// Renderer flags shared by `render` and `view`: what `bench` sweeps, and
/// the rest ([`ShadingArgs`], which `bench` takes too).
#[derive(Args, Debug, Clone)]
pub struct RendererArgs {
    /// VPLs per frame (N), 1 to 16384.
    #[arg(long, default_value_t = Settings::default().vpls)]
    pub vpls: usize,
    /// How VPLs are chosen each frame.
    #[arg(long, value_enum, default_value_t = crate::vpl::SamplerKind::Mh)]
    pub sampler: crate::vpl::SamplerKind,
    /// Interleaved sampling: each pixel of a KxK tile gathers 1/K² of the VPLs, and a geometry-aware filter over the tile rebuilds the sum (1, 2, 3, 4 or 8; 1 = every pixel gathers every VPL).
    #[arg(long, default_value_t = Settings::default().interleave)]
    pub interleave: u32,
    #[command(flatten)]
    pub shading: ShadingArgs,
}

/// Renderer flags shared by `render`, `view` and `bench`.
#[derive(Args, Debug, Clone)]
pub struct ShadingArgs {
    /// Light paths shot per frame (M), 1 to 16777216. Default: 4 × VPLS, doubled up to 16 × where a pilot of a quarter of that finds under half of its paths reaching what the camera sees (a room lit through a window: the sun's paths on the roof light nothing); `--stats` prints the count.
    #[arg(long)]
    pub paths: Option<usize>,
    /// MH only: probability that a chain proposes a move each frame, 0 to 1 (lower: steadier; a still view renews its VPLs more slowly). Chains follow a changing view or scene at any rate.
    #[arg(long, default_value_t = Settings::default().mh_rate, allow_negative_numbers = true)]
    pub mh_rate: f64,
    /// MH only: frames H whose chain states each frame gathers, 1 to 16 (this one's and the last H − 1, weighted by the balance heuristic over the frames' sample sets, so every frame stays unbiased). A chain that moved keeps lighting from its old state for H − 1 frames, which fades out instead of jumping: less flicker, at the cost of the VPLs those states add (at 4, about 1.2 × --vpls under a fast-moving light and 1.05 × in a still view). 1 = this frame's states alone.
    #[arg(long, default_value_t = Settings::default().mh_history)]
    pub mh_history: usize,
    /// Geometry-term clamp, in units of 1/diagonal² of the scene bounds; 0 = off (unbiased).
    #[arg(long, default_value_t = Settings::default().clamp, allow_negative_numbers = true)]
    pub clamp: f32,
    /// VPL shadows. Exact: auto (kept hemicubes, the new ones drawn within a per-frame budget and shadow rays for the VPLs still waiting, or rays alone where a cost model of triangles, VPLs, pixels and K says maps never pay), exact (a hemicube per VPL, all drawn in the frame they are needed, kept across frames), rays (a shadow ray per pixel and VPL through the BVH). auto weighs this device's costs: measured once per device (`bounce calibrate`) and cached. Approximate, on request only: ism (imperfect shadow maps from a point set; leaks through walls and occluders thinner than the points' spacing, without bound), hybrid (exact for the VPLs most important to the view, ism with edge rays for the rest; leaks less).
    #[arg(long, value_enum, default_value_t = Settings::default().visibility)]
    pub shadows: crate::render::settings::Visibility,
    /// Keep each VPL's hemicube from frame to frame while its position, normal and the geometry in its view are unchanged; off: draw every map every frame (the same image, slower).
    #[arg(long, value_enum, default_value_t = Switch::from(Settings::default().keep_maps))]
    pub keep_maps: Switch,
    /// How shadow rays are traced: auto (hardware ray queries on a GPU that has them, the software BVH on a CPU adapter such as lavapipe, where its ray queries measured about 3.5× slower), on (ray queries wherever the adapter has them: Mesa 25's lavapipe does), off (the software BVH). Alpha-tested scenes always take the BVH. The `note:` line says which is used.
    #[arg(long, value_enum, default_value_t = Settings::default().ray_queries)]
    pub ray_queries: crate::render::settings::RayQueries,
    /// The direct light of emissive surfaces: rays (each pixel traces 4 exact shadow rays a frame to points on the emitters, 1 while accumulating, chosen by power and by their light at the pixel; the VPLs carry only reflected light), vpls (the VPLs on the emitters, clamped and compensated like the rest), or auto (rays with --accumulate, where one frame's error measured 39 % lower on the Cornell box; vpls in a frame sequence, whose MH chains keep them steady).
    #[arg(long, value_enum, default_value_t = Settings::default().emitters)]
    pub emitters: crate::render::settings::EmitterLight,
    /// Points each VPL's imperfect shadow map splats (64 to 1048576).
    #[arg(long, default_value_t = Settings::default().ism_points)]
    pub ism_points: u32,
    /// Face size of each VPL's shadow map in texels: the hemicube's (4 to 4096), or the imperfect map's side (rounded up to a power of two, at most 256).
    #[arg(long, default_value_t = Settings::default().vpl_shadow_res)]
    pub shadow_res: u32,
    /// Side of the shadow map of each of the sky's 32 directions, in texels (4 to 4096). The file's own lights and the sun have none: their shadows are exact rays.
    #[arg(long, default_value_t = Settings::default().sky_shadow_res)]
    pub sky_shadow_res: u32,
    /// Receiver offset along the normal before each shadow lookup, in shadow-map texels (0 to 64).
    #[arg(long, default_value_t = Settings::default().normal_offset, allow_negative_numbers = true)]
    pub normal_offset: f32,
    /// Trace an exact shadow ray where a VPL's shadow map is undecided (at occluders' edges, such as a thin wall's seams); off: the map alone.
    #[arg(long, value_enum, default_value_t = Switch::from(Settings::default().exact_edges))]
    pub exact_edges: Switch,
    /// Bias compensation: short rays from each receiver put back the light the geometry-term clamp removes, so the clamped image keeps its mean (and --accumulate converges); off: the clamp's light is lost.
    #[arg(long, value_enum, default_value_t = Switch::from(Settings::default().compensate))]
    pub compensate: Switch,
    /// Camera rays that find the view points VPL importance is measured at (1 to 65536).
    #[arg(long, default_value_t = Settings::default().view_points)]
    pub view_points: usize,
    /// Seed of every random choice; the same seed gives the same frames on the same device.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// An on/off option's value.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Switch {
    On,
    Off,
}

impl From<bool> for Switch {
    fn from(on: bool) -> Self {
        if on { Switch::On } else { Switch::Off }
    }
}

/// Frames of a sequence at most: files are named frame_0000 … frame_9999.
pub const MAX_FRAMES: i64 = 10_000;
/// Reference samples per pixel at most.
pub const MAX_SPP: i64 = 1 << 20;

/// A finite number.
pub fn finite(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err("must be a finite number".into())
    }
}

/// A finite number above 0.
pub fn positive(s: &str) -> Result<f32, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err("must be above 0".into())
    }
}

/// Exposure in stops, within [`frame::EXPOSURE_EV`].
pub fn exposure(s: &str) -> Result<f32, String> {
    let v = finite(s)?;
    let r = frame::EXPOSURE_EV;
    if r.contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "must be between {} and {} stops",
            r.start(),
            r.end()
        ))
    }
}

impl ShadingArgs {
    /// `base` with these flags' values (not validated).
    pub fn apply(&self, base: Settings) -> Settings {
        Settings {
            paths: self.paths,
            clamp: self.clamp,
            vpl_shadow_res: self.shadow_res,
            sky_shadow_res: self.sky_shadow_res,
            normal_offset: self.normal_offset,
            view_points: self.view_points,
            mh_rate: self.mh_rate,
            mh_history: self.mh_history,
            seed: self.seed,
            visibility: self.shadows,
            keep_maps: self.keep_maps == Switch::On,
            ray_queries: self.ray_queries,
            emitters: self.emitters,
            ism_points: self.ism_points,
            exact_edges: self.exact_edges == Switch::On,
            compensate: self.compensate == Switch::On,
            ..base
        }
    }
}

impl RendererArgs {
    /// The renderer's settings at `size`, validated.
    pub fn settings(&self, (width, height): (u32, u32), accumulate: bool) -> Result<Settings> {
        let s = self.shading.apply(Settings {
            width,
            height,
            vpls: self.vpls,
            sampler: self.sampler,
            interleave: self.interleave,
            accumulate,
            ..Settings::default()
        });
        s.validate()?;
        Ok(s)
    }
}

/// `bounce bench`: its sweep, and the renderer flags it keeps fixed.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
    #[arg(default_value = "cornell_box_animated")]
    pub scene: String,
    #[command(flatten)]
    pub light: LightArgs,
    /// The renderer flags of `bounce render` that the sweep does not vary.
    #[command(flatten)]
    pub shading: ShadingArgs,
    /// VPL counts to sweep (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "64,128,256,512,1024,2048"
    )]
    pub vpls: Vec<usize>,
    /// Samplers to compare (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "mh,cdf,stratified"
    )]
    pub samplers: Vec<SamplerKind>,
    /// Interleaving factors K to sweep (comma-separated; 1, 2, 3, 4 or 8).
    #[arg(long, value_delimiter = ',', default_values_t = [Settings::default().interleave])]
    pub interleave: Vec<u32>,
    /// Frames per run (scene time i/FPS).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(2..=MAX_FRAMES))]
    pub frames: u32,
    /// Frames per second of scene time.
    #[arg(long, default_value_t = 30.0, value_parser = positive)]
    pub fps: f32,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "64x64", value_parser = crate::frame::parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel of the reference frames (sampled at pixel centres,
    /// like the renderer's frames).
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=MAX_SPP))]
    pub spp: u32,
    /// Seeds per point (--seed, --seed + 1, …): relMSE, TE and the MH
    /// statistics are averaged over this many photon pools and VPL
    /// sequences (timings too).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub seeds: u64,
    /// Output folder. Default: out/bench/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite an existing report.
    #[arg(long)]
    pub force: bool,
}

/// The radiosity solve's options (`bounce radiosity`, `bounce view
/// --radiosity`), checked by [`crate::radiosity::Options::validate`].
#[derive(Args, Debug, Clone, PartialEq)]
pub struct SolveArgs {
    /// Longest element edge in metres (every triangle is subdivided until
    /// its edges are no longer). Default: the size that gives --elements.
    #[arg(long, conflicts_with = "elements", allow_negative_numbers = true)]
    pub element_size: Option<f32>,
    /// Target element count, front and back sides counted (each triangle
    /// is two-sided, as in the path tracer): the uniform mesh's nearest
    /// step to it, which every --mesh then has.
    #[arg(long, default_value_t = crate::radiosity::Options::default().elements)]
    pub elements: usize,
    /// uniform: midpoint subdivision to the element size; adaptive:
    /// uniform, then --adaptive passes (2 if not given); discontinuity:
    /// triangles cut along the shadow boundaries and contacts of direct
    /// light, on a coarser uniform base, to the uniform mesh's count (the
    /// boundary search is under a second on the Cornell box; refused on
    /// scenes so large it would pass 4·10⁹ tests).
    #[arg(long, value_enum, default_value = "uniform")]
    pub mesh: crate::radiosity::MeshKind,
    /// Adaptive passes: after each solve, split the elements whose value
    /// differs from a neighbouring vertex's by more than --gradient of the
    /// mean, and solve again (each pass's solve is paid).
    #[arg(long, default_value_t = 0)]
    pub adaptive: u32,
    /// Threshold of --adaptive, as a share of the mean radiosity.
    #[arg(long, default_value_t = crate::radiosity::Options::default().gradient)]
    pub gradient: f32,
    /// Hemicube face resolution in texels (even).
    #[arg(long, default_value_t = crate::radiosity::Options::default().hemicube)]
    pub hemicube: u32,
    /// shoot: progressive refinement (a hemicube per shot; O(n²) to
    /// converge); jacobi: gathering with every row held (n² memory, at most
    /// 20 000 elements, a cross-check); hierarchical: links between quadtree
    /// nodes refined by --link-error (4 to 64 rays per link; above 2000
    /// triangles the links start from clusters of triangles: 8 rays per
    /// cluster link); stochastic: random walks through the
    /// BVH, no form factors (--particles × path length rays, O(n) memory,
    /// noisy).
    #[arg(long, value_enum, default_value = "shoot")]
    pub solver: crate::radiosity::Solver,
    /// Stop when this share of the injected power is left unshot (jacobi:
    /// when no element changes by more than this share of the brightest;
    /// hierarchical: when the leaving power changes by at most this share
    /// in a sweep).
    #[arg(long, default_value_t = crate::radiosity::Options::default().max_unshot)]
    pub max_unshot: f64,
    /// Most shots (jacobi: sweeps; hierarchical: sweeps per refinement
    /// round).
    #[arg(long, default_value_t = crate::radiosity::Options::default().iterations)]
    pub iterations: usize,
    /// Particles of --solver stochastic (the standard error falls as
    /// 1/√particles; 0.5 to 1 s per million on 2 cores: the Cornell box,
    /// hall_coarse).
    #[arg(long, default_value_t = crate::radiosity::Options::default().particles)]
    pub particles: u64,
    /// Seed of --solver stochastic's walks.
    #[arg(long, default_value_t = crate::radiosity::Options::default().seed)]
    pub walk_seed: u64,
    /// --solver hierarchical refines a link that carries more than this
    /// share of the injected power (smaller: more links, finer leaves).
    #[arg(long, default_value_t = crate::radiosity::Options::default().link_error)]
    pub link_error: f64,
}

impl SolveArgs {
    pub fn options(&self) -> Result<crate::radiosity::Options> {
        let o = crate::radiosity::Options {
            element_size: self.element_size,
            elements: self.elements,
            mesh: self.mesh,
            adaptive: self.adaptive,
            gradient: self.gradient,
            hemicube: self.hemicube,
            solver: self.solver,
            max_unshot: self.max_unshot,
            iterations: self.iterations,
            particles: self.particles,
            seed: self.walk_seed,
            link_error: self.link_error,
        };
        o.validate()?;
        Ok(o)
    }
}

#[derive(Args, Debug)]
pub struct RadiosityArgs {
    /// A .gltf/.glb file, a built-in scene name, or family:N[:still|light|camera|block|all] for scene N of the seeded random family (docs/scene-family.md).
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    #[command(flatten)]
    pub light: LightArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = frame::parse_size)]
    pub size: (u32, u32),
    /// Output EXR (linear radiance); a tonemapped PNG is written beside it.
    /// Default: out/<scene>-radiosity.exr.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Index of the scene camera to use (default: the first; a framing camera if the file has none).
    #[arg(long)]
    pub camera: Option<usize>,
    /// Scene time in seconds (the solve is of this instant).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
    pub time: f32,
    /// Exposure in stops for the PNG only; the EXR is never scaled.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = exposure)]
    pub exposure: f32,
    /// Draw the mesh's element edges over the PNG (the EXR stays the
    /// solution alone), e.g. to see a --mesh discontinuity's cuts.
    #[arg(long)]
    pub edges: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}
