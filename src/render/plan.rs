//! The frame plan: every per-frame decision, made once from the settings
//! and the frame number, before anything is uploaded. The upload phase and
//! the passes only carry it out, so that what a frame does can be read (and
//! tested) in one place, on the CPU.

use super::settings::{
    EMITTER_SAMPLES, EMITTER_SAMPLES_ACCUMULATING, Settings, effective_interleave,
};
use crate::sampling::{self, uniform2};
use glam::Vec2;

/// Reflected bounces the compensation traces in a real-time frame. Two
/// left out −0.6 % of the image on `tiny_lamp`, −0.07 % on `corridor` and
/// −0.02 % on `cornell_box`, but 4.4 % on `cove_room`, where the light
/// reaches the view through a cavity whose every wall lies in the clamp's
/// reach of the others (one frame, mean of 12 seeds: 0.878 → 0.922 of the
/// accumulated truth with four; eight: 0.927), and 5 % on `sunlit_room`,
/// whose clamp reaches across the room (0.955 → 1.009). Four cost about a quarter
/// more compensation, a few per cent of a frame (docs/renderer.md, Bias
/// compensation).
pub const COMPENSATION_STEPS: u32 = 4;
/// When accumulating: each step added a quarter to a third of the one
/// before on `tiny_lamp` (+8.4, +1.9, +0.45 %), so about 0.1 % is left.
pub const COMPENSATION_STEPS_ACCUMULATING: u32 = 4;

/// What the bias compensation does this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compensation {
    /// The random key of its per-pixel streams.
    pub seed: u32,
    /// Reflected bounces traced.
    pub steps: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// Frames since the last reset.
    pub frame: u64,
    /// The first light path shot: new paths every accumulated frame, the
    /// same paths every frame of a coherent sequence.
    pub first_path: u64,
    /// K of the K×K interleaving: the setting, or less where the frame has
    /// fewer than K² VPLs (the one value every pass uses).
    pub interleave: u32,
    /// How far the interleaving subsets turn: accumulating, every frame (so
    /// that each pixel gathers every subset in turn and its own mean is
    /// unbiased); otherwise not at all, so that a slot keeps its subset and
    /// a kept MH chain its pixels.
    pub rotation: u32,
    /// Sub-pixel camera jitter (accumulating only).
    pub jitter: Vec2,
    /// Weight of this frame in the running mean (1 without accumulation:
    /// each frame stands alone).
    pub blend: f32,
    /// The filter's weight of the neighbours relative to the pixel:
    /// accumulating, frame f weighs them K²/(K² + f) (`filter.rs`).
    pub neighbours: f32,
    /// The frame the sky's directions are drawn for (accumulating: afresh
    /// every frame), or none (the fixed strata of a coherent sequence).
    pub sky_frame: Option<u64>,
    /// The bias compensation, if it runs (asked for, with a clamp).
    pub compensation: Option<Compensation>,
    /// Rasterise the G-buffer: false only where the renderer knows that
    /// it holds this frame's already (`Renderer::render`: the same camera
    /// bytes, jitter included, and no geometry moved since it was drawn).
    pub gbuffer: bool,
    /// Box-filter the emission the camera sees from a 2×2 raster
    /// (`gbuffer.rs`): accumulating only, and only where the scene has an
    /// emitter (`Renderer::render` clears it otherwise).
    pub fine_emission: bool,
    /// `--emitters rays`: the random key of the emitter-rays pass's points on
    /// the emitters (the same every frame of a coherent sequence, so that
    /// each pixel keeps its points; new every accumulated frame), and the
    /// rays per pixel.
    pub emitter_rays: Option<(u32, u32)>,
}

impl FramePlan {
    /// The first light path of frame `frame`.
    pub fn first_path(s: &Settings, frame: u64) -> u64 {
        if s.accumulate {
            frame * s.paths() as u64
        } else {
            0
        }
    }

