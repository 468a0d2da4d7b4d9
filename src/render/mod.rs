//! The instant-radiosity renderer. One frame, phase by phase:
//!
//! 1. **CPU preparation** (`vpl::stage`): photons (BVH, rayon) → candidate
//!    VPLs, view importance, selection of N VPLs and the kept share;
//! 2. **upload** (`prepare.rs`): VPL frames, shadow views, lights and the
//!    camera and shading uniforms;
//! 3. **encoding**, one call per pass in its own file: G-buffer
//!    (`gbuffer.rs`), shadow atlas (`shadow.rs`) and imperfect shadow
//!    maps (`ism.rs`), punctual direct light
//!    (`direct.rs`), the VPL sum over each pixel's interleaving subset
//!    (`indirect.rs`), exact rays where shadow maps are undecided
//!    (`edges.rs`), the clamp's bias compensation (`compensate.rs`), and
//!    the reconstruction filter with the composition and
//!    the running mean (`filter.rs`);
//! 4. **readback** of the linear frame.
//!
//! The same `Renderer` serves the headless frame writer and the window.
//! Its options live in [`Settings`] (`settings.rs`), validated once.

pub mod compensate;
pub mod direct;
pub mod edges;
pub mod filter;
pub mod gbuffer;
pub mod indirect;
pub mod ism;
pub mod prepare;
pub mod present;
pub mod projection;
pub mod scene;
pub mod settings;
pub mod shadow;
pub mod stats;
pub mod wgsl;

use crate::frame::{Frame, FrameError};
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError};
use crate::sampling::{self, uniform2};
use crate::scene::{Camera, Scene, World};
use crate::trace::Bvh;
use crate::vpl::SamplerKind;
use crate::vpl::stage::{self, Selection, VplStage};
use glam::Vec3;
use prepare::Targets;
use scene::{GpuBvh, GpuScene};
pub use settings::{Settings, SettingsError};
use shadow::ShadowPass;
pub use stats::{FrameStats, GPU_STAGE, Laps, StageTimes};
use std::time::Instant;
pub use wgsl::{LAYOUTS, shaders};

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error(transparent)]
    Settings(#[from] SettingsError),
}

pub struct Output {
    /// Linear radiance: this frame, or the running mean with `accumulate`.
    pub image: Frame,
    pub stats: FrameStats,
    /// World-space positions of this frame's VPLs (for the window's overlay).
    pub vpls: Vec<Vec3>,
    /// Frames averaged into `image` (1 without accumulation).
    pub accumulated: u64,
    /// Warnings raised since the last frame (resources the adapter could
    /// not hold, reduced sizes): each is said once.
    pub warnings: Vec<String>,
}

pub struct Renderer {
    gpu: Gpu,
    settings: Settings,
    scene: GpuScene,
    bvh: Bvh,
    gpu_bvh: GpuBvh,
    gbuffer: gbuffer::GBufferPass,
    shadow: ShadowPass,
    ism: ism::IsmPass,
    direct: direct::DirectPass,
    indirect: indirect::IndirectPass,
    edges: edges::EdgesPass,
    /// Made on the first frame that compensates (it needs the world's
    /// emitters), dropped with the indirect pass.
    compensate: Option<compensate::CompensatePass>,
    filter: filter::FilterPass,
    targets: Targets,
    timer: Timer,
    vpl: VplStage,
    /// Frames since the last reset; keys the per-frame random streams, so a
    /// sequence replays exactly after a reset.
    frames: u64,
    diag: f32,
    /// This frame's VPLs with exact hemicubes.
    exact_vpls: usize,
}

