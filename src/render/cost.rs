//! The visibility cost model: what `--shadows auto` chooses among the
//! exact methods, and how many new hemicubes a frame may draw.
//!
//! Both exact methods decide every pixel–VPL pair from the scene's
//! triangles; they differ only in cost. Per VPL, with P pixels, K×K
//! interleaving (each VPL lights P/K² pixels) and T triangles:
//!
//! - a hemicube costs `MAP_FIXED + MAP_PER_TRIANGLE · T` once, to draw,
//!   and `LOOKUP · P/K²` every frame it is used (kept maps, `shadow.rs`);
//! - rays cost `RAY · (1 + log₂ T) · P/K²` every frame.
//!
//! A VPL lives one frame when accumulating (new light paths every frame)
//! and about [`KEPT_FRAMES`] otherwise (a still light: MH keeps most of
//! its chains). Maps pay when drawing one and looking it up over that life
//! costs less than tracing over it. The constants were measured on
//! lavapipe (Mesa 25.0.7, llvmpipe, 2 cores) with `bounce render --stats`
//! at 128×96, 1024 VPLs, K = 4 (docs/visibility.md); a GPU rasterises
//! far faster than it traverses a software BVH, so there the crossover
//! moves towards maps. Measuring them on the running device is left open.
//!
//! **The budget.** A frame draws new maps only while their cost stays
//! below that of tracing rays for every VPL of the frame: the first frame
//! of a large scene costs at most about two ray-traced frames, and the
//! maps fill in over the next frames (the VPLs waiting trace rays).

/// Drawing one hemicube, fixed part (five draws), ns: 190 ms for 1018
/// maps of the 32-triangle Cornell room.
pub const MAP_FIXED_NS: f64 = 190_000.0;
/// Drawing one hemicube, per scene triangle, ns: 4.06 s for 64 maps of
/// the 100 380-triangle hall.
pub const MAP_PER_TRIANGLE_NS: f64 = 630.0;
/// One pixel–VPL lookup in a kept hemicube with its share of the edges
/// pass, ns: 46 + 20 ms for 786 k pairs in the Cornell room.
pub const LOOKUP_NS: f64 = 83.0;
/// One pixel–VPL shadow ray, per level of the BVH (1 + log₂ T), ns: 90 ms
/// for 786 k pairs in the Cornell room (6 levels), 260 ms in the hall
/// (17.6 levels).
pub const RAY_PER_LEVEL_NS: f64 = 19.0;
/// Frames a VPL is expected to live outside accumulation.
pub const KEPT_FRAMES: f64 = 16.0;

/// What the costs depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    pub triangles: usize,
    pub vpls: usize,
    pub pixels: usize,
    /// K of the K×K interleaving, as the frame uses it.
    pub interleave: u32,
    /// New VPLs every frame.
    pub accumulate: bool,
}

impl Scale {
    /// Pixels one VPL lights.
    fn pairs(&self) -> f64 {
        self.pixels as f64 / (self.interleave.max(1) as f64).powi(2)
    }

    /// Drawing one hemicube, ns.
    pub fn map_ns(&self) -> f64 {
        MAP_FIXED_NS + MAP_PER_TRIANGLE_NS * self.triangles as f64
    }

    /// Looking one kept hemicube up over a frame, ns.
    pub fn lookup_ns(&self) -> f64 {
        LOOKUP_NS * self.pairs()
    }

    /// Tracing one VPL's rays over a frame, ns.
    pub fn rays_ns(&self) -> f64 {
        RAY_PER_LEVEL_NS * (1.0 + (self.triangles.max(1) as f64).log2()) * self.pairs()
    }

    /// Frames a VPL is expected to live.
    pub fn life(&self) -> f64 {
        if self.accumulate { 1.0 } else { KEPT_FRAMES }
    }
}

/// The exact methods `auto` chooses between.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Kept hemicubes, the new ones within [`budget`].
    Maps,
    /// A shadow ray per pixel and VPL.
    Rays,
}

/// What `auto` uses at `s`: maps where a map pays over a VPL's life, rays
/// where it does not.
pub fn choose(s: &Scale) -> Method {
    let life = s.life();
    if s.map_ns() + life * s.lookup_ns() < life * s.rays_ns() {
        Method::Maps
    } else {
        Method::Rays
    }
}

/// New hemicubes one `auto` frame may draw: as many as cost no more than
/// tracing rays for all its VPLs (at least one, so the maps fill in).
pub fn budget(s: &Scale) -> usize {
    let all_rays = s.vpls as f64 * s.rays_ns();
    ((all_rays / s.map_ns()).floor() as usize).clamp(1, s.vpls.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scale(triangles: usize, accumulate: bool) -> Scale {
        Scale {
            triangles,
            vpls: 1024,
            pixels: 128 * 96,
            interleave: 4,
            accumulate,
        }
    }

    #[test]
    fn maps_pay_on_small_kept_scenes_and_rays_on_large_or_churning_ones() {
        assert_eq!(choose(&scale(40, false)), Method::Maps);
        assert_eq!(choose(&scale(100_000, false)), Method::Rays);
        // Accumulating, a VPL lives one frame: a map must pay at once.
        assert_eq!(choose(&scale(40, true)), Method::Rays);
        // Past a few hundred triangles (below, a ray's few levels can beat
        // a map's fixed cost) the choice moves towards rays as the scene
        // grows: never back.
        for acc in [false, true] {
            let mut rays = false;
            for t in (8..24).map(|e| 1usize << e) {
                let r = choose(&scale(t, acc)) == Method::Rays;
                assert!(!rays || r, "back to maps at {t} triangles");
                rays = r;
            }
        }
    }

    #[test]
    fn the_budget_bounds_a_frame_by_its_rays() {
        for t in [40, 1000, 127_000] {
            let s = scale(t, false);
            let b = budget(&s);
            assert!((1..=1024).contains(&b));
            // Drawing them costs no more than a frame of rays (one map
            // more at the floor of one).
            assert!(b as f64 * s.map_ns() <= (1024.0 * s.rays_ns()).max(s.map_ns()));
            // and one more would cost more, unless all are drawn.
            assert!(b == 1024 || (b + 1) as f64 * s.map_ns() > 1024.0 * s.rays_ns());
        }
    }
}
