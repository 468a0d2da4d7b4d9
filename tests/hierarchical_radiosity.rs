//! The hierarchical radiosity solver (`src/radiosity/hierarchical.rs`): the
//! furnace, the Cornell box against the path tracer, and the links' growth.
//! Every bound is a measured value with margin; each test says which
//! mutation it was checked to catch.

mod common;

use bounce::radiosity::hierarchical::{self, Refine};
use bounce::radiosity::{self, Options, Solver, display::Display};
use bounce::scene::generate;
use glam::Vec3;

fn refine(world: &bounce::scene::World, elements: usize, link_error: f64) -> Refine {
    Refine {
        link_error,
        min_edge: radiosity::mesh::size_for_count(world, elements),
        tolerance: 1e-5,
        iterations: 10_000,
        push_pull: true,
    }
}

/// The furnace: a closed cube of albedo ρ = 0.6 emitting E = 0.5 inside
/// has B = E / (1 − ρ) = 1.25 everywhere. Gathering makes that exact only
/// if every receiver's links, its own and its ancestors', sum to 1, so the
/// figure is the error of the estimated form factors where the refinement
/// left them: the area-weighted mean within 0.1 %, every element within
/// 0.5 %, and the books' escaped share (what the links do not carry, in a
/// scene nothing escapes) within 0.1 % (issue 31's power balance).
/// Measured (--link-error 10⁻⁴, 2 000 elements' finest level, the Gauss
/// points of `links::quadrature`): 1 536 elements, 363 k links, mean off by
/// 2.3·10⁻⁶, worst element 0.001, escaped −4.2·10⁻⁶. Mutation: the
/// leaf's Hammersley points instead (the rule before) give 6.6·10⁻⁴,
/// 0.017 and −1.1·10⁻³, and fail. (With the Gauss rule, 4 points for
/// every near pair still pass: the refinement takes the nearest pairs to
/// the finest level, where they get 64.)
/// (The push-pull left out moves the furnace's mean by only 4·10⁻³ at this
/// refinement, since most links end at leaves; the Cornell box test
/// catches that one.)
#[test]
fn furnace_by_hierarchy_is_emission_over_one_minus_albedo() {
    let (rho, e) = (0.6, 0.5);
    let world = common::scene_from(&generate::furnace(rho, e)).world(0.0);
    let bvh = world.bvh();
    let (mesh, sol) =
        hierarchical::solve(&world, &bvh, refine(&world, 2000, 1e-4), &mut |_, _| true).unwrap();
    let want = e / (1.0 - rho);
    let (mut sum, mut area, mut worst) = (0.0f64, 0.0f64, 0.0f32);
    for (k, el) in mesh.elements.iter().enumerate().step_by(2) {
        let b = sol.radiosity[k];
        sum += b.x as f64 * el.area as f64;
        area += el.area as f64;
        worst = worst.max(((b - Vec3::splat(want)).abs() / want).max_element());
    }
    let mean = (sum / area / want as f64 - 1.0).abs();
    let escaped = sol.escaped / sol.injected;
    eprintln!(
        "furnace, hierarchy: {} elements, {} links, mean off by {mean:.2e}, worst element {worst:.3}, escaped {escaped:.2e}",
        mesh.elements.len(),
        sol.links
    );
    assert!(mean < 1e-3, "mean off by {mean}");
    assert!(worst < 5e-3, "worst element {worst}");
    assert!(escaped.abs() < 1e-3, "escaped {escaped}");
}

/// The Cornell box against the path tracer (pixel centres, 48², 512 spp),
/// through `radiosity::solve` as `bounce radiosity --solver hierarchical`
/// runs it (defaults, 2 400 elements' finest level): relMSE below 0.025
/// and the energy within 2 %; the hierarchy without its push-pull is run
/// beside it and must fail, so the test shows its own power. Measured:
/// 2 704 elements, 558 k links, relMSE 0.0169, energy 0.998; without
/// push-pull relMSE 0.041, energy 0.947. Mutation: visibility as "any ray
/// arrived" instead of the kernel-weighted share of the rays (relMSE
/// 0.071, energy 1.051).
#[test]
fn hierarchy_matches_the_path_tracer_on_the_cornell_box() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    let size = 48;
    let reference = common::reference_centres(&world, &bvh, size, 512, 3);
    let o = Options {
        elements: 2400,
        solver: Solver::Hierarchical,
        ..Options::default()
    };
    let solved = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {}).unwrap();
    let camera = world.camera(None);
    let show = |solved: &radiosity::Solved| {
        Display::new(&gpu, &scene, &world, solved)
            .unwrap()
            .render(&gpu, &camera, (size, size))
            .unwrap()
    };
    let img = show(&solved);
    let err = bounce::metrics::relmse(&img, &reference).unwrap();
    let energy = img.mean() / reference.mean();
    eprintln!(
        "Cornell box, hierarchy: {} elements, {} links, relMSE {err:.4}, energy {energy:.4}",
        solved.mesh.elements.len(),
        solved.solution.links
    );
    assert!(err < 0.025, "relMSE {err}");
    assert!((energy - 1.0).abs() < 0.02, "energy {energy}");
    let mut r = refine(&world, 2400, o.link_error);
    r.tolerance = o.max_unshot;
    r.push_pull = false;
    let (mesh, solution) = hierarchical::solve(&world, &bvh, r, &mut |_, _| true).unwrap();
    let flat = radiosity::Solved {
        mesh,
        solution,
        passes: vec![],
    };
    let img = show(&flat);
    let err_flat = bounce::metrics::relmse(&img, &reference).unwrap();
    let energy_flat = img.mean() / reference.mean();
    eprintln!(
        "Cornell box, hierarchy without push-pull: relMSE {err_flat:.4}, energy {energy_flat:.4}"
    );
    assert!(
        err_flat > 0.025 || (energy_flat - 1.0).abs() > 0.02,
        "the test cannot tell a hierarchy without push-pull: relMSE {err_flat}, energy {energy_flat}"
    );
}
