//! Helpers shared by the benchmarks: the path-traced reference, accumulated
//! curves of relMSE against seconds, and their log-log plot.
#![allow(dead_code)]

use bounce::frame::Frame;
use bounce::render::{Renderer, Settings};
use bounce::scene::{Scene, World};
use bounce::trace::Bvh;
use std::time::Instant;

pub fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    let i = args.iter().position(|a| a == name)?;
    args.get(i + 1).cloned()
}

pub fn flag(name: &str) -> bool {
    std::env::args().any(|a| a == name)
}

pub fn gpu() -> bounce::gpu::Gpu {
    bounce::gpu::Gpu::new().expect("a GPU adapter")
}

/// The path-traced reference; `box_filter` false samples pixel centres,
/// as a real-time frame does (accumulated frames jitter over the pixel).
pub fn reference(
    world: &World,
    bvh: &Bvh,
    (w, h): (u32, u32),
    spp: u32,
    seed: u64,
    box_filter: bool,
) -> Frame {
    let s = bounce::reference::Settings {
        width: w,
        height: h,
        spp,
        seed,
        box_filter,
        ..Default::default()
    };
    bounce::reference::render(world, bvh, &s, &|| {}).expect("reference")
}

/// relMSE against seconds of one estimator.
pub struct Curve {
    pub name: String,
    /// (seconds, relMSE, frames or spp)
    pub points: Vec<(f64, f64, u32)>,
}

impl Curve {
    /// Keeps, for every point whose count `other` has too, the faster of
    /// the two times (the same estimator run again; its errors repeat).
    /// Returns the largest ratio slower / faster of the points' times: how
    /// much the machine's speed varied between the runs.
    pub fn fastest(&mut self, other: &Curve) -> f64 {
        let mut worst = 1.0f64;
        for p in &mut self.points {
            if let Some(o) = other.points.iter().find(|o| o.2 == p.2) {
                worst = worst.max(p.0.max(o.0) / p.0.min(o.0).max(1e-12));
                p.0 = p.0.min(o.0);
            }
        }
        worst
    }

    /// Seconds to reach relMSE `target`: interpolated in log-log between
    /// the last point above it and the first at or below it; the first
    /// point's time if that is below already (an upper bound); none if
    /// never reached.
    pub fn time_to(&self, target: f64) -> Option<(f64, bool)> {
        let i = self.points.iter().position(|p| p.1 <= target)?;
        if i == 0 {
            return Some((self.points[0].0, true));
        }
        let (a, b) = (self.points[i - 1], self.points[i]);
        let f = (target.ln() - a.1.ln()) / (b.1.ln() - a.1.ln());
        Some(((a.0.ln() + f * (b.0.ln() - a.0.ln())).exp(), false))
    }
}

/// The running mean of up to `last` accumulated frames of `s` (with
/// `accumulate` set) against `truth`, at every power of two and until
/// `seconds` of frame time have passed. Time is the frames' own wall time
/// (`FrameStats::total_ms`) after a warm-up frame and a reset: start-up
/// excluded.
pub fn accumulate(
    scene: &Scene,
    world: &World,
    truth: &Frame,
    s: Settings,
    (last, seconds): (u32, f64),
    name: &str,
) -> anyhow::Result<Curve> {
    let cam = world.camera(None);
    let mut r = Renderer::new(gpu(), scene, world, s)?;
    r.render(world, &cam)?;
    r.reset();
    let mut points = Vec::new();
    let mut t = 0.0;
    for f in 1..=last {
        let out = r.render(world, &cam)?;
        t += out.stats.total_ms / 1e3;
        if f.is_power_of_two() || f == last || t >= seconds {
            points.push((t, bounce::metrics::relmse(&out.image, truth)?, f));
        }
        if t >= seconds {
            break;
        }
    }
    Ok(Curve {
        name: name.into(),
        points,
    })
}

/// `bounce reference` at 1, 2, 4, … spp (seed `seed`, box-filtered) until
/// `max_spp` or `seconds` for one image, each timed on its own.
pub fn reference_curve(
    world: &World,
    bvh: &Bvh,
    size: (u32, u32),
    truth: &Frame,
    (max_spp, seconds): (u32, f64),
    seed: u64,
) -> anyhow::Result<Curve> {
    let mut c = Curve {
        name: "bounce reference (CPU path tracer)".into(),
        points: Vec::new(),
    };
    let mut spp = 1;
    while spp <= max_spp {
        let start = Instant::now();
        let img = reference(world, bvh, size, spp, seed, true);
        let t = start.elapsed().as_secs_f64();
        c.points
            .push((t, bounce::metrics::relmse(&img, truth)?, spp));
        if t >= seconds {
            break;
        }
        spp *= 2;
    }
    Ok(c)
}

/// Writes `text` to `path` atomically (refused over an existing file
/// without `force`).
pub fn write_text(path: &std::path::Path, force: bool, text: &str) -> anyhow::Result<()> {
    bounce::frame::write_atomic(path, force, |tmp| {
        std::fs::write(tmp, text).map_err(image::ImageError::IoError)
    })?;
    Ok(())
}

/// The curves as CSV: estimator,count,seconds,relmse.
pub fn csv(curves: &[Curve]) -> String {
    let mut csv = String::from("estimator,count,seconds,relmse\n");
    for c in curves {
        for p in &c.points {
            csv += &format!("{},{},{},{}\n", c.name, p.2, p.0, p.1);
        }
    }
    csv
}

/// relMSE against seconds, log-log, one line per curve.
pub fn plot(
    path: &std::path::Path,
    title: &str,
    curves: &[Curve],
    force: bool,
) -> anyhow::Result<()> {
    use plotters::prelude::*;
    if !bounce::cli::plot_font()? {
        println!("no DejaVu Sans font (apt-get install fonts-dejavu-core): no plot");
        return Ok(());
    }
    let (w, h) = (900u32, 600u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let e = |e: &dyn std::fmt::Display| anyhow::anyhow!("plot: {e}");
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let all = curves.iter().flat_map(|c| &c.points);
        let (t0, t1) = all
            .clone()
            .fold((f64::INFINITY, 0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (e0, e1) = all.fold((f64::INFINITY, 0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (t0 * 0.8..t1 * 1.25).log_scale(),
                (e0 * 0.8..e1 * 1.25).log_scale(),
            )
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("seconds (this machine)")
            .y_desc("relMSE")
            .draw()
            .map_err(|x| e(&x))?;
        for (i, c) in curves.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    c.points.iter().map(|p| (p.0, p.1)),
                    colour.stroke_width(2),
                ))
                .map_err(|x| e(&x))?
                .label(c.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow::anyhow!("plot buffer"))?;
    bounce::frame::write_atomic(path, force, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
    })?;
    Ok(())
}
