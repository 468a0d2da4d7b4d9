//! The visibility cost model: what `--shadows auto` chooses among the
//! exact methods, and how many new hemicubes a frame may draw.
//!
//! Both exact methods decide every pixel–VPL pair from the scene's
//! triangles; they differ only in cost. Per VPL, with P pixels, K×K
//! interleaving (each VPL lights P/K² pixels) and T triangles:
//!
//! - a hemicube costs `map_fixed + map_per_triangle · T` once, to draw,
//!   and `lookup · P/K²` every frame it is used (kept maps, `shadow.rs`);
//! - rays cost `ray_per_level · (1 + log₂ T) · P/K²` every frame.
//!
//! A VPL lives one frame when accumulating (new light paths every frame);
//! otherwise as long as the renderer sees it live: the share of each
//! frame's VPLs that the last frame had too, s, gives a life of 1/(1 − s)
//! frames, at most [`KEPT_FRAMES`] (a still light: MH keeps most of its
//! chains; a moving light moves every VPL, and its maps live one frame). Maps pay when drawing one and looking it up over that life
//! costs less than tracing over it.
//!
//! **The constants** ([`Constants`]) are the running device's: measured
//! on it by `calibrate.rs` (the command line does so once per device and
//! keeps them in a cache, `cli/costs.rs`), or [`Constants::LAVAPIPE`],
//! measured by hand on the project's software device. A GPU rasterises
//! far faster than it traverses a software BVH, so there the crossover
//! moves towards maps.
//!
//! **The budget.** A frame draws new maps only while their cost stays
//! below that of tracing rays for every VPL of the frame: the first frame
//! of a large scene costs at most about two ray-traced frames, and the
//! maps fill in over the next frames (the VPLs waiting trace rays).

/// The device's costs, ns, that the model weighs (each measured with
/// `bounce render --stats`-style GPU timestamps; see `calibrate.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constants {
    /// Drawing one hemicube, fixed part (five draws).
    pub map_fixed_ns: f64,
    /// Drawing one hemicube, per scene triangle.
    pub map_per_triangle_ns: f64,
    /// One pixel–VPL lookup in a kept hemicube with its share of the
    /// edges pass.
    pub lookup_ns: f64,
    /// One pixel–VPL shadow ray, per level of the BVH (1 + log₂ T).
    pub ray_per_level_ns: f64,
}

impl Constants {
    /// Measured by hand on lavapipe (Mesa 25.0.7, llvmpipe, 2 cores) at
    /// 128×96, 1024 VPLs, K = 4 (docs/visibility.md): 190 ms for 1018 maps
    /// of the 32-triangle Cornell room; 4.06 s for 64 maps of the
    /// 100 380-triangle hall; 46 + 20 ms of gather and edges for 786 k
    /// pairs in the Cornell room; rays 90 ms for those pairs (6 levels)
    /// and 260 ms in the hall (17.6 levels). `--shadows auto` uses them on
    /// that device and until a device has measured its own. The two map
    /// costs were then scaled by what the thin triangles' bands
    /// (`vs_thin` in shaders/shadow.wgsl) added in `bounce calibrate` on
    /// that device, with and without them in one session: ×1.46 fixed
    /// (82 → 120 µs) and ×3.8 per triangle (181 → 686 ns); not re-measured
    /// by hand.
    pub const LAVAPIPE: Self = Self {
        map_fixed_ns: 277_000.0,
        map_per_triangle_ns: 2_390.0,
        lookup_ns: 83.0,
        ray_per_level_ns: 19.0,
    };

    /// Whether [`Constants::LAVAPIPE`] was measured on the device `info`
    /// describes (its driver and version).
    pub fn lavapipe_matches(info: &wgpu::AdapterInfo) -> bool {
        info.name.starts_with("llvmpipe") && info.driver_info.starts_with("Mesa 25.0.7")
    }

    /// All four finite and positive (a cache line or a measurement that
    /// is not is refused).
    pub fn is_valid(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite() && *v > 0.0)
    }

    pub fn to_array(&self) -> [f64; 4] {
        [
            self.map_fixed_ns,
            self.map_per_triangle_ns,
            self.lookup_ns,
            self.ray_per_level_ns,
        ]
    }

    pub fn from_array(a: [f64; 4]) -> Self {
        Self {
            map_fixed_ns: a[0],
            map_per_triangle_ns: a[1],
            lookup_ns: a[2],
            ray_per_level_ns: a[3],
        }
    }
}

