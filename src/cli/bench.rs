//! `bounce bench`: speed against error. Sweeps sampler × interleaving K × N
//! over a frame sequence of an animated scene and records, for each point,
//! ms/frame (in total and per stage), the mean per-frame relMSE against the
//! path-traced reference sequence, and the temporal error TE. Writes
//! `bench.csv`, `bench.md` and `bench.png` (relMSE and TE against ms/frame,
//! log-log, one curve per sampler and K).

use super::args::BenchArgs;
use crate::frame::Frame;
use crate::metrics::{self, flicker};
use crate::reference;
use crate::render::{Renderer, Settings};
use crate::vpl::SamplerKind;
use anyhow::{Context as _, Result, bail};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Frames the bench may hold in memory at once, bytes.
const MAX_HELD_BYTES: u64 = 8 << 30;

struct Point {
    sampler: SamplerKind,
    interleave: u32,
    vpls: usize,
    ms: f64,
    stages: crate::render::StageTimes,
    relmse: f64,
    te: f64,
    acceptance: f64,
    kept: f64,
    /// Mean share of a frame's VPLs by shadow route: hemicube (kept or
    /// drawn), shadow rays, imperfect map; and hemicubes drawn that frame.
    routes: [f64; 4],
    /// The (pixel, VPL) pairs of every frame by route and cause (the pair
    /// census, run after each frame, outside its time).
    pairs: crate::render::PairCensus,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("out/bench"));
    let files = ["bench.csv", "bench.md", "bench.png"].map(|f| dir.join(f));
    for f in &files {
        crate::frame::check_overwrite(f, a.force)?;
    }
    if a.vpls.is_empty() || a.samplers.is_empty() || a.interleave.is_empty() {
        bail!("--vpls, --samplers and --interleave need at least one value each");
    }
    let (w, h) = a.size;
    // Every point's settings are valid, before minutes of reference frames.
    let point = |vpls, interleave, sampler| {
        a.shading.apply(Settings {
            width: w,
            height: h,
            vpls,
            interleave,
            sampler,
            ..Settings::default()
        })
    };
    for &n in &a.vpls {
        for &k in &a.interleave {
            point(n, k, SamplerKind::Mh).validate()?;
        }
    }
    // The reference and one run's frames are held in memory at once.
    let bytes =
        2 * a.frames as u64 * w as u64 * h as u64 * std::mem::size_of::<glam::Vec3>() as u64;
    if bytes > MAX_HELD_BYTES {
        bail!(
            "--frames {} at {w}x{h} would hold {:.1} GiB of frames; at most {} GiB (fewer frames or a smaller --size)",
            a.frames,
            bytes as f64 / (1u64 << 30) as f64,
            MAX_HELD_BYTES >> 30
        );
    }
    let scene = super::load_lit(&a.scene, &a.light)?;
    let times: Vec<f32> = (0..a.frames).map(|i| i as f32 / a.fps).collect();
    let pb = super::progress_bar(
        (times.len() * h as usize) as u64,
        "reference frames",
        "rows",
    );
    let rs = reference::Settings {
        width: w,
        height: h,
        spp: a.spp,
        seed: 1,
        box_filter: false,
        ..Default::default()
    };
    let mut refs: Vec<Frame> = Vec::new();
    for &t in &times {
        let world = scene.world(t);
        let bvh = world.bvh();
        refs.push(reference::render(&world, &bvh, &rs, &|| pb.inc(1))?);
    }
    pb.finish_and_clear();
    let mut device = String::new();
    let (costs, _, warnings) = super::costs::resolve(&crate::gpu::Gpu::new()?);
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let mut points = Vec::new();
    let runs = a.samplers.len() * a.interleave.len() * a.vpls.len();
    let pb = super::progress_bar(runs as u64, "sampler x K x N", "runs");
    let mut sweep = Vec::with_capacity(runs);
    for &s in &a.samplers {
        for &k in &a.interleave {
            sweep.extend(a.vpls.iter().map(|&n| (s, k, n)));
        }
    }
    for (sampler, k, n) in sweep {
        let mut stages = crate::render::StageTimes::default();
        let (mut acc, mut kept, mut relmse, mut te) = (0.0, 0.0, 0.0, 0.0);
        let mut routes = [0.0; 4];
        let mut pairs = crate::render::PairCensus::default();
        for seed in (0..a.seeds).map(|i| a.shading.seed.wrapping_add(i)) {
            let gpu = crate::gpu::Gpu::new()?;
            device = gpu.describe();
            let world0 = scene.world(times[0]);
            let s = Settings {
                seed,
                ..point(n, k, sampler)
            };
            let mut r = Renderer::new(gpu, &scene, &world0, s)?;
            r.set_costs(costs);
            // Warm-up outside the timings (pipelines, first allocations).
            let warm = r.render(&world0, &world0.camera(None))?;
            for w in warm.warnings {
                pb.suspend(|| eprintln!("warning: {}: {w}", scene.name));
            }
            r.reset();
            let mut frames = Vec::new();
            for (i, &t) in times.iter().enumerate() {
                let world = scene.world(t);
                let out = r.render(&world, &world.camera(None))?;
                stages.add(&out.stats);
                pairs.add(&r.census()?);
                let (v, n) = (out.stats.sources, out.stats.vpls.max(1) as f64);
                for (r, c) in routes.iter_mut().zip([v.maps, v.rays, v.ism, v.drawn]) {
                    *r += c as f64 / n;
                }
                if i > 0 {
                    acc += out.stats.acceptance;
                    kept += out.stats.kept;
                }
                frames.push(out.image);
            }
            relmse += frames
                .iter()
                .zip(&refs)
                .map(|(f, r)| metrics::relmse(f, r))
                .sum::<Result<f64, _>>()?
                / frames.len() as f64;
            te += flicker::temporal_error(&frames, Some(&refs))?;
        }
        let seeds = a.seeds as f64;
        let steps = seeds * (times.len() as f64 - 1.0);
        let (relmse, te) = (relmse / seeds, te / seeds);
        points.push(Point {
            sampler,
            interleave: k,
            vpls: n,
            ms: stages.mean("total"),
            stages,
            relmse,
            te,
            acceptance: acc / steps,
            kept: kept / steps,
            routes: routes.map(|r| r / (seeds * times.len() as f64)),
            pairs,
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create '{}'", dir.display()))?;
    let header = format!(
        "{} on {device}: {} frames at {}x{} (scene time 0..{:.2} s), {} seed(s) per point, reference {} spp at pixel centres",
        scene.name,
        a.frames,
        w,
        h,
        times.last().copied().unwrap_or(0.0),
        a.seeds,
        a.spp
    );
    write_text(&files[0], &csv(&points), a.force)?;
    write_text(&files[1], &markdown(&points, &header), a.force)?;
    plot(&files[2], &points, a.force)?;
    print!("{}", markdown(&points, &header));
    eprintln!(
        "wrote {}, {} and {}",
        files[0].display(),
        files[1].display(),
        files[2].display()
    );
    Ok(())
}

fn stage(p: &Point, k: &str) -> f64 {
    p.stages.mean(k)
}

/// A numeric column of the report: CSV name, Markdown name (`None`: CSV
/// only), its value and how it is printed.
struct Column {
    csv: &'static str,
    md: Option<&'static str>,
    value: fn(&Point) -> f64,
    kind: Kind,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Ms,
    /// Milliseconds, with the share of the frame in the Markdown table.
    MsShare,
    Error,
    Ratio,
    /// A share of the pairs: a fraction in the CSV, a percentage in the
    /// Markdown table.
    Share,
}

/// Column `c` of point `p`, as the CSV (`md` false) or Markdown prints it.
fn cell(c: &Column, p: &Point, md: bool) -> String {
    let v = (c.value)(p);
    match (c.kind, md) {
        (Kind::Ms | Kind::MsShare, false) => format!("{v:.3}"),
        (Kind::Ms, true) => format!("{v:.1}"),
        (Kind::MsShare, true) => format!("{v:.2} ({:.1} %)", 100.0 * v / p.ms),
        (Kind::Error, false) => format!("{v:.6e}"),
        (Kind::Error, true) => format!("{v:.4}"),
        (Kind::Ratio, false) => format!("{v:.4}"),
        (Kind::Ratio, true) => format!("{v:.2}"),
        (Kind::Share, false) => format!("{v:.6}"),
        (Kind::Share, true) => format!("{:.2} %", 100.0 * v),
    }
}

#[rustfmt::skip]
const COLUMNS: &[Column] = &[
    Column { csv: "ms_per_frame", md: Some("ms/frame"), value: |p| p.ms, kind: Kind::Ms },
    Column { csv: "photons_ms", md: Some("photons"), value: |p| stage(p, "photons"), kind: Kind::Ms },
    Column { csv: "importance_ms", md: Some("importance"), value: |p| stage(p, "importance"), kind: Kind::Ms },
    Column { csv: "selection_ms", md: Some("selection (share)"), value: |p| stage(p, "selection"), kind: Kind::MsShare },
    Column { csv: "gbuffer_ms", md: Some("G-buffer"), value: |p| stage(p, "gbuffer") + stage(p, "resolve"), kind: Kind::Ms },
    Column { csv: "shadow_ms", md: Some("shadow"), value: |p| stage(p, "shadow"), kind: Kind::Ms },
    Column { csv: "direct_ms", md: None, value: |p| stage(p, "direct"), kind: Kind::Ms },
    Column { csv: "indirect_ms", md: Some("indirect"), value: |p| stage(p, "indirect"), kind: Kind::Ms },
    Column { csv: "edges_ms", md: Some("edge rays"), value: |p| stage(p, "edges"), kind: Kind::Ms },
    Column { csv: "compensate_ms", md: Some("compensation"), value: |p| stage(p, "compensate") + stage(p, "compensate gather"), kind: Kind::Ms },
    Column { csv: "filter_ms", md: Some("filter"), value: |p| stage(p, "filter"), kind: Kind::Ms },
    Column { csv: "vpls_hemicube", md: Some("VPLs: hemicube"), value: |p| p.routes[0], kind: Kind::Ratio },
    Column { csv: "vpls_rays", md: Some("rays"), value: |p| p.routes[1], kind: Kind::Ratio },
    Column { csv: "vpls_ism", md: Some("ISM"), value: |p| p.routes[2], kind: Kind::Ratio },
    Column { csv: "vpls_drawn", md: Some("maps drawn"), value: |p| p.routes[3], kind: Kind::Ratio },
    Column { csv: "pairs_map", md: Some("pairs: map"), value: |p| p.pairs.share(p.pairs.hemicube + p.pairs.imperfect), kind: Kind::Share },
    Column { csv: "pairs_ray", md: Some("ray"), value: |p| p.pairs.share(p.pairs.rays), kind: Kind::Share },
    Column { csv: "pairs_edge_ray", md: Some("edge ray"), value: |p| p.pairs.share(p.pairs.slots), kind: Kind::Share },
    Column { csv: "pairs_past_slots", md: Some("re-gathered"), value: |p| p.pairs.share(p.pairs.past_slots), kind: Kind::Share },
    Column { csv: "undecided_coplanar", md: None, value: |p| p.pairs.share(p.pairs.coplanar), kind: Kind::Share },
    Column { csv: "undecided_contact", md: None, value: |p| p.pairs.share(p.pairs.contact), kind: Kind::Share },
    Column { csv: "undecided_contact_nearer", md: None, value: |p| p.pairs.share(p.pairs.contact_nearer), kind: Kind::Share },
    Column { csv: "undecided_resolution", md: None, value: |p| p.pairs.share(p.pairs.resolution), kind: Kind::Share },
    Column { csv: "undecided_ism_edge", md: None, value: |p| p.pairs.share(p.pairs.ism_edge), kind: Kind::Share },
    Column { csv: "undecided_ism_pyramid", md: None, value: |p| p.pairs.share(p.pairs.ism_pyramid), kind: Kind::Share },
    Column { csv: "relmse", md: Some("relMSE"), value: |p| p.relmse, kind: Kind::Error },
    Column { csv: "te", md: Some("TE"), value: |p| p.te, kind: Kind::Error },
    Column { csv: "acceptance", md: Some("accepted"), value: |p| p.acceptance, kind: Kind::Ratio },
    Column { csv: "kept", md: Some("kept"), value: |p| p.kept, kind: Kind::Ratio },
];

fn csv(points: &[Point]) -> String {
    let names: Vec<&str> = COLUMNS.iter().map(|c| c.csv).collect();
    let mut s = format!("sampler,interleave,vpls,{}\n", names.join(","));
    for p in points {
        let cells: Vec<String> = COLUMNS.iter().map(|c| cell(c, p, false)).collect();
        let _ = writeln!(
            s,
            "{},{},{},{}",
            p.sampler.name(),
            p.interleave,
            p.vpls,
            cells.join(",")
        );
    }
    s
}

fn markdown(points: &[Point], header: &str) -> String {
    let cols: Vec<&Column> = COLUMNS.iter().filter(|c| c.md.is_some()).collect();
    let names: Vec<&str> = cols.iter().filter_map(|c| c.md).collect();
    let mut s = format!(
        "{header}\n\n| sampler | K | VPLs | {} |\n",
        names.join(" | ")
    );
    s.push_str(&"|---".repeat(names.len() + 3));
    s.push_str("|\n");
    for p in points {
        let cells: Vec<String> = cols.iter().map(|c| cell(c, p, true)).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            p.sampler.name(),
            p.interleave,
            p.vpls,
            cells.join(" | ")
        );
    }
    s
}

/// The interleaving factors among `points`, ascending.
fn interleaves(points: &[Point]) -> Vec<u32> {
    let mut ks: Vec<u32> = points.iter().map(|p| p.interleave).collect();
    ks.sort_unstable();
    ks.dedup();
    ks
}

fn write_text(path: &Path, text: &str, force: bool) -> Result<()> {
    crate::frame::check_overwrite(path, force)?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write '{}'", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write '{}'", path.display()))?;
    Ok(())
}

