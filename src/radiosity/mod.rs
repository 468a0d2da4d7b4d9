//! Classical radiosity: the view-independent solution of
//! B_i = E_i + ρ_i Σ_j F_ij B_j over mesh elements, a cross-check that shares
//! no code with the path tracer or the VPL renderer, and a "preprocess once,
//! view fast" alternative to instant radiosity for static scenes.
//!
//! The stages, one file each, in the order they run:
//! - `mesh`: midpoint subdivision of every triangle, uniform or adaptive,
//!   welded vertices, handled T-junctions; `discontinuity`: triangles cut
//!   along the boundaries of direct light first;
//! - `hemicube`: form factors on the GPU (element ids into hemicube faces,
//!   delta form factors); `form_factor`: by ray casting on the CPU, the
//!   analytic cross-check;
//! - `solve`: direct light from punctual lights and the sky, progressive
//!   refinement (shooting) and Jacobi gathering;
//! - `hierarchical`: links between the nodes of each triangle's quadtree,
//!   refined by the power they carry, gathered and push-pulled;
//! - `stochastic`: random-walk shooting through the BVH, no form factors
//!   (`locate` maps a ray's hit to its element);
//! - `display`: vertex radiosities, Gouraud-shaded on the GPU.
//!
//! Its options live in [`Options`], validated once.

pub mod discontinuity;
pub mod display;
pub mod form_factor;
pub mod hemicube;
pub mod hierarchical;
pub mod locate;
pub mod mesh;
pub mod nodal;
pub mod solve;
pub mod stochastic;
mod summary;

use crate::gpu::{Gpu, GpuError};
use crate::scene::World;
use crate::trace::Bvh;
use glam::Vec3;
use hemicube::{Hemicube, Row, Shooter};
use mesh::{Mesh, MeshError};
pub use solve::{FormFactors, Solution, Stop};
use std::sync::Arc;

/// Every WGSL module the radiosity passes compile, for validation.
pub fn shaders() -> Vec<(&'static str, String)> {
    vec![
        ("radiosity", hemicube::SOURCE.to_string()),
        ("radiosity_display", display::SOURCE.to_string()),
    ]
}

/// Rust structs mirrored in WGSL: (shader, WGSL struct, Rust size).
pub const LAYOUTS: &[(&str, &str, usize)] = &[
    ("radiosity", "HemicubeView", hemicube::VIEW_SIZE),
    (
        "radiosity_display",
        "Camera",
        crate::gpu::camera::CAMERA_SIZE,
    ),
];

#[derive(Debug, thiserror::Error)]
pub enum RadiosityError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Hierarchy(#[from] hierarchical::HierarchyError),
    #[error("{0}")]
    Options(String),
    #[error("the solve was stopped")]
    Stopped,
    #[error(
        "the Jacobi solver holds every row; {0} elements is more than its {JACOBI_MAX} (use --solver shoot or fewer --elements)"
    )]
    TooBigForJacobi(usize),
}

/// Fewest particles (one per batch) and most of `Solver::Stochastic`.
pub const BATCHES_MIN: u64 = stochastic::BATCHES;
pub const MAX_PARTICLES: u64 = 1 << 40;

/// Most elements `Solver::Jacobi` takes.
pub const JACOBI_MAX: usize = 20_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Solver {
    /// Progressive refinement: shoot the most unshot power first. Each shot
    /// renders a hemicube of the whole scene (O(n) per shot, O(n²) to
    /// converge); rows are cached up to 32 M entries.
    Shoot,
    /// Jacobi gathering with every form-factor row held (small scenes:
    /// n rows in memory, at most 20 000 elements).
    Jacobi,
    /// Hierarchical radiosity: links between the nodes of each triangle's
    /// quadtree, refined where they carry more than --link-error of the
    /// power (O(n) links, 4 to 64 BVH rays each); the mesh is its leaves,
    /// no finer than --elements' uniform mesh. Above 2000 triangles the
    /// links start from a cluster tree over them (`hierarchical::clusters`).
    Hierarchical,
    /// Random walks from the emitters through the BVH, no form factors:
    /// O(--particles × path length) rays, O(n) memory; noisy, with each
    /// element's standard error estimated (∝ 1/√particles).
    Stochastic,
}

/// How the scene is meshed (`--mesh`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshKind {
    /// Every triangle split by midpoints to the element size.
    Uniform,
    /// Uniform, then --adaptive passes (2 if not given) that split where
    /// the solution's gradient is steep, each solved afresh (every pass's
    /// solve is paid).
    Adaptive,
    /// Triangles first cut along the shadow boundaries and contacts of
    /// direct light (`radiosity::discontinuity`), then bisected to the
    /// element size; a boundary search of sources × silhouette edges ×
    /// triangles (under a second on the Cornell box; refused above 4·10⁹
    /// tests).
    Discontinuity,
}