impl Renderer {
    pub fn new(
        gpu: Gpu,
        scene: &Scene,
        world: &World,
        settings: Settings,
    ) -> Result<Self, RenderError> {
        settings.validate()?;
        let gscene = GpuScene::new(&gpu, scene, world)?;
        let lights = prepare::light_count(world);
        let targets = Targets::new(&gpu, settings.width, settings.height, lights)?;
        let gbuffer = gbuffer::GBufferPass::new(&gpu, &gscene, &targets)?;
        let shadow = ShadowPass::new(&gpu, &gscene)?;
        let ism = ism::IsmPass::new(&gpu)?;
        let direct = direct::DirectPass::new(&gpu)?;
        let indirect = indirect::IndirectPass::new(
            &gpu,
            settings.shadows,
            settings.exact_edges,
            settings.deinterleave,
        )?;
        let edges = edges::EdgesPass::new(&gpu, indirect.chunk())?;
        let filter = filter::FilterPass::new(&gpu)?;
        let timer = Timer::new(&gpu);
        let bvh = Bvh::for_world(world);
        Ok(Self {
            vpl: VplStage::new(settings.sampler, settings.seed, settings.mh_rate),
            gpu_bvh: GpuBvh::new(&gpu, &bvh),
            bvh,
            diag: world.diagonal(),
            gpu,
            scene: gscene,
            gbuffer,
            shadow,
            ism,
            direct,
            indirect,
            edges,
            compensate: None,
            filter,
            targets,
            timer,
            settings,
            frames: 0,
            exact_vpls: 0,
        })
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Forgets temporal history: the sampler's chains and the accumulation.
    pub fn reset(&mut self) {
        self.vpl.reset();
        self.frames = 0;
    }

    /// Takes new settings, doing only what the changes need: a new size
    /// makes new frame buffers, a new sampler, count, seed or accumulation
    /// mode resets temporal history, and the rest apply from the next frame.
    pub fn apply(&mut self, s: &Settings) -> Result<(), RenderError> {
        s.validate()?;
        if s == &self.settings {
            return Ok(());
        }
        self.resize(s.width, s.height)?;
        self.set_sampler(s.sampler, s.seed, s.mh_rate);
        self.set_vpls(s.vpls);
        self.set_accumulate(s.accumulate);
        let passes = |s: &Settings| (s.shadows, s.exact_edges, s.deinterleave);
        if passes(s) != passes(&self.settings) {
            self.indirect =
                indirect::IndirectPass::new(&self.gpu, s.shadows, s.exact_edges, s.deinterleave)?;
            // The edges pass binds the indirect pass's buffers: a new one
            // starts its generations again, so its bind group must go too.
            self.edges = edges::EdgesPass::new(&self.gpu, self.indirect.chunk())?;
            self.compensate = None;
            self.reset();
        }
        if (s.visibility, s.ism_points) != (self.settings.visibility, self.settings.ism_points) {
            self.reset();
        }
        if s.compensate != self.settings.compensate {
            self.reset();
        }
        if s.interleave != self.settings.interleave {
            self.reset();
        }
        if s.paths() != self.settings.paths() {
            self.reset();
        }
        // Clamp, shadow resolutions, normal offset and view points need no
        // new resources and keep the history.
        self.settings = s.clone();
        Ok(())
    }

    /// Changes the image size: new G-buffer and frame buffers (resets history).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        if (width, height) == (self.settings.width, self.settings.height) {
            return Ok(());
        }
        crate::frame::check_size(width, height)?;
        let lights = self.targets.light_capacity();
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

    /// Turns accumulation on or off (resets history when it changes: an
    /// accumulated frame set and a coherent sequence use different paths).
    pub fn set_accumulate(&mut self, on: bool) {
        if on != self.settings.accumulate {
            self.settings.accumulate = on;
            self.reset();
        }
    }

    /// Changes the VPL count (resets history when it changes).
    pub fn set_vpls(&mut self, n: usize) {
        if n != self.settings.vpls {
            self.settings.vpls = n;
            self.reset();
        }
    }

    /// Changes the sampler or its seed or rate (a new sampler starts
    /// without history).
    pub fn set_sampler(&mut self, kind: SamplerKind, seed: u64, mh_rate: f64) {
        if self.vpl.set_sampler(kind, seed, mh_rate) {
            self.settings.sampler = kind;
            self.settings.seed = seed;
            self.settings.mh_rate = mh_rate;
            self.reset();
        }
    }

    /// Where this renderer's VPL shadows come from: the setting, with
    /// `auto` resolved for the scene's triangle count.
    pub fn visibility(&self) -> settings::Visibility {
        self.settings
            .visibility
            .resolve(self.scene.triangle_count as usize)
    }

    /// GPU memory the shadow stage holds: the hemicube atlas (depth and
    /// ids, 8 bytes a texel) and the imperfect maps with their points.
    pub fn shadow_memory(&self) -> u64 {
        let (w, h) = self.shadow.atlas_size();
        w as u64 * h as u64 * 8 + self.ism.memory()
    }

    /// Wall-clock ms of the last frame's shadow stage (hemicubes and
    /// imperfect maps) run again on its own and waited for: the benchmarks'
    /// measure, since lavapipe's timestamps miss most of the ISM splat.
    pub fn time_shadow_stage(&mut self) -> Result<f64, RenderError> {
        self.gpu.wait()?;
        let start = Instant::now();
        self.timer.begin_frame();
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        self.shadow.encode(&mut enc, &self.scene, &mut self.timer);
        self.ism
            .encode(&mut enc, &self.scene, &self.gpu, &mut self.timer);
        self.gpu.queue.submit([enc.finish()]);
        self.gpu.wait()?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    }

    /// GPU memory the scene's buffers hold: triangle soup, shading
    /// records, surface planes and the BVH.
    pub fn scene_memory(&self) -> u64 {
        self.scene.memory() + self.gpu_bvh.memory()
    }

