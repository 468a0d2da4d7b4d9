//! What the developer examples share. (Cargo builds only the files directly
//! in `examples/` as examples; this folder is a module they include.)
#![allow(dead_code)]

/// The positional `[SIZE] [FRAMES] [VPLS] [REF_SPP]` arguments, each
/// falling back to its default; a value that does not parse is an error.
pub fn size_frames_vpls_spp(defaults: [u32; 4]) -> anyhow::Result<[u32; 4]> {
    let mut out = defaults;
    for (i, s) in std::env::args().skip(1).take(4).enumerate() {
        out[i] = s
            .parse()
            .map_err(|_| anyhow::anyhow!("argument {} '{s}' is not a whole number", i + 1))?;
    }
    Ok(out)
}

/// TE of `frames` against the reference sequence `refs`, and their mean
/// per-frame relMSE.
pub fn te_and_relmse(
    frames: &[bounce::frame::Frame],
    refs: &[bounce::frame::Frame],
) -> anyhow::Result<(f64, f64)> {
    let te = bounce::metrics::flicker::temporal_error(frames, Some(refs))?;
    let mut rel = 0.0;
    for (f, r) in frames.iter().zip(refs) {
        rel += bounce::metrics::relmse(f, r)?;
    }
    Ok((te, rel / frames.len().max(1) as f64))
}

/// The reference image of `world` (its first camera), `size`² at `spp`.
pub fn reference(
    world: &bounce::scene::World,
    size: u32,
    spp: u32,
    seed: u64,
    box_filter: bool,
) -> anyhow::Result<bounce::frame::Frame> {
    let bvh = world.bvh();
    let rs = bounce::reference::Settings {
        width: size,
        height: size,
        spp,
        seed,
        box_filter,
        ..Default::default()
    };
    Ok(bounce::reference::render(world, &bvh, &rs, &|| {})?)
}

/// Each candidate's shadowed, clamped contribution (luminance) to each view
/// point, `g[c][j]`: P_c · G(c, x_j) · ρ(x_j), G clamped at `g_max`, 0 where
/// the segment is blocked (rays offset by `eps` along the normals). The CPU
/// proxies' exact per-candidate images.
pub fn contributions(
    bvh: &bounce::trace::Bvh,
    cands: &[bounce::vpl::Candidate],
    points: &[bounce::vpl::importance::ViewPoint],
    g_max: f32,
    eps: f32,
) -> Vec<Vec<f64>> {
    use bounce::vpl::{importance, luminance};
    use rayon::prelude::*;
    cands
        .par_iter()
        .map(|c| {
            let o = c.pos + c.normal * eps;
            points
                .iter()
                .map(|x| {
                    let gt = importance::geometry(c.pos, c.normal, x.pos, x.normal, g_max);
                    if gt <= 0.0 {
                        return 0.0;
                    }
                    let t = x.pos + x.normal * eps;
                    if bvh.occluded(&bounce::trace::Ray::new(o, t - o), 1.0) {
                        return 0.0;
                    }
                    luminance(c.power) * gt as f64 * luminance(x.albedo)
                })
                .collect()
        })
        .collect()
}

/// A generated scene's glTF text, loaded like a file named `name`.
pub fn scene(text: &str, name: &str) -> anyhow::Result<bounce::scene::Scene> {
    Ok(bounce::scene::load_bytes(
        text.as_bytes(),
        std::path::Path::new(&format!("<{name}>")),
        std::path::Path::new("."),
        name.into(),
    )?)
}
