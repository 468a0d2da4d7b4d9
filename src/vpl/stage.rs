//! The CPU half of a frame, in the order it runs: photons → candidates
//! (`photons`), view importance (`importance`), selection of N VPLs by the
//! sampler, and the "kept" share. The renderer times each step; the GPU
//! half (`render::prepare`) takes the [`Selection`] from here.

use super::photons::{self, Focus};
use super::{Chosen, Pool, SamplerKind, VplSampler, importance, make_sampler};
use crate::scene::emitters::Emitters;
use crate::scene::{World, WorldLightKind};
use crate::trace::Bvh;
use glam::Vec3;
use rayon::prelude::*;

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
    /// The automatic path count's factor last frame (`fit_paths`).
    path_factor: usize,
    /// Where the sky's and suns' beams were aimed last frame (`fit_focus`).
    focus: Option<Focus>,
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
            path_factor: 1,
            focus: None,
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
        self.path_factor = 1;
        self.focus = None;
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
/// `first_path` (path k always draws the same random numbers), the sky's
/// and suns' beams aimed at `focus` too (`photons::Focus`). Without
/// `on_emitters` the paths' first vertices, on the emitters, are left out
/// (the renderer traces the emitters' light by rays, `--emitters rays`):
/// the estimator's sum over the other candidates is unchanged, so the VPLs
/// then carry the reflected light alone.
pub fn shoot(
    world: &World,
    bvh: &Bvh,
    (paths, on_emitters, focus): (usize, bool, Option<Focus>),
    seed: u64,
    first_path: u64,
) -> Pool {
    let emitters = Emitters::new(world);
    let mut pool = photons::shoot_focused(world, bvh, &emitters, (paths, focus), seed, first_path);
    if !on_emitters {
        pool.candidates.retain(|c| c.bounce > 0);
    }
    pool
}

/// A focus is set only where it is at most this share of the scene's
/// bounding radius (a quarter of its cross-section or less).
pub const FOCUS_SHARE: f32 = 0.5;

/// The share of the view points, the nearest to the camera, that the focus
/// is drawn around: a room's view points, without the few that see the
/// ground far outside through its window.
pub const FOCUS_POINTS: f32 = 0.8;

/// The sphere that the sky's and suns' beams are aimed at, for the camera
/// at `eye` seeing view points `points`: around the bounds of the nearest
/// [`FOCUS_POINTS`] of them, 1.25 × their half-diagonal, so that a camera
/// that moves a little keeps it. None where the world has neither a sky
/// nor a directional light, where the camera sees nothing, or where the
/// sphere would not be much smaller than the scene.
pub fn focus_for(world: &World, eye: Vec3, points: &[importance::ViewPoint]) -> Option<Focus> {
    let beams = world.sky.is_some()
        || world
            .lights
            .iter()
            .any(|l| matches!(l.kind, WorldLightKind::Directional));
    if !beams || points.is_empty() {
        return None;
    }
    let mut near: Vec<(f32, Vec3)> = points
        .iter()
        .map(|p| (p.pos.distance_squared(eye), p.pos))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(((FOCUS_POINTS * near.len() as f32).ceil() as usize).max(1));
    let (lo, hi) = near.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &(_, p)| (lo.min(p), hi.max(p)),
    );
    let (_, scene) = world.bounding_sphere();
    let radius = 1.25 * 0.5 * (hi - lo).length() + 0.01 * scene;
    (radius <= FOCUS_SHARE * scene).then_some(Focus {
        centre: 0.5 * (lo + hi),
        radius,
    })
}

/// Most light paths an automatic path count shoots, as a multiple of its
/// base (`Settings::paths`, 4 × N): what it pays where the view sees a
/// small part of the lights' reach, as a room lit through a window.
pub const MAX_PATH_FACTOR: usize = 16;

/// Where a frame's pilot paths are numbered from (a quarter of a base, one
/// base apart from frame to frame), and its extra light paths
/// (`MAX_PATH_FACTOR − 1` bases per base path before it): far beyond any
/// frame's base paths and each other, so that no two sets share a random
/// stream, and in a coherent sequence a factor's extra paths are a prefix
/// of a larger one's.
const PILOT_PATHS: u64 = 1 << 61;
const EXTRA_PATHS: u64 = 1 << 62;

/// Shadow rays a pilot path's vertex may spend to find a view point it
/// lights (`importance::lights_any`).
pub const PILOT_TESTS: usize = 8;

/// The factor (1, 2, 4, 8 or 16) of light paths that a pilot `pool` asks
/// for, `lit` saying which of its candidates light the view: the least
/// that makes half a base's worth of paths light it, where a path lights
/// it if one of its vertices does. A path that reaches nothing the camera
/// sees (a sun's photon on a roof, or on the ground outside) adds nothing
/// but cost; where most do not, the few that do are a few distinct VPLs,
/// and one frame is as noisy as they are few. `previous` is the factor
/// last frame: it grows at once and shrinks only when a quarter of it
/// would do, so that a sequence does not swap its paths back and forth.
pub fn path_factor(pool: &Pool, lit: &[bool], previous: usize) -> usize {
    let mut paths = 0usize;
    let mut last = None;
    for (c, &l) in pool.candidates.iter().zip(lit) {
        if l && last != Some(c.path) {
            paths += 1;
            last = Some(c.path);
        }
    }
    let mut want = 1;
    while want < MAX_PATH_FACTOR && 2 * paths * want < pool.paths {
        want *= 2;
    }
    if want > previous || 4 * want <= previous {
        want
    } else {
        previous.min(MAX_PATH_FACTOR)
    }
}

