//! Developer tool: where the flicker under a moving light comes from, on the
//! CPU, with no GPU. A grid of camera-visible points stands in for pixels,
//! and each candidate's shadowed, clamped contribution to each point is
//! computed exactly (like `sampler_proxy.rs`). The full pool's sum is the
//! selection-free estimate R_t. Each step t − 1 → t of a sampler's sequence
//! is split, slot by slot, into three parts, whose sum is the step F_t − F_{t−1}:
//!
//! - **replaced:** slots whose VPL changed identity (an accepted MH move, a
//!   chain that followed the changed target, a lost state; every slot for
//!   `cdf`), F's change from those slots;
//! - **moved:** slots that kept their light path, which was re-traced in the
//!   moved scene, at last frame's weight; shown as |moved − ΔR|, the error
//!   beyond the selection-free change;
//! - **weight:** the same kept slots' change from w_{t−1} to w_t = 1/(N M p_t).
//!
//! Each is printed as mean |·| / mean R over points and steps; TE is
//! mean |ΔF − ΔR| / mean R, at most the sum of the three. MH's event shares
//! come from its `SamplerStats`.
//!
//! `cargo run --release --example light_flicker -- [SEEDS] [FRAMES] [VPLS] [CASE]`
//! (`MH_RATE` sets the MH rate)
//! with CASE `room` (`cornell_room` at 12 fps, the default), `box` (the
//! flicker test's moving light at 30 fps) or a family scene such as
//! `family:15:light` (12 fps). `MH_HISTORY` sets `--mh-history`; with more
//! than 1 a slot's past states count as its own in every part.
mod common;

use bounce::scene::emitters::Emitters;
use bounce::scene::generate::{Motion, cornell_box_moving, cornell_room};
use bounce::vpl::{self, SamplerKind, importance, photons};