/// Radiosity options, validated once by [`Options::validate`].
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Longest element edge in metres; `None`: from `elements`.
    pub element_size: Option<f32>,
    /// Target element count (front and back sides), used without
    /// `element_size`: the uniform mesh's nearest step to it, and the
    /// same count for every `mesh`.
    pub elements: usize,
    pub mesh: MeshKind,
    /// Adaptive passes: re-mesh where the gradient is steep, re-solve.
    pub adaptive: u32,
    /// Split an element whose value differs from a corner's by more than
    /// this share of the mean radiosity.
    pub gradient: f32,
    /// Hemicube face resolution R.
    pub hemicube: u32,
    pub solver: Solver,
    /// Stop shooting once this share of the injected power is unshot
    /// (Jacobi: once no element changes by more than it).
    pub max_unshot: f64,
    /// Most shots (Jacobi: sweeps).
    pub iterations: usize,
    /// Particles of the stochastic solver.
    pub particles: u64,
    /// Seed of the stochastic solver's walks.
    pub seed: u64,
    /// The hierarchical solver refines a link carrying more than this
    /// share of the injected power.
    pub link_error: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            element_size: None,
            elements: 4000,
            mesh: MeshKind::Uniform,
            adaptive: 0,
            gradient: 0.25,
            hemicube: hemicube::DEFAULT_RES,
            solver: Solver::Shoot,
            max_unshot: 1e-3,
            iterations: 1_000_000,
            particles: 4 << 20,
            seed: 0,
            link_error: 1e-5,
        }
    }
}

impl Options {
    pub fn validate(&self) -> Result<(), RadiosityError> {
        let bad = |m: String| Err(RadiosityError::Options(m));
        if let Some(s) = self.element_size
            && !(s.is_finite() && s > 0.0)
        {
            return bad(format!(
                "--element-size must be a positive length in metres, not {s}"
            ));
        }
        if self.elements < 2 || self.elements > mesh::MAX_ELEMENTS {
            return bad(format!("--elements must be in 2..={}", mesh::MAX_ELEMENTS));
        }
        if !(16..=1024).contains(&self.hemicube) || !self.hemicube.is_multiple_of(2) {
            return bad(format!(
                "--hemicube must be even and in 16..=1024, not {}",
                self.hemicube
            ));
        }
        if !(self.max_unshot.is_finite() && (0.0..1.0).contains(&self.max_unshot)) {
            return bad(format!(
                "--max-unshot must be in [0, 1), not {}",
                self.max_unshot
            ));
        }
        if !(self.gradient.is_finite() && self.gradient > 0.0) {
            return bad(format!(
                "--gradient must be positive, not {}",
                self.gradient
            ));
        }
        if !(BATCHES_MIN..=MAX_PARTICLES).contains(&self.particles) {
            return bad(format!(
                "--particles must be in {BATCHES_MIN}..={MAX_PARTICLES}, not {}",
                self.particles
            ));
        }
        if !(self.link_error.is_finite() && self.link_error > 0.0 && self.link_error < 1.0) {
            return bad(format!(
                "--link-error must be in (0, 1), not {}",
                self.link_error
            ));
        }
        if self.solver == Solver::Hierarchical && self.mesh != MeshKind::Uniform {
            return bad(format!(
                "--mesh {} is for shoot, jacobi and stochastic; the hierarchical solver meshes by its own refinement (--link-error)",
                if self.mesh == MeshKind::Adaptive {
                    "adaptive"
                } else {
                    "discontinuity"
                }
            ));
        }
        if self.solver == Solver::Hierarchical && self.adaptive > 0 {
            return bad(
                "--adaptive re-meshes for shoot, jacobi and stochastic; the hierarchical solver refines its own hierarchy (--link-error)".into(),
            );
        }
        if self.iterations == 0 {
            return bad("--iterations must be at least 1".into());
        }
        Ok(())
    }

    /// Adaptive passes to run: --adaptive, or 2 for `--mesh adaptive`
    /// without it.
    pub fn passes(&self) -> u32 {
        match (self.mesh, self.adaptive) {
            (MeshKind::Adaptive, 0) => 2,
            (_, n) => n,
        }
    }

    pub fn stop(&self) -> Stop {
        Stop {
            tolerance: self.max_unshot,
            iterations: self.iterations,
        }
    }
}

/// Hemicube rows for a mesh's elements, from their centroids.
pub struct HemicubeFactors<'a> {
    pub gpu: &'a Gpu,
    pub cube: Hemicube,
    pub mesh: &'a Mesh,
}

