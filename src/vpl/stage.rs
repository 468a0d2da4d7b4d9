//! The CPU half of a frame, in the order it runs: photons → candidates
//! (`photons`), view importance (`importance`), selection of N VPLs by the
//! sampler, and the "kept" share. The renderer times each step; the GPU
//! half (`render::prepare`) takes the [`Selection`] from here.

use super::{Chosen, Pool, SamplerKind, VplSampler, importance, make_sampler, photons};
use crate::scene::emitters::Emitters;
use crate::scene::{Camera, World};
use crate::trace::Bvh;

/// Shadow rays a sampler may spend per candidate to ask whether it lights
/// any view point (`importance::lights_any`).
pub const VISIBILITY_TESTS: usize = 32;

/// What the CPU stages chose for one frame.
pub struct Selection {
    pub pool: Pool,
    pub chosen: Vec<Chosen>,
    /// The sampler's statistics: the share of proposals accepted, and of MH
    /// chains that moved, followed the target, lost their state.
    pub stats: super::SamplerStats,
    /// Share of VPL slots that hold the same light-path vertex as last frame.
    pub kept: f64,
}

impl Selection {
    /// The number of slots (chains or draws) the VPLs come from: N, where
    /// an MH chain may give several VPLs (its state and its past frames'
    /// states, `--mh-history`).
    pub fn slots(&self) -> usize {
        super::slots(&self.chosen)
    }
}

/// The sampler and what it remembers between frames.
pub struct VplStage {
    sampler: Box<dyn VplSampler>,
    kind: SamplerKind,
    seed: u64,
    mh: (f64, usize),
    /// (path, bounce) of last frame's VPLs, for `kept`.
    prev_ids: Vec<(u32, u32)>,
}

impl VplStage {
    /// `mh`: the MH chains' proposal rate and history (`make_sampler`).
    pub fn new(kind: SamplerKind, seed: u64, mh: (f64, usize)) -> Self {
        Self {
            sampler: make_sampler(kind, seed, mh),
            kind,
            seed,
            mh,
            prev_ids: Vec::new(),
        }
    }

    /// Switches the sampler (a new one starts without history); a no-op if
    /// nothing changed. Returns true if it changed.
    pub fn set_sampler(&mut self, kind: SamplerKind, seed: u64, mh: (f64, usize)) -> bool {
        if (kind, seed, mh) == (self.kind, self.seed, self.mh) {
            return false;
        }
        *self = Self::new(kind, seed, mh);
        true
    }

    /// Forgets temporal history (the chains and the kept ids).
    pub fn reset(&mut self) {
        self.sampler.reset();
        self.prev_ids.clear();
    }

    /// Selects `n` VPLs from `pool` by their importance to `points`.
    /// `fresh`: the pool is new this frame (accumulation), so chains must not
    /// carry identities over.
    #[allow(clippy::too_many_arguments)]
    pub fn select(
        &mut self,
        world: &World,
        bvh: &Bvh,
        pool: Pool,
        importance: &[f64],
        points: &[importance::ViewPoint],
        n: usize,
        frame: u64,
        fresh: bool,
    ) -> Selection {
        if fresh {
            self.sampler.reset();
        }
        let visible = |i: usize| {
            importance::lights_any(world, bvh, &pool.candidates[i], points, VISIBILITY_TESTS)
        };
        let (chosen, stats) = self.sampler.select(&pool, importance, n, frame, &visible);
        // Each slot's own VPL: the first of its entries (an MH chain also
        // gathers its past frames' states, after its own).
        let ids: Vec<(u32, u32)> = chosen
            .iter()
            .enumerate()
            .filter(|&(k, _)| super::first_of_slot(&chosen, k))
            .map(|(_, c)| {
                let cand = &pool.candidates[c.candidate];
                (cand.path, cand.bounce)
            })
            .collect();
        let same = ids
            .iter()
            .zip(&self.prev_ids)
            .filter(|(a, b)| a == b)
            .count();
        let kept = if ids.is_empty() {
            0.0
        } else {
            same as f64 / ids.len() as f64
        };
        self.prev_ids = ids;
        Selection {
            pool,
            chosen,
            stats,
            kept,
        }
    }
}

/// Photons: `paths` light paths from the world's lights, numbered from
/// `first_path` (path k always draws the same random numbers). Without
/// `on_emitters` the paths' first vertices, on the emitters, are left out
/// (the renderer traces the emitters' light by rays, `--emitters rays`):
/// the estimator's sum over the other candidates is unchanged, so the VPLs
/// then carry the reflected light alone.
pub fn shoot(
    world: &World,
    bvh: &Bvh,
    (paths, on_emitters): (usize, bool),
    seed: u64,
    first_path: u64,
) -> Pool {
    let emitters = Emitters::new(world);
    let mut pool = photons::shoot(world, bvh, &emitters, paths, seed, first_path);
    if !on_emitters {
        pool.candidates.retain(|c| c.bounce > 0);
    }
    pool
}

/// View points and each candidate's importance for `camera`.
pub fn view_importance(
    world: &World,
    bvh: &Bvh,
    camera: &Camera,
    (width, height): (u32, u32),
    view_points: usize,
    pool: &Pool,
    g_max: f32,
) -> (Vec<importance::ViewPoint>, Vec<f64>) {
    let points = importance::view_points(world, bvh, camera, width, height, view_points);
    let imp = importance::importance(&pool.candidates, &points, g_max);
    (points, imp)
}