    /// The imperfect maps' point positions as the GPU last placed them.
    pub fn ism_points(&self) -> Result<Vec<Vec3>, RenderError> {
        Ok(self.ism.read_points(&self.gpu)?)
    }

    fn g_max(&self, clamp: f32) -> f32 {
        clamp / (self.diag * self.diag)
    }

    /// Whether this frame runs the bias compensation: asked for, with a
    /// clamp to compensate.
    fn compensating(&self) -> bool {
        self.settings.compensate && self.settings.clamp > 0.0
    }

    /// Renders one frame of `world` seen by `camera` and reads it back.
    pub fn render(&mut self, world: &World, camera: &Camera) -> Result<Output, RenderError> {
        let start = Instant::now();
        let mut laps = Laps::start();
        // Geometry: upload and refit only when the scene moved.
        if self.scene.update(&self.gpu, world) {
            self.bvh.refit(&world.triangles);
            self.gpu_bvh.update(&self.gpu, &self.bvh);
            self.ism.geometry_moved();
            if let Some(c) = &mut self.compensate {
                c.update_emitters(&self.gpu, world);
            }
        }
        if self.compensating() && self.compensate.is_none() {
            self.compensate = Some(compensate::CompensatePass::new(
                &self.gpu,
                self.indirect.chunk(),
                self.settings.shadows,
                world,
            )?);
        }
        laps.lap("geometry");
        let (sel, importance) = self.select(world, camera, &mut laps);
        let eyes = self.upload(world, camera, &sel, &importance)?;
        laps.lap("upload");
        self.encode();
        let image = self.readback()?;
        laps.lap(GPU_STAGE);
        let gpu_ms = self.timer.read(&self.gpu);
        self.frames += 1;
        let mut warnings = std::mem::take(&mut self.scene.warnings);
        warnings.append(&mut self.shadow.warnings);
        warnings.append(&mut self.ism.warnings);
        let s = &self.settings;
        Ok(Output {
            image,
            vpls: eyes,
            accumulated: if s.accumulate { self.frames } else { 1 },
            warnings,
            stats: FrameStats {
                cpu_ms: laps.laps,
                gpu_ms,
                total_ms: start.elapsed().as_secs_f64() * 1e3,
                candidates: sel.pool.candidates.len(),
                vpls: sel.chosen.len(),
                acceptance: sel.stats.acceptance,
                kept: sel.kept,
                exact_vpls: self.exact_vpls,
                ism_vpls: sel.chosen.len() - self.exact_vpls,
                shadows: self.visibility().name(),
            },
        })
    }

    /// CPU preparation: photons, importance and selection. Returns the
    /// selection and each chosen VPL's importance to the view.
    fn select(&mut self, world: &World, camera: &Camera, laps: &mut Laps) -> (Selection, Vec<f64>) {
        let s = &self.settings;
        let m = s.paths();
        let first_path = if s.accumulate {
            self.frames * m as u64
        } else {
            0
        };
        let pool = stage::shoot(world, &self.bvh, m, s.seed, first_path);
        laps.lap("photons");
        // With the clamp off, importance still clamps (at the default) so
        // that selection never chases singular VPLs.
        let clamp = if s.clamp > 0.0 {
            s.clamp
        } else {
            settings::DEFAULT_CLAMP
        };
        let size = (s.width, s.height);
        let (points, imp) = stage::view_importance(
            world,
            &self.bvh,
            camera,
            size,
            s.view_points,
            &pool,
            self.g_max(clamp),
        );
        laps.lap("importance");
        let sel = self.vpl.select(
            world,
            &self.bvh,
            pool,
            &imp,
            &points,
            s.vpls,
            self.frames,
            s.accumulate,
        );
        laps.lap("selection");
        let chosen = sel.chosen.iter().map(|c| imp[c.candidate]).collect();
        (sel, chosen)
    }

