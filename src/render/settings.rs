//! The renderer's settings: the one owner of every option, its default and
//! its range. The command line, the window, `bench` and library callers all
//! build a [`Settings`] and go through [`Settings::validate`]; adding an
//! option means a field here, one flag in `cli/args.rs` and one control in
//! `app/panel.rs`.

use crate::vpl::{self, SamplerKind};
use std::ops::RangeInclusive;

/// Renderer settings. Defaults are what `bounce render` uses.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    /// N, the number of VPLs per frame.
    pub vpls: usize,
    /// M, light paths shot per frame; `None`: 4 N, or up to 16 × that where
    /// the view needs it (`vpl::stage::VplStage::fit_paths`).
    pub paths: Option<usize>,
    /// Geometry-term clamp in units of 1/diagonal² of the scene bounds
    /// (100: G ≤ 1/(0.1·diagonal)²). 0 turns clamping off.
    pub clamp: f32,
    /// Hemicube face size of a VPL's shadow map, in texels.
    pub vpl_shadow_res: u32,
    /// Side of the shadow map of each of the sky's directions, in texels
    /// (the file's lights and the sun take exact shadow rays, no map).
    pub sky_shadow_res: u32,
    /// Receiver offset along its normal before a shadow lookup, in texels.
    pub normal_offset: f32,
    /// Camera rays that find the view points for importance.
    pub view_points: usize,
    pub sampler: SamplerKind,
    /// MH only: probability that a chain proposes a move each frame.
    pub mh_rate: f64,
    /// MH only: the frames whose chain states each frame gathers (this
    /// one's and the last `mh_history − 1`, balance-heuristic weights).
    pub mh_history: usize,
    pub seed: u64,
    /// Keller's accumulation: new photons, new VPLs and a sub-pixel jitter
    /// every frame, averaged. For still views.
    pub accumulate: bool,
    /// VPL shadows; off only to benchmark the unshadowed roof.
    pub shadows: bool,
    /// How VPL shadows are found: exact hemicubes, shadow rays, imperfect
    /// shadow maps, both maps (`hybrid`), or the exact methods chosen by
    /// a cost model (`auto`).
    pub visibility: Visibility,
    /// Keep each VPL's hemicube from frame to frame while it stays valid
    /// (`render/shadow.rs`); false: draw every map every frame.
    pub keep_maps: bool,
    /// Whether the gathers' shadow rays are hardware ray queries
    /// (`gpu/accel.rs`) or the software BVH.
    pub ray_queries: RayQueries,
    /// Points each VPL's imperfect shadow map splats.
    pub ism_points: u32,
    /// Trace an exact ray where a VPL's shadow map is undecided (its
    /// comparison footprint straddles an occluder's edge).
    pub exact_edges: bool,
    /// Bias compensation: put back, by short rays from each receiver, the
    /// light the geometry-term clamp removes (`render/compensate.rs`), so
    /// that the clamped image keeps its mean and accumulation converges.
    /// Nothing to do with the clamp off.
    pub compensate: bool,
    /// Interleaved sampling: the VPLs are split into K×K subsets, each pixel
    /// of a K×K tile gathers one subset (weighted N/n_s, K² for equal ones), and a geometry-aware
    /// filter over the tile reconstructs the full sum. 1: every pixel
    /// gathers every VPL.
    pub interleave: u32,
    /// Interleaving's memory layout, for benchmarks: gather from a
    /// deinterleaved copy of the G-buffer (one sub-image per subset,
    /// Segovia et al. 2006) rather than from every K-th pixel in place.
    pub deinterleave: bool,
    /// How the direct light of emissive surfaces reaches the image: exact
    /// shadow rays to points on the emitters from every pixel, or the
    /// VPLs on the emitters (bounce 0) like the rest of the light.
    pub emitters: EmitterLight,
}

/// How the direct light of emissive surfaces is found (`--emitters`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum EmitterLight {
    /// Rays while a still view accumulates, the VPLs in a coherent
    /// sequence (docs/renderer.md, Rays to the emitters).
    #[default]
    Auto,
    /// Next-event estimation: each pixel traces 4 shadow rays a frame (1
    /// while accumulating; `EMITTER_SAMPLES`, `EMITTER_SAMPLES_ACCUMULATING`)
    /// to points on the emitters (chosen by power and by their unoccluded
    /// light at the pixel; fixed per pixel in a coherent
    /// sequence, new every accumulated frame), added to the VPL sum with
    /// its clamp; the VPLs carry only the reflected light.
    Rays,
    /// The VPLs on the emitters (the light paths' first vertices), with the
    /// clamp and its compensation like every other VPL.
    Vpls,
}

