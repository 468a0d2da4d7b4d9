//! `bounce info`, `compare` and `flicker`: commands that read and report.

use super::warn_if_dark;
use crate::frame::{self, Frame};
use crate::scene;
use anyhow::{Context as _, Result, bail};
use std::path::Path;

pub fn flicker(dir: &Path, reference: Option<&Path>) -> Result<()> {
    use crate::metrics::flicker;
    let frames = frame::read_sequence(dir)?;
    let refs = reference.map(frame::read_sequence).transpose()?;
    if let Some(r) = &refs
        && r.len() != frames.len()
    {
        bail!(
            "'{}' has {} frames but the reference has {}",
            dir.display(),
            frames.len(),
            r.len()
        );
    }
    if frames.len() < 2 {
        bail!(
            "'{}' has one frame; flicker needs at least two",
            dir.display()
        );
    }
    let te = flicker::temporal_errors(&frames, refs.as_deref())?;
    let mean = te.iter().sum::<f64>() / te.len() as f64;
    println!("frames {}", frames.len());
    println!(
        "TE     {mean:.6e}{}",
        if refs.is_none() {
            " (static view: no reference given)"
        } else {
            ""
        }
    );
    if let Some([lo, med, p90, hi]) = flicker::distribution(&te) {
        println!("TE per step: min {lo:.4e}, median {med:.4e}, p90 {p90:.4e}, max {hi:.4e}");
    }
    if let Some(r) = &refs {
        let rel: Vec<f64> = frames
            .iter()
            .zip(r)
            .map(|(f, r)| crate::metrics::relmse(f, r))
            .collect::<Result<_, _>>()?;
        let m = rel.iter().sum::<f64>() / rel.len() as f64;
        println!("relMSE {m:.6e} (mean over frames)");
        if let Some([lo, med, p90, hi]) = flicker::distribution(&rel) {
            println!(
                "relMSE per frame: min {lo:.4e}, median {med:.4e}, p90 {p90:.4e}, max {hi:.4e}"
            );
        }
    }
    Ok(())
}

pub fn compare(test: &Path, reference: &Path) -> Result<()> {
    let t = Frame::read_exr(test)?;
    let r = Frame::read_exr(reference)?;
    let e = crate::metrics::all(&t, &r).with_context(|| {
        format!(
            "cannot compare '{}' with '{}'",
            test.display(),
            reference.display()
        )
    })?;
    println!("rmse   {:.6e}", e.rmse);
    println!("relmse {:.6e}", e.relmse);
    println!("smape  {:.6e}", e.smape);
    println!("flip   {:.6e}", e.flip);
    println!(
        "mean   {:.6e} (reference {:.6e}, ratio {:.4})",
        t.mean(),
        r.mean(),
        t.mean() / r.mean()
    );
    Ok(())
}

pub fn info(spec: &str, light: &super::args::LightArgs) -> Result<()> {
    let scene = super::load_lit(spec, light)?;
    let world = scene.world(0.0);
    let emitters = scene::emitters::Emitters::new(&world);
    println!("scene      {}", scene.name);
    println!("triangles  {}", world.triangles.len());
    println!("materials  {}", scene.materials.len());
    println!("textures   {}", scene.textures.len());
    println!(
        "emissive   {} triangles, {:.4} W emitted",
        emitters.count(),
        emitters.power()
    );
    let lines = scene.light_lines();
    match lines.split_first() {
        None => println!("lights     none"),
        Some((first, rest)) => {
            println!("lights     {first}");
            for l in rest {
                println!("           {l}");
            }
        }
    }
    println!("cameras    {} perspective", world.cameras.len());
    println!("animation  {:.3} s", scene.duration());
    let (lo, hi) = world.bounds;
    let a = scene.anchor;
    println!(
        "bounds     {} .. {} (the renderer works relative to the centre {a})",
        lo.as_dvec3() + a,
        hi.as_dvec3() + a
    );
    warn_if_dark(&scene, &world);
    Ok(())
}