/// A slot's VPL: its identity (path, bounce), weight and contribution per point.
type Slot = ((u32, u32), f64, Vec<f64>);

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: u64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (seeds, frames, n) = (num(0, 4), num(1, 13) as u32, num(2, 256) as usize);
    let case = a.get(3).map_or("room", |s| s.as_str());
    let (text, fps) = match case {
        "room" => (cornell_room(), 12.0f32),
        "box" => (
            cornell_box_moving(
                Motion {
                    light: true,
                    block: false,
                },
                false,
            ),
            30.0,
        ),
        other if other.starts_with("family:") => (String::new(), 12.0),
        other => anyhow::bail!("unknown case '{other}' (room, box or family:N:light)"),
    };
    let scene = if text.is_empty() {
        bounce::scene::open(case)?
    } else {
        common::scene(&text, case)?
    };
    let (w, h) = (128u32, 96u32);
    let kinds = [SamplerKind::Cdf, SamplerKind::Stratified, SamplerKind::Mh];
    let rate = std::env::var("MH_RATE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(vpl::mh::DEFAULT_RATE);
    let history = std::env::var("MH_HISTORY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(vpl::mh::DEFAULT_HISTORY);
    // [kind] → [replaced, moved, weight, te, relmse]; MH events [moved, followed, invalid].
    let mut sums = [[0.0f64; 5]; 3];
    let mut events = [0.0f64; 3];
    for seed in 0..seeds {
        let mut stages: Vec<_> = kinds
            .into_iter()
            .map(|k| vpl::stage::VplStage::new(k, seed, (rate, history)))
            .collect();
        // Per kind: last frame's (id, weight, contribution per point) per slot.
        let mut last: Vec<Vec<Option<Slot>>> = vec![vec![None; n]; 3];
        let mut last_truth: Option<Vec<f64>> = None;
        for f in 0..frames {
            let world = scene.world(f as f32 / fps);
            let cam = world.camera(None);
            let bvh = world.bvh();
            let em = Emitters::new(&world);
            let pool = photons::shoot(&world, &bvh, &em, 4 * n, seed, 0);
            let vp = importance::view_points(&world, &bvh, &cam, w, h, 256);
            let px = importance::view_points(&world, &bvh, &cam, w, h, 48 * 36);
            let diag = (world.bounds.1 - world.bounds.0).length();
            let g_max = 100.0 / (diag * diag);
            let imp = importance::importance(&pool.candidates, &vp, g_max);
            let eps = world.ray_offset();
            let g = common::contributions(&bvh, &pool.candidates, &px, g_max, eps);
            let m = pool.paths as f64;
            let truth: Vec<f64> = (0..px.len())
                .map(|j| g.iter().map(|r| r[j]).sum::<f64>() / m)
                .collect();
            let mean_r = truth.iter().sum::<f64>() / truth.len() as f64;
            for (k, stage) in stages.iter_mut().enumerate() {
                let sel = stage.select(&world, &bvh, pool.clone(), &imp, &vp, n, f as u64, false);
                let mut slots: Vec<Option<Slot>> = vec![None; n];
                for c in &sel.chosen {
                    let cand = &pool.candidates[c.candidate];
                    let v: Vec<f64> = g[c.candidate].iter().map(|g| g * c.weight).collect();
                    // A slot's first entry is its state; an MH chain's later
                    // ones (past frames' states) add to its contribution.
                    match &mut slots[c.slot] {
                        Some(s) => s.2.iter_mut().zip(&v).for_each(|(a, b)| *a += b),
                        None => slots[c.slot] = Some(((cand.path, cand.bounce), c.weight, v)),
                    }
                }
                let est: Vec<f64> = (0..px.len())
                    .map(|j| slots.iter().flatten().map(|s| s.2[j]).sum())
                    .collect();
                let rel: f64 = est
                    .iter()
                    .zip(&truth)
                    .map(|(e, t)| (e - t).powi(2) / (t * t + 1e-3))
                    .sum::<f64>()
                    / px.len() as f64;
                sums[k][4] += rel / frames as f64;
                if let Some(prev_truth) = &last_truth {
                    let (mut rep, mut mov, mut wt, mut te) = (0.0, 0.0, 0.0, 0.0);
                    for j in 0..px.len() {
                        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
                        for (now, before) in slots.iter().zip(&last[k]) {
                            let old = before.as_ref().map_or(0.0, |s| s.2[j]);
                            match (now, before) {
                                (Some(s), Some(o)) if s.0 == o.0 => {
                                    // Kept: re-traced at the old weight, then re-weighted.
                                    let at_old = s.2[j] * o.1 / s.1;
                                    b += at_old - old;
                                    c += s.2[j] - at_old;
                                }
                                _ => a += now.as_ref().map_or(0.0, |s| s.2[j]) - old,
                            }
                        }
                        let dr = truth[j] - prev_truth[j];
                        rep += a.abs();
                        mov += (b - dr).abs();
                        wt += c.abs();
                        te += (a + b + c - dr).abs();
                    }
                    let norm = px.len() as f64 * mean_r * (frames - 1) as f64;
                    for (i, v) in [rep, mov, wt, te].into_iter().enumerate() {
                        sums[k][i] += v / norm;
                    }
                    if k == 2 {
                        let s = sel.stats;
                        for (e, v) in events.iter_mut().zip([s.moved, s.followed, s.invalid]) {
                            *e += v / (frames - 1) as f64;
                        }
                    }
                }
                last[k] = slots;
            }
            last_truth = Some(truth);
        }
    }
    let s = seeds as f64;
    println!("{case}: {seeds} seeds, {frames} frames at {fps} fps, N {n}, 48x36 points");
    println!("| sampler | TE | replaced | moved (vs dR) | weight | relMSE |");
    println!("|---|---|---|---|---|---|");
    for (k, kind) in kinds.iter().enumerate() {
        let v = sums[k].map(|v| v / s);
        println!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            kind.name(),
            v[3],
            v[0],
            v[1],
            v[2],
            v[4]
        );
    }
    println!(
        "mh/cdf TE {:.3}, relMSE {:.3}; MH chains per frame: {:.3} moved (MH), {:.3} followed the target, {:.3} lost their state",
        sums[2][3] / sums[0][3],
        sums[2][4] / sums[0][4],
        events[0] / s,
        events[1] / s,
        events[2] / s
    );
    Ok(())
}