impl EmitterLight {
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Rays => "rays",
            Self::Vpls => "vpls",
        }
    }
}

impl Settings {
    /// The MH chains' proposal rate and history, as `vpl::make_sampler`
    /// takes them.
    pub fn mh(&self) -> (f64, usize) {
        (self.mh_rate, self.mh_history)
    }

    /// Whether the emitters' direct light is traced by rays this frame
    /// (rather than carried by the bounce-0 VPLs).
    pub fn emitter_rays(&self) -> bool {
        match self.emitters {
            EmitterLight::Auto => self.accumulate,
            EmitterLight::Rays => true,
            EmitterLight::Vpls => false,
        }
    }
}

/// Shadow rays to the emitters per pixel and frame with `--emitters rays`
/// in a coherent sequence (each frame's estimate is what is seen).
pub const EMITTER_SAMPLES: u32 = 4;

/// The same while a still view accumulates: every frame's rays are new, and
/// one per pixel converges faster per second than four, whose cost buys
/// little against the VPLs' noise (Cornell box 128×96: relMSE after 1 and
/// 8 frames 0.0172 and 0.0036 against 0.0166 and 0.0035, at 14.9 against
/// 17.3 ms a frame; docs/renderer.md, Rays to the emitters).
pub const EMITTER_SAMPLES_ACCUMULATING: u32 = 1;

/// A setting out of its range. The message names the command-line flag.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{flag} {value}: {why}")]
pub struct SettingsError {
    pub flag: &'static str,
    pub value: String,
    pub why: String,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 256,
            height: 256,
            vpls: 256,
            paths: None,
            clamp: DEFAULT_CLAMP,
            vpl_shadow_res: 64,
            sky_shadow_res: 256,
            normal_offset: 1.0,
            view_points: 256,
            sampler: SamplerKind::Mh,
            mh_rate: vpl::mh::DEFAULT_RATE,
            mh_history: vpl::mh::DEFAULT_HISTORY,
            seed: 0,
            accumulate: false,
            shadows: true,
            visibility: Visibility::Auto,
            keep_maps: true,
            ray_queries: RayQueries::Auto,
            ism_points: DEFAULT_ISM_POINTS,
            exact_edges: true,
            compensate: true,
            interleave: DEFAULT_INTERLEAVE,
            deinterleave: false,
            emitters: EmitterLight::Auto,
        }
    }
}

/// Points each VPL's imperfect shadow map splats, by default (the
/// paper's 8 k).
pub const DEFAULT_ISM_POINTS: u32 = 8192;

/// The default interleaving factor K: measured (docs/renderer.md, Interleaved
/// sampling), 4 reaches relMSE 0.02 4.7× sooner than K = 1 at 640×360 and
/// costs no error at equal N; 8 is faster still at 640×360 but blurs more
/// and doubles the error at equal N at 128×96.
pub const DEFAULT_INTERLEAVE: u32 = 4;

/// The interleaving a frame of `vpls` VPLs uses: `k`, or the largest
/// allowed K below it with at least one VPL per subset (K² ≤ VPLs), so that
/// no subset is empty.
pub fn effective_interleave(k: u32, vpls: usize) -> u32 {
    Settings::INTERLEAVE
        .into_iter()
        .filter(|&c| c <= k && (c * c) as usize <= vpls.max(1))
        .max()
        .unwrap_or(1)
}

