//! The instant-radiosity renderer. One frame:
//!
//! 1. photons (CPU, BVH, rayon) → candidate VPLs (`vpl::photons`);
//! 2. view importance and selection of N VPLs (`vpl`);
//! 3. G-buffer (`gbuffer.rs`), shadow atlas (`shadow.rs`), punctual direct
//!    light (`direct.rs`) and the VPL sum with the running mean
//!    (`indirect.rs`) on the GPU.
//!
//! The same `Renderer` serves the headless frame writer and the window.

pub mod direct;
pub mod gbuffer;
pub mod indirect;
pub mod present;
pub mod projection;
pub mod shadow;

use crate::frame::{Frame, FrameError};
use crate::gpu::scene::GpuScene;
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError};
use crate::sampling::{self, uniform2};
use crate::scene::emitters::Emitters;
use crate::scene::{Camera, Scene, World, WorldLightKind};
use crate::trace::Bvh;
use crate::vpl::{self, Pool, SamplerKind, VplSampler, importance, photons};
use glam::{Mat4, Vec3};
use indirect::GpuVpl;
use shadow::{ShadowPass, VplFrame};
use std::time::Instant;

/// Every WGSL module as the passes compose it, for validation.
pub const SHADERS: &[(&str, &str)] = &[
    ("gbuffer", gbuffer::RASTER_SOURCE),
    ("resolve", gbuffer::RESOLVE_SOURCE),
    ("shadow", shadow::SOURCE),
    ("direct", direct::SOURCE),
    ("indirect", indirect::SOURCE),
    ("present", present::SOURCE),
];

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Frame(#[from] FrameError),
}

/// Renderer settings. Defaults are what `bounce render` uses.
#[derive(Clone, Debug)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    /// N, the number of VPLs per frame.
    pub vpls: usize,
    /// M, light paths shot per frame; `None`: 4 N.
    pub paths: Option<usize>,
    /// Geometry-term clamp in units of 1/diagonal² of the scene bounds
    /// (100: G ≤ 1/(0.1·diagonal)²). 0 turns clamping off.
    pub clamp: f32,
    /// Hemicube face size of a VPL's shadow map, in texels.
    pub vpl_shadow_res: u32,
    /// Cube face size of a punctual light's shadow map, in texels.
    pub light_shadow_res: u32,
    /// Receiver offset along its normal before a shadow lookup, in texels.
    pub normal_offset: f32,
    /// Camera rays that find the view points for importance.
    pub view_points: usize,
    pub sampler: SamplerKind,
    /// MH only: probability that a chain proposes a move each frame.
    pub mh_rate: f64,
    pub seed: u64,
    /// Keller's accumulation: new photons, new VPLs and a sub-pixel jitter
    /// every frame, averaged. For still views.
    pub accumulate: bool,
    /// VPL shadows; off only to benchmark the unshadowed roof.
    pub shadows: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 256,
            height: 256,
            vpls: 256,
            paths: None,
            clamp: 100.0,
            vpl_shadow_res: 64,
            light_shadow_res: 512,
            normal_offset: 1.0,
            view_points: 256,
            sampler: SamplerKind::Mh,
            mh_rate: vpl::mh::DEFAULT_RATE,
            seed: 0,
            accumulate: false,
            shadows: true,
        }
    }
}

impl Settings {
    pub fn paths(&self) -> usize {
        self.paths.unwrap_or(4 * self.vpls).max(1)
    }
}

/// The CPU-side stage that waits for the GPU passes and the read-back.
pub const GPU_STAGE: &str = "gpu + readback";

