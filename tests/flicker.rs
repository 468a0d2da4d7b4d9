//! Frame-sequence flicker tests: the MH sampler against the CDF baselines at
//! equal N, with the renderer's defaults (interleaving, bias compensation),
//! on the Cornell box for a static view, a moving camera, a moving light and
//! a moving block (one thing moving at a time), and on `cornell_room`, a
//! room 4.4 m across whose light moves 1 % of its width a frame at 12 fps.

mod common;

use bounce::frame::Frame;
use bounce::gpu::Gpu;
use bounce::metrics::flicker;
use bounce::render::{Renderer, Settings};
use bounce::scene::generate::{Motion, cornell_box_moving, cornell_room};
use bounce::scene::{Camera, Scene, World};
use bounce::vpl::SamplerKind;
use common::*;
use glam::Vec3;

/// Seeds averaged. One MH sequence keeps most of its VPLs, so its mean error
/// over frames is that of very few VPL sets, and the seed also picks the
/// photon pool: one seed alone swings the comparison by ±20 %, 24 by ±10 %.
const SEEDS: u64 = 24;

/// Seeds to run: `SEEDS`, or `BOUNCE_FLICKER_SEEDS` for a measurement (the
/// figures in docs/sampling-and-flicker.md use 96).
fn seeds() -> u64 {
    std::env::var("BOUNCE_FLICKER_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(SEEDS)
}

struct Case {
    scene: Scene,
    camera_moves: bool,
    size: (u32, u32),
    frames: u32,
    vpls: usize,
    fps: f32,
    /// Interleaving K: 1 for the 32² box cases (at K = 4 a 32² image gives
    /// each of the 16 subsets 8 VPLs and 64 pixels), the default for the room.
    interleave: u32,
}

impl Case {
    /// The Cornell box: 32², 128 VPLs, 10 frames at 30 fps.
    fn new(motion: Motion, camera_moves: bool) -> Self {
        Self {
            scene: scene_from(&cornell_box_moving(motion, false)),
            camera_moves,
            size: (32, 32),
            frames: 10,
            vpls: 128,
            fps: 30.0,
            interleave: 1,
        }
    }

    /// The hard moving-light case: `cornell_room` at 128×96, 256 VPLs, 13
    /// frames at 12 fps (the light moves 4.4 cm a frame).
    fn room() -> Self {
        Self {
            scene: scene_from(&cornell_room()),
            camera_moves: false,
            size: (128, 96),
            frames: 13,
            vpls: 256,
            fps: 12.0,
            interleave: Settings::default().interleave,
        }
    }

    fn frame(&self, i: u32) -> (World, Camera) {
        let w = self.scene.world(i as f32 / self.fps);
        let mut c = w.camera(None);
        if self.camera_moves {
            c.position += Vec3::new(0.004, 0.002, 0.0) * i as f32; // 13 cm/s
        }
        (w, c)
    }

    /// Path-traced frames, sampled at pixel centres like the renderer's.
    /// Each pixel's random stream is the same every frame, so the
    /// reference's own noise changes little between frames.
    fn reference(&self, frames: u32, spp: u32) -> Vec<Frame> {
        (0..frames)
            .map(|i| {
                let (mut w, c) = self.frame(i);
                w.cameras = vec![c];
                let bvh = w.bvh();
                let s = bounce::reference::Settings {
                    width: self.size.0,
                    height: self.size.1,
                    spp,
                    seed: 1,
                    box_filter: false,
                    ..Default::default()
                };
                bounce::reference::render(&w, &bvh, &s, &|| {}).unwrap()
            })
            .collect()
    }

    fn render(&self, kind: SamplerKind, seed: u64) -> Vec<Frame> {
        let gpu = Gpu::new().expect("a GPU adapter (apt-get install mesa-vulkan-drivers)");
        let (w0, _) = self.frame(0);
        let s = Settings {
            width: self.size.0,
            height: self.size.1,
            vpls: self.vpls,
            sampler: kind,
            seed,
            interleave: self.interleave,
            ..Settings::default()
        };
        let mut r = Renderer::new(gpu, &self.scene, &w0, s).unwrap();
        (0..self.frames)
            .map(|i| {
                let (w, c) = self.frame(i);
                let img = r.render(&w, &c).unwrap().image;
                assert!(img.is_finite());
                img
            })
            .collect()
    }
}

/// Per-seed TE and mean relMSE of MH and a baseline, as (baseline, MH) pairs.
struct Pairs {
    te: Vec<(f64, f64)>,
    rel: Vec<(f64, f64)>,
}

impl Pairs {
    fn mean(v: &[(f64, f64)]) -> (f64, f64) {
        let n = v.len() as f64;
        (
            v.iter().map(|p| p.0).sum::<f64>() / n,
            v.iter().map(|p| p.1).sum::<f64>() / n,
        )
    }
}

/// TE and mean per-frame relMSE of MH against the plain CDF baseline and the
/// stratified one, on the same seeds (the seed also picks the photon paths,
/// so all samplers see the same candidate pools).
fn compare(name: &str, case: &Case, refs: &[Frame], static_view: bool) -> [Pairs; 2] {
    let te_of = |f: &[Frame]| {
        flicker::temporal_error(f, if static_view { None } else { Some(refs) }).unwrap()
    };
    let seeds = seeds();
    let mut out = [SamplerKind::Cdf, SamplerKind::Stratified].map(|_| Pairs {
        te: Vec::new(),
        rel: Vec::new(),
    });
    for seed in 0..seeds {
        let mh = case.render(SamplerKind::Mh, seed);
        let (te_mh, rel_mh) = (te_of(&mh), mean_relmse(&mh, refs));
        for (k, kind) in [SamplerKind::Cdf, SamplerKind::Stratified]
            .into_iter()
            .enumerate()
        {
            let f = case.render(kind, seed);
            out[k].te.push((te_of(&f), te_mh));
            out[k].rel.push((mean_relmse(&f, refs), rel_mh));
        }
    }
    for (k, base) in ["cdf", "stratified"].iter().enumerate() {
        let (te_b, te_mh) = Pairs::mean(&out[k].te);
        let (rel_b, rel_mh) = Pairs::mean(&out[k].rel);
        let (tr, tlo, thi) = ratio_interval(&out[k].te);
        let (rr, rlo, rhi) = ratio_interval(&out[k].rel);
        eprintln!(
            "{name} ({seeds} seeds), MH vs {base}: TE {te_b:.5} vs mh {te_mh:.5}, ratio {tr:.3} \
             [{tlo:.3}, {thi:.3}]; relMSE {rel_b:.5} vs mh {rel_mh:.5}, ratio {rr:.3} \
             [{rlo:.3}, {rhi:.3}] (5-95 % bootstrap over seeds)"
        );
    }
    out
}

/// The bounds (docs/sampling-and-flicker.md, Flicker, for the figures over 96 seeds):
///
/// - TE: MH's at most `te` times either baseline's: 0.3 in every moving
///   case, 0.5 in the still view (where `cdf`'s own TE is pure noise and
///   MH's is the few chains that move). A sampler that loses coherence
///   fails (mutation checks, each run): with every chain proposing every
///   frame and every proposal accepted the static TE ratio is 1.14 (8
///   seeds); turning the interleaved subsets every frame (what accumulation
///   does, `Renderer::upload`) makes kept VPLs jump between pixels and the
///   room's ratio is 0.405. Leaving for fresh draws from p_t instead of the
///   residual is a bias, not a loss of coherence: these tests pass with it
///   (TE ratios 0.17 and 0.22, 8 seeds) and `tests/vpl.rs`
///   (`mh_chains_follow_a_moving_target_exactly`) fails.
/// - relMSE: MH's at most `rel[0]`× `cdf`'s and `rel[1]`× `stratified`'s.
///   On the room (the renderer's defaults) these are the 1.05 and
///   1.10. On the 32² box at 128 VPLs one MH sequence keeps most of one
///   VPL set, so 24 seeds are few sets and the ratio's 5–95 % interval is
///   about ±15 %: there the bounds stay 1.1 and 1.3 (measured ratios and
///   96-seed figures in docs/sampling-and-flicker.md, Flicker).
fn check(name: &str, r: [Pairs; 2], te: f64, rel: [f64; 2]) {
    for (k, base, rel_bound) in [(0, "cdf", rel[0]), (1, "stratified", rel[1])] {
        let (te_b, te_mh) = Pairs::mean(&r[k].te);
        assert!(te_b > 0.0, "{name}: {base} frames do not change at all");
        assert!(
            te_mh <= te * te_b,
            "{name}: MH TE {te_mh:.5} is more than {te}x {base}'s {te_b:.5}"
        );
        let (rel_b, rel_mh) = Pairs::mean(&r[k].rel);
        assert!(
            rel_mh <= rel_bound * rel_b,
            "{name}: MH relMSE {rel_mh:.5} is more than {rel_bound}x {base}'s {rel_b:.5}"
        );
    }
}

/// TE ratio bound of the moving cases.
const MOVING_TE: f64 = 0.3;

/// relMSE ratio bounds (against cdf, stratified) of the box and the room.
const BOX_REL: [f64; 2] = [1.1, 1.3];
const ROOM_REL: [f64; 2] = [1.05, 1.10];

fn run(name: &str, case: &Case, moving: bool, spp: u32, rel: [f64; 2]) {
    let _g = device();
    let refs = if moving {
        case.reference(case.frames, spp)
    } else {
        vec![case.reference(1, spp)[0].clone(); case.frames as usize]
    };
    let r = compare(name, case, &refs, !moving);
    check(name, r, if moving { MOVING_TE } else { 0.5 }, rel);
}

const STILL: Motion = Motion {
    light: false,
    block: false,
};
const LIGHT: Motion = Motion {
    light: true,
    block: false,
};
const BLOCK: Motion = Motion {
    light: false,
    block: true,
};

#[test]
fn static_view() {
    run("static", &Case::new(STILL, false), false, 1024, BOX_REL);
}

#[test]
fn moving_camera() {
    run("camera", &Case::new(STILL, true), true, 1024, BOX_REL);
}

#[test]
fn moving_light() {
    run("light", &Case::new(LIGHT, false), true, 1024, BOX_REL);
}

#[test]
fn moving_block() {
    run("block", &Case::new(BLOCK, false), true, 1024, BOX_REL);
}

/// The hard case: a room 4.4 m across, 256 VPLs at 128×96, its light moving
/// 4.4 cm a frame at 12 fps, at the renderer's defaults. The reference is
/// 256 spp, the same for all three samplers (not checked against a denser
/// one: 13 frames at 1024 spp would add a minute to the test).
#[test]
fn moving_light_room() {
    run("room", &Case::room(), true, 256, ROOM_REL);
}