/// Where VPL shadows come from (`--shadows`). `auto`, `exact` and `rays`
/// are exact (each pixel–VPL pair is decided by the scene's triangles);
/// `ism` and `hybrid` are approximate and can leak light without bound
/// near occluders, so they are used only on request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Visibility {
    /// Exact, by a cost model: kept hemicubes, the new ones drawn within a
    /// per-frame budget and shadow rays for the VPLs still waiting for
    /// theirs; or rays alone where maps never pay.
    #[default]
    Auto,
    /// A hemicube per VPL, rasterised from every triangle (cost VPLs ×
    /// triangles, once per map while it is kept), with exact rays where a
    /// map is undecided. Every map is drawn in the frame it is needed.
    Exact,
    /// A shadow ray through the scene's BVH for every pixel–VPL pair (cost
    /// pixels × VPLs / K² × log triangles, every frame).
    Rays,
    /// Approximate: an imperfect shadow map per VPL, splatted from a point
    /// set (cost VPLs × points, whatever the triangle count). Leaks near
    /// occluders thinner than the points' spacing.
    Ism,
    /// Approximate: exact hemicubes for the 12.5 % of VPLs
    /// with the most importance to the view, imperfect maps for the rest,
    /// and exact rays where a map cannot decide (lit and shadowed texels
    /// side by side); leaks where a map is wrong but decided.
    Hybrid,
}

/// How shadow rays are traced (`--ray-queries`). Ray queries need the
/// adapter's `EXPERIMENTAL_RAY_QUERY` and a scene without alpha-tested
/// materials; elsewhere every mode is the software BVH.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum RayQueries {
    /// Ray queries on a GPU; the software BVH on a CPU adapter (lavapipe's
    /// ray queries measured about 3.5× slower than the BVH there, docs/visibility.md).
    #[default]
    Auto,
    /// Ray queries wherever the adapter has them.
    On,
    /// The software BVH everywhere.
    Off,
}

impl RayQueries {
    /// Whether to use them on an adapter that has them (`cpu`: a software
    /// one).
    pub fn wanted(self, cpu: bool) -> bool {
        match self {
            Self::Auto => !cpu,
            Self::On => true,
            Self::Off => false,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::On => "on",
            Self::Off => "off",
        }
    }
}

/// The share of VPLs `hybrid` gives exact hemicubes (docs/visibility.md).
pub const HYBRID_EXACT_SHARE: f64 = 0.125;

impl Visibility {
    /// What `auto` means at `scale` (`cost::choose`); the others as they
    /// are.
    pub fn resolve(self, scale: &super::cost::Scale) -> Self {
        match self {
            Self::Auto => match super::cost::choose(scale) {
                super::cost::Method::Maps => Self::Exact,
                super::cost::Method::Rays => Self::Rays,
            },
            v => v,
        }
    }

    /// Exact whatever the scene (the default may be only one of these).
    pub fn is_exact(self) -> bool {
        matches!(self, Self::Auto | Self::Exact | Self::Rays)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Exact => "exact",
            Self::Rays => "rays",
            Self::Ism => "ism",
            Self::Hybrid => "hybrid",
        }
    }
}

/// The default geometry-term clamp (also what importance uses when the
/// clamp is off, so that selection never chases singular VPLs).
pub const DEFAULT_CLAMP: f32 = 100.0;

impl Settings {
    /// VPLs per frame.
    pub const VPLS: RangeInclusive<usize> = 1..=16384;
    /// Light paths per frame (each path's candidates take about 40 bytes per
    /// bounce; 2²⁴ paths are a few GB at most).
    pub const PATHS: RangeInclusive<usize> = 1..=1 << 24;
    /// Shadow-map face sizes, texels.
    pub const SHADOW_RES: RangeInclusive<u32> = 4..=4096;
    /// Points per imperfect shadow map.
    pub const ISM_POINTS: RangeInclusive<u32> = 64..=1 << 20;
    /// Camera rays for importance.
    pub const VIEW_POINTS: RangeInclusive<usize> = 1..=1 << 16;
    /// Shadow-lookup normal offset, texels.
    pub const NORMAL_OFFSET: RangeInclusive<f32> = 0.0..=64.0;
    /// Interleaving factors K (tiles of K×K pixels, K² VPL subsets).
    pub const INTERLEAVE: [u32; 5] = [1, 2, 3, 4, 8];
    /// Geometry-term clamp (0 = off).
    pub const CLAMP: RangeInclusive<f32> = 0.0..=1e12;

    pub fn paths(&self) -> usize {
        self.paths.unwrap_or(4 * self.vpls).max(1)
    }