    /// Upload: VPLs, shadow views, lights and uniforms. Returns the VPLs'
    /// eye positions.
    fn upload(
        &mut self,
        world: &World,
        camera: &Camera,
        sel: &Selection,
        importance: &[f64],
    ) -> Result<Vec<Vec3>, RenderError> {
        let visibility = self.visibility();
        let (gpu, s, t) = (&self.gpu, &self.settings, &self.targets);
        let frames = prepare::vpl_frames(sel, world.ray_offset());
        let exact = prepare::exact_shadows(visibility, importance);
        let (exact_frames, ism_vpls) = prepare::split_frames(sel, &frames, &exact);
        self.exact_vpls = exact_frames.len();
        let ism = self.ism.prepare(
            gpu,
            world,
            &ism_vpls,
            s.vpl_shadow_res,
            s.ism_points as usize,
            s.seed,
        );
        // The sky's directions are drawn afresh every frame when accumulating.
        let sky_frame = s.accumulate.then_some(self.frames);
        let mut lights = prepare::frame_lights(world, sky_frame);
        lights.truncate(t.light_capacity());
        let sky_lights = lights.len().saturating_sub(world.lights.len());
        let layout = self.shadow.prepare(
            gpu,
            &self.scene,
            &exact_frames,
            (&lights, sky_lights),
            world.bounding_sphere(),
            (s.vpl_shadow_res, s.light_shadow_res),
        )?;
        // Accumulating, the subsets turn every frame, so that each pixel
        // gathers every subset in turn (its own mean is then unbiased);
        // otherwise a slot keeps its subset, and a kept MH chain its pixels.
        let k = settings::effective_interleave(s.interleave, sel.chosen.len());
        let rotation = if s.accumulate {
            (self.frames % (k * k) as u64) as u32
        } else {
            0
        };
        let rays = visibility == settings::Visibility::Hybrid;
        let shadows = prepare::vpl_shadows(&exact, &layout, rays);
        let (vpls, subsets) = prepare::gpu_vpls(sel, &frames, &shadows, (k, rotation));
        self.indirect
            .prepare(gpu, &vpls, &subsets, k, (&layout, &ism), world.ray_offset());
        prepare::upload_lights(gpu, t, &lights, &layout);
        let g_max = self.g_max(s.clamp);
        if let Some(c) = &mut self.compensate {
            // Still views keep their pattern; accumulating, every frame
            // draws afresh.
            let key = if s.accumulate { self.frames } else { 0 };
            let seed = sampling::mix64(s.seed ^ sampling::salt::COMPENSATE ^ sampling::mix64(key));
            let steps = if s.accumulate {
                compensate::STEPS_ACCUMULATING
            } else {
                compensate::STEPS
            };
            c.prepare(gpu, g_max, world.ray_offset(), seed as u32, steps);
        }
        let jitter = if s.accumulate {
            uniform2(&mut sampling::stream(
                s.seed ^ sampling::salt::JITTER,
                self.frames,
            )) - 0.5
        } else {
            glam::Vec2::ZERO
        };
        prepare::upload_camera(gpu, t, camera, jitter, world.sky);
        prepare::upload_shading(
            gpu,
            t,
            &prepare::Shading {
                lights: lights.len(),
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
                atlas: self.shadow.atlas_size(),
                interleave: k,
                // Accumulating, frame f weighs the filter's neighbours
                // K²/(K² + f) (`filter.rs`).
                neighbours: if s.accumulate {
                    let k2 = (k * k) as f32;
                    k2 / (k2 + self.frames as f32)
                } else {
                    1.0
                },
            },
        );
        Ok(frames.iter().map(|f| f.eye).collect())
    }

    /// Encodes every pass, one line each, and submits them with the copy
    /// of the running mean to the readback buffer.
    fn encode(&mut self) {
        let (gpu, t) = (&self.gpu, &self.targets);
        self.timer.begin_frame();
        let mut enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        self.gbuffer.encode(&mut enc, &self.scene, &mut self.timer);
        self.shadow.encode(&mut enc, &self.scene, &mut self.timer);
        self.ism.encode(&mut enc, &self.scene, gpu, &mut self.timer);
        let lookup = shadow::Lookup {
            gpu,
            targets: t,
            shadow: &self.shadow,
            bvh: &self.gpu_bvh,
            planes: &self.scene.planes,
            ism: &self.ism,
            scene: &self.scene,
        };
        self.direct.encode(&lookup, &mut enc, &mut self.timer);
        self.indirect.encode(&lookup, &mut enc, &mut self.timer);
        if self.settings.exact_edges && self.settings.shadows {
            self.edges
                .encode(&lookup, &self.indirect, &mut enc, &mut self.timer);
        }
        if self.compensating()
            && let Some(c) = &mut self.compensate
        {
            c.encode(
                &lookup,
                &self.scene,
                &self.indirect,
                &mut enc,
                &mut self.timer,
            );
        }
        self.filter
            .encode(gpu, t, self.settings.interleave, &mut enc, &mut self.timer);
        self.timer.resolve(&mut enc);
        enc.copy_buffer_to_buffer(&t.accum, 0, &t.readback, 0, t.image_bytes());
        gpu.queue.submit([enc.finish()]);
    }

    /// Waits for the frame and reads the running mean back.
    fn readback(&self) -> Result<Frame, RenderError> {
        let data = self.gpu.read_buffer(&self.targets.readback)?;
        let texels: &[[f32; 4]] = bytemuck::cast_slice(&data);
        let pixels = texels.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let (w, h) = self.targets.size;
        Ok(Frame::from_pixels(w, h, pixels))
    }
}
