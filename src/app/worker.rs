//! The render thread. It owns the [`Renderer`] (the same one `bounce render`
//! uses), so photon shooting, selection and the GPU frame never block the
//! window: the window thread posts the latest [`Request`] and keeps drawing
//! the last finished frame; the worker always renders the newest request.
//!
//! Accumulation: a frame whose request equals the previous one is "still",
//! and still frames average (fresh photons and VPLs each frame) up to
//! `accumulate_limit`; any change — camera, scene time or a setting — shades
//! one plain frame, which restarts the average. While things move, the MH
//! chains carry over from frame to frame; that is what keeps them steady.
//!
//! Radiosity (`--radiosity`): the solve runs on a thread of its own and
//! posts its solution so far through a [`Feed`] a few times a second; the
//! worker uploads it to a [`Display`] that binds the renderer's own
//! materials and draws it on the GPU into a texture that the window
//! presents as it is, with no copy back to the CPU.

use crate::frame::Frame;
use crate::gpu::Gpu;
use crate::gpu::scene::GpuScene;
use crate::radiosity::display::{Display, DisplayVertex};
use crate::render::{FrameStats, Renderer, Settings};
use crate::scene::{Camera, Scene, Sun, World};
use glam::Vec3;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Instant;

/// What the window wants rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub camera: Camera,
    pub time: f32,
    /// The renderer's settings, render size included. `accumulate` is the
    /// worker's own choice (still frames average) and is ignored here.
    pub settings: Settings,
    /// Camera cuts so far: a new value resets the renderer's temporal
    /// history (MH chains), as a jump of the view should.
    pub cut: u64,
    /// The sun as the panel has it (None: the scene has none).
    pub sun: Option<Sun>,
    /// Show the radiosity solution (`--radiosity`) instead of live IR.
    pub radiosity: bool,
}

/// A finished frame's image.
pub enum Image {
    /// On the CPU (the IR renderer's frames): uploaded to be presented.
    Frame(Frame),
    /// On the GPU (the radiosity display's, linear RGBA32F): presented as
    /// it is, read back only for a screenshot.
    Texture(wgpu::Texture),
}

impl Image {
    pub fn size(&self) -> (u32, u32) {
        match self {
            Image::Frame(f) => (f.width, f.height),
            Image::Texture(t) => (t.width(), t.height()),
        }
    }
}

/// A finished frame.
pub struct Done {
    pub image: Image,
    pub stats: FrameStats,
    pub vpls: Vec<Vec3>,
    /// The camera and size the frame was rendered with (for the overlay).
    pub camera: Camera,
    /// Frames averaged into `image`.
    pub accumulated: u64,
    /// Wall time of the frame on the worker, milliseconds.
    pub wall_ms: f64,
    /// The renderer's warnings since the last frame taken.
    pub warnings: Vec<String>,
}

#[derive(Default)]
struct State {
    request: Option<Request>,
    done: Option<Done>,
    error: Option<String>,
    quit: bool,
    /// Frames rendered.
    rendered: u64,
    /// The radiosity solve's newest look not yet uploaded.
    posted: Option<Posted>,
    /// The radiosity solve's progress line, and whether it has ended.
    radiosity: Option<(String, bool)>,
    /// The radiosity solve whose posts count (each `Worker::feed` starts a
    /// new one; an older solve's posts are dropped and it is told to stop).
    solve: u64,
}

/// A look at the radiosity solution, as display vertices.
struct Posted {
    vertices: Vec<DisplayVertex>,
    /// The solve's final solution.
    last: bool,
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
    notify: Box<dyn Fn() + Send + Sync>,
}

/// Where a radiosity solve on another thread posts to the worker.
#[derive(Clone)]
pub struct Feed {
    shared: Arc<Shared>,
    /// The solve this feed belongs to (`State::solve`).
    solve: u64,
}

