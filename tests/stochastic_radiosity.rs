//! The stochastic radiosity solver (`src/radiosity/stochastic.rs`): the
//! furnace with its error bars, the power books, the Cornell box against
//! the path tracer, and seeding. Every bound is a measured value with
//! margin; each test says which mutation it was checked to catch.

mod common;

use bounce::radiosity::mesh::Mesh;
use bounce::radiosity::stochastic::{Walk, random_walk};
use bounce::radiosity::{self, Options, Solver, display::Display};
use bounce::scene::generate;
use glam::Vec3;

fn walk(particles: u64, seed: u64) -> Walk {
    Walk {
        particles,
        seed,
        reflect: true,
    }
}

fn solve(world: &bounce::scene::World, mesh: &Mesh, w: Walk) -> radiosity::Solution {
    let bvh = world.bvh();
    let direct = radiosity::solve::direct(world, &bvh, mesh);
    random_walk(world, &bvh, mesh, &direct, w, &mut |_, _| true)
}

/// The furnace: a closed cube of albedo ρ = 0.6 emitting E = 0.5 inside
/// has B = E / (1 − ρ) = 1.25 on every element. On an irregular mesh
/// (every third leaf split once more; areas differ fourfold) the walk is
/// unbiased and its error bars are honest:
/// - the area-weighted mean of B is within 0.2 % (the total power is
///   booked exactly per walk, so only the split between elements is noisy);
/// - the errors in units of each element's own standard error have an RMS
///   near 1 (16 batches: a t-distribution with 15 degrees of freedom, RMS
///   1.07), and about 94 % lie within 2.
///
/// Measured (1 M particles, 1 536 inner elements): mean 1.7·10⁻⁴, RMS z
/// 1.06, 94.4 % within 2, worst element 7.7 %. Mutations, each run: no
/// reflection (B = E + ρE = 0.8: mean off by 0.36, RMS z 42); the
/// standard error of one batch instead of the mean's (RMS z 0.285, 100 %
/// within 2); the scores divided by the area twice (mean off by 38).
#[test]
fn furnace_by_random_walk_is_unbiased_with_honest_error_bars() {
    let (rho, e) = (0.6, 0.5);
    let world = common::scene_from(&generate::furnace(rho, e)).world(0.0);
    let coarse = Mesh::uniform(&world, 0.5).unwrap();
    let split: Vec<bool> = (0..coarse.leaves.len()).map(|k| k % 3 == 0).collect();
    let mesh = coarse.refine(&world, &split).unwrap();
    let sol = solve(&world, &mesh, walk(1 << 20, 1));
    let want = e / (1.0 - rho);
    let (mut sum, mut area, mut z2, mut within, mut n, mut worst) =
        (0.0f64, 0.0f64, 0.0f64, 0usize, 0usize, 0.0f32);
    for (k, el) in mesh.elements.iter().enumerate().step_by(2) {
        let b = sol.radiosity[k];
        let se = sol.std_error[k];
        sum += b.x as f64 * el.area as f64;
        area += el.area as f64;
        worst = worst.max(((b - Vec3::splat(want)).abs() / want).max_element());
        for c in 0..3 {
            let z = ((b[c] - want) / se[c]) as f64;
            z2 += z * z;
            within += usize::from(z.abs() <= 2.0);
            n += 1;
        }
    }
    let mean = (sum / area / want as f64 - 1.0).abs();
    let rms = (z2 / n as f64).sqrt();
    let share = within as f64 / n as f64;
    eprintln!(
        "furnace, random walk: {} inner elements, mean off by {mean:.1e}, RMS z {rms:.3}, {:.1} % within 2σ, worst element {worst:.3}",
        n / 3,
        100.0 * share
    );
    assert!(mean < 2e-3, "mean off by {mean}");
    assert!((0.85..1.3).contains(&rms), "RMS z {rms}");
    assert!((0.88..0.99).contains(&share), "{share} within 2σ");
}

