//! Frame-sequence flicker tests: the MH sampler against the CDF baseline at
//! equal N on the Cornell box, for a static view, a moving camera, a moving
//! light and a moving block (one thing moving at a time).

mod common;

use bounce::frame::Frame;
use bounce::gpu::Gpu;
use bounce::metrics::{self, flicker};
use bounce::render::{Renderer, Settings};
use bounce::scene::generate::{Motion, cornell_box_moving};
use bounce::scene::{Camera, Scene, World};
use bounce::vpl::SamplerKind;
use common::*;
use glam::Vec3;
use std::sync::Mutex;

static DEVICE: Mutex<()> = Mutex::new(());

const SIZE: u32 = 32;
const FRAMES: u32 = 10;
const VPLS: usize = 128;
const FPS: f32 = 30.0;
/// Seeds averaged. One MH sequence keeps most of its VPLs, so its mean error
/// over frames is that of very few VPL sets, and the seed also picks the
/// photon pool: one seed alone swings the comparison by ±20 %, 24 by ±10 %.
const SEEDS: u64 = 24;

/// Seeds to run: `SEEDS`, or `BOUNCE_FLICKER_SEEDS` for a measurement (the
/// README's figures use 96).
fn seeds() -> u64 {
    std::env::var("BOUNCE_FLICKER_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(SEEDS)
}

/// Ratio of sums Σb/Σa over seeds and its 5–95 % bootstrap interval
/// (resampling seeds; fixed generator, so the interval is reproducible).
fn ratio_interval(pairs: &[(f64, f64)]) -> (f64, f64, f64) {
    let ratio = |ix: &mut dyn Iterator<Item = usize>| {
        let (mut a, mut b) = (0.0, 0.0);
        for i in ix {
            a += pairs[i].0;
            b += pairs[i].1;
        }
        b / a
    };
    let r = ratio(&mut (0..pairs.len()));
    let mut state = 0x853c_49e6_748f_ea9bu64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as usize % pairs.len()
    };
    let mut rs: Vec<f64> = (0..2000)
        .map(|_| ratio(&mut (0..pairs.len()).map(|_| next())))
        .collect();
    rs.sort_by(f64::total_cmp);
    (r, rs[rs.len() / 20], rs[rs.len() * 19 / 20])
}

struct Case {
    scene: Scene,
    camera_moves: bool,
    /// Interleaving K: 1 (every pixel gathers every VPL) for the sampler's
    /// own tests, the default 4 for `interleaving_keeps_mh_steady`.
    interleave: u32,
}

impl Case {
    fn new(motion: Motion, camera_moves: bool) -> Self {
        Self {
            scene: scene_from(&cornell_box_moving(motion, false)),
            camera_moves,
            interleave: 1,
        }
    }

    fn frame(&self, i: u32) -> (World, Camera) {
        let w = self.scene.world(i as f32 / FPS);
        let mut c = w.camera(None);
        if self.camera_moves {
            c.position += Vec3::new(0.004, 0.002, 0.0) * i as f32; // 13 cm/s
        }
        (w, c)
    }

