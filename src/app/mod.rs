//! The real-time window (`bounce view`): winit 0.30, a wgpu surface and an
//! egui panel over the same [`crate::render::Renderer`] the headless path
//! uses, which runs on its own thread (`worker.rs`). The window thread only
//! handles input, posts requests and presents finished frames
//! (`render/present.rs`), so it never waits on photons, selection or the GPU.

pub mod input;
pub mod panel;
pub mod worker;

use crate::frame::{self, FrameError};
use crate::gpu::Gpu;
use crate::render::Settings;
use crate::render::present::PresentPass;
use crate::scene::{Scene, World};
use crate::vpl::SamplerKind;
use input::{Action, FlyCamera, Held};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};
use worker::{Done, Limits, Request, Worker};

#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("cannot open a window: {0}")]
    Window(String),
    #[error("cannot draw to the window: {0}")]
    Surface(String),
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    #[error("render thread: {0}")]
    Render(String),
    #[error(transparent)]
    Frame(#[from] FrameError),
}

/// Everything `bounce view` takes.
#[derive(Clone, Debug)]
pub struct Options {
    /// Window size (inner, physical pixels).
    pub size: (u32, u32),
    /// Render size as a fraction of the window; `None`: ½ on a software
    /// (CPU) device, 1 otherwise.
    pub scale: Option<f32>,
    /// Renderer settings; width and height come from the window.
    pub settings: Settings,
    pub camera: Option<usize>,
    pub time: f32,
    pub play: bool,
    pub exposure: f32,
    /// Exit after this many rendered frames.
    pub frames: Option<u64>,
    /// With `frames`: write this PNG (and the EXR beside it) of the last frame.
    pub screenshot: Option<PathBuf>,
    /// Folder for screenshots taken with the key or button.
    pub screenshot_dir: PathBuf,
    pub force: bool,
    /// Still frames averaged before the renderer idles.
    pub accumulate_limit: u64,
}

/// The live switches, edited by keys and the panel.
#[derive(Clone, Debug)]
pub struct Controls {
    pub sampler: SamplerKind,
    pub vpls: usize,
    pub clamp_on: bool,
    /// Clamp value while on (see [`Settings::clamp`]).
    pub clamp: f32,
    pub exposure: f32,
    pub time: f32,
    pub playing: bool,
    pub overlay: bool,
    pub panel: bool,
}

/// Largest VPL count the switches offer.
pub const MAX_VPLS: usize = 4096;
/// Scene seconds per scrub step.
const SCRUB_STEP: f32 = 1.0 / 30.0;

impl Controls {
    /// Applies a one-shot action; returns false for actions the window
    /// handles itself (reset, screenshot, quit).
    pub fn apply(&mut self, a: Action, duration: f32) -> bool {
        match a {
            Action::ToggleSampler => {
                self.sampler = match self.sampler {
                    SamplerKind::Mh => SamplerKind::Cdf,
                    SamplerKind::Cdf => SamplerKind::Stratified,
                    SamplerKind::Stratified => SamplerKind::Mh,
                }
            }
            Action::MoreVpls => self.vpls = input::step_vpls(self.vpls, true, MAX_VPLS),
            Action::FewerVpls => self.vpls = input::step_vpls(self.vpls, false, MAX_VPLS),
            Action::ToggleClamp => self.clamp_on = !self.clamp_on,
            Action::ExposureUp => self.exposure = (self.exposure + 0.5).min(16.0),
            Action::ExposureDown => self.exposure = (self.exposure - 0.5).max(-16.0),
            Action::TogglePlay => self.playing = !self.playing && duration > 0.0,
            Action::ScrubForward | Action::ScrubBack if duration > 0.0 => {
                let step = if a == Action::ScrubForward {
                    SCRUB_STEP
                } else {
                    -SCRUB_STEP
                };
                self.playing = false;
                self.time = (self.time + step).clamp(0.0, duration);
            }
            Action::ScrubForward | Action::ScrubBack => {}
            Action::ToggleOverlay => self.overlay = !self.overlay,
            Action::TogglePanel => self.panel = !self.panel,
            Action::ResetCamera | Action::Screenshot | Action::Quit => return false,
        }
        true
    }