/// Fonts for the plot's labels: DejaVu Sans from Debian's fonts-dejavu-core.
const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers DejaVu Sans as the plots' "sans-serif" font; false if it is
/// not installed (the caller then skips its plot). Also used by
/// `benches/compensate.rs`.
pub fn plot_font() -> Result<bool> {
    let Some(font) = FONT_PATHS.iter().find_map(|p| std::fs::read(p).ok()) else {
        return Ok(false);
    };
    let font: &'static [u8] = Box::leak(font.into_boxed_slice());
    plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, font)
        .map_err(|_| anyhow::anyhow!("the DejaVu Sans font could not be read"))?;
    Ok(true)
}

fn plot(path: &Path, points: &[Point], force: bool) -> Result<()> {
    use plotters::prelude::*;
    if !plot_font()? {
        eprintln!(
            "warning: no DejaVu Sans font found (apt-get install fonts-dejavu-core); bench.png not written"
        );
        return Ok(());
    }
    let (w, h) = (1200u32, 500u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let panels = root.split_evenly((1, 2));
        let xs: Vec<f64> = points.iter().map(|p| p.ms).collect();
        let (x0, x1) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(0.0, f64::max),
        );
        for (panel, (title, get)) in panels.iter().zip([
            (
                "relMSE against ms/frame",
                (|p: &Point| p.relmse) as fn(&Point) -> f64,
            ),
            ("temporal error (TE) against ms/frame", |p: &Point| p.te),
        ]) {
            let ys: Vec<f64> = points.iter().map(get).filter(|v| *v > 0.0).collect();
            let (y0, y1) = (
                ys.iter().copied().fold(f64::INFINITY, f64::min),
                ys.iter().copied().fold(0.0, f64::max),
            );
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(
                    (x0 * 0.8..x1 * 1.25).log_scale(),
                    (y0 * 0.8..y1 * 1.25).log_scale(),
                )
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
            chart
                .configure_mesh()
                .x_desc("ms/frame")
                .y_desc(if title.starts_with("rel") {
                    "relMSE"
                } else {
                    "TE"
                })
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
            let ks = interleaves(points);
            let mut curves = Vec::new();
            for (sampler, c) in [
                (SamplerKind::Mh, RED),
                (SamplerKind::Cdf, BLUE),
                (SamplerKind::Stratified, GREEN),
            ] {
                for (i, &k) in ks.iter().enumerate() {
                    // Larger K: the sampler's colour, darker.
                    let f = 1.0 - 0.5 * i as f64 / ks.len() as f64;
                    let shade = |v: u8| (v as f64 * f) as u8;
                    curves.push((sampler, k, RGBColor(shade(c.0), shade(c.1), shade(c.2))));
                }
            }
            for (sampler, interleave, color) in curves {
                let series: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.sampler == sampler && p.interleave == interleave && get(p) > 0.0)
                    .map(|p| (p.ms, get(p)))
                    .collect();
                if series.is_empty() {
                    continue;
                }
                let label = if ks.len() > 1 {
                    format!("{} K={interleave}", sampler.name())
                } else {
                    sampler.name().to_string()
                };
                chart
                    .draw_series(LineSeries::new(series.clone(), color.stroke_width(2)))
                    .map_err(|e| anyhow::anyhow!("plot: {e}"))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                chart
                    .draw_series(
                        series
                            .iter()
                            .map(|&(x, y)| Circle::new((x, y), 4, color.filled())),
                    )
                    .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("plot buffer")?;
    crate::frame::write_atomic(path, force, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
    })?;
    Ok(())
}