    /// Path-traced frames, sampled at pixel centres like the renderer's.
    /// Each pixel's random stream is the same every frame, so the
    /// reference's own noise changes little between frames.
    fn reference(&self, frames: u32) -> Vec<Frame> {
        (0..frames)
            .map(|i| {
                let (mut w, c) = self.frame(i);
                w.cameras = vec![c];
                let bvh = bounce::trace::Bvh::for_world(&w);
                let s = bounce::reference::Settings {
                    width: SIZE,
                    height: SIZE,
                    spp: 1024,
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
            width: SIZE,
            height: SIZE,
            vpls: VPLS,
            sampler: kind,
            seed,
            interleave: self.interleave,
            ..Settings::default()
        };
        let mut r = Renderer::new(gpu, &self.scene, &w0, s).unwrap();
        (0..FRAMES)
            .map(|i| {
                let (w, c) = self.frame(i);
                let img = r.render(&w, &c).unwrap().image;
                assert!(img.is_finite());
                img
            })
            .collect()
    }
}

fn mean_relmse(frames: &[Frame], refs: &[Frame]) -> f64 {
    frames
        .iter()
        .zip(refs)
        .map(|(f, r)| metrics::relmse(f, r).unwrap())
        .sum::<f64>()
        / frames.len() as f64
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

/// Measured on lavapipe over 96 seeds (README; cases static, camera, light,
/// block), MH against plain inverse-CDF sampling (`cdf`, the baseline): TE
/// ratios 0.22, 0.38, 0.30, 0.25, relMSE ratios 1.04, 1.02, 1.03, 1.00;
/// against stratified inverse-CDF: TE 0.22, 0.40, 0.31, 0.26, relMSE 1.11,
/// 1.13, 1.08, 1.09. This test's 24 seeds: relMSE against `cdf` 0.90, 0.88,
/// 1.02, 0.92 and against `stratified` 1.03, 0.98, 1.12, 1.06 (the seed picks
/// the photon pool, so the ratio over 24 seeds still moves by ±0.1).
///
/// - TE: MH's at most half of either baseline's (the bound). A
///   sampler that loses coherence fails: with every chain proposing every
///   frame and every proposal accepted, the static TE ratio is 1.16 (and
///   relMSE 1.6×, 4 seeds); re-seeding the light paths every frame makes
///   every VPL jump.
/// - relMSE against `cdf`: at most 10 % above (the bound; the test
///   is deterministic on one device, and its seeds give 8–22 points of margin).
/// - relMSE against `stratified`: at most 30 % above. MH's chains are
///   independent draws from p once mixed, so their per-frame error tends to
///   that of independent draws, which stratification beats by 10–20 % at
///   this N; the bound catches a broken weight, which costs far more.
fn check(name: &str, r: [Pairs; 2]) {
    check_te(name, &r);
    for (k, base, rel_bound) in [(0, "cdf", 1.1), (1, "stratified", 1.3)] {
        let (rel_b, rel_mh) = Pairs::mean(&r[k].rel);
        assert!(
            rel_mh <= rel_bound * rel_b,
            "{name}: MH relMSE {rel_mh:.5} is more than {rel_bound}x {base}'s {rel_b:.5}"
        );
    }
}

/// TE: MH's at most half of either baseline's.
fn check_te(name: &str, r: &[Pairs; 2]) {
    for (k, base) in [(0, "cdf"), (1, "stratified")] {
        let (te_b, te_mh) = Pairs::mean(&r[k].te);
        assert!(te_b > 0.0, "{name}: {base} frames do not change at all");
        assert!(
            te_mh <= 0.5 * te_b,
            "{name}: MH TE {te_mh:.5} is not at most half of {base}'s {te_b:.5}"
        );
    }
}

/// With the default 4×4 interleaving, MH keeps its flicker gain: in the
/// static view and under the moving light, MH's TE stays at most half of
/// either baseline's, the bound of the K = 1 tests above. A slot keeps its
/// subset, so a chain that keeps its state keeps lighting the same pixels;
/// turning the subsets every frame (the accumulation's rotation in every
/// frame, `Renderer::upload`) makes kept VPLs jump between pixels: the
/// static TE ratio against cdf goes from 0.205 to 0.589 and this test
/// fails (mutation check). Measured (24 seeds): TE ratios 0.205 / 0.219
/// (static, against cdf / stratified), 0.287 / 0.294 (light); at K = 1 over
/// 96 seeds 0.22 / 0.22 and 0.30 / 0.31.
///
/// relMSE is printed, not bounded, at this K: measured MH's relMSE is
/// 1.08× cdf's and 1.35× stratified's in the static view, 1.09× and 1.08×
/// under the moving light. Every
/// subset of a stratified draw is itself stratified (slot i mod 16 takes
/// every 16th stratum), so at 8 VPLs per pixel stratification's lead over
/// independent draws grows; MH's chains, once mixed, are independent draws.
/// The trade (README, Flicker): MH flickers a fifth as much.
#[test]
fn interleaving_keeps_mh_steady() {
    let _g = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    for (name, light) in [("static, K = 4", false), ("light, K = 4", true)] {
        let mut case = Case::new(
            Motion {
                light,
                block: false,
            },
            false,
        );
        case.interleave = 4;
        let refs = if light {
            case.reference(FRAMES)
        } else {
            vec![case.reference(1)[0].clone(); FRAMES as usize]
        };
        check_te(name, &compare(name, &case, &refs, !light));
    }
}

#[test]
fn static_view() {
    let _g = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let case = Case::new(
        Motion {
            light: false,
            block: false,
        },
        false,
    );
    let r = case.reference(1);
    let refs = vec![r[0].clone(); FRAMES as usize];
    check("static", compare("static", &case, &refs, true));
}

#[test]
fn moving_camera() {
    let _g = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let case = Case::new(
        Motion {
            light: false,
            block: false,
        },
        true,
    );
    let refs = case.reference(FRAMES);
    check("camera", compare("camera", &case, &refs, false));
}

#[test]
fn moving_light() {
    let _g = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let case = Case::new(
        Motion {
            light: true,
            block: false,
        },
        false,
    );
    let refs = case.reference(FRAMES);
    check("light", compare("light", &case, &refs, false));
}

#[test]
fn moving_block() {
    let _g = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let case = Case::new(
        Motion {
            light: false,
            block: true,
        },
        false,
    );
    let refs = case.reference(FRAMES);
    check("block", compare("block", &case, &refs, false));
}
