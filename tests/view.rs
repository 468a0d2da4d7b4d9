//! The window (`bounce view`) end to end under Xvfb with the Vulkan software
//! device: it runs a fixed number of frames, exits on its own, and its
//! screenshot is the frame `bounce render` makes of the same view.
//!
//! Needs `Xvfb` on PATH (`.ci/run` installs it). Keyboard handling is tested
//! on the input-to-action layer (`src/app/input.rs`), not through a window.

mod common;

use bounce::frame::Frame;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// A private X server for one test, stopped on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        for _ in 0..20 {
            let n =
                200 + (std::process::id() % 500) * 20 + NEXT.fetch_add(1, Ordering::Relaxed) % 20;
            let socket = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
            // A display is taken while its lock names a live process; Xvfb
            // itself replaces a stale lock (one left by a killed server).
            let lock = std::fs::read_to_string(format!("/tmp/.X{n}-lock"));
            if lock.is_ok_and(|pid| Path::new(&format!("/proc/{}", pid.trim())).exists()) {
                continue;
            }
            let child = Command::new("Xvfb")
                .args([
                    format!(":{n}").as_str(),
                    "-screen",
                    "0",
                    "800x600x24",
                    "-nolisten",
                    "tcp",
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("Xvfb runs (apt-get install xvfb; .ci/run installs it)");
            let mut x = Self {
                child,
                display: format!(":{n}"),
            };
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(10) {
                if socket.exists() {
                    return x;
                }
                if let Ok(Some(_)) = x.child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = x.child.kill();
        }
        panic!("could not start Xvfb on a free display");
    }

    /// Runs `bounce` on this display, killing it after `limit`.
    fn bounce(&self, args: &[&str], dir: &Path, limit: Duration) -> Output {
        let mut child = Command::new(env!("CARGO_BIN_EXE_bounce"))
            .args(args)
            .current_dir(dir)
            .env("DISPLAY", &self.display)
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("runs the binary");
        let start = Instant::now();
        loop {
            if child.try_wait().expect("waits").is_some() {
                return child.wait_with_output().expect("collects output");
            }
            if start.elapsed() > limit {
                let _ = child.kill();
                let out = child.wait_with_output().expect("collects output");
                panic!(
                    "bounce {args:?} did not exit within {limit:?}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Xvfb {
    /// SIGTERM first, so that Xvfb removes its lock and socket (SIGKILL
    /// leaves them behind, and they used to pile up until no display was
    /// free); SIGKILL if it has not gone within a second.
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .arg(self.child.id().to_string())
            .status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(1) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const LIMIT: Duration = Duration::from_secs(180);

/// The window's still frames accumulate exactly as `bounce render
/// --accumulate` does, so after 30 frames its screenshot is that command's
/// frame 29. Measured on llvmpipe: identical (FLIP 0, relMSE 0); the
/// tolerance (mean FLIP ≤ 0.01, relMSE ≤ 1e-4) allows for a driver that
/// reorders float sums, and still fails for an image that is off by one
/// accumulated frame (FLIP ≈ 0.03 at this size) or a different sampler seed.
#[test]
fn view_runs_30_frames_and_its_screenshot_matches_the_headless_render() {
    let x = Xvfb::start();
    let dir = temp_dir("view-shot");
    let o = x.bounce(
        &[
            "view",
            "cornell_box",
            "--size",
            "40x40",
            "--scale",
            "1",
            // Few VPLs keep the 30 frames short; K = 1 keeps them as long
            // as when the draw rate below was measured.
            "--vpls",
            "64",
            "--interleave",
            "1",
            "--frames",
            "30",
            "--screenshot",
            "shot.png",
        ],
        &dir,
        LIMIT,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    let shot = Frame::read_exr(&dir.join("shot.exr")).expect("the screenshot's EXR");
    assert_eq!((shot.width, shot.height), (40, 40));
    assert!(shot.is_finite());
    // Not black: bright on average, and lit nearly everywhere (the Cornell
    // box fills the view; only the emitter's back and deep shadow are dark).
    assert!(shot.mean() > 0.05, "mean {}", shot.mean());
    let lit = shot
        .pixels
        .iter()
        .filter(|p| p.max_element() > 1e-3)
        .count();
    assert!(
        lit as f64 > 0.9 * shot.pixels.len() as f64,
        "{lit} lit pixels"
    );
    // The PNG is the tonemapped EXR.
    let png = image::open(dir.join("shot.png"))
        .expect("the screenshot's PNG")
        .to_rgb8();
    assert_eq!(png.as_raw(), &shot.to_srgb8(0.0));
    // The summary names the frame count and the CPU share.
    let e = stderr(&o);
    assert!(e.contains("30 frames at 40x40"), "{e}");
    assert!(e.contains("CPU stages"), "{e}");
    // The summary gives the draw and render rates. Their ratio is printed,
    // not bounded: on lavapipe it cannot tell a redraw loop from egui's own
    // second layout pass per changed frame. Measured (64 VPLs, K = 1):
    // 1.7–2.2 draws per rendered frame, and 2.37–2.54 with a redraw
    // requested on every draw (the loop it used to guard against; each
    // draw waits behind the frame on the software device's one queue). A
    // bound of 2 failed one run in three after issue 12 made frames
    // shorter; a bound between the two would be a timing test.
    let number_before = |key: &str| -> f64 {
        let i = e.find(key).unwrap_or_else(|| panic!("no '{key}' in: {e}"));
        let head = e[..i].trim_end();
        let start = head.rfind(['(', ' ']).map_or(0, |k| k + 1);
        head[start..]
            .parse()
            .unwrap_or_else(|_| panic!("no number before '{key}': {e}"))
    };
    let rendered = number_before(" fps) on the render thread");
    let drawn = number_before(" fps\n");
    assert!(rendered > 0.0 && drawn > 0.0, "{e}");
    eprintln!(
        "window drew {drawn} fps, rendered {rendered}: {:.2} draws per frame",
        drawn / rendered
    );

    let h = std::process::Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args([
            "render",
            "cornell_box",
            "--size",
            "40x40",
            "--vpls",
            "64",
            "--interleave",
            "1",
            "--frames",
            "30",
            "--accumulate",
            "--out",
            "h",
        ])
        .current_dir(&dir)
        .env_remove("DISPLAY")
        .output()
        .expect("runs the binary");
    assert!(h.status.success(), "{}", stderr(&h));
    let head = Frame::read_exr(&dir.join("h/frame_0029.exr")).unwrap();
    let flip = bounce::metrics::flip(&shot, &head).unwrap();
    let rel = bounce::metrics::relmse(&shot, &head).unwrap();
    assert!(flip <= 0.01 && rel <= 1e-4, "FLIP {flip}, relMSE {rel}");
    // The tolerance can fail: one accumulated frame fewer is visibly different.
    let fewer = Frame::read_exr(&dir.join("h/frame_0003.exr")).unwrap();
    let flip_fewer = bounce::metrics::flip(&shot, &fewer).unwrap();
    assert!(flip_fewer > 0.01, "FLIP against 4 frames {flip_fewer}");
}

/// `--scale` sets the render size from the window size.
#[test]
fn view_renders_at_a_fraction_of_the_window() {
    let x = Xvfb::start();
    let dir = temp_dir("view-scale");
    let o = x.bounce(
        &[
            "view",
            "--size",
            "64x48",
            "--scale",
            "0.5",
            "--frames",
            "2",
            "--sampler",
            "cdf",
            "--screenshot",
            "s.png",
        ],
        &dir,
        LIMIT,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let shot = Frame::read_exr(&dir.join("s.exr")).unwrap();
    assert_eq!((shot.width, shot.height), (32, 24));
    assert!(shot.mean() > 0.05);
}

#[test]
fn view_of_a_bad_scene_is_a_clear_error() {
    let x = Xvfb::start();
    let dir = temp_dir("view-bad");
    std::fs::write(dir.join("broken.gltf"), "{ not json").unwrap();
    for (scene, what) in [
        ("missing.gltf", "missing.gltf"),
        ("broken.gltf", "broken.gltf"),
    ] {
        let o = x.bounce(&["view", scene, "--frames", "1"], &dir, LIMIT);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(what) && e.starts_with("error:"), "{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn view_refuses_to_overwrite_a_screenshot() {
    let x = Xvfb::start();
    let dir = temp_dir("view-force");
    std::fs::write(dir.join("s.png"), b"keep me").unwrap();
    let args = [
        "view",
        "--size",
        "16x16",
        "--frames",
        "1",
        "--screenshot",
        "s.png",
    ];
    let o = x.bounce(&args, &dir, LIMIT);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("s.png")).unwrap(), b"keep me");
    // Not a PNG name: refused before any window opens.
    let o = x.bounce(
        &["view", "--frames", "1", "--screenshot", "s.jpg"],
        &dir,
        LIMIT,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(".png"), "{}", stderr(&o));
    let mut forced = args.to_vec();
    forced.push("--force");
    let o = x.bounce(&forced, &dir, LIMIT);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(dir.join("s.png")).unwrap(), b"keep me");
}

/// `bounce view --radiosity` solves before the window opens and shows the
/// Gouraud-shaded solution: its screenshot is the radiosity image, lit
/// and close to `bounce radiosity`'s of the same solve (same mesh, same
/// camera; the window renders at the window's size).
#[test]
fn view_shows_the_radiosity_solution() {
    let x = Xvfb::start();
    let dir = temp_dir("view-radiosity");
    let common = ["--elements", "300", "--hemicube", "32"];
    let mut args = vec![
        "view",
        "cornell_box",
        "--radiosity",
        "--size",
        "32x32",
        "--scale",
        "1",
    ];
    args.extend(common);
    args.extend(["--frames", "2", "--screenshot", "shot.png"]);
    let o = x.bounce(&args, &dir, LIMIT);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("radiosity:"), "{}", stderr(&o));
    let shot = Frame::read_exr(&dir.join("shot.exr")).expect("the screenshot's EXR");
    let mut args = vec![
        "radiosity",
        "cornell_box",
        "--size",
        "32x32",
        "--out",
        "rad.exr",
    ];
    args.extend(common);
    let o = x.bounce(&args, &dir, LIMIT);
    assert!(o.status.success(), "{}", stderr(&o));
    let headless = Frame::read_exr(&dir.join("rad.exr")).unwrap();
    let err = bounce::metrics::relmse(&shot, &headless).unwrap();
    assert!(
        shot.mean() > 0.05 && err < 1e-6,
        "mean {}, relMSE {err}",
        shot.mean()
    );
}

/// A radiosity solve that fails once the window is open (the hierarchy's
/// finest level on the 10⁵-triangle hall at 1 mm elements would be
/// billions of elements) closes the window with one `error:`
/// line naming the problem and exit 1. Mutation: the solve thread's error
/// not posted to the window (it waits for ever: the test times out).
#[test]
fn view_radiosity_failing_solve_closes_with_one_error() {
    let x = Xvfb::start();
    let dir = temp_dir("view-radiosity-error");
    let o = x.bounce(
        &[
            "view",
            "hall",
            "--radiosity",
            "--solver",
            "hierarchical",
            "--element-size",
            "0.001",
            "--size",
            "32x32",
            "--frames",
            "2",
        ],
        &dir,
        LIMIT,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.matches("error:").count(), 1, "{e}");
    assert!(e.contains("more than the 2000000 allowed"), "{e}");
}

/// The render thread with a radiosity solve feeding it (what `bounce view
/// --radiosity` runs, without a window): it draws nothing before the
/// solve's first look, then draws the look it was posted on the GPU (an
/// `Image::Texture`, no read-back) — the same image, read back, as the
/// headless display of that solution — and goes to live IR (an
/// `Image::Frame`, lit) when a request turns the radiosity view off.
/// Measured: mean 0.118, relMSE 0 against the headless image; IR mean 0.119.
/// A newer feed drops the older one's posts. Mutations: the posted look
/// not uploaded (a black image: fails); a stale feed's post accepted
/// (fails); an
/// image drawn before any look (fails the first check on a machine that
/// draws within 0.3 s, as this one does). Both mutations were run.
#[test]
fn the_render_thread_draws_posted_looks_then_live_ir() {
    use bounce::app::worker::{Image, Limits, Request, Worker};
    use bounce::radiosity::{self, Options, display};
    use std::sync::mpsc;
    let gpu = common::gpu();
    let scene = common::scene_from(&bounce::scene::generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    let (tx, rx) = mpsc::channel();
    let tx = std::sync::Mutex::new(tx);
    let worker = Worker::spawn(
        gpu.clone(),
        std::sync::Arc::new(scene.clone()),
        (world.clone(), 0.0),
        true,
        Limits {
            accumulate_limit: 1,
            stop_after: None,
            costs: bounce::render::cost::Constants::LAVAPIPE,
        },
        move || {
            let _ = tx.lock().unwrap().send(());
        },
    );
    let size = 32;
    let camera = world.camera(None);
    let mut req = Request {
        camera,
        time: 0.0,
        settings: bounce::render::Settings {
            width: size,
            height: size,
            vpls: 16,
            ..Default::default()
        },
        cut: 0,
        sun: None,
        radiosity: true,
    };
    worker.request(req.clone());
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        worker.take().is_none(),
        "an image before the solve's first look"
    );
    let o = Options {
        elements: 300,
        hemicube: 32,
        ..Options::default()
    };
    let solved = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {}).unwrap();
    let vertices = display::vertices(&world, &solved.mesh, &solved.display_incident());
    worker.feed().post(vertices, true);
    let next = |what: &str| loop {
        rx.recv_timeout(LIMIT)
            .unwrap_or_else(|_| panic!("no {what}"));
        assert!(worker.error().is_none(), "{:?}", worker.error());
        if let Some(d) = worker.take() {
            break d;
        }
    };
    let d = next("radiosity image");
    let Image::Texture(t) = &d.image else {
        panic!("the radiosity image was read back to the CPU")
    };
    let shown = display::read_image(&gpu, t).unwrap();
    let headless = display::Display::new(&gpu, &scene, &world, &solved)
        .unwrap()
        .render(&gpu, &camera, (size, size))
        .unwrap();
    let err = bounce::metrics::relmse(&shown, &headless).unwrap();
    eprintln!("radiosity look: mean {:.3}, relMSE {err:.2e}", shown.mean());
    assert!(
        shown.mean() > 0.05 && err < 1e-6,
        "mean {}, relMSE {err}",
        shown.mean()
    );
    req.radiosity = false;
    worker.request(req.clone());
    let d = next("IR frame");
    let Image::Frame(f) = &d.image else {
        panic!("an IR frame is a CPU frame")
    };
    eprintln!("IR frame: mean {:.3}", f.mean());
    assert!(f.mean() > 0.05, "IR frame mean {}", f.mean());
    // A newer solve's feed ("solve again") makes the older one unwanted
    // and drops its posts: an empty look posted on the old feed does not
    // replace the solution on show.
    let (old, new) = (worker.feed(), worker.feed());
    assert!(
        !old.wanted() && new.wanted(),
        "the older solve is still wanted"
    );
    old.post(Vec::new(), true);
    req.radiosity = true;
    worker.request(req);
    let d = next("radiosity image again");
    let Image::Texture(t) = &d.image else {
        panic!("the radiosity image was read back to the CPU")
    };
    let again = display::read_image(&gpu, t).unwrap();
    let err = bounce::metrics::relmse(&again, &headless).unwrap();
    assert!(
        err < 1e-6,
        "an older solve's post replaced the look: relMSE {err}"
    );
}
