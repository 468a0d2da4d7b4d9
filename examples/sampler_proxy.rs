//! Developer tool: the samplers' per-frame selection error on the CPU, with
//! no GPU. A grid of camera-visible points stands in for pixels; each
//! candidate's shadowed contribution to each point is computed exactly, so a
//! frame's estimate is Σ w_i g(x_i) and its error against the full pool's
//! sum is the selection error alone. Thousands of frames in seconds.
//! `cargo run --release --example sampler_proxy -- [SEEDS] [FRAMES] [VPLS] [CASE]`
mod common;

use bounce::scene::emitters::Emitters;
use bounce::scene::generate::{Motion, cornell_box_moving};
use bounce::vpl::{self, SamplerKind, importance, photons};

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: u64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (seeds, frames, n) = (num(0, 24), num(1, 10) as u32, num(2, 128) as usize);
    let case = a.get(3).map_or("static", |s| s.as_str());
    let motion = Motion {
        light: case == "light",
        block: case == "block",
    };
    let text = cornell_box_moving(motion, false);
    let scene = common::scene(&text, "proxy")?;
    let (size, fps) = (32u32, 30.0f32);
    let kinds = [SamplerKind::Cdf, SamplerKind::Stratified, SamplerKind::Mh];
    let mut sums = [0.0f64; 3];
    // How far p moves between frames, in stratum widths (1/N): the largest
    // shift of its CDF, which is how far stratum boundaries move.
    let (mut shift, mut shifts) = (0.0f64, 0usize);
    for seed in 0..seeds {
        let mut samplers: Vec<_> = kinds
            .into_iter()
            .map(|kind| {
                vpl::make_sampler(
                    kind,
                    seed,
                    (vpl::mh::DEFAULT_RATE, vpl::mh::DEFAULT_HISTORY),
                )
            })
            .collect();
        {
            let mut prev_p: Option<Vec<f64>> = None;
            for f in 0..frames {
                let world = scene.world(f as f32 / fps);
                let mut cam = world.camera(None);
                if case == "camera" {
                    cam.position += glam::Vec3::new(0.004, 0.002, 0.0) * f as f32;
                }
                let bvh = world.bvh();
                let em = Emitters::new(&world);
                let pool = photons::shoot(&world, &bvh, &em, 4 * n, seed, 0);
                let vp = importance::view_points(&world, &bvh, &cam, size, size, 256);
                let px = importance::view_points(&world, &bvh, &cam, size, size, 1024);
                let diag = (world.bounds.1 - world.bounds.0).length();
                let g_max = 100.0 / (diag * diag);
                let imp = importance::importance(&pool.candidates, &vp, g_max);
                let p = vpl::selection_pmf(&pool, &imp);
                if let Some(q) = &prev_p
                    && q.len() == p.len()
                {
                    let (mut a, mut b, mut worst) = (0.0, 0.0, 0.0f64);
                    for (x, y) in p.iter().zip(q) {
                        a += x;
                        b += y;
                        worst = worst.max((a - b).abs());
                    }
                    shift += worst * n as f64;
                    shifts += 1;
                }
                prev_p = Some(p);
                let eps = 1e-4 * diag;
                // g[c][j]: candidate c's shadowed contribution to point j.
                let g = common::contributions(&bvh, &pool.candidates, &px, g_max, eps);
                let m = pool.paths as f64;
                let truth: Vec<f64> = (0..px.len())
                    .map(|j| g.iter().map(|r| r[j]).sum::<f64>() / m)
                    .collect();
                let visible = |i: usize| {
                    importance::lights_any(
                        &world,
                        &bvh,
                        &pool.candidates[i],
                        &vp,
                        bounce::vpl::stage::VISIBILITY_TESTS,
                    )
                };
                for (k, sampler) in samplers.iter_mut().enumerate() {
                    let (chosen, _) = sampler.select(&pool, &imp, n, f as u64, &visible);
                    let mut e = 0.0;
                    for j in 0..px.len() {
                        let est: f64 = chosen.iter().map(|c| c.weight * g[c.candidate][j]).sum();
                        let d = est - truth[j];
                        e += d * d / (truth[j] * truth[j] + 1e-3);
                    }
                    sums[k] += e / px.len() as f64 / (frames as f64);
                }
            }
        }
    }
    let m = |k: usize| sums[k] / seeds as f64;
    if shifts > 0 {
        println!(
            "{case}: the CDF of p moves by {:.2} stratum widths per frame (largest shift, mean over frames)",
            shift / shifts as f64
        );
    }
    println!(
        "{case}: selection relMSE cdf {:.5}, stratified {:.5}, mh {:.5}; mh/cdf {:.3}, \
         mh/stratified {:.3} ({seeds} seeds, {frames} frames, N {n})",
        m(0),
        m(1),
        m(2),
        m(2) / m(0),
        m(2) / m(1)
    );
    Ok(())
}