    /// Checks every value against its range, once for every caller.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let err = |flag: &'static str, value: String, why: String| {
            Err(SettingsError { flag, value, why })
        };
        if let Err(e) = crate::frame::check_size(self.width, self.height) {
            return err(
                "--size",
                format!("{}x{}", self.width, self.height),
                e.to_string(),
            );
        }
        within("--vpls", self.vpls, &Self::VPLS)?;
        if let Some(m) = self.paths {
            within("--paths", m, &Self::PATHS)?;
        } else if !Self::PATHS.contains(&self.paths()) {
            return err(
                "--vpls",
                self.vpls.to_string(),
                format!(
                    "the default 4 × VPLs light paths exceed {}; give --paths",
                    Self::PATHS.end()
                ),
            );
        }
        within("--shadow-res", self.vpl_shadow_res, &Self::SHADOW_RES)?;
        within("--sky-shadow-res", self.sky_shadow_res, &Self::SHADOW_RES)?;
        within("--view-points", self.view_points, &Self::VIEW_POINTS)?;
        within("--ism-points", self.ism_points, &Self::ISM_POINTS)?;
        within("--normal-offset", self.normal_offset, &Self::NORMAL_OFFSET)?;
        if !Self::CLAMP.contains(&self.clamp) {
            return err(
                "--clamp",
                self.clamp.to_string(),
                "must be 0 (off) or a positive number".into(),
            );
        }
        within("--mh-rate", self.mh_rate, &(0.0..=1.0))?;
        within("--mh-history", self.mh_history, &(1..=vpl::mh::MAX_HISTORY))?;
        if !Self::INTERLEAVE.contains(&self.interleave) {
            return err(
                "--interleave",
                self.interleave.to_string(),
                "must be 1, 2, 3, 4 or 8".into(),
            );
        }
        Ok(())
    }
}

/// What a change of settings needs ([`Settings::changes`]); the renderer
/// does exactly this and nothing more (`Renderer::apply`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Changes {
    /// New frame buffers (the image size).
    pub resize: bool,
    /// A new sampler (kind, seed or MH rate).
    pub sampler: bool,
    /// New gather passes: the indirect pass, the edges pass and the
    /// compensation, which bind the same VPL chunks and are built from the
    /// same switches (`shadows`, `exact_edges`, `deinterleave`,
    /// `ray_queries`).
    pub gather: bool,
    /// Temporal history (the sampler's chains, the accumulation) starts
    /// again.
    pub reset: bool,
}

impl Settings {
    /// What going from `old` to these settings needs. Each field is listed
    /// once: what it rebuilds, and whether history must go. The clamp, the
    /// shadow resolutions, the normal offset and the view points need no
    /// new resources and keep the history.
    pub fn changes(&self, old: &Settings) -> Changes {
        let Settings {
            width,
            height,
            vpls,
            paths: _,
            clamp,
            vpl_shadow_res,
            sky_shadow_res,
            normal_offset,
            view_points,
            sampler,
            mh_rate,
            mh_history,
            seed,
            accumulate,
            shadows,
            visibility,
            keep_maps,
            ray_queries,
            ism_points,
            exact_edges,
            compensate,
            interleave,
            deinterleave,
            emitters,
        } = self;
        // Fields that keep the history (listed so that a new field must be
        // placed here or below). Kept maps give the same image as drawn
        // ones.
        let _ = (
            keep_maps,
            clamp,
            vpl_shadow_res,
            sky_shadow_res,
            normal_offset,
            view_points,
        );
        let resize = (*width, *height) != (old.width, old.height);
        let sampler = (*sampler, *seed, *mh_rate, *mh_history)
            != (old.sampler, old.seed, old.mh_rate, old.mh_history);
        let gather = (*shadows, *exact_edges, *deinterleave, *ray_queries)
            != (
                old.shadows,
                old.exact_edges,
                old.deinterleave,
                old.ray_queries,
            );
        // `paths` counts through `paths()`: None and Some(4 N) are the same.
        let history = (*vpls, *accumulate, self.paths()) != (old.vpls, old.accumulate, old.paths())
            || (*visibility, *ism_points) != (old.visibility, old.ism_points)
            || (*compensate, *interleave) != (old.compensate, old.interleave)
            || *emitters != old.emitters;
        Changes {
            resize,
            sampler,
            gather,
            reset: resize || sampler || gather || history,
        }
    }
}

