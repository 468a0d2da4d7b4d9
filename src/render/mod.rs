//! The instant-radiosity renderer. One frame, phase by phase:
//!
//! 1. **CPU preparation** (`vpl::stage`): photons (BVH, rayon) → candidate
//!    VPLs, view importance, selection of N VPLs and the kept share;
//! 2. **plan** (`plan.rs`): every per-frame decision, from the settings and
//!    the frame number;
//! 3. **upload** (`prepare.rs`, `chunks.rs`, the passes' `upload`): VPL
//!    chunks, shadow views, lights and the camera and shading uniforms,
//!    as the plan says;
//! 4. **encoding**, one `Pass` per file (`pass.rs`), in the order of
//!    `Renderer::encode`: G-buffer (`gbuffer.rs`), shadow atlas
//!    (`shadow.rs`) and imperfect maps (`ism.rs`), punctual direct light
//!    (`direct.rs`), the VPL sum over each pixel's interleaving subset
//!    (`indirect.rs`), exact rays where maps are undecided (`edges.rs`),
//!    rays to the emitters (`emitter_rays.rs`), the clamp's compensation
//!    (`compensate.rs`), and the reconstruction filter with the
//!    composition and the running mean (`filter.rs`);
//! 5. **readback** of the linear frame.
//!
//! The same `Renderer` serves the headless frame writer and the window.
//! Its options live in [`Settings`] (`settings.rs`), validated once.

pub mod calibrate;
pub mod census;
pub mod chunks;
pub mod compensate;
pub mod cost;
pub mod direct;
pub mod edges;
pub mod emitter_rays;
pub mod filter;
pub mod gbuffer;
pub mod indirect;
pub mod ism;
pub mod kept;
pub mod lookup;
pub mod pass;
mod passes;
pub mod plan;
pub mod prepare;
pub mod present;
pub mod reuse;
mod select;
pub mod settings;
pub mod shadow;
pub mod stats;
pub mod targets;
pub mod wgsl;

use crate::frame::{Frame as Image, FrameError};
use crate::gpu::scene::{GpuBvh, GpuScene};
use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError};
use crate::scene::{Camera, Scene, World};
use crate::trace::Bvh;
use crate::vpl::stage::{Selection, VplStage};
pub use census::PairCensus;
use chunks::VplChunks;
use glam::Vec3;
use lookup::LookupSet;
use pass::{Frame, Pass, PassConfig};
use passes::Passes;
use plan::FramePlan;
pub use settings::{Settings, SettingsError};
pub use stats::{FrameStats, GPU_STAGE, Laps, StageTimes};
use std::time::Instant;
use targets::Targets;
pub use wgsl::LAYOUTS;
pub use wgsl::shaders;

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
    pub image: Image,
    pub stats: FrameStats,
    /// World-space positions of this frame's VPLs (for the window's overlay).
    pub vpls: Vec<Vec3>,
    /// Frames averaged into `image` (1 without accumulation).
    pub accumulated: u64,
    /// Warnings raised since the last frame (resources the adapter could
    /// not hold, reduced sizes): each is said once.
    pub warnings: Vec<String>,
}

/// What [`Renderer::encode`] records.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encode {
    /// The frame: every pass.
    Frame,
    /// The shadow stage alone, for [`Renderer::time_shadow_stage`].
    Shadows,
    /// The pair census over the last frame, for [`Renderer::census`].
    Census,
}