/// What one frame cost and chose.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// CPU stages, milliseconds.
    pub cpu_ms: Vec<(&'static str, f64)>,
    /// GPU passes from timestamp queries (empty without the feature).
    pub gpu_ms: Vec<(&'static str, f64)>,
    pub total_ms: f64,
    pub candidates: usize,
    pub vpls: usize,
    pub acceptance: f64,
    pub kept: f64,
}

impl FrameStats {
    /// Every timed stage: CPU stages, GPU passes, then "total".
    pub fn stages(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.cpu_ms
            .iter()
            .chain(&self.gpu_ms)
            .copied()
            .chain(std::iter::once(("total", self.total_ms)))
    }
}

/// Per-stage timings summed over frames, in first-seen order.
#[derive(Clone, Debug, Default)]
pub struct StageTimes {
    sums: Vec<(&'static str, f64)>,
    frames: usize,
}

impl StageTimes {
    pub fn add(&mut self, stats: &FrameStats) {
        for (k, v) in stats.stages() {
            match self.sums.iter_mut().find(|(n, _)| *n == k) {
                Some(e) => e.1 += v,
                None => self.sums.push((k, v)),
            }
        }
        self.frames += 1;
    }

    /// Mean milliseconds per frame of stage `k` (0 if never timed).
    pub fn mean(&self, k: &str) -> f64 {
        self.sums
            .iter()
            .find(|(n, _)| *n == k)
            .map_or(0.0, |e| e.1 / self.frames.max(1) as f64)
    }

    /// (stage, mean ms) for every stage seen.
    pub fn means(&self) -> Vec<(&'static str, f64)> {
        self.sums
            .iter()
            .map(|&(k, v)| (k, v / self.frames.max(1) as f64))
            .collect()
    }
}

pub struct Output {
    /// Linear radiance: this frame, or the running mean with `accumulate`.
    pub image: Frame,
    pub stats: FrameStats,
    /// World-space positions of this frame's VPLs (for the window's overlay).
    pub vpls: Vec<Vec3>,
    /// Frames averaged into `image` (1 without accumulation).
    pub accumulated: u64,
}

/// GPU buffers shared by the passes.
pub struct Targets {
    pub size: (u32, u32),
    pub camera: wgpu::Buffer,
    pub shading: wgpu::Buffer,
    pub gbuf: wgpu::Buffer,
    pub direct: wgpu::Buffer,
    pub frame: wgpu::Buffer,
    pub accum: wgpu::Buffer,
    pub readback: wgpu::Buffer,
    pub lights: wgpu::Buffer,
    /// Bumped when a buffer is replaced.
    pub generation: u64,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CameraU {
    view_proj: [f32; 16],
    position: [f32; 4],
    size: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ShadingU {
    width: u32,
    height: u32,
    vpl_count: u32,
    light_count: u32,
    g_max: f32,
    blend: f32,
    normal_offset: f32,
    pad0: f32,
    texel: [f32; 2],
    pad1: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuLight {
    position: [f32; 4],
    direction: [f32; 4],
    intensity: [f32; 4],
    view: [u32; 4],
}

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST);

impl Targets {
    fn new(gpu: &Gpu, w: u32, h: u32, lights: usize) -> Result<Self, GpuError> {
        let px = w as u64 * h as u64;
        let limit = gpu.limits().max_storage_buffer_binding_size;
        if px * 64 > limit {
            return Err(GpuError::Unsupported(format!(
                "{w}x{h} needs {} bytes of G-buffer; this adapter binds at most {limit}",
                px * 64
            )));
        }
        let uni = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        Ok(Self {
            size: (w, h),
            camera: gpu.buffer("camera", std::mem::size_of::<CameraU>() as u64, uni),
            shading: gpu.buffer("shading", std::mem::size_of::<ShadingU>() as u64, uni),
            gbuf: gpu.buffer("gbuffer", px * 64, wgpu::BufferUsages::STORAGE),
            direct: gpu.buffer("direct", px * 16, wgpu::BufferUsages::STORAGE),
            frame: gpu.buffer(
                "frame",
                px * 16,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            accum: gpu.buffer(
                "accumulation",
                px * 16,
                STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: gpu.buffer(
                "readback",
                px * 16,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            lights: gpu.buffer(
                "lights",
                (lights.max(1) * std::mem::size_of::<GpuLight>()) as u64,
                STORAGE,
            ),
            generation: 0,
        })
    }
}

pub struct Renderer {
    gpu: Gpu,
    settings: Settings,
    scene: GpuScene,
    bvh: Bvh,
    gbuffer: gbuffer::GBufferPass,
    shadow: ShadowPass,
    direct: direct::DirectPass,
    indirect: indirect::IndirectPass,
    targets: Targets,
    timer: Timer,
    sampler: Box<dyn VplSampler>,
    /// Frames since the last reset; keys the per-frame random streams, so a
    /// sequence replays exactly after a reset.
    frames: u64,
    prev_ids: Vec<(u32, u32)>,
    diag: f32,
}

impl Renderer {
    pub fn new(
        gpu: Gpu,
        scene: &Scene,
        world: &World,
        settings: Settings,
    ) -> Result<Self, RenderError> {
        crate::frame::check_size(settings.width, settings.height)?;
        let gscene = GpuScene::new(&gpu, scene, world)?;
        let targets = Targets::new(&gpu, settings.width, settings.height, world.lights.len())?;
        let gbuffer = gbuffer::GBufferPass::new(&gpu, &gscene, &targets)?;
        let shadow = ShadowPass::new(&gpu)?;
        let direct = direct::DirectPass::new(&gpu)?;
        let indirect = indirect::IndirectPass::new(&gpu, settings.shadows)?;
        let timer = Timer::new(&gpu);
        let (lo, hi) = world.bounds;
        let diag = if lo.cmple(hi).all() {
            (hi - lo).length().max(1e-6)
        } else {
            1.0
        };
        Ok(Self {
            sampler: vpl::make_sampler(settings.sampler, settings.seed, settings.mh_rate),
            bvh: Bvh::build(&world.triangles),
            gpu,
            scene: gscene,
            gbuffer,
            shadow,
            direct,
            indirect,
            targets,
            timer,
            settings,
            frames: 0,
            prev_ids: Vec::new(),
            diag,
        })
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Forgets temporal history: the sampler's chains and the accumulation.
    pub fn reset(&mut self) {
        self.sampler.reset();
        self.frames = 0;
        self.prev_ids.clear();
    }

    /// Changes the image size: new G-buffer and frame buffers (resets history).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        if (width, height) == (self.settings.width, self.settings.height) {
            return Ok(());
        }
        crate::frame::check_size(width, height)?;
        let lights = self.targets.lights.size() as usize / std::mem::size_of::<GpuLight>();
        let mut targets = Targets::new(&self.gpu, width, height, lights)?;
        // Passes cache bind groups by generation: a new set must not match.
        targets.generation = self.targets.generation + 1;
        self.gbuffer = gbuffer::GBufferPass::new(&self.gpu, &self.scene, &targets)?;
        self.targets = targets;
        self.settings.width = width;
        self.settings.height = height;
        self.reset();
        Ok(())
    }

    /// Sets the geometry-term clamp (see [`Settings::clamp`]). Temporal
    /// history stays: the next frame simply shades with the new clamp.
    pub fn set_clamp(&mut self, clamp: f32) {
        self.settings.clamp = clamp.max(0.0);
    }

    /// Turns accumulation on or off (resets history when it changes: an
    /// accumulated frame set and a coherent sequence use different paths).
    pub fn set_accumulate(&mut self, on: bool) {
        if on != self.settings.accumulate {
            self.settings.accumulate = on;
            self.reset();
        }
    }

    /// Changes the VPL count or sampler (resets history).
    pub fn set_vpls(&mut self, n: usize, kind: SamplerKind) {
        if kind != self.settings.sampler {
            self.sampler = vpl::make_sampler(kind, self.settings.seed, self.settings.mh_rate);
        }
        self.settings.vpls = n;
        self.settings.sampler = kind;
        self.reset();
    }

    fn g_max(&self, clamp: f32) -> f32 {
        clamp / (self.diag * self.diag)
    }

    /// Renders one frame of `world` seen by `camera` and reads it back.
    pub fn render(&mut self, world: &World, camera: &Camera) -> Result<Output, RenderError> {
        let start = Instant::now();
        let mut cpu_ms = Vec::new();
        let mut lap = {
            let mut t = Instant::now();
            move |label: &'static str, out: &mut Vec<(&'static str, f64)>| {
                out.push((label, t.elapsed().as_secs_f64() * 1e3));
                t = Instant::now();
            }
        };
        let gpu = &self.gpu;
        let s = &self.settings;
        let (w, h) = (s.width, s.height);

        // Geometry: upload and refit only when the scene moved.
        if self.scene.update(gpu, world) {
            self.bvh.refit(&world.triangles);
        }
        lap("geometry", &mut cpu_ms);

        // Photons → candidates.
        let emitters = Emitters::new(world);
        let m = s.paths();
        let first_path = if s.accumulate {
            self.frames * m as u64
        } else {
            0
        };
        let pool: Pool = photons::shoot(world, &self.bvh, &emitters, m, s.seed, first_path);
        lap("photons", &mut cpu_ms);

        // Importance and selection.
        let points = importance::view_points(world, &self.bvh, camera, w, h, s.view_points);
        let g_imp = self.g_max(if s.clamp > 0.0 {
            s.clamp
        } else {
            Settings::default().clamp
        });
        let imp = importance::importance(&pool.candidates, &points, g_imp);
        lap("importance", &mut cpu_ms);
        if s.accumulate {
            // Accumulation needs an independent VPL set per frame: the pool is
            // new, so chains must not carry identities over.
            self.sampler.reset();
        }
        let bvh = &self.bvh;
        let visible =
            |i: usize| importance::lights_any(world, bvh, &pool.candidates[i], &points, 32);
        let (chosen, mut sstats) = self
            .sampler
            .select(&pool, &imp, s.vpls, self.frames, &visible);
        let ids: Vec<(u32, u32)> = chosen
            .iter()
            .map(|c| {
                (
                    pool.candidates[c.candidate].path,
                    pool.candidates[c.candidate].bounce,
                )
            })
            .collect();
        let same = ids
            .iter()
            .zip(&self.prev_ids)
            .filter(|(a, b)| a == b)
            .count();
        sstats.kept = if ids.is_empty() {
            0.0
        } else {
            same as f64 / ids.len() as f64
        };
        self.prev_ids = ids;
        lap("selection", &mut cpu_ms);

        // VPLs and shadow views.
        let eps = 1e-4 * self.diag;
        let frames: Vec<VplFrame> = chosen
            .iter()
            .map(|c| {
                let cand = &pool.candidates[c.candidate];
                let (t, b) = sampling::basis(cand.normal);
                VplFrame {
                    eye: cand.pos + cand.normal * eps,
                    n: cand.normal,
                    t,
                    b,
                }
            })
            .collect();
        let layout = self.shadow.prepare(
            gpu,
            &frames,
            &world.lights,
            world.bounds,
            s.vpl_shadow_res,
            s.light_shadow_res,
        )?;
        let gv: Vec<GpuVpl> = chosen
            .iter()
            .zip(&frames)
            .zip(&layout.vpl_tiles)
            .map(|((c, f), tiles)| {
                GpuVpl::new(
                    f,
                    pool.candidates[c.candidate].power * c.weight as f32,
                    tiles,
                )
            })
            .collect();
        self.indirect.prepare(gpu, &gv, &layout);
        let firsts = &layout.light_views;
        let lights: Vec<GpuLight> = world
            .lights
            .iter()
            .zip(firsts)
            .map(|(l, &first)| {
                let (kind, ci, co) = match l.kind {
                    WorldLightKind::Point => (0.0, 1.0, 1.0),
                    WorldLightKind::Spot {
                        cos_inner,
                        cos_outer,
                    } => (1.0, cos_inner, cos_outer),
                    WorldLightKind::Directional => (2.0, 1.0, 1.0),
                };
                GpuLight {
                    position: l.position.extend(kind).to_array(),
                    direction: l.direction.normalize_or_zero().extend(ci).to_array(),
                    intensity: l.intensity.extend(co).to_array(),
                    view: [first, 0, 0, 0],
                }
            })
            .collect();
        if !lights.is_empty() {
            gpu.queue
                .write_buffer(&self.targets.lights, 0, bytemuck::cast_slice(&lights));
        }

        // Uniforms.
        let jitter = if s.accumulate {
            uniform2(&mut sampling::stream(
                s.seed ^ 0x6a69_7474_6572,
                self.frames,
            )) - 0.5
        } else {
            glam::Vec2::ZERO
        };
        let aspect = w as f32 / h as f32;
        let znear = camera.znear.max(1e-6);
        let proj = projection::perspective(
            camera.yfov,
            aspect,
            znear,
            camera.zfar.filter(|&f| f > znear),
        );
        let proj = Mat4::from_translation(Vec3::new(
            2.0 * jitter.x / w as f32,
            -2.0 * jitter.y / h as f32,
            0.0,
        )) * proj;
        let view = projection::look_to(camera.position, camera.forward, camera.up);
        let cam = CameraU {
            view_proj: (proj * view).to_cols_array(),
            position: camera.position.extend(1.0).to_array(),
            size: [w as f32, h as f32, 0.0, 0.0],
        };
        gpu.queue
            .write_buffer(&self.targets.camera, 0, bytemuck::bytes_of(&cam));
        let (aw, ah) = self.shadow.atlas_size();
        let sh = ShadingU {
            width: w,
            height: h,
            vpl_count: gv.len() as u32,
            light_count: lights.len() as u32,
            g_max: if s.clamp > 0.0 {
                self.g_max(s.clamp)
            } else {
                0.0
            },
            // Without accumulation each frame stands alone.
            blend: if s.accumulate {
                1.0 / (self.frames + 1) as f32
            } else {
                1.0
            },
            normal_offset: s.normal_offset,
            pad0: 0.0,
            texel: [1.0 / aw as f32, 1.0 / ah as f32],
            pad1: [0.0; 2],
        };
        gpu.queue
            .write_buffer(&self.targets.shading, 0, bytemuck::bytes_of(&sh));
        lap("upload", &mut cpu_ms);

        // GPU passes.
        self.timer.begin_frame();
        let mut enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        self.gbuffer.encode(&mut enc, &self.scene, &mut self.timer);
        self.shadow.encode(&mut enc, &self.scene, &mut self.timer);
        self.direct
            .encode(gpu, &mut enc, &self.targets, &self.shadow, &mut self.timer);
        self.indirect
            .encode(gpu, &mut enc, &self.targets, &self.shadow, &mut self.timer);
        self.timer.resolve(&mut enc);
        let bytes = w as u64 * h as u64 * 16;
        enc.copy_buffer_to_buffer(&self.targets.accum, 0, &self.targets.readback, 0, bytes);
        gpu.queue.submit([enc.finish()]);
        let data = gpu.read_buffer(&self.targets.readback)?;
        lap(GPU_STAGE, &mut cpu_ms);
        let gpu_ms = self.timer.read(gpu);

        let texels: &[[f32; 4]] = bytemuck::cast_slice(&data);
        let pixels = texels.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let image = Frame::from_pixels(w, h, pixels);
        self.frames += 1;
        Ok(Output {
            image,
            vpls: frames.iter().map(|f| f.eye).collect(),
            accumulated: if s.accumulate { self.frames } else { 1 },
            stats: FrameStats {
                cpu_ms,
                gpu_ms,
                total_ms: start.elapsed().as_secs_f64() * 1e3,
                candidates: pool.candidates.len(),
                vpls: gv.len(),
                acceptance: sstats.acceptance,
                kept: sstats.kept,
            },
        })
    }
}
