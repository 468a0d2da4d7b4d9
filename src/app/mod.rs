//! The real-time window (`bounce view`): winit 0.30, a wgpu surface and an
//! egui panel over the same [`crate::render::Renderer`] the headless path
//! uses, which runs on its own thread (`worker.rs`). The window thread only
//! handles input, posts requests and presents finished frames
//! (`render/present.rs`), so it never waits on photons, selection or the GPU.

pub mod controls;
pub mod input;
mod open;
pub mod panel;
pub mod radiosity;
pub mod screenshot;
pub mod surface;
pub mod ui;
pub mod worker;

use crate::frame::{self, FrameError};
use crate::render::Settings;
use crate::render::present::PresentPass;
use crate::scene::{Scene, World};
use controls::Controls;
use input::{Action, FlyCamera, Held};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use surface::SurfaceWrapper;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};
use worker::{Done, Image, Limits, Request, Worker};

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
    /// A radiosity solve (`--radiosity`) started as the window opens; its
    /// solution so far is shown instead of live IR while the panel's
    /// toggle is on (it starts on).
    pub radiosity: Option<crate::radiosity::Options>,
    /// The device's costs for `--shadows auto` (`cli/costs.rs` finds them).
    pub costs: crate::render::cost::Constants,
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
    surface: SurfaceWrapper,
    /// The render thread's device, for a screenshot's read-back and the
    /// radiosity solves.
    gpu: crate::gpu::Gpu,
    /// `--radiosity`: the solve's options and the scene at the start time,
    /// for the panel's "solve again".
    solve: Option<(crate::radiosity::Options, World)>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    present: PresentPass,
    ui: ui::Ui,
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
    /// The lights in use, one line each, but the sun (the panel edits it).
    lights: Vec<String>,
    /// Stage times of every frame shown, for the summary at exit.
    times: crate::render::StageTimes,
    wall_ms: f64,
    shown: u64,
    /// Window frames drawn, and since when.
    drawn: u64,
    opened: Instant,
    /// Seconds from the window's opening to the first image shown.
    first: Option<f64>,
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
}

impl Win {
    fn render_size(&self) -> (u32, u32) {
        let f = |x: u32| ((x as f32 * self.scale).round() as u32).clamp(1, frame::MAX_DIMENSION);
        let (w, h) = self.surface.size();
        (f(w), f(h))
    }

    fn request(&self) -> Request {
        Request {
            camera: self.fly.camera(),
            time: self.controls.time,
            settings: self.controls.render_settings(self.render_size()),
            cut: self.cuts,
            sun: self.controls.sun,
            radiosity: self.controls.radiosity == Some(true),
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
        let read;
        let image = match &f.image {
            Image::Frame(f) => f,
            Image::Texture(t) => {
                read = crate::radiosity::display::read_image(&self.gpu, t)?;
                &read
            }
        };
        self.status = screenshot::save(image, png, self.controls.exposure, force)?;
        eprintln!("{}", self.status);
        Ok(())
    }

    /// A screenshot under the screenshot folder, never over an old one.
    fn screenshot_next(&mut self, scene: &Scene) -> Result<(), AppError> {
        let png = screenshot::next_free(&self.shots, &scene.name)?;
        self.screenshot(&png, false)
    }

    /// Takes a finished frame as the one shown.
    fn keep(&mut self, mut d: Done) {
        for w in d.warnings.drain(..) {
            eprintln!("warning: {w}");
            self.status = w;
        }
        self.render.tick();
        self.first
            .get_or_insert_with(|| self.opened.elapsed().as_secs_f64());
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
        let share = self.times.cpu_share();
        let (w, h) = self.frame.as_ref().map_or((0, 0), |f| f.image.size());
        Some(format!(
            "{} frames at {w}x{h} ({}x{} window): {ms:.1} ms/frame ({:.2} fps) on the render thread; \
             CPU stages {:.0} % of the frame; first image {:.2} s after the window opened; the window drew {:.1} fps",
            self.worker.rendered(),
            self.surface.size().0,
            self.surface.size().1,
            1e3 / ms.max(1e-9),
            100.0 * share,
            self.first.unwrap_or(0.0),
            self.drawn as f64 / self.opened.elapsed().as_secs_f64().max(1e-9)
        ))
    }

    fn draw(&mut self, scene: &Scene) -> Result<(), AppError> {
        if self.minimized {
            return Ok(());
        }
        if let Some(d) = self.worker.take() {
            match &d.image {
                Image::Frame(f) => self.present.upload(&self.device, &self.queue, f),
                Image::Texture(t) => self.present.show(&self.device, t),
            }
            self.keep(d);
        }
        let Some(tex) = self.surface.acquire()? else {
            return Ok(());
        };
        self.display.tick();
        self.drawn += 1;
        let view = tex.texture.create_view(&Default::default());
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("window"),
            });
        let size = self.surface.size();
        self.present
            .encode(&self.queue, &mut enc, &view, size, self.controls.exposure);

        // The panel.
        let mut shot = false;
        let radiosity_line = self.worker.radiosity();
        let readout = panel::Readout {
            device: &self.device_name,
            scene: &scene.name,
            duration: scene.duration(),
            display_fps: self.display.per_s,
            render_fps: self.render.per_s,
            frame: self.frame.as_ref(),
            status: &self.status,
            lights: &self.lights,
            radiosity: radiosity_line.as_ref(),
        };
        let controls = &mut self.controls;
        let overlay = controls.overlay;
        let (extra, repaint_at) = self.ui.paint(
            &self.window,
            &self.device,
            &self.queue,
            &mut enc,
            &view,
            size,
            |ui| {
                let ctx = ui.ctx().clone();
                if overlay && let Some(f) = readout.frame {
                    panel::overlay(&ctx, f, ctx.content_rect().size());
                }
                shot |= panel::show(&ctx, controls, &readout);
            },
        );
        self.repaint_at = repaint_at;
        // The panel's "solve again": a new solve, the old one stopped.
        if std::mem::take(&mut self.controls.resolve)
            && let Some((options, world)) = &self.solve
        {
            let options = crate::radiosity::Options {
                solver: self.controls.solver,
                mesh: self.controls.mesh,
                ..*options
            };
            match options.validate() {
                Ok(()) => {
                    let feed = self.worker.feed();
                    radiosity::spawn(self.gpu.clone(), world.clone(), options, feed, false);
                    self.controls.radiosity = Some(true);
                    self.worker.request(self.request());
                }
                Err(e) => self.status = format!("radiosity: {e}"),
            }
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
        // Wakes queued before --frames' exit (fast frames) change nothing.
        if event_loop.exiting() {
            return;
        }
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
        let repaint = w.ui.on_event(&w.window, &event);
        // egui asks to repaint on RedrawRequested itself; following that
        // would redraw in a loop.
        if repaint && !matches!(event, WindowEvent::RedrawRequested) {
            w.window.request_redraw();
        }
        let egui_keys = w.ui.wants_keyboard();
        let egui_pointer = w.ui.wants_pointer();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                w.minimized = size.width == 0 || size.height == 0;
                if !w.minimized {
                    w.surface.resize(size.width, size.height);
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