    /// Advances a playing animation by `dt` seconds, looping.
    pub fn advance(&mut self, dt: f32, duration: f32) {
        if self.playing && duration > 0.0 && dt > 0.0 {
            self.time = (self.time + dt) % duration;
        }
    }

    pub fn clamp_value(&self) -> f32 {
        if self.clamp_on { self.clamp } else { 0.0 }
    }
}

/// Opens the window and runs until it is closed (or `--frames` are done).
/// `world` is `scene` instanced at `opts.time` (the caller has it already).
pub fn run(scene: Scene, world: World, opts: Options) -> Result<(), AppError> {
    if let Some(p) = &opts.screenshot {
        frame::check_overwrite(p, opts.force)?;
        frame::check_overwrite(&p.with_extension("exr"), opts.force)?;
    }
    let event_loop = EventLoop::<Wake>::with_user_event()
        .build()
        .map_err(|e| AppError::Window(e.to_string()))?;
    let mut app = App {
        proxy: event_loop.create_proxy(),
        scene: Arc::new(scene),
        world: Some(world),
        opts,
        win: None,
        result: Ok(()),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| AppError::Window(e.to_string()))?;
    app.result
}

/// Sent by the render thread when a frame is done.
#[derive(Clone, Copy, Debug)]
struct Wake;

struct App {
    proxy: EventLoopProxy<Wake>,
    scene: Arc<Scene>,
    /// The scene at the start time, until the render thread takes it.
    world: Option<World>,
    opts: Options,
    win: Option<Win>,
    result: Result<(), AppError>,
}

/// Smoothed events per second.
#[derive(Default)]
struct Rate {
    last: Option<Instant>,
    per_s: f64,
}

impl Rate {
    fn tick(&mut self) {
        let now = Instant::now();
        if let Some(l) = self.last {
            let dt = now.duration_since(l).as_secs_f64().max(1e-6);
            let r = 1.0 / dt;
            self.per_s = if self.per_s == 0.0 {
                r
            } else {
                0.9 * self.per_s + 0.1 * r
            };
        }
        self.last = Some(now);
    }
}