impl Feed {
    /// The state, if this feed's solve is still the one that counts.
    fn current(&self) -> Option<MutexGuard<'_, State>> {
        let st = self.shared.lock();
        (st.solve == self.solve).then_some(st)
    }

    /// Posts the solution so far (`last`: the final one), replacing one not
    /// yet shown, and wakes the worker to draw it.
    pub fn post(&self, vertices: Vec<DisplayVertex>, last: bool) {
        if let Some(mut st) = self.current() {
            st.posted = Some(Posted { vertices, last });
            self.shared.wake.notify_all();
        }
    }

    /// The progress line for the panel (`done`: the solve has ended).
    pub fn status(&self, line: String, done: bool) {
        if let Some(mut st) = self.current() {
            st.radiosity = Some((line, done));
            drop(st);
            if done {
                (self.shared.notify)();
            }
        }
    }

    /// The solve failed: the window stops with `e`.
    pub fn fail(&self, e: String) {
        if let Some(mut st) = self.current() {
            st.error = Some(e);
            drop(st);
            (self.shared.notify)();
        }
    }

    /// Whether the solve should go on: the window is open and no newer
    /// solve has started.
    pub fn wanted(&self) -> bool {
        self.current().is_some_and(|st| !st.quit)
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic on the worker poisons the lock; the state is still usable.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

pub struct Worker {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

/// Worker limits.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Still frames averaged before the worker idles.
    pub accumulate_limit: u64,
    /// Stop after this many frames (for `--frames`).
    pub stop_after: Option<u64>,
    /// The device's costs for `--shadows auto` (`render/cost.rs`).
    pub costs: crate::render::cost::Constants,
}

impl Worker {
    /// Starts the thread. `notify` is called after each frame (and on error)
    /// from the worker; it wakes the window's event loop.
    /// `start` is the scene instanced at a time, to begin with.
    /// `radiosity`: a solve will post to [`Worker::feed`], and requests may
    /// ask to show it.
    pub fn spawn(
        gpu: Gpu,
        scene: Arc<Scene>,
        start: (World, f32),
        radiosity: bool,
        limits: Limits,
        notify: impl Fn() + Send + Sync + 'static,
    ) -> Self {
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            wake: Condvar::new(),
            notify: Box::new(notify),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("bounce-render".into())
            .spawn(move || {
                // A panic must reach the window as an error, not leave it
                // waiting for frames that never come.
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run(gpu, &scene, start, radiosity, limits, &s)
                }))
                .unwrap_or_else(|p| {
                    let msg = p
                        .downcast_ref::<&str>()
                        .map(|m| m.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown panic".into());
                    Err(format!("the render thread stopped: {msg}"))
                });
                if let Err(e) = result {
                    s.lock().error = Some(e);
                    (s.notify)();
                }
            })
            .ok();
        if thread.is_none() {
            shared.lock().error = Some("cannot start the render thread".into());
        }
        Self { shared, thread }
    }

    /// Posts the newest request (replacing one not yet started).
    pub fn request(&self, r: Request) {
        let mut st = self.shared.lock();
        if st.request.as_ref() != Some(&r) {
            st.request = Some(r);
            self.shared.wake.notify_all();
        }
    }

    /// The newest finished frame, if one came since the last call.
    pub fn take(&self) -> Option<Done> {
        self.shared.lock().done.take()
    }

    /// The error that stopped the worker, if any.
    pub fn error(&self) -> Option<String> {
        self.shared.lock().error.clone()
    }

    pub fn rendered(&self) -> u64 {
        self.shared.lock().rendered
    }

    /// Where a new radiosity solve posts its solution. An older solve's
    /// feed stops counting: its posts are dropped, and
    /// [`Feed::wanted`] tells it to stop.
    pub fn feed(&self) -> Feed {
        let mut st = self.shared.lock();
        st.solve += 1;
        st.posted = None;
        st.radiosity = None;
        Feed {
            shared: self.shared.clone(),
            solve: st.solve,
        }
    }

    /// The radiosity solve's progress line, and whether it has ended.
    pub fn radiosity(&self) -> Option<(String, bool)> {
        self.shared.lock().radiosity.clone()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.shared.lock().quit = true;
        self.shared.wake.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    gpu: Gpu,
    scene: &Scene,
    (mut world, mut world_time): (World, f32),
    radiosity: bool,
    limits: Limits,
    shared: &Shared,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", scene.name);
    let notify = &shared.notify;
    // The renderer is built from the first request, whose settings are the
    // start-up ones; later requests apply their changes to it.
    let first = {
        let mut st = shared.lock();
        loop {
            if st.quit {
                return Ok(());
            }
            if let Some(r) = &st.request {
                break r.clone();
            }
            st = shared.wake.wait(st).unwrap_or_else(|e| e.into_inner());
        }
    };
    if first.time != world_time && scene.is_animated() {
        world = scene.world(first.time);
        world_time = first.time;
    }
    set_sun(scene, &mut world, first.sun);
    // The scene on the GPU, shared by the renderer and the radiosity
    // display. The renderer (its pipelines take the longest to build) is
    // built for the first IR frame, so a radiosity view starts without it.
    let mut gscene = Some(GpuScene::new(&gpu, scene, &world).map_err(|e| err(&e))?);
    let display = match radiosity {
        true => Some(
            Display::with_materials(&gpu, gscene.as_ref().expect("made above"))
                .map_err(|e| err(&e))?,
        ),
        false => None,
    };
    let mut display = display;
    let mut renderer: Option<Renderer> = None;
    // Looks at the solution uploaded, and whether the last was final.
    let (mut version, mut last) = (0u64, false);
    let mut prev: Option<Request> = None;
    let mut accumulated = 0u64;
    // The view and look the radiosity image on show was drawn for.
    let mut shown = None;
    let view = |r: &Request| (r.camera, r.settings.width, r.settings.height);
    loop {
        let (req, posted) = {
            let mut st = shared.lock();
            loop {
                if st.quit || limits.stop_after.is_some_and(|n| st.rendered >= n) {
                    return Ok(());
                }
                if let Some(r) = &st.request {
                    // The radiosity solution depends on the view alone:
                    // time, sun and IR settings do not change its image.
                    // With --frames, the final solution is drawn until they
                    // are done.
                    // Nothing is drawn before the solve's first look.
                    let idle = if r.radiosity && display.is_some() {
                        st.posted.is_none()
                            && (version == 0 || shown == Some((view(r), version)))
                            && !(last && limits.stop_after.is_some())
                    } else {
                        prev.as_ref() == Some(r) && accumulated >= limits.accumulate_limit
                    };
                    if !idle {
                        let r = r.clone();
                        let posted = if r.radiosity { st.posted.take() } else { None };
                        break (r, posted);
                    }
                }
                st = shared.wake.wait(st).unwrap_or_else(|e| e.into_inner());
            }
        };
        let start = Instant::now();
        if let (true, Some(d)) = (req.radiosity, &mut display) {
            if let Some(p) = posted {
                d.set(&gpu, &p.vertices).map_err(|e| err(&e))?;
                version += 1;
                last = p.last;
            }
            let size = (req.settings.width, req.settings.height);
            let image = d.draw(&gpu, &req.camera, size).map_err(|e| err(&e))?;
            shown = Some((view(&req), version));
            let mut st = shared.lock();
            // With --frames, only images of the final solution count.
            if last || limits.stop_after.is_none() {
                st.rendered += 1;
            }
            let warnings = st.done.take().map(|d| d.warnings).unwrap_or_default();
            st.done = Some(Done {
                warnings,
                image: Image::Texture(image),
                stats: FrameStats::default(),
                vpls: Vec::new(),
                camera: req.camera,
                accumulated: 1,
                wall_ms: start.elapsed().as_secs_f64() * 1e3,
            });
            drop(st);
            // The IR renderer's history no longer matches the view.
            if let Some(r) = &mut renderer {
                r.reset();
            }
            prev = Some(req);
            notify();
            continue;
        }
        // The first frame counts as still: a window that opens and does
        // nothing renders the same sequence as `bounce render --accumulate`.
        let still = prev.as_ref().is_none_or(|p| *p == req);
        if req.time != world_time && scene.is_animated() {
            world = scene.world(req.time);
            world_time = req.time;
        }
        set_sun(scene, &mut world, req.sun);
        let renderer = match &mut renderer {
            Some(r) => {
                r.apply(&settings_for(&req, still)).map_err(|e| err(&e))?;
                if prev.as_ref().is_some_and(|p| p.cut != req.cut) {
                    r.reset();
                }
                r
            }
            None => {
                // The scene on the GPU is of the start time; the renderer
                // brings it to the world's as any frame does.
                let g = match gscene.take() {
                    Some(g) => g,
                    None => GpuScene::new(&gpu, scene, &world).map_err(|e| err(&e))?,
                };
                let mut r = Renderer::with_scene(gpu.clone(), g, &world, settings_for(&req, still))
                    .map_err(|e| err(&e))?;
                r.set_costs(limits.costs);
                renderer.insert(r)
            }
        };
        let out = renderer.render(&world, &req.camera).map_err(|e| err(&e))?;
        // An IR frame replaces the radiosity image on show.
        shown = None;
        accumulated = out.accumulated;
        let mut st = shared.lock();
        st.rendered += 1;
        // Warnings of a frame the window never took are not lost.
        let mut warnings = st.done.take().map(|d| d.warnings).unwrap_or_default();
        warnings.extend(out.warnings);
        st.done = Some(Done {
            warnings,
            image: Image::Frame(out.image),
            stats: out.stats,
            vpls: out.vpls,
            camera: req.camera,
            accumulated: out.accumulated,
            wall_ms: start.elapsed().as_secs_f64() * 1e3,
        });
        drop(st);
        prev = Some(req);
        notify();
    }
}

/// Puts the panel's sun in place of the scene's (the world's last light,
/// [`Scene::world`]); a moving light, as any other, for the sampler.
fn set_sun(scene: &Scene, world: &mut World, sun: Option<Sun>) {
    if let (Some(_), Some(sun), Some(last)) = (scene.sun, sun, world.lights.last_mut()) {
        *last = sun.light();
    }
}

/// The request's settings, accumulating if the frame is still.
fn settings_for(r: &Request, still: bool) -> Settings {
    Settings {
        accumulate: still,
        ..r.settings.clone()
    }
}
