//! `bounce reference`: the CPU path-traced ground truth, one image or a
//! frame sequence.

use super::args::ReferenceArgs;
use super::{check_exr_out, frame_paths, open_at, png_beside, progress_bar, scene_stem};
use crate::frame;
use crate::reference::{self, Settings};
use anyhow::Result;
use std::path::PathBuf;

pub fn run(a: ReferenceArgs) -> Result<()> {
    let sequence = a.frames > 1;
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = scene_stem(&a.scene);
        PathBuf::from("out").join(if sequence {
            format!("{stem}-reference")
        } else {
            format!("{stem}-reference.exr")
        })
    });
    let targets: Vec<(PathBuf, PathBuf, f32)> = if sequence {
        (0..a.frames)
            .map(|i| {
                let (e, p) = frame_paths(&out, i);
                (e, p, a.time + i as f32 / a.fps)
            })
            .collect()
    } else {
        check_exr_out(&out)?;
        vec![(out.clone(), png_beside(&out), a.time)]
    };
    // Refuse before spending minutes on the render.
    for (e, p, _) in &targets {
        frame::check_overwrite(e, a.force)?;
        frame::check_overwrite(p, a.force)?;
    }
    let (scene, world0) = open_at(&a.scene, &a.light, a.time, a.camera)?;
    let (width, height) = a.size;
    let settings = Settings {
        width,
        height,
        spp: a.spp,
        max_bounces: a.max_bounces,
        seed: a.seed,
        camera: a.camera,
        box_filter: !a.pixel_centers,
        ..Settings::default()
    };
    let pb = progress_bar(
        height as u64 * targets.len() as u64,
        &format!(
            "reference {} {}x{} {} spp",
            scene.name, width, height, a.spp
        ),
        "rows",
    );
    let start = std::time::Instant::now();
    let mut triangles = 0;
    for (exr, png, t) in &targets {
        let world = if *t == a.time {
            world0.clone()
        } else {
            scene.world(*t)
        };
        triangles = world.triangles.len();
        let bvh = world.bvh();
        let img = reference::render(&world, &bvh, &settings, &|| pb.inc(1))?;
        img.write_exr(exr, a.force)?;
        img.write_png(png, a.exposure, a.force)?;
    }
    pb.finish_and_clear();
    let what = if sequence {
        format!("{} frames to {}", targets.len(), out.display())
    } else {
        format!("{} and {}", out.display(), png_beside(&out).display())
    };
    eprintln!(
        "wrote {what} ({:.2} s, {triangles} triangles)",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