struct Win {
    window: Arc<Window>,
    instance: wgpu::Instance,
    adapter: wgpu::Adapter,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    device: wgpu::Device,
    queue: wgpu::Queue,
    present: PresentPass,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    worker: Worker,
    device_name: String,
    scale: f32,
    fly: FlyCamera,
    held: Held,
    drag: Option<(f64, f64)>,
    cursor: (f64, f64),
    controls: Controls,
    frame: Option<Done>,
    last_tick: Instant,
    display: Rate,
    render: Rate,
    status: String,
    minimized: bool,
    shots: PathBuf,
    /// Stage times of every frame shown, for the summary at exit.
    times: crate::render::StageTimes,
    wall_ms: f64,
    shown: u64,
    /// Window frames drawn, and since when.
    drawn: u64,
    opened: Instant,
    /// Camera cuts (R): each one resets the sampler's chains.
    cuts: u64,
    /// When egui wants the next repaint (animations, tooltips).
    repaint_at: Option<Instant>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: AppError) {
        if self.result.is_ok() {
            self.result = Err(e);
        }
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Win, AppError> {
        let o = &self.opts;
        let attrs = Window::default_attributes()
            .with_title(format!("bounce — {}", self.scene.name))
            .with_inner_size(winit::dpi::PhysicalSize::new(o.size.0, o.size.1));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle(
            Box::new(event_loop.owned_display_handle()),
        ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| AppError::Surface(e.to_string()))?;
        let gpu = Gpu::with_instance(instance.clone(), Some(&surface))?;
        let device_name = gpu.describe();
        eprintln!("device: {device_name}");
        let caps = surface.get_capabilities(&gpu.adapter);
        // A plain unorm format: the present pass encodes sRGB exactly as
        // the PNG files do, and egui draws in gamma space.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| AppError::Surface("the surface offers no format".into()))?;
        let inner = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: inner.width.max(1),
            height: inner.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&gpu.device, &config);
        let present = PresentPass::new(&gpu.device, format);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, Default::default());
        let scale = o
            .scale
            .unwrap_or(if gpu.info.device_type == wgpu::DeviceType::Cpu {
                0.5
            } else {
                1.0
            });
        let world = self
            .world
            .take()
            .unwrap_or_else(|| self.scene.world(o.time));
        let home = world.camera(o.camera);
        let lit = world.has_light();
        let (lo, hi) = world.bounds;
        let fly = FlyCamera::new(home, (hi - lo).length());
        let s = &o.settings;
        let controls = Controls {
            sampler: s.sampler,
            vpls: s.vpls.clamp(1, MAX_VPLS),
            clamp_on: s.clamp > 0.0,
            clamp: if s.clamp > 0.0 {
                s.clamp
            } else {
                Settings::default().clamp
            },
            exposure: o.exposure,
            time: o.time,
            playing: o.play && self.scene.is_animated(),
            overlay: false,
            panel: true,
        };
        let (device, queue, adapter) = (gpu.device.clone(), gpu.queue.clone(), gpu.adapter.clone());
        let proxy = self.proxy.clone();
        let worker = Worker::spawn(
            gpu,
            self.scene.clone(),
            (world, o.time),
            o.settings.clone(),
            Limits {
                accumulate_limit: o.accumulate_limit.max(1),
                stop_after: o.frames,
            },
            move || {
                let _ = proxy.send_event(Wake);
            },
        );
        Ok(Win {
            window,
            instance,
            adapter,
            surface,
            config,
            device,
            queue,
            present,
            egui_ctx,
            egui_state,
            egui_renderer,
            worker,
            device_name,
            scale,
            fly,
            held: Held::default(),
            drag: None,
            cursor: (0.0, 0.0),
            controls,
            frame: None,
            last_tick: Instant::now(),
            display: Rate::default(),
            render: Rate::default(),
            status: if lit {
                String::new()
            } else {
                "the scene has no light (no emissive surface, no punctual light): it renders black"
                    .into()
            },
            minimized: false,
            shots: o.screenshot_dir.clone(),
            times: Default::default(),
            wall_ms: 0.0,
            shown: 0,
            drawn: 0,
            opened: Instant::now(),
            cuts: 0,
            repaint_at: None,
        })
    }
}

impl Win {
    fn render_size(&self) -> (u32, u32) {
        let f = |x: u32| ((x as f32 * self.scale).round() as u32).clamp(1, frame::MAX_DIMENSION);
        (f(self.config.width), f(self.config.height))
    }

    fn request(&self) -> Request {
        Request {
            camera: self.fly.camera(),
            time: self.controls.time,
            size: self.render_size(),
            vpls: self.controls.vpls,
            sampler: self.controls.sampler,
            clamp: self.controls.clamp_value(),
            cut: self.cuts,
        }
    }

    /// Moves the camera and the animation by the time since the last tick.
    fn tick(&mut self, duration: f32) {
        let now = Instant::now();
        let dt = now.duration_since(self.last_tick).as_secs_f32().min(0.25);
        self.last_tick = now;
        self.fly.fly(&self.held, dt);
        self.controls.advance(dt, duration);
        self.worker.request(self.request());
    }