    /// The plan of frame `frame` (since the last reset) under `s`, for a
    /// selection of `vpls` VPLs.
    pub fn new(s: &Settings, frame: u64, vpls: usize) -> Self {
        let acc = s.accumulate;
        let k = effective_interleave(s.interleave, vpls);
        let k2 = k * k;
        let compensation = (s.compensate && s.clamp > 0.0).then(|| {
            // Still views keep their pattern; accumulating, every frame
            // draws afresh.
            let key = if acc { frame } else { 0 };
            let seed = sampling::mix64(s.seed ^ sampling::salt::COMPENSATE ^ sampling::mix64(key));
            Compensation {
                seed: seed as u32,
                steps: if acc {
                    COMPENSATION_STEPS_ACCUMULATING
                } else {
                    COMPENSATION_STEPS
                },
            }
        });
        Self {
            frame,
            first_path: Self::first_path(s, frame),
            interleave: k,
            rotation: if acc { (frame % k2 as u64) as u32 } else { 0 },
            // Stratified over frames rather than independent: at 128×96
            // most of the first frames' error is edge pixels' coverage,
            // which strata average out faster (docs/renderer.md). Within
            // one turn of the K² subsets the offsets are R2's first K²
            // points; each turn adds a Halton (2, 3) step, so that every
            // subset, which a pixel gathers once a turn, is itself sampled
            // at well-spread offsets (R2 alone brings frame f + K² back
            // within 0.14 px of frame f, and the 32 frames of a contact
            // shadow sampled each subset at one spot: relMSE 0.0198
            // against 0.0125 for independent offsets).
            //
            // The first frame samples the pixel centres, as a real-time
            // frame does: accumulation starts from the image the view
            // already showed, without a sub-pixel jump, and a centre
            // sample's coverage error at an edge is half a random
            // offset's in expectation (midpoint against Monte Carlo).
            // On the Cornell box at 128×96 one frame's relMSE against
            // the box-filtered truth goes 0.051 → 0.026 (mean of seeds
            // 0–23; median 0.035 → 0.025), most of it at the light's
            // edge, and two frames' 0.022 → 0.019 (median 0.015 → 0.016).
            // Later frames keep the shifted sequence from its second
            // point, so accumulation stays consistent.
            jitter: if acc && frame > 0 {
                let shift = uniform2(&mut sampling::stream(s.seed ^ sampling::salt::JITTER, 0));
                let (turn, within) = (frame / k2 as u64, frame % k2 as u64);
                sampling::r2(within, shift + sampling::halton23(turn)) - 0.5
            } else {
                Vec2::ZERO
            },
            blend: if acc { 1.0 / (frame + 1) as f32 } else { 1.0 },
            neighbours: if acc {
                let k2 = k2 as f32;
                k2 / (k2 + frame as f32)
            } else {
                1.0
            },
            sky_frame: acc.then_some(frame),
            compensation,
            gbuffer: true,
            fine_emission: acc,
            emitter_rays: s.emitter_rays().then(|| {
                let key = if acc { frame } else { 0 };
                let seed =
                    sampling::mix64(s.seed ^ sampling::salt::EMITTERS ^ sampling::mix64(key));
                let rays = if acc {
                    EMITTER_SAMPLES_ACCUMULATING
                } else {
                    EMITTER_SAMPLES
                };
                (seed as u32, rays)
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn accumulating() -> Settings {
        Settings {
            accumulate: true,
            ..Default::default()
        }
    }

    #[test]
    fn a_coherent_sequence_plans_every_frame_alike() {
        let s = Settings::default();
        let first = FramePlan::new(&s, 0, s.vpls);
        for f in [1, 2, 17, 1000] {
            let p = FramePlan::new(&s, f, s.vpls);
            assert_eq!(
                FramePlan { frame: 0, ..p },
                first,
                "frame {f} differs from frame 0 in more than its number"
            );
        }
        assert_eq!(first.first_path, 0);
        assert_eq!(first.jitter, Vec2::ZERO);
        assert_eq!((first.blend, first.neighbours), (1.0, 1.0));
        assert_eq!(first.sky_frame, None);
        assert!(!first.fine_emission);
        assert_eq!(first.rotation, 0);
        assert_eq!(
            first.compensation.map(|c| c.steps),
            Some(COMPENSATION_STEPS)
        );
    }

    #[test]
    fn accumulation_draws_anew_and_turns_every_subset() {
        let s = accumulating();
        let plans: Vec<FramePlan> = (0..64).map(|f| FramePlan::new(&s, f, s.vpls)).collect();
        let k2 = (s.interleave * s.interleave) as usize;
        // Paths do not repeat, and consecutive frames' paths abut.
        for w in plans.windows(2) {
            assert_eq!(w[1].first_path - w[0].first_path, s.paths() as u64);
        }
        // Every pixel sees every subset once per K² frames.
        let mut seen: Vec<u32> = plans[..k2].iter().map(|p| p.rotation).collect();
        seen.sort();
        assert_eq!(seen, (0..k2 as u32).collect::<Vec<_>>());
        // The running mean weighs frame f by 1/(f + 1).
        for p in &plans {
            assert_eq!(p.blend, 1.0 / (p.frame + 1) as f32);
            assert_eq!(p.sky_frame, Some(p.frame));
            assert!(p.fine_emission);
        }
        // The filter's neighbours fade: half after one turn, towards 0.
        assert_eq!(plans[0].neighbours, 1.0);
        assert_eq!(plans[k2].neighbours, 0.5);
        assert!(plans.windows(2).all(|w| w[1].neighbours < w[0].neighbours));
        // Jitter stays within the pixel and differs from frame to frame,
        // and so do the compensation's streams.
        for p in &plans {
            assert!(p.jitter.abs().max_element() <= 0.5);
            assert_eq!(
                p.compensation.map(|c| c.steps),
                Some(COMPENSATION_STEPS_ACCUMULATING)
            );
        }
        assert_ne!(plans[1].jitter, plans[2].jitter);
        // The first frame is the real-time frame's: pixel centres.
        // Mutation: the shifted sequence's first point there fails it.
        assert_eq!(plans[0].jitter, Vec2::ZERO);
        // Each subset (one frame a turn) is sampled at well-spread
        // offsets too: the first 4 turns' offsets of one subset lie at
        // least 0.2 px apart (0.27 with the Halton step; R2 alone brings
        // them within 0.14 px). Mutation: the turn's step removed fails it.
        for r in 0..k2 {
            let own: Vec<Vec2> = (0..4).map(|t| plans[t * k2 + r].jitter).collect();
            let spread = sampling::tests::min_distance(&own);
            assert!(spread > 0.2, "subset {r}: offsets {spread} apart");
        }
        // The jitter is stratified across frames (R2), not independent:
        // the first turn's 15 offsets after the first frame's centre lie
        // at least 0.15 pixels apart, where 15 independent ones would be
        // 0.046 apart in the median and closer than 0.131 in 999 of 1000
        // draws. Mutation: the old independent draw per frame fails it.
        let offsets: Vec<Vec2> = plans[1..k2].iter().map(|p| p.jitter).collect();
        let spread = sampling::tests::min_distance(&offsets);
        assert!(spread > 0.15, "jitter offsets {spread} apart");
        assert_ne!(plans[1].compensation, plans[2].compensation);
    }

    #[test]
    fn the_plan_owns_the_effective_interleave_and_the_compensation() {
        let s = Settings {
            interleave: 8,
            ..Default::default()
        };
        // 63 VPLs cannot fill 64 subsets: K drops to 4 for every pass.
        assert_eq!(FramePlan::new(&s, 0, 63).interleave, 4);
        assert_eq!(FramePlan::new(&s, 0, 64).interleave, 8);
        let off = Settings {
            clamp: 0.0,
            ..Default::default()
        };
        assert_eq!(FramePlan::new(&off, 0, 256).compensation, None);
    }
}