impl FormFactors for HemicubeFactors<'_> {
    fn rows(&mut self, elements: &[u32]) -> Result<Vec<Row>, RadiosityError> {
        let pts: Vec<Shooter> = elements
            .iter()
            .map(|&i| {
                let e = &self.mesh.elements[i as usize];
                Shooter {
                    centre: e.centroid,
                    normal: e.normal,
                    leaf: Some(e.leaf),
                }
            })
            .collect();
        Ok(self.cube.rows(self.gpu, &pts)?)
    }

    fn batch(&self) -> usize {
        self.cube.batch()
    }
}

/// Where a solve stands, for progress bars.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Mesh pass (0: the first mesh; adaptive passes follow; the
    /// hierarchy: its refinement round, 1 to 3).
    pub pass: u32,
    pub elements: usize,
    /// The hierarchy's links so far while it refines them (0 otherwise).
    pub links: usize,
    /// Unshot share (shooting), last sweep's change (Jacobi) or the
    /// relative standard error so far (stochastic).
    pub residual: f64,
    /// Share of a fixed amount of work done, where there is one
    /// (stochastic: batches; the hierarchy: its refinement rounds, each
    /// with its sweeps' change toward --max-unshot).
    pub done: Option<f64>,
}

impl Progress {
    /// One line for a progress bar or the window's panel: the pass, the
    /// elements and the residual under the name `solver` gives it.
    pub fn line(&self, solver: Solver) -> String {
        let what = match solver {
            Solver::Shoot => "unshot",
            Solver::Jacobi | Solver::Hierarchical => "change",
            Solver::Stochastic => "std. error",
        };
        // The hierarchy's element count is known only once it is built.
        let elements = if self.elements > 0 {
            format!(" · {} elements", self.elements)
        } else {
            String::new()
        };
        if self.links > 0 {
            return format!("pass {} · refining · {} links", self.pass, self.links);
        }
        format!(
            "pass {}{elements} · {what} {:.2e}",
            self.pass, self.residual
        )
    }
}

/// A solved scene.
#[derive(Debug)]
pub struct Solved {
    pub mesh: Mesh,
    pub solution: Solution,
    /// Element count of each mesh pass.
    pub passes: Vec<usize>,
    /// What discontinuity meshing found (`--mesh discontinuity`).
    pub cuts: Option<discontinuity::Found>,
}

impl Solved {
    /// The display's value per element: the incident radiance, with the
    /// ambient term where light arrived.
    pub fn display_incident(&self) -> Vec<Vec3> {
        solve::with_ambient(&self.solution.incident, self.solution.ambient)
    }
}

/// The solution so far, for a live display (`bounce view --radiosity`):
/// the mesh and the display's value per element (as
/// [`Solved::display_incident`]).
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub mesh: Arc<Mesh>,
    pub incident: Vec<Vec3>,
}

/// Makes the [`Snapshot`] of a solve in progress when called; it costs
/// O(elements), so a watcher calls it only as often as it draws. `None`
/// while the hierarchy refines its links (a report with
/// [`Progress::links`] > 0): the solution has not moved since the last
/// sweep's look.
pub type Peek<'a> = &'a dyn Fn() -> Option<Snapshot>;

/// Meshes `world`, solves, and re-meshes adaptively `options.adaptive`
/// times (each pass solved afresh on the refined mesh).
pub fn solve(
    gpu: &Gpu,
    world: &World,
    bvh: &Bvh,
    options: &Options,
    progress: &mut dyn FnMut(Progress),
) -> Result<Solved, RadiosityError> {
    solve_watched(gpu, world, bvh, options, &mut |p, _| {
        progress(p);
        true
    })
}