    fn screenshot(&mut self, png: &Path, force: bool) -> Result<(), AppError> {
        let Some(f) = &self.frame else {
            self.status = "no frame yet to save".into();
            return Ok(());
        };
        let exr = png.with_extension("exr");
        if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| FrameError::Write {
                path: dir.to_owned(),
                source,
            })?;
        }
        f.image.write_exr(&exr, force)?;
        f.image.write_png(png, self.controls.exposure, force)?;
        self.status = format!("saved {} and {}", png.display(), exr.display());
        eprintln!("{}", self.status);
        Ok(())
    }

    /// Takes a finished frame as the one shown.
    fn keep(&mut self, d: Done) {
        self.render.tick();
        self.times.add(&d.stats);
        self.wall_ms += d.wall_ms;
        self.shown += 1;
        self.frame = Some(d);
    }

    /// One line on what the session rendered.
    fn summary(&self) -> Option<String> {
        if self.shown == 0 {
            return None;
        }
        let ms = self.wall_ms / self.shown as f64;
        let total = self.times.mean("total");
        let share = if total > 0.0 {
            (1.0 - self.times.mean(crate::render::GPU_STAGE) / total).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (w, h) = self
            .frame
            .as_ref()
            .map_or((0, 0), |f| (f.image.width, f.image.height));
        Some(format!(
            "{} frames at {w}x{h} ({}x{} window): {ms:.1} ms/frame ({:.2} fps) on the render thread; \
             CPU stages {:.0} % of the frame; the window drew {:.1} fps",
            self.worker.rendered(),
            self.config.width,
            self.config.height,
            1e3 / ms.max(1e-9),
            100.0 * share,
            self.drawn as f64 / self.opened.elapsed().as_secs_f64().max(1e-9)
        ))
    }

    fn configure(&mut self) {
        self.surface.configure(&self.device, &self.config);
    }

    fn draw(&mut self, scene: &Scene) -> Result<(), AppError> {
        if self.minimized {
            return Ok(());
        }
        if let Some(d) = self.worker.take() {
            self.present.upload(&self.device, &self.queue, &d.image);
            self.keep(d);
        }
        let tex = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => t,
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                // Draw this one, reconfigure before the next.
                self.configure();
                t
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                self.configure();
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                self.surface = self
                    .instance
                    .create_surface(self.window.clone())
                    .map_err(|e| AppError::Surface(e.to_string()))?;
                let caps = self.surface.get_capabilities(&self.adapter);
                if !caps.formats.contains(&self.config.format) {
                    return Err(AppError::Surface(
                        "the recreated surface lost its format".into(),
                    ));
                }
                self.configure();
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(AppError::Surface("surface validation error".into()));
            }
        };
        self.display.tick();
        self.drawn += 1;
        let view = tex.texture.create_view(&Default::default());
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("window"),
            });
        let size = (self.config.width, self.config.height);
        self.present
            .encode(&self.queue, &mut enc, &view, size, self.controls.exposure);

        // The panel.
        let raw = self.egui_state.take_egui_input(&self.window);
        let mut shot = false;
        let readout = panel::Readout {
            device: &self.device_name,
            scene: &scene.name,
            duration: scene.duration(),
            display_fps: self.display.per_s,
            render_fps: self.render.per_s,
            frame: self.frame.as_ref(),
            status: &self.status,
            max_vpls: MAX_VPLS,
        };
        let controls = &mut self.controls;
        let overlay = controls.overlay;
        let out = self.egui_ctx.run_ui(raw, |ui| {
            let ctx = ui.ctx().clone();
            if overlay && let Some(f) = readout.frame {
                panel::overlay(&ctx, f, ctx.content_rect().size());
            }
            shot |= panel::show(&ctx, controls, &readout);
        });
        self.egui_state
            .handle_platform_output(&self.window, out.platform_output);
        self.repaint_at = out
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map(|v| v.repaint_delay)
            .filter(|d| *d < Duration::from_secs(10))
            .map(|d| Instant::now() + d);
        let ppp = out.pixels_per_point;
        let prims = self.egui_ctx.tessellate(out.shapes, ppp);
        let sd = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.0, size.1],
            pixels_per_point: ppp,
        };
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                self.egui_renderer
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
        let extra =
            self.egui_renderer
                .update_buffers(&self.device, &self.queue, &mut enc, &prims, &sd);
        {
            let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.egui_renderer.render(&mut pass, &prims, &sd);
        }
        for id in &out.textures_delta.free {
            self.egui_renderer.free_texture(id);
        }
        self.queue
            .submit(extra.into_iter().chain(std::iter::once(enc.finish())));
        self.window.pre_present_notify();
        self.queue.present(tex);
        if shot && let Err(e) = self.screenshot_next(scene) {
            self.status = e.to_string();
        }
        Ok(())
    }

    /// A screenshot under the screenshot folder, never over an old one.
    fn screenshot_next(&mut self, scene: &Scene) -> Result<(), AppError> {
        let dir = self.shots.clone();
        let stem: String = scene
            .name
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let png = (0..10_000)
            .map(|i| dir.join(format!("{stem}-{i:04}.png")))
            .find(|p| !p.exists() && !p.with_extension("exr").exists())
            .ok_or_else(|| AppError::Render(format!("'{}' is full", dir.display())))?;
        self.screenshot(&png, false)
    }
}