/// Makes `pool` (and its importance `imp`) `factor` × `base` paths: shoots
/// the extra paths it lacks (numbered after the base, each drawing the
/// stream of its own number, from `EXTRA_PATHS`) and their importance to
/// `points`, or drops those beyond. The estimator's M becomes the total.
#[allow(clippy::too_many_arguments)]
pub fn resize_pool(
    world: &World,
    bvh: &Bvh,
    (pool, imp): (&mut Pool, &mut Vec<f64>),
    (base, factor): (usize, usize),
    (on_emitters, focus): (bool, Option<Focus>),
    (seed, first_path): (u64, u64),
    (points, g_max): (&[importance::ViewPoint], f32),
) {
    let want = base * factor;
    if pool.paths > want {
        let keep = pool
            .candidates
            .iter()
            .take_while(|c| (c.path as usize) < want)
            .count();
        pool.candidates.truncate(keep);
        imp.truncate(keep);
    } else if pool.paths < want {
        let have = pool.paths;
        let first = EXTRA_PATHS + first_path * (MAX_PATH_FACTOR as u64 - 1) + (have - base) as u64;
        let mut more = shoot(world, bvh, (want - have, on_emitters, focus), seed, first);
        for c in &mut more.candidates {
            c.path += have as u32;
        }
        imp.extend(importance::importance(&more.candidates, points, g_max));
        pool.candidates.append(&mut more.candidates);
    }
    pool.paths = want;
}

impl VplStage {
    /// The automatic path count: fits `pool` (its base of `base` paths
    /// from `first_path`, and its importance `imp`) to the factor that a
    /// pilot of a quarter of a base asks for ([`path_factor`]; a vertex
    /// lights the view if a shadow ray reaches one of the view points it
    /// faces). The pilot's paths are its own (from `PILOT_PATHS`), and it
    /// only decides how many paths the frame shoots; none of its light
    /// reaches the image. So the factor does not depend on the paths it
    /// weighs, and each frame's estimate stays unbiased, as with a fixed
    /// count.
    pub fn fit_paths(
        &mut self,
        world: &World,
        bvh: &Bvh,
        (pool, imp): (&mut Pool, &mut Vec<f64>),
        (base, on_emitters, focus): (usize, bool, Option<Focus>),
        (seed, first_path): (u64, u64),
        (points, g_max): (&[importance::ViewPoint], f32),
    ) {
        let n = (base / 4).max(1);
        let pilot = shoot(
            world,
            bvh,
            (n, on_emitters, focus),
            seed,
            PILOT_PATHS + first_path,
        );
        let lit: Vec<bool> = pilot
            .candidates
            .par_iter()
            .map(|c| {
                super::luminance(c.power) > 0.0
                    && importance::lights_any(world, bvh, c, points, PILOT_TESTS)
            })
            .collect();
        self.path_factor = path_factor(&pilot, &lit, self.path_factor);
        let sizes = (base, self.path_factor);
        let view = (points, g_max);
        resize_pool(
            world,
            bvh,
            (pool, imp),
            sizes,
            (on_emitters, focus),
            (seed, first_path),
            view,
        );
    }

    /// The focus for `points` ([`focus_for`]), or last frame's where that
    /// holds the new one and is at most twice its radius: a camera moving
    /// within a room keeps its photons' paths.
    pub fn fit_focus(
        &mut self,
        world: &World,
        eye: Vec3,
        points: &[importance::ViewPoint],
    ) -> Option<Focus> {
        let new = focus_for(world, eye, points);
        self.focus = match (self.focus, new) {
            (Some(old), Some(f))
                if old.centre.distance(f.centre) + f.radius <= old.radius
                    && old.radius <= 2.0 * f.radius =>
            {
                Some(old)
            }
            _ => new,
        };
        self.focus
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vpl::Candidate;

    /// A pilot of `paths` paths, one candidate each, the first `lit` of
    /// them lighting the view.
    fn pilot(paths: u32, lit: u32) -> (Pool, Vec<bool>) {
        let c = |path| Candidate {
            pos: Vec3::ZERO,
            normal: Vec3::Y,
            power: Vec3::ONE,
            path,
            bounce: 1,
        };
        let pool = Pool {
            candidates: (0..paths).map(c).collect(),
            paths: paths as usize,
        };
        (pool, (0..paths).map(|k| k < lit).collect())
    }

    /// The factor makes half a base light the view, up to 16; it grows at
    /// once and shrinks only when a quarter of it would do. Mutations: no
    /// hysteresis (`f(40, 8)`) or no cap (`f(0, 1)`) fail.
    #[test]
    fn the_path_factor_asks_for_half_a_base_and_holds_it() {
        let f = |lit, previous| {
            let (p, l) = pilot(256, lit);
            path_factor(&p, &l, previous)
        };
        assert_eq!(f(256, 1), 1);
        assert_eq!(f(128, 1), 1);
        assert_eq!(f(0, 1), MAX_PATH_FACTOR);
        assert_eq!(f(127, 1), 2);
        assert_eq!(f(20, 1), 8);
        // Last frame took 8: a pilot that asks for 4 keeps it; one that
        // asks for a quarter of it (2) or less, or for more (16), moves.
        assert_eq!(f(40, 8), 8);
        assert_eq!(f(127, 8), 2);
        assert_eq!(f(200, 8), 1);
        assert_eq!(f(5, 8), 16);
    }
}