impl Default for Constants {
    fn default() -> Self {
        Self::LAVAPIPE
    }
}

impl std::fmt::Display for Constants {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "hemicube {:.1} µs + {:.3} ns/triangle, lookup {:.2} ns/pair, ray {:.2} ns/pair/level",
            self.map_fixed_ns / 1e3,
            self.map_per_triangle_ns,
            self.lookup_ns,
            self.ray_per_level_ns
        )
    }
}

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
    /// The share of a frame's VPLs that were the last frame's too (eye and
    /// normal bit for bit), smoothed over frames; none before a second
    /// frame. A moving light or moving geometry moves the VPLs: their maps
    /// live one frame.
    pub survival: Option<f64>,
    /// The running device's costs.
    pub costs: Constants,
}

impl Scale {
    /// Pixels one VPL lights.
    pub fn pairs(&self) -> f64 {
        self.pixels as f64 / (self.interleave.max(1) as f64).powi(2)
    }

    /// Drawing one hemicube, ns.
    pub fn map_ns(&self) -> f64 {
        self.costs.map_fixed_ns + self.costs.map_per_triangle_ns * self.triangles as f64
    }

    /// Looking one kept hemicube up over a frame, ns.
    pub fn lookup_ns(&self) -> f64 {
        self.costs.lookup_ns * self.pairs()
    }

    /// Tracing one VPL's rays over a frame, ns.
    pub fn rays_ns(&self) -> f64 {
        self.costs.ray_per_level_ns * self.levels() * self.pairs()
    }

    /// Levels of the BVH a ray descends, 1 + log₂ T.
    pub fn levels(&self) -> f64 {
        1.0 + (self.triangles.max(1) as f64).log2()
    }

    /// Frames a VPL is expected to live: one when accumulating; 1/(1 − s)
    /// for a per-frame survival s (a geometric life), at most
    /// [`KEPT_FRAMES`]; [`KEPT_FRAMES`] before it is known.
    pub fn life(&self) -> f64 {
        match (self.accumulate, self.survival) {
            (true, _) => 1.0,
            (false, None) => KEPT_FRAMES,
            (false, Some(s)) => (1.0 / (1.0 - s.clamp(0.0, 1.0)).max(1e-9)).clamp(1.0, KEPT_FRAMES),
        }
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
            survival: None,
            costs: Constants::LAVAPIPE,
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
    fn the_choice_follows_the_devices_constants() {
        // A device that rasterises 100× faster than lavapipe and traces at
        // its speed: maps pay on the 100 k-triangle hall too.
        let mut s = scale(100_000, false);
        s.costs.map_fixed_ns /= 100.0;
        s.costs.map_per_triangle_ns /= 100.0;
        assert_eq!(choose(&s), Method::Maps);
        // and rays that cost nothing against lookups win everywhere.
        let mut s = scale(40, false);
        s.costs.ray_per_level_ns = 1e-6;
        assert_eq!(choose(&s), Method::Rays);
    }

    #[test]
    fn vpls_that_move_every_frame_take_rays() {
        // The Cornell box, still: maps pay; its light moving (no VPL
        // survives a frame): rays, as when accumulating.
        let mut s = scale(40, false);
        assert_eq!(s.life(), KEPT_FRAMES);
        s.survival = Some(0.98);
        assert_eq!(choose(&s), Method::Maps);
        s.survival = Some(0.0);
        assert_eq!(s.life(), 1.0);
        assert_eq!(choose(&s), Method::Rays);
        s.survival = Some(0.5);
        assert_eq!(s.life(), 2.0);
        s.survival = Some(1.0);
        assert_eq!(s.life(), KEPT_FRAMES);
    }

    #[test]
    fn constants_refuse_what_is_not_a_cost() {
        assert!(Constants::LAVAPIPE.is_valid());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            for i in 0..4 {
                let mut a = Constants::LAVAPIPE.to_array();
                a[i] = bad;
                assert!(!Constants::from_array(a).is_valid(), "{i} = {bad}");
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
