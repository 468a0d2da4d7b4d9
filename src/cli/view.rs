//! `bounce view`: checks the window's options, then hands over to `app`.

use super::args::ViewArgs;
use super::open_at;
use anyhow::{Result, bail};

pub fn run(a: ViewArgs) -> Result<()> {
    if let Some(s) = a.scale
        && !(s.is_finite() && s > 0.0 && s <= 4.0)
    {
        bail!("--scale must be in (0, 4]");
    }
    if let Some(p) = &a.screenshot
        && p.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png"))
    {
        bail!(
            "--screenshot '{}' must name a .png file; the linear EXR is written beside it",
            p.display()
        );
    }
    let settings = a.r.settings(a.size, false)?;
    let (scene, world) = open_at(&a.scene, &a.light, a.time, a.camera)?;
    if !a.radiosity && a.solve != super::default_args::<super::args::SolveArgs>() {
        bail!("the radiosity solve's flags (--elements, --hemicube, ...) need --radiosity");
    }
    // Solved on its own thread once the window is open, shown as it goes.
    let radiosity = if a.radiosity {
        Some(a.solve.options()?)
    } else {
        None
    };
    // The panel can switch to auto at any time: find the costs now (on a
    // headless device of the same adapter; cached after the first time).
    let (costs, _, warnings) = super::costs::resolve(&crate::gpu::Gpu::new()?);
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let opts = crate::app::Options {
        size: a.size,
        scale: a.scale,
        settings,
        camera: a.camera,
        time: a.time,
        play: a.play,
        exposure: a.exposure,
        frames: a.frames,
        screenshot: a.screenshot,
        screenshot_dir: a.screenshot_dir,
        force: a.force,
        accumulate_limit: a.accumulate_limit,
        radiosity,
        costs,
    };
    crate::app::run(scene, world, opts)?;
    Ok(())
}
