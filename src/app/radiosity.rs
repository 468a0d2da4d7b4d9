//! The window's radiosity solve (`bounce view --radiosity`): it runs on a
//! thread of its own from the moment the window opens, and posts the
//! solution so far to the render thread a few times a second (shooting:
//! after a batch of shots, with the ambient term for the unshot power;
//! Jacobi and the hierarchy: after a sweep; the random walk: after a
//! batch), then the final one. The solve's own numbers do not depend on
//! when it is looked at: the looks only read it.

use super::worker::Feed;
use crate::gpu::Gpu;
use crate::radiosity::{self, Options, display};
use crate::scene::World;
use std::time::{Duration, Instant};

/// Least time between two looks at the solution.
const EVERY: Duration = Duration::from_millis(100);

/// Starts the solve of `world` (the scene at the window's start time).
/// `fatal`: a failed solve closes the window with its error (the solve
/// `--radiosity` asked for); otherwise (the panel's "solve again") the
/// error stays on the panel.
pub fn spawn(gpu: Gpu, world: World, options: Options, feed: Feed, fatal: bool) {
    let f = feed.clone();
    let started = std::thread::Builder::new()
        .name("bounce-radiosity".into())
        .spawn(move || {
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                solve(&gpu, &world, &options, &f)
            }))
            .unwrap_or_else(|_| Err("the radiosity thread stopped".into()));
            match result {
                Err(e) if fatal => f.fail(format!("radiosity: {e}")),
                Err(e) => f.status(format!("failed: {e}"), true),
                Ok(()) => {}
            }
        });
    if started.is_err() {
        feed.fail("cannot start the radiosity thread".into());
    }
}

fn solve(gpu: &Gpu, world: &World, options: &Options, feed: &Feed) -> Result<(), String> {
    let start = Instant::now();
    feed.status("solving: meshing and direct light…".into(), false);
    let bvh = world.bvh();
    let mut looked: Option<Instant> = None;
    let solved = radiosity::solve_watched(gpu, world, &bvh, options, &mut |p, peek| {
        feed.status(
            format!(
                "solving: {:.1} s · {}",
                start.elapsed().as_secs_f64(),
                p.line(options.solver)
            ),
            false,
        );
        // The first look at once, then a few a second while the window
        // is open.
        if looked.is_none_or(|t| t.elapsed() >= EVERY)
            && feed.wanted()
            && let Some(s) = peek()
        {
            feed.post(display::vertices(world, &s.mesh, &s.incident), false);
            looked = Some(Instant::now());
        }
        // Stopped by a newer solve or the window's closing.
        feed.wanted()
    });
    let solved = match solved {
        Ok(s) => s,
        Err(radiosity::RadiosityError::Stopped) => return Ok(()),
        Err(e) => return Err(e.to_string()),
    };
    let line = solved.summary(start.elapsed().as_secs_f64());
    // Printed as `bounce radiosity` prints it, and kept on the panel.
    eprintln!("{line}");
    feed.post(
        display::vertices(world, &solved.mesh, &solved.display_incident()),
        true,
    );
    feed.status(line.replacen("radiosity:", "solved:", 1), true);
    Ok(())
}
