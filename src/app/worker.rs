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

use crate::frame::Frame;
use crate::gpu::Gpu;
use crate::radiosity::{Solved, display::Display};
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

/// A finished frame.
pub struct Done {
    pub image: Frame,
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
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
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
    /// `solved`: a radiosity solution to show when a request asks for it.
    pub fn spawn(
        gpu: Gpu,
        scene: Arc<Scene>,
        start: (World, f32),
        solved: Option<Arc<Solved>>,
        limits: Limits,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            wake: Condvar::new(),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("bounce-render".into())
            .spawn(move || {
                // A panic must reach the window as an error, not leave it
                // waiting for frames that never come.
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run(gpu, &scene, start, solved, limits, &s, &notify)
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
                    notify();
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
    solved: Option<Arc<Solved>>,
    limits: Limits,
    shared: &Shared,
    notify: &dyn Fn(),
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", scene.name);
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
    let mut renderer =
        Renderer::new(gpu, scene, &world, settings_for(&first, true)).map_err(|e| err(&e))?;
    renderer.set_costs(limits.costs);
    // The solved mesh is view-independent: uploaded once, drawn per view.
    let mut display = match &solved {
        Some(s) => Some(Display::new(renderer.gpu(), scene, &world, s).map_err(|e| err(&e))?),
        None => None,
    };
    let mut prev: Option<Request> = None;
    let mut accumulated = 0u64;
    // The view the radiosity image on show was drawn for.
    let mut shown = None;
    let view = |r: &Request| (r.camera, r.settings.width, r.settings.height);
    loop {
        let req = {
            let mut st = shared.lock();
            loop {
                if st.quit || limits.stop_after.is_some_and(|n| st.rendered >= n) {
                    return Ok(());
                }
                if let Some(r) = &st.request {
                    // The radiosity solution depends on the view alone:
                    // time, sun and IR settings do not change its image.
                    let idle = if r.radiosity && display.is_some() {
                        limits.stop_after.is_none() && shown == Some(view(r))
                    } else {
                        prev.as_ref() == Some(r) && accumulated >= limits.accumulate_limit
                    };
                    if !idle {
                        break r.clone();
                    }
                }
                st = shared.wake.wait(st).unwrap_or_else(|e| e.into_inner());
            }
        };
        let start = Instant::now();
        if let (true, Some(d)) = (req.radiosity, &mut display) {
            let size = (req.settings.width, req.settings.height);
            let image = d
                .render(renderer.gpu(), &req.camera, size)
                .map_err(|e| err(&e))?;
            shown = Some(view(&req));
            let mut st = shared.lock();
            st.rendered += 1;
            let warnings = st.done.take().map(|d| d.warnings).unwrap_or_default();
            st.done = Some(Done {
                warnings,
                image,
                stats: FrameStats::default(),
                vpls: Vec::new(),
                camera: req.camera,
                accumulated: 1,
                wall_ms: start.elapsed().as_secs_f64() * 1e3,
            });
            drop(st);
            // The IR renderer's history no longer matches the view.
            renderer.reset();
            prev = Some(req);
            notify();
            continue;
        }
        // The first frame counts as still: a window that opens and does
        // nothing renders the same sequence as `bounce render --accumulate`.
        let still = prev.as_ref().is_none_or(|p| *p == req);
        renderer
            .apply(&settings_for(&req, still))
            .map_err(|e| err(&e))?;
        if prev.as_ref().is_some_and(|p| p.cut != req.cut) {
            renderer.reset();
        }
        if req.time != world_time && scene.is_animated() {
            world = scene.world(req.time);
            world_time = req.time;
        }
        set_sun(scene, &mut world, req.sun);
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
            image: out.image,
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