impl ApplicationHandler<Wake> for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.win.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(w) => {
                w.worker.request(w.request());
                w.window.request_redraw();
                self.win = Some(w);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn user_event(&mut self, event_loop: &ActiveEventLoop, _: Wake) {
        let Some(w) = &mut self.win else { return };
        if let Some(e) = w.worker.error() {
            return self.fail(event_loop, AppError::Render(e));
        }
        w.window.request_redraw();
        // --frames: done once the worker has rendered them all.
        if let Some(n) = self.opts.frames
            && w.worker.rendered() >= n
        {
            if let Some(d) = w.worker.take() {
                w.keep(d);
            }
            if let Some(p) = self.opts.screenshot.clone() {
                let force = self.opts.force;
                if let Err(e) = w.screenshot(&p, force) {
                    return self.fail(event_loop, e);
                }
            }
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let duration = self.scene.duration();
        let Some(w) = &mut self.win else { return };
        let response = w.egui_state.on_window_event(&w.window, &event);
        // egui asks to repaint on RedrawRequested itself; following that
        // would redraw in a loop.
        if response.repaint && !matches!(event, WindowEvent::RedrawRequested) {
            w.window.request_redraw();
        }
        let egui_keys = w.egui_ctx.egui_wants_keyboard_input();
        let egui_pointer =
            w.egui_ctx.egui_wants_pointer_input() || w.egui_ctx.is_pointer_over_egui();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                w.minimized = size.width == 0 || size.height == 0;
                if !w.minimized {
                    w.config.width = size.width;
                    w.config.height = size.height;
                    w.configure();
                    w.worker.request(w.request());
                    w.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event: k, .. } => {
                let PhysicalKey::Code(code) = k.physical_key else {
                    return;
                };
                let down = k.state == ElementState::Pressed;
                if egui_keys && down {
                    return;
                }
                w.held.set(code, down);
                if down
                    && !k.repeat
                    && let Some(a) = input::action_for(code)
                {
                    if !w.controls.apply(a, duration) {
                        match a {
                            Action::ResetCamera => {
                                w.fly.reset();
                                w.cuts += 1;
                            }
                            Action::Quit => event_loop.exit(),
                            Action::Screenshot => {
                                let scene = self.scene.clone();
                                if let Err(e) = w.screenshot_next(&scene) {
                                    w.status = e.to_string();
                                }
                            }
                            _ => {}
                        }
                    }
                    w.worker.request(w.request());
                }
                w.window.request_redraw();
            }
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => {
                w.drag = (state == ElementState::Pressed && !egui_pointer).then_some(w.cursor);
            }
            WindowEvent::CursorMoved { position, .. } => {
                w.cursor = (position.x, position.y);
                if let Some((x, y)) = w.drag {
                    if w.fly.look((position.x - x) as f32, (position.y - y) as f32) {
                        w.worker.request(w.request());
                        w.window.request_redraw();
                    }
                    w.drag = Some(w.cursor);
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !egui_pointer => {
                let notches = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                w.fly.scroll(notches);
            }
            WindowEvent::Focused(false) => w.held = Held::default(),
            WindowEvent::RedrawRequested => {
                w.tick(duration);
                let scene = self.scene.clone();
                if let Err(e) = w.draw(&scene) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let duration = self.scene.duration();
        let Some(w) = &mut self.win else { return };
        let now = Instant::now();
        if w.repaint_at.is_some_and(|t| t <= now) {
            w.repaint_at = None;
            w.window.request_redraw();
        }
        let mut wake = w.repaint_at;
        if w.held.moving() || w.controls.playing {
            // Keep moving the camera and the clock at about 60 Hz. Only the
            // request is updated here; the window redraws when a frame is
            // done or egui asks, so drawing never takes time from rendering.
            w.tick(duration);
            let tick = now + Duration::from_millis(16);
            wake = Some(wake.map_or(tick, |t| t.min(tick)));
        }
        event_loop.set_control_flow(match wake {
            Some(t) => ControlFlow::WaitUntil(t),
            None => ControlFlow::Wait,
        });
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(line) = self.win.as_ref().and_then(Win::summary) {
            eprintln!("{line}");
        }
        // Stop the render thread before the window and surface go.
        self.win = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls() -> Controls {
        Controls {
            sampler: SamplerKind::Mh,
            vpls: 256,
            clamp_on: true,
            clamp: 100.0,
            exposure: 0.0,
            time: 0.0,
            playing: false,
            overlay: false,
            panel: true,
        }
    }

    #[test]
    fn actions_change_the_switches() {
        let mut c = controls();
        assert!(c.apply(Action::ToggleSampler, 2.0));
        assert_eq!(c.sampler, SamplerKind::Cdf);
        c.apply(Action::ToggleSampler, 2.0);
        assert_eq!(c.sampler, SamplerKind::Stratified);
        c.apply(Action::ToggleSampler, 2.0);
        assert_eq!(c.sampler, SamplerKind::Mh);
        c.apply(Action::ToggleSampler, 2.0);
        c.apply(Action::MoreVpls, 2.0);
        assert_eq!(c.vpls, 512);
        c.apply(Action::ToggleClamp, 2.0);
        assert_eq!(c.clamp_value(), 0.0);
        c.apply(Action::ToggleClamp, 2.0);
        assert_eq!(c.clamp_value(), 100.0);
        c.apply(Action::ExposureDown, 2.0);
        assert_eq!(c.exposure, -0.5);
        c.apply(Action::ToggleOverlay, 2.0);
        assert!(c.overlay);
        assert!(!c.apply(Action::Screenshot, 2.0));
        assert!(!c.apply(Action::ResetCamera, 2.0));
    }

    #[test]
    fn play_scrub_and_loop() {
        let mut c = controls();
        c.apply(Action::TogglePlay, 2.0);
        assert!(c.playing);
        c.advance(1.5, 2.0);
        c.advance(1.0, 2.0);
        assert!((c.time - 0.5).abs() < 1e-6, "loops at the end");
        c.apply(Action::ScrubForward, 2.0);
        assert!(!c.playing, "scrubbing pauses");
        assert!((c.time - (0.5 + SCRUB_STEP)).abs() < 1e-6);
        c.time = 0.0;
        c.apply(Action::ScrubBack, 2.0);
        assert_eq!(c.time, 0.0);
        // A still scene never plays.
        let mut s = controls();
        s.apply(Action::TogglePlay, 0.0);
        assert!(!s.playing);
    }
}