pub struct Renderer {
    gpu: Gpu,
    settings: Settings,
    scene: GpuScene,
    bvh: Bvh,
    gpu_bvh: GpuBvh,
    passes: Passes,
    lookup: LookupSet,
    chunks: VplChunks,
    targets: Targets,
    timer: Timer,
    vpl: VplStage,
    /// Frames since the last reset; keys the per-frame random streams, so a
    /// sequence replays exactly after a reset.
    frames: u64,
    diag: f32,
    /// This frame's VPLs by shadow source.
    sources: stats::VplSources,
    /// The device's costs that `--shadows auto` weighs (`cost.rs`).
    costs: cost::Constants,
    /// What a frame re-uses from the last (`reuse.rs`).
    reuse: reuse::Reuse,
    /// The pair census, made on the first [`Renderer::census`].
    census: Option<census::CensusPass>,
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
        Self::with_scene(gpu, gscene, world, settings)
    }

    /// A renderer over `gscene`, the scene already on the GPU (made by
    /// `GpuScene::new` from the same scene and `world`).
    pub fn with_scene(
        gpu: Gpu,
        mut gscene: GpuScene,
        world: &World,
        settings: Settings,
    ) -> Result<Self, RenderError> {
        settings.validate()?;
        if indirect::uses_ray_queries(&gpu, &settings, &gscene) {
            gscene.ensure_accel(&gpu);
        }
        let lights = prepare::light_count(world);
        let targets = Targets::new(&gpu, settings.width, settings.height, lights)?;
        let lookup = LookupSet::new(&gpu);
        let chunk = VplChunks::chunk_for(&gpu)?;
        let c = PassConfig {
            settings: &settings,
            scene: &gscene,
            lookup: lookup.layout(),
            chunk,
        };
        let mut passes = Passes::new(&gpu, &c)?;
        passes.compensate.upload_emitters(&gpu, world);
        let bvh = world.bvh();
        Ok(Self {
            vpl: VplStage::new(settings.sampler, settings.seed, settings.mh()),
            gpu_bvh: GpuBvh::new(&gpu, &bvh),
            bvh,
            diag: world.diagonal(),
            chunks: VplChunks::new(&gpu, chunk),
            timer: Timer::new(&gpu),
            gpu,
            scene: gscene,
            passes,
            lookup,
            targets,
            settings,
            frames: 0,
            sources: Default::default(),
            costs: cost::Constants::LAVAPIPE,
            reuse: Default::default(),
            census: None,
        })
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The scene on the GPU, whose materials the radiosity display binds.
    pub fn gpu_scene(&self) -> &GpuScene {
        &self.scene
    }

    /// Forgets temporal history: the sampler's chains and the accumulation.
    pub fn reset(&mut self) {
        self.vpl.reset();
        self.frames = 0;
        self.reuse.clear();
    }

    /// Makes the next frame recompute what a still frame re-uses (the
    /// G-buffer, the photons and their importance), changing nothing else:
    /// its image is the same bit for bit (`tests/render.rs` checks that).
    pub fn forget_reuse(&mut self) {
        self.reuse.forget();
    }

    /// Takes new settings, doing what [`Settings::changes`] says they need
    /// and nothing more: new frame buffers for a new size, a new sampler,
    /// new gather passes, and a reset of temporal history; the rest apply
    /// from the next frame.
    pub fn apply(&mut self, s: &Settings) -> Result<(), RenderError> {
        s.validate()?;
        let changes = s.changes(&self.settings);
        if changes.resize {
            crate::frame::check_size(s.width, s.height)?;
            let lights = self.targets.light_capacity();
            self.targets = Targets::new(&self.gpu, s.width, s.height, lights)?;
        }
        if changes.sampler {
            self.vpl.set_sampler(s.sampler, s.seed, s.mh());
        }
        if changes.gather {
            if indirect::uses_ray_queries(&self.gpu, s, &self.scene) {
                self.scene.ensure_accel(&self.gpu);
            }
            let c = PassConfig {
                settings: s,
                scene: &self.scene,
                lookup: self.lookup.layout(),
                chunk: self.chunks.chunk(),
            };
            let p = &mut self.passes;
            (p.indirect, p.edges) = (Pass::new(&self.gpu, &c)?, Pass::new(&self.gpu, &c)?);
            let mut compensate = compensate::CompensatePass::new(&self.gpu, &c)?;
            std::mem::swap(&mut p.compensate, &mut compensate);
            p.compensate.take_emitters(compensate);
        }
        self.settings = s.clone();
        // New targets, passes or options: recompute before re-using.
        self.forget_reuse();
        if changes.reset {
            self.reset();
        }
        Ok(())
    }

    /// Whether the gathers' shadow rays are hardware ray queries rather
    /// than the software BVH (`indirect::uses_ray_queries`).
    pub fn ray_queries(&self) -> bool {
        indirect::uses_ray_queries(&self.gpu, &self.settings, &self.scene)
    }

    /// Where this renderer's VPL shadows come from: the setting, with
    /// `auto` resolved by the cost model (`cost.rs`).
    pub fn visibility(&self) -> settings::Visibility {
        self.settings.visibility.resolve(&self.scale())
    }

    /// Gives `--shadows auto` the device's measured costs (`calibrate.rs`;
    /// [`cost::Constants::LAVAPIPE`] until then). Takes effect from the
    /// next frame; a renderer's choice is reproducible for given constants.
    pub fn set_costs(&mut self, costs: cost::Constants) {
        self.costs = costs;
    }

    pub fn costs(&self) -> cost::Constants {
        self.costs
    }

    /// What the visibility costs depend on, for this scene and settings.
    pub fn scale(&self) -> cost::Scale {
        let s = &self.settings;
        cost::Scale {
            triangles: self.scene.triangle_count as usize,
            vpls: s.vpls,
            pixels: s.width as usize * s.height as usize,
            interleave: settings::effective_interleave(s.interleave, s.vpls),
            accumulate: s.accumulate,
            survival: self.reuse.survival(),
            costs: self.costs,
        }
    }

    /// Hemicubes a frame may draw: `auto`'s budget, or all of them.
    fn map_budget(&self) -> usize {
        match self.settings.visibility {
            settings::Visibility::Auto => cost::budget(&self.scale()),
            _ => usize::MAX,
        }
    }

    /// GPU memory the shadow stage holds: the hemicube atlas (depth and
    /// ids, 8 bytes a texel) and the imperfect maps with their points.
    pub fn shadow_memory(&self) -> u64 {
        let (w, h) = self.passes.shadow.atlas_size();
        w as u64 * h as u64 * 8 + self.passes.ism.memory()
    }

    /// GPU memory the scene's buffers hold: triangle soup, shading
    /// records, surface planes and the BVH.
    pub fn scene_memory(&self) -> u64 {
        self.scene.memory() + self.gpu_bvh.memory()
    }

    /// The imperfect maps' point positions as the GPU last placed them.
    pub fn ism_points(&self) -> Result<Vec<Vec3>, RenderError> {
        Ok(self.passes.ism.read_points(&self.gpu)?)
    }

    fn g_max(&self, clamp: f32) -> f32 {
        clamp / (self.diag * self.diag)
    }

    /// Renders one frame of `world` seen by `camera` and reads it back.
    pub fn render(&mut self, world: &World, camera: &Camera) -> Result<Output, RenderError> {
        let start = Instant::now();
        let mut laps = Laps::start();
        // Geometry: upload and refit only when the scene moved.
        if let Some(moved) = self.scene.update(&self.gpu, world) {
            self.bvh.refit(&world.triangles);
            self.gpu_bvh.update(&self.gpu, &self.bvh);
            self.passes.ism.geometry_moved();
            self.passes.shadow.geometry_moved(moved);
            self.passes.compensate.upload_emitters(&self.gpu, world);
            self.reuse.forget();
        }
        laps.lap("geometry");
        let (sel, importance) = self.select(world, camera, &mut laps);
        let mut plan = FramePlan::new(&self.settings, self.frames, sel.slots());
        let eyes = self.upload(world, camera, &sel, &importance, &mut plan)?;
        laps.lap("upload");
        self.timer.begin_frame();
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        self.encode(&plan, &mut enc, Encode::Frame);
        let t = &self.targets;
        self.timer.resolve(&mut enc);
        enc.copy_buffer_to_buffer(&t.accum, 0, &t.readback, 0, t.image_bytes());
        self.gpu.queue.submit([enc.finish()]);
        let image = self.readback()?;
        laps.lap(GPU_STAGE);
        let gpu_ms = self.timer.read(&self.gpu);
        self.frames += 1;
        let mut warnings = std::mem::take(&mut self.scene.warnings);
        warnings.append(&mut self.passes.shadow.warnings);
        warnings.append(&mut self.passes.ism.warnings);
        Ok(Output {
            image,
            vpls: eyes,
            accumulated: if self.settings.accumulate {
                self.frames
            } else {
                1
            },
            warnings,
            stats: FrameStats {
                cpu_ms: laps.laps,
                gpu_ms,
                total_ms: start.elapsed().as_secs_f64() * 1e3,
                paths: sel.pool.paths,
                candidates: sel.pool.candidates.len(),
                vpls: sel.chosen.len(),
                acceptance: sel.stats.acceptance,
                kept: sel.kept,
                sources: self.sources,
                shadows: self.visibility().name(),
            },
        })
    }

    /// Upload: carries out `plan`, writing the VPLs, shadow views, lights
    /// and uniforms. Returns the VPLs' eye positions.
    fn upload(
        &mut self,
        world: &World,
        camera: &Camera,
        sel: &Selection,
        importance: &[f64],
        plan: &mut FramePlan,
    ) -> Result<Vec<Vec3>, RenderError> {
        let frames = prepare::vpl_frames(sel, world.ray_offset());
        self.reuse.observe_vpls(&frames, self.frames == 0);
        let visibility = self.visibility();
        let budget = self.map_budget();
        let g_max = self.g_max(self.settings.clamp);
        let (gpu, s, t, p) = (&self.gpu, &self.settings, &self.targets, &mut self.passes);
        let sources = prepare::shadow_sources(visibility, importance);
        let split = prepare::split_frames(sel, &frames, (&sources, importance));
        let (map_frames, priority, ism_vpls) = (&split.maps, &split.priority, &split.ism);
        let ism = p.ism.upload(
            gpu,
            world,
            ism_vpls,
            s.vpl_shadow_res,
            s.ism_points as usize,
            s.seed,
        );
        let mut lights = prepare::frame_lights(world, plan.sky_frame);
        lights.truncate(t.light_capacity());
        let sky_lights = lights.len().saturating_sub(world.lights.len());
        let layout = p.shadow.upload(
            gpu,
            &shadow::Upload {
                vpls: map_frames,
                priority,
                budget,
                keep: s.keep_maps,
                sky: &lights[lights.len() - sky_lights..],
                sphere: world.bounding_sphere(),
                res: (s.vpl_shadow_res, s.sky_shadow_res),
            },
        )?;
        let k = plan.interleave;
        let edge_rays = visibility == settings::Visibility::Hybrid;
        let shadows = prepare::vpl_shadows(&sources, &layout, edge_rays);
        let count = |f: fn(&chunks::VplShadow) -> bool| shadows.iter().filter(|v| f(v)).count();
        self.sources = stats::VplSources {
            maps: count(|v| matches!(v, chunks::VplShadow::Hemicube(_))),
            rays: count(|v| matches!(v, chunks::VplShadow::Ray)),
            ism: ism_vpls.len(),
            drawn: layout.drawn,
        };
        let (vpls, subsets) = prepare::gpu_vpls(sel, &frames, &shadows, (k, plan.rotation));
        let mut lookups = prepare::chunk_lookups(&layout, &ism, world.ray_offset());
        // The compensation's gathers' offset into each chunk (SUBSAMPLE).
        // An integer below 2²³, exact in an f32.
        lookups.view[1] = (plan.compensation.as_ref().map_or(0, |c| c.seed) >> 9) as f32;
        self.chunks.upload(gpu, &vpls, &subsets, k, &lookups);
        prepare::upload_lights(gpu, t, &lights, &layout.light_views);
        if let Some(c) = &plan.compensation {
            p.compensate.upload(gpu, g_max, world.ray_offset(), c);
        }
        let cam = prepare::upload_camera(gpu, t, camera, plan.jitter, world.sky);
        // The G-buffer is the camera's and the geometry's alone: kept while
        // neither changes (moved geometry makes `reuse` forget it).
        plan.gbuffer = self.reuse.draw_gbuffer(bytemuck::bytes_of(&cam));
        plan.fine_emission &=
            plan.gbuffer && (p.gbuffer).upload_fine(gpu, world, camera, t.size, plan.jitter);
        prepare::upload_shading(
            gpu,
            t,
            &prepare::Shading {
                lights: lights.len(),
                g_max: if s.clamp > 0.0 { g_max } else { 0.0 },
                blend: plan.blend,
                normal_offset: s.normal_offset,
                atlas: p.shadow.atlas_size(),
                interleave: k,
                neighbours: plan.neighbours,
                ray_offset: world.ray_offset(),
                emitters: p.compensate.emitter_count(),
                emitter_rays: plan.emitter_rays,
            },
        );
        Ok(frames.iter().map(|f| f.eye).collect())
    }

    /// The encoder list: every pass, one line each, in order (or what
    /// `what` asks for instead).
    pub(crate) fn encode(
        &mut self,
        plan: &FramePlan,
        enc: &mut wgpu::CommandEncoder,
        what: Encode,
    ) {
        let p = &mut self.passes;
        let lookup = self.lookup.bind(
            &self.gpu,
            (&self.targets, &p.shadow, &p.ism),
            (&self.scene, &self.gpu_bvh, p.compensate.emitters()),
        );
        let f = Frame {
            gpu: &self.gpu,
            settings: &self.settings,
            targets: &self.targets,
            scene: &self.scene,
            lookup,
            vpls: &self.chunks,
            plan,
            timer: &self.timer,
        };
        match what {
            Encode::Shadows => {
                p.shadow.encode(&f, enc);
                p.ism.encode(&f, enc);
                return;
            }
            Encode::Census => {
                if let Some(c) = &mut self.census {
                    c.encode(&f, enc);
                }
                return;
            }
            Encode::Frame => {}
        }
        p.gbuffer.encode(&f, enc);
        p.shadow.encode(&f, enc);
        p.ism.encode(&f, enc);
        p.direct.encode(&f, enc);
        p.indirect.encode(&f, enc);
        p.edges.encode(&f, enc);
        p.emitter_rays.encode(&f, enc);
        p.compensate.encode(&f, enc);
        p.filter.encode(&f, enc);
    }

    /// Waits for the frame and reads the running mean back.
    fn readback(&self) -> Result<Image, RenderError> {
        let data = self.gpu.read_buffer(&self.targets.readback)?;
        let texels: &[[f32; 4]] = bytemuck::cast_slice(&data);
        let pixels = texels.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let (w, h) = self.targets.size;
        Ok(Image::from_pixels(w, h, pixels))
    }
}
