//! `bounce render`: the headless frame-sequence renderer (EXR + PNG).

use super::args::RenderArgs;
use super::{open_at, progress_bar, scene_stem};
use crate::render::Renderer;
use anyhow::{Context as _, Result, bail};
use std::path::{Path, PathBuf};

/// Frame file names in a frame-set folder.
pub fn frame_paths(dir: &Path, i: u32) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("frame_{i:04}.exr")),
        dir.join(format!("frame_{i:04}.png")),
    )
}

pub fn run(a: RenderArgs) -> Result<()> {
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(scene_stem(&a.scene)));
    if dir.exists() && !dir.is_dir() {
        bail!("--out '{}' exists and is not a folder", dir.display());
    }
    // Refuse before any work if a frame set is already there.
    if !a.force && dir.is_dir() {
        let existing = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read '{}'", dir.display()))?
            .filter_map(|e| e.ok())
            .any(|e| e.file_name().to_string_lossy().starts_with("frame_"));
        if existing {
            bail!(
                "'{}' already holds a frame set; pass --force to overwrite it",
                dir.display()
            );
        }
    }
    let settings = a.r.settings(a.size, a.accumulate)?;
    let (scene, world0) = open_at(&a.scene, &a.light, a.start, a.camera)?;
    if a.accumulate && scene.is_animated() && a.frames > 1 {
        eprintln!(
            "warning: --accumulate averages frames; the scene's animation is held at --start"
        );
    }
    let gpu = crate::gpu::Gpu::new()?;
    eprintln!("device: {}", gpu.describe());
    let mut renderer = Renderer::new(gpu, &scene, &world0, settings)?;
    let costs = super::costs::apply(&mut renderer);
    eprintln!(
        "{}",
        crate::cli::shadows_note(&renderer, world0.triangles.len(), costs.as_ref())
    );
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create '{}'", dir.display()))?;
    let pb = progress_bar(a.frames as u64, "render", "frames");
    let mut totals = crate::render::StageTimes::default();
    let mut pairs = crate::render::PairCensus::default();
    let start = std::time::Instant::now();
    for i in 0..a.frames {
        let t = if a.accumulate {
            a.start
        } else {
            a.start + i as f32 / a.fps
        };
        let world = if scene.is_animated() && t != a.start {
            scene.world(t)
        } else {
            world0.clone()
        };
        let camera = world.camera(a.camera);
        let out = renderer.render(&world, &camera)?;
        for w in &out.warnings {
            pb.suspend(|| eprintln!("warning: {}: {w}", scene.name));
        }
        let (exr, png) = frame_paths(&dir, i);
        out.image.write_exr(&exr, true)?;
        out.image.write_png(&png, a.exposure, true)?;
        if a.stats {
            let census = renderer.census()?;
            pairs.add(&census);
            let s = &out.stats;
            let cpu: Vec<String> = s
                .cpu_ms
                .iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect();
            let gpu: Vec<String> = s
                .gpu_ms
                .iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect();
            let line = format!(
                "frame {i}: {:.1} ms | cpu ms: {} | gpu ms: {} | {} paths, {} candidates, {} vpls, accepted {:.2}, kept {:.2} | shadows: {} | {census}",
                s.total_ms,
                cpu.join(", "),
                if gpu.is_empty() {
                    "n/a (no timestamp queries)".into()
                } else {
                    gpu.join(", ")
                },
                s.paths,
                s.candidates,
                s.vpls,
                s.acceptance,
                s.kept,
                s.sources
            );
            // A hidden bar (no terminal) swallows println; print directly then.
            if pb.is_hidden() {
                eprintln!("{line}");
            } else {
                pb.println(line);
            }
            totals.add(s);
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    if a.stats {
        let mean: Vec<String> = totals
            .means()
            .iter()
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect();
        eprintln!("mean ms/frame: {}", mean.join(", "));
        eprintln!("all frames: {pairs}");
    }
    eprintln!(
        "wrote {} frame(s) to {} ({:.2} s)",
        a.frames,
        dir.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