/// Power in the open Cornell box: injected = absorbed + escaped + lost to
/// rounding (the books are kept per walk), nothing lost (every hit finds
/// its element), and the estimate agrees with the books: Σ (1 − ρ) H A +
/// escaped = injected within 0.3 % (the noise of 1 M particles). The
/// escaped share matches progressive shooting's on the same mesh (0.306)
/// within 1 %. Measured: books 4·10⁻⁹, estimate 1.6·10⁻⁴, escaped 0.3062.
/// Mutations, each run: escaped booked as 0 (books off by 0.31); the
/// scores divided by the area twice (estimate off by 120); no reflection
/// (estimate off by 0.43).
#[test]
fn random_walk_conserves_power() {
    let world = common::scene_from(&generate::cornell_box(false, false)).world(0.0);
    let mesh = Mesh::uniform(&world, radiosity::mesh::size_for_count(&world, 800)).unwrap();
    let s = solve(&world, &mesh, walk(1 << 20, 2));
    let books = (s.absorbed + s.escaped + s.left - s.injected).abs() / s.injected;
    let estimate: f64 = mesh
        .elements
        .iter()
        .zip(&s.incident)
        .map(|(e, h)| {
            let a = (Vec3::ONE - e.albedo) * *h;
            (a.x + a.y + a.z) as f64 * e.area as f64
        })
        .sum::<f64>()
        + s.escaped;
    let gap = (estimate - s.injected).abs() / s.injected;
    let escaped = s.escaped / s.injected;
    eprintln!(
        "random walk power: books {books:.1e}, estimate {gap:.1e}, escaped {escaped:.4}, lost {:.1e}",
        s.left / s.injected
    );
    assert!(books < 1e-6, "books off by {books}");
    assert!(s.left == 0.0, "lost {}", s.left);
    assert!(gap < 3e-3, "estimate off by {gap}");
    assert!((escaped - 0.306).abs() < 0.01, "escaped {escaped}");
}

/// The Cornell box against the path tracer (pixel centres, 48², 512 spp),
/// through `radiosity::solve` as `bounce radiosity --solver stochastic`
/// runs it: relMSE below 0.011 and the energy within 2 %. The walk without
/// reflection is run beside it and must fail both, so the test shows its
/// own power. Measured at 2 400 elements, 2 M particles: relMSE 0.0055,
/// energy 0.998; without reflection relMSE 0.173, energy 0.791 (0.0156 and
/// 0.168 before the display took the direct light at the vertices,
/// `nodal`). Mutation:
/// the scores divided by the area twice (relMSE 3·10⁵).
#[test]
fn random_walk_matches_the_path_tracer_on_the_cornell_box() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    let size = 48;
    let reference = common::reference_centres(&world, &bvh, size, 512, 3);
    let o = Options {
        elements: 2400,
        solver: Solver::Stochastic,
        particles: 2 << 20,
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
    eprintln!("Cornell box, random walk: relMSE {err:.4}, energy {energy:.4}");
    assert!(err < 0.011, "relMSE {err}");
    assert!((energy - 1.0).abs() < 0.02, "energy {energy}");
    let direct = radiosity::solve::direct(&world, &bvh, &solved.mesh);
    let mut w = walk(o.particles, o.seed);
    w.reflect = false;
    let flat = radiosity::Solved {
        solution: random_walk(&world, &bvh, &solved.mesh, &direct, w, &mut |_, _| true),
        mesh: solved.mesh.clone(),
        passes: vec![],
        cuts: None,
    };
    let img = show(&flat);
    let err = bounce::metrics::relmse(&img, &reference).unwrap();
    let energy = img.mean() / reference.mean();
    eprintln!("Cornell box, walk without reflection: relMSE {err:.4}, energy {energy:.4}");
    assert!(
        err > 0.02 && (energy - 1.0).abs() > 0.02,
        "the test cannot tell a walk without reflection: relMSE {err}, energy {energy}"
    );
}

/// One seed, one solution, bit for bit (the landings are added in particle
/// order, whatever the threads do); another seed, another one. Mutation:
/// the seed left out of the particles' streams fails it.
#[test]
fn random_walk_is_seeded() {
    let world = common::scene_from(&generate::cornell_box(false, false)).world(0.0);
    let mesh = Mesh::uniform(&world, radiosity::mesh::size_for_count(&world, 400)).unwrap();
    let a = solve(&world, &mesh, walk(100_000, 5));
    let b = solve(&world, &mesh, walk(100_000, 5));
    let c = solve(&world, &mesh, walk(100_000, 6));
    assert!(a.radiosity == b.radiosity && a.std_error == b.std_error);
    assert!(a.radiosity != c.radiosity);
}