/// [`solve`], with a look at the solution so far beside each report.
/// `progress` returns false to stop the solve: it then ends with
/// [`RadiosityError::Stopped`] at its next report.
pub fn solve_watched(
    gpu: &Gpu,
    world: &World,
    bvh: &Bvh,
    options: &Options,
    progress: &mut dyn FnMut(Progress, Peek<'_>) -> bool,
) -> Result<Solved, RadiosityError> {
    options.validate()?;
    // Whether the caller wants the solve to go on.
    let go = std::cell::Cell::new(true);
    let mut progress = |p: Progress, peek: Peek<'_>| {
        go.set(progress(p, peek));
        go.get()
    };
    let size = options
        .element_size
        .unwrap_or_else(|| mesh::size_for_count(world, options.elements));
    if options.solver == Solver::Hierarchical {
        let refine = hierarchical::Refine {
            link_error: options.link_error,
            min_edge: size,
            tolerance: options.max_unshot,
            iterations: options.iterations,
            push_pull: true,
            cluster_above: hierarchical::CLUSTER_ABOVE,
        };
        // Each round's share of the bar: its refinement, then its sweeps'
        // change on a log scale down to --max-unshot.
        let floor = options.max_unshot.max(1e-12).ln();
        let (mesh, solution) = hierarchical::solve(world, bvh, refine, &mut |step, peek| {
            let (pass, links, residual, within) = match step {
                hierarchical::Step::Refining { round, links } => (round, links, 0.0, 0.0),
                hierarchical::Step::Sweep { round, change } => {
                    let within = if change > 0.0 {
                        (change.ln() / floor).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    (round, 0, change, within)
                }
            };
            let p = Progress {
                pass: pass as u32,
                elements: 0,
                links,
                residual,
                done: Some(((pass - 1) as f64 + within) / hierarchical::ROUNDS as f64),
            };
            progress(p, peek)
        })?;
        if !go.get() {
            return Err(RadiosityError::Stopped);
        }
        return Ok(Solved {
            passes: vec![mesh.elements.len()],
            mesh,
            solution,
            cuts: None,
        });
    }
    let (first, cuts) = match options.mesh {
        MeshKind::Discontinuity => {
            // The uniform mesh's count for the same request (its nearest
            // step to --elements), so that --mesh changes where the
            // elements go, not how many there are.
            let n = mesh::count_at(world, size);
            let (m, found) = discontinuity::mesh(world, bvh, n, true)?;
            (m, Some(found))
        }
        _ => (Mesh::uniform(world, size)?, None),
    };
    let mut mesh = Arc::new(first);
    let mut passes = Vec::new();
    let mut pass = 0;
    loop {
        passes.push(mesh.elements.len());
        let direct = solve::direct(world, bvh, &mesh);
        let elements = mesh.elements.len();
        let mut batch = 0u64;
        let shown = mesh.clone();
        let mut report = |residual, incident: &dyn Fn() -> Vec<Vec3>| {
            batch += 1;
            let p = Progress {
                pass,
                elements,
                links: 0,
                residual,
                done: (options.solver == Solver::Stochastic)
                    .then(|| batch as f64 / stochastic::BATCHES as f64),
            };
            let peek = || {
                Some(Snapshot {
                    mesh: shown.clone(),
                    incident: incident(),
                })
            };
            progress(p, &peek)
        };
        let hemicube = || -> Result<HemicubeFactors, RadiosityError> {
            let cube = Hemicube::new(gpu, &mesh.drawn(), mesh.elements.len(), options.hemicube)?;
            Ok(HemicubeFactors {
                gpu,
                cube,
                mesh: &mesh,
            })
        };
        let solution = match options.solver {
            Solver::Shoot => solve::shoot(
                &mesh,
                &direct,
                &mut hemicube()?,
                options.stop(),
                &mut report,
            )?,
            Solver::Jacobi => {
                if elements > JACOBI_MAX {
                    return Err(RadiosityError::TooBigForJacobi(elements));
                }
                let all: Vec<u32> = (0..elements as u32).collect();
                let rows = hemicube()?.rows(&all)?;
                solve::jacobi(&mesh, &direct, &rows, options.stop(), &mut report)
            }
            Solver::Hierarchical => unreachable!("solved above"),
            Solver::Stochastic => stochastic::random_walk(
                world,
                bvh,
                &mesh,
                &direct,
                stochastic::Walk {
                    particles: options.particles,
                    seed: options.seed,
                    reflect: true,
                },
                &mut report,
            ),
        };
        if !go.get() {
            return Err(RadiosityError::Stopped);
        }
        let split = (pass < options.passes())
            .then(|| steep(&mesh, &solution.radiosity, options.gradient))
            .filter(|split| split.iter().any(|&s| s));
        let Some(split) = split else {
            // The last look's handle goes first, so the mesh is ours alone.
            drop(shown);
            return Ok(Solved {
                mesh: Arc::try_unwrap(mesh).unwrap_or_else(|m| (*m).clone()),
                solution,
                passes,
                cuts,
            });
        };
        mesh = Arc::new(mesh.refine(world, &split)?);
        pass += 1;
    }
}

/// Leaves to split: an element whose radiosity differs from the Gouraud
/// value at one of its corners by more than `gradient` × the mean
/// radiosity (luminance, area-weighted over the lit elements).
pub fn steep(mesh: &Mesh, b: &[Vec3], gradient: f32) -> Vec<bool> {
    let lum = |v: Vec3| v.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let (mut s, mut a) = (0.0f64, 0.0f64);
    for (e, v) in mesh.elements.iter().zip(b) {
        if lum(*v) > 0.0 {
            s += (lum(*v) * e.area) as f64;
            a += e.area as f64;
        }
    }
    let mean = if a > 0.0 { (s / a) as f32 } else { 0.0 };
    let at = mesh.vertex_values(b);
    let mut split = vec![false; mesh.leaves.len()];
    for (e, v) in mesh.elements.iter().zip(b) {
        let d = e
            .vertices
            .iter()
            .map(|&k| (lum(at[k as usize]) - lum(*v)).abs())
            .fold(0.0f32, f32::max);
        if d > gradient * mean {
            split[e.leaf as usize] = true;
        }
    }
    split
}
