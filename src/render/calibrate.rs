//! Measures the cost model's constants (`cost.rs`) on the running device:
//! what `--shadows auto` weighs when it chooses between kept hemicubes and
//! shadow rays.
//!
//! Four short runs of the renderer at 128×96 on two built-in scenes, the
//! 32-triangle `cornell_box` (A) and the 100 380-triangle `hall` (B), each
//! held still, with the same stage timings as `bounce render --stats`:
//!
//! 1. **hemicubes**: every map drawn every frame (`exact`, maps not kept):
//!    the shadow stage's time per map on A (256 VPLs) and on B (8 VPLs)
//!    gives the fixed part and the part per triangle (a line through the
//!    two);
//! 2. **lookups**: `exact` with kept maps on A, steady (no map drawn): the
//!    gather and edges passes' time per pixel–VPL pair;
//! 3. **rays**: `rays` on A and on B: the gather's time per pair, divided
//!    by the BVH's levels (1 + log₂ T) and fitted through the origin over
//!    the two.
//!
//! The shadow rays are traced as `--ray-queries auto` would on the device.
//! Without GPU timestamps a run's whole frame time stands for its stage
//! (the lookups and rays then include the frame's common passes, which
//! makes the two methods' per-pair costs closer than they are). On lavapipe
//! the whole measurement takes about 20 s; on a GPU well under one.

use super::cost::{Constants, Scale};
use super::settings::{RayQueries, Visibility};
use super::{RenderError, Renderer, Settings};
use crate::gpu::Gpu;
use crate::scene::{Camera, LoadError, Scene, World};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error("calibration scene: {0}")]
    Scene(#[from] LoadError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(
        "the calibration measured no usable cost ({0}); the device's timings are not finite or not positive"
    )]
    Unusable(String),
}

/// The runs, in order, for a progress bar.
pub const STEPS: [&str; 5] = [
    "hemicubes (cornell_box)",
    "lookups (cornell_box)",
    "rays (cornell_box)",
    "hemicubes (hall)",
    "rays (hall)",
];

/// Measures [`Constants`] on `gpu`; `step(i)` is called as run `i` of
/// [`STEPS`] starts.
pub fn measure(gpu: &Gpu, step: &mut dyn FnMut(usize)) -> Result<Constants, CalibrateError> {
    let small = Bench::new(gpu, "cornell_box")?;
    step(0);
    let (map_a, _) = small.maps(256)?;
    step(1);
    let lookup = small.lookups()?;
    step(2);
    let ray_a = small.rays()?;
    let large = Bench::new(gpu, "hall")?;
    step(3);
    let (map_b, _) = large.maps(8)?;
    step(4);
    let ray_b = large.rays()?;
    let (ta, tb) = (small.triangles as f64, large.triangles as f64);
    // The line through (T_A, map_A) and (T_B, map_B); a device whose map
    // cost does not grow with T still pays something per triangle.
    let per_triangle = ((map_b - map_a) / (tb - ta)).max(map_b / tb * 1e-3);
    let fixed = (map_a - per_triangle * ta).max(map_a * 0.1);
    // Least squares through the origin of (levels, ns a pair).
    let ((la, ya), (lb, yb)) = (ray_a, ray_b);
    let per_level = (la * ya + lb * yb) / (la * la + lb * lb);
    let c = Constants {
        map_fixed_ns: fixed,
        map_per_triangle_ns: per_triangle,
        lookup_ns: lookup,
        ray_per_level_ns: per_level,
    };
    if c.is_valid() {
        Ok(c)
    } else {
        Err(CalibrateError::Unusable(format!("{c:?}")))
    }
}

/// One calibration scene on the device.
struct Bench<'a> {
    gpu: &'a Gpu,
    scene: Scene,
    world: World,
    camera: Camera,
    triangles: usize,
}

/// Frames each run renders before it measures, and measures (their
/// least: interference only adds time, and lavapipe's pass times vary
/// by a third from frame to frame).
const WARM: usize = 2;
const MEASURED: usize = 5;

impl<'a> Bench<'a> {
    fn new(gpu: &'a Gpu, name: &str) -> Result<Self, CalibrateError> {
        let text = crate::scene::generate::builtin(name)
            .ok_or_else(|| LoadError::NotFound(name.into()))?;
        let at = format!("<built-in {name}>");
        let scene =
            crate::scene::load_bytes(text.as_bytes(), Path::new(&at), Path::new("."), name.into())?;
        let world = scene.world(0.0);
        let camera = world.camera(None);
        let triangles = world.triangles.len();
        Ok(Self {
            gpu,
            scene,
            world,
            camera,
            triangles,
        })
    }

    fn settings(vpls: usize, visibility: Visibility, keep_maps: bool) -> Settings {
        Settings {
            width: 128,
            height: 96,
            vpls,
            visibility,
            keep_maps,
            ray_queries: RayQueries::Auto,
            ..Settings::default()
        }
    }

    /// Least ms a frame of `stages` (GPU timestamps; the whole frame
    /// without them) over [`MEASURED`] frames after [`WARM`], and the
    /// renderer's scale and last VPL sources.
    fn run(
        &self,
        s: Settings,
        stages: &[&str],
    ) -> Result<(f64, Scale, super::stats::VplSources), CalibrateError> {
        let mut r = Renderer::new(self.gpu.clone(), &self.scene, &self.world, s)?;
        let (mut ms, mut sources) = (Vec::new(), Default::default());
        for i in 0..WARM + MEASURED {
            let out = r.render(&self.world, &self.camera)?;
            if i >= WARM {
                let st = &out.stats;
                ms.push(if st.gpu_ms.is_empty() {
                    st.total_ms
                } else {
                    st.gpu_ms
                        .iter()
                        .filter(|(k, _)| stages.contains(k))
                        .map(|(_, v)| v)
                        .sum::<f64>()
                });
                sources = st.sources;
            }
        }
        ms.sort_by(f64::total_cmp);
        Ok((ms[0], r.scale(), sources))
    }

    /// ns to draw one hemicube, every map drawn every frame; and the maps.
    fn maps(&self, vpls: usize) -> Result<(f64, usize), CalibrateError> {
        let (ms, _, src) = self.run(Self::settings(vpls, Visibility::Exact, false), &["shadow"])?;
        let n = src.drawn.max(1);
        Ok((ms * 1e6 / n as f64, n))
    }

    /// ns a pair of the gather and edges passes with every map kept.
    fn lookups(&self) -> Result<f64, CalibrateError> {
        let (ms, scale, _) = self.run(
            Self::settings(256, Visibility::Exact, true),
            &["indirect", "edges"],
        )?;
        Ok(ms * 1e6 / (scale.vpls as f64 * scale.pairs()))
    }

    /// (BVH levels, ns a pair of the gather) with every VPL on rays.
    fn rays(&self) -> Result<(f64, f64), CalibrateError> {
        let (ms, scale, _) =
            self.run(Self::settings(256, Visibility::Rays, true), &["indirect"])?;
        Ok((
            scale.levels(),
            ms * 1e6 / (scale.vpls as f64 * scale.pairs()),
        ))
    }
}