/// `value` within `range` (NaN never is).
fn within<T: PartialOrd + std::fmt::Display>(
    flag: &'static str,
    value: T,
    range: &RangeInclusive<T>,
) -> Result<(), SettingsError> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(SettingsError {
            flag,
            value: value.to_string(),
            why: format!("must be between {} and {}", range.start(), range.end()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--emitters rays`' help gives the counts in words (clap prints doc
    /// comments as they are): it must say what the constants are.
    #[test]
    fn the_emitters_help_gives_the_ray_counts() {
        assert_eq!((EMITTER_SAMPLES, EMITTER_SAMPLES_ACCUMULATING), (4, 1));
    }

    #[test]
    fn interleaving_never_leaves_a_subset_empty() {
        assert_eq!(effective_interleave(4, 256), 4);
        assert_eq!(effective_interleave(8, 63), 4);
        assert_eq!(effective_interleave(8, 64), 8);
        assert_eq!(effective_interleave(3, 8), 2);
        assert_eq!(effective_interleave(4, 0), 1);
        assert_eq!(effective_interleave(1, 10_000), 1);
    }

    #[test]
    fn changes_say_what_each_setting_needs() {
        let old = Settings::default();
        let c = |edit: fn(&mut Settings)| {
            let mut s = old.clone();
            edit(&mut s);
            s.changes(&old)
        };
        assert_eq!(c(|_| ()), Changes::default());
        // Kept history: the clamp, the shadow resolutions, the explicit
        // default path count.
        assert_eq!(c(|s| s.clamp = 10.0), Changes::default());
        assert_eq!(c(|s| s.vpl_shadow_res = 128), Changes::default());
        assert_eq!(c(|s| s.paths = Some(4 * s.vpls)), Changes::default());
        let size = c(|s| s.width = 64);
        assert!(size.resize && size.reset && !size.gather);
        let seed = c(|s| s.seed = 3);
        assert!(seed.sampler && seed.reset && !seed.resize);
        let history = c(|s| s.mh_history = 1);
        assert!(history.sampler && history.reset && !history.resize);
        let edges = c(|s| s.exact_edges = false);
        assert!(edges.gather && edges.reset);
        let rq = c(|s| s.ray_queries = RayQueries::Off);
        assert!(rq.gather && rq.reset);
        // Kept maps give the image drawn maps give: no history lost.
        assert_eq!(c(|s| s.keep_maps = false), Changes::default());
        for edit in [
            (|s: &mut Settings| s.vpls = 64) as fn(&mut Settings),
            |s| s.interleave = 1,
            |s| s.compensate = false,
            |s| s.visibility = Visibility::Ism,
            |s| s.accumulate = true,
            |s| s.emitters = EmitterLight::Vpls,
        ] {
            let ch = c(edit);
            assert!(ch.reset && !ch.gather && !ch.resize && !ch.sampler);
        }
    }

    #[test]
    fn the_emitters_take_rays_while_accumulating_at_the_default() {
        let s = Settings::default();
        assert!(!s.emitter_rays());
        assert!(
            Settings {
                accumulate: true,
                ..s.clone()
            }
            .emitter_rays()
        );
        let vpls = Settings {
            emitters: EmitterLight::Vpls,
            accumulate: true,
            ..s.clone()
        };
        assert!(!vpls.emitter_rays());
        assert!(
            Settings {
                emitters: EmitterLight::Rays,
                ..s
            }
            .emitter_rays()
        );
    }

    #[test]
    fn defaults_are_valid_and_every_range_is_checked() {
        assert_eq!(Settings::default().validate(), Ok(()));
        let bad: [fn(&mut Settings); 16] = [
            |s| s.vpls = 0,
            |s| s.vpls = 1 << 20,
            |s| s.paths = Some(0),
            |s| s.paths = Some(1_000_000_000),
            |s| s.vpl_shadow_res = 2,
            |s| s.sky_shadow_res = 1 << 20,
            |s| s.view_points = 0,
            |s| s.normal_offset = f32::NAN,
            |s| s.clamp = f32::INFINITY,
            |s| s.clamp = -1.0,
            |s| s.mh_rate = f64::NAN,
            |s| s.mh_history = 0,
            |s| s.mh_history = 17,
            |s| s.width = 0,
            |s| s.interleave = 5,
            |s| s.interleave = 0,
        ];
        for edit in bad {
            let mut s = Settings::default();
            edit(&mut s);
            assert!(s.validate().is_err(), "{s:?} passed");
        }
    }
}
