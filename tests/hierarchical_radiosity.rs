//! The hierarchical radiosity solver (`src/radiosity/hierarchical/`): the
//! furnace, the Cornell box against the path tracer, and the links
//! started from clusters (a tiled furnace, two tiled rooms behind a
//! doorway).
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
        cluster_above: hierarchical::CLUSTER_ABOVE,
    }
}

/// A furnace solve's errors against its B = `want` everywhere: the
/// area-weighted mean's, the worst front side's, and the books' escaped
/// share.
fn furnace_errors(
    mesh: &radiosity::mesh::Mesh,
    sol: &radiosity::solve::Solution,
    want: f32,
) -> (f64, f32, f64) {
    let (mut sum, mut area, mut worst) = (0.0f64, 0.0f64, 0.0f32);
    for (k, el) in mesh.elements.iter().enumerate().step_by(2) {
        let b = sol.radiosity[k];
        sum += b.x as f64 * el.area as f64;
        area += el.area as f64;
        worst = worst.max(((b - Vec3::splat(want)).abs() / want).max_element());
    }
    let mean = (sum / area / want as f64 - 1.0).abs();
    (mean, worst, sol.escaped / sol.injected)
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
    let (mean, worst, escaped) = furnace_errors(&mesh, &sol, e / (1.0 - rho));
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
/// runs it (defaults, 2 400 elements' finest level): relMSE below 0.012
/// and the energy within 2 %; the hierarchy without its push-pull is run
/// beside it and must fail, so the test shows its own power. Measured:
/// 2 704 elements, 570 k links, relMSE 0.0060, energy 0.998; without
/// push-pull relMSE 0.033, energy 0.948 (0.0169 and 0.041 before the
/// display took the direct light at the vertices, `nodal`). Mutation: visibility as "any ray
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
    assert!(err < 0.012, "relMSE {err}");
    assert!((energy - 1.0).abs() < 0.02, "energy {energy}");
    let mut r = refine(&world, 2400, o.link_error);
    r.tolerance = o.max_unshot;
    r.push_pull = false;
    let (mesh, solution) = hierarchical::solve(&world, &bvh, r, &mut |_, _| true).unwrap();
    let flat = radiosity::Solved {
        mesh,
        solution,
        passes: vec![],
        cuts: None,
    };
    let img = show(&flat);
    let err_flat = bounce::metrics::relmse(&img, &reference).unwrap();
    let energy_flat = img.mean() / reference.mean();
    eprintln!(
        "Cornell box, hierarchy without push-pull: relMSE {err_flat:.4}, energy {energy_flat:.4}"
    );
    assert!(
        err_flat > 0.012 || (energy_flat - 1.0).abs() > 0.02,
        "the test cannot tell a hierarchy without push-pull: relMSE {err_flat}, energy {energy_flat}"
    );
}

/// The furnace again, its faces cut into 8 × 8 tiles (768 triangles) and
/// its links started from clusters (`cluster_above` 0): the cluster links'
/// separable far field, calibrated per link by 32 point pairs, must keep
/// the mean within 0.1 %, every element within 6 % and the books within
/// 0.1 % (issue 31's power balance). Measured (--link-error 10⁻⁴, 2 000
/// elements' finest level): 1 536 elements, 88 k links against 492 k
/// without clusters, mean off by 1.5·10⁻⁴, worst element 0.037, escaped
/// −2.3·10⁻⁴ (without clusters 5·10⁻⁶, 0.000, 7·10⁻⁷: the far field's
/// spread among a receiver's triangles is the worst element). With the
/// pairs' points on each triangle taken in the order of its pick (not
/// scrambled) the books were 1.1·10⁻³ out. Mutations: the calibration left
/// out (the centres' far field alone) gives a mean 4.3 % high and −7.2 %
/// escaped; the cluster links' light left out of the gather a mean 51 %
/// low and 86 % escaped; both fail.
#[test]
fn furnace_by_clusters_keeps_its_balance() {
    let (rho, e) = (0.6, 0.5);
    let world = common::scene_from(&generate::furnace_tiled(rho, e, 8)).world(0.0);
    let bvh = world.bvh();
    let mut r = refine(&world, 2000, 1e-4);
    r.cluster_above = 0;
    let (mesh, sol) = hierarchical::solve(&world, &bvh, r, &mut |_, _| true).unwrap();
    let (mean, worst, escaped) = furnace_errors(&mesh, &sol, e / (1.0 - rho));
    eprintln!(
        "tiled furnace, clusters: {} elements, {} links, mean off by {mean:.2e}, worst element {worst:.3}, escaped {escaped:.2e}",
        mesh.elements.len(),
        sol.links
    );
    assert!(mean < 1e-3, "mean off by {mean}");
    assert!(worst < 0.06, "worst element {worst}");
    assert!(escaped.abs() < 1e-3, "escaped {escaped}");
}

/// Two rooms, 2 × 2 × 2 m each, side by side, every surface tiled in
/// `tile`-metre quads, with a thin wall between them (one plane, two
/// sides) and a 0.5 × 1 m doorway in it; a 0.5 m square of the first
/// room's ceiling emits. The second room sees the light only through the
/// doorway.
fn tiled_rooms(tile: f32) -> bounce::scene::Scene {
    use bounce::scene::generate::Builder;
    let mut b = Builder::default();
    let grey = b.material("grey", Vec3::splat(0.6), Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::splat(0.6), Vec3::splat(20.0));
    let v = Vec3::new;
    // Tiles of the axis-aligned rectangle from `lo` to `hi` (flat in one
    // axis), kept where `keep` says, each facing `towards`.
    let tiles =
        |b: &mut Builder, lo: Vec3, hi: Vec3, towards: Vec3, keep: &dyn Fn(Vec3) -> bool| {
            let flat = (hi - lo).abs().min_position();
            let (u, w) = ((flat + 1) % 3, (flat + 2) % 3);
            let (nu, nw) = (
                ((hi[u] - lo[u]) / tile).round().max(1.0) as usize,
                ((hi[w] - lo[w]) / tile).round().max(1.0) as usize,
            );
            for i in 0..nu {
                for j in 0..nw {
                    let at = |a: usize, c: usize| {
                        let mut p = lo;
                        p[u] = lo[u] + (hi[u] - lo[u]) * a as f32 / nu as f32;
                        p[w] = lo[w] + (hi[w] - lo[w]) * c as f32 / nw as f32;
                        p
                    };
                    let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                    if keep((q[0] + q[2]) / 2.0) {
                        b.quad(q, towards);
                    }
                }
            }
        };
    let inside = v(2.0, 1.0, 1.0);
    let all = |_: Vec3| true;
    let lit = |c: Vec3| (c.x - 1.0).abs() < 0.25 && (c.z - 1.0).abs() < 0.25;
    let door = |c: Vec3| (c.z - 1.0).abs() < 0.25 && c.y < 1.0;
    for (lo, hi) in [
        (v(0.0, 0.0, 0.0), v(4.0, 0.0, 2.0)),
        (v(0.0, 0.0, 0.0), v(4.0, 2.0, 0.0)),
        (v(0.0, 0.0, 2.0), v(4.0, 2.0, 2.0)),
        (v(0.0, 0.0, 0.0), v(0.0, 2.0, 2.0)),
        (v(4.0, 0.0, 0.0), v(4.0, 2.0, 2.0)),
    ] {
        tiles(&mut b, lo, hi, inside, &all);
    }
    let ceiling = (v(0.0, 2.0, 0.0), v(4.0, 2.0, 2.0));
    tiles(&mut b, ceiling.0, ceiling.1, inside, &|c| !lit(c));
    tiles(
        &mut b,
        v(2.0, 0.0, 0.0),
        v(2.0, 2.0, 2.0),
        v(0.0, 1.0, 1.0),
        &|c| !door(c),
    );
    let walls = b.finish_mesh(grey);
    tiles(&mut b, ceiling.0, ceiling.1, inside, &lit);
    let lamp_mesh = b.finish_mesh(lamp);
    let n1 = b.node(serde_json::json!({ "mesh": walls }));
    let n2 = b.node(serde_json::json!({ "mesh": lamp_mesh }));
    let cam = b.camera(1.2, v(3.5, 1.0, 1.0), glam::Quat::from_rotation_y(-1.2));
    common::scene_from(&b.finish(&[n1, n2, cam]))
}

/// The area-weighted mean radiosity of the sides in the second room of
/// `tiled_rooms` (x > 0 once the loader has centred the scene, and the
/// wall's side facing +x), and in the first.
fn room_means(mesh: &radiosity::mesh::Mesh, b: &[Vec3]) -> (f64, f64) {
    let (mut sums, mut areas) = ([0.0f64; 2], [0.0f64; 2]);
    for (el, b) in mesh.elements.iter().zip(b) {
        let second = el.centroid.x > 1e-3 || (el.centroid.x > -1e-3 && el.normal.x > 0.0);
        let k = second as usize;
        sums[k] += (b.x + b.y + b.z) as f64 / 3.0 * el.area as f64;
        areas[k] += el.area as f64;
    }
    (sums[1] / areas[1], sums[0] / areas[0])
}

/// Clusters against the pairs where visibility decides: `tiled_rooms`
/// (1 392 triangles), the second room lit only through the doorway, solved
/// with the links started from clusters (`cluster_above` 0) and from every
/// pair of triangles, --link-error 10⁻⁵. The second room's mean radiosity
/// must agree within 8 % and the first's within 1 %, with the books within
/// 0.1 %. Measured: second room 0.00883 against 0.00863 (+2.3 %), first
/// 0.2786 against 0.2787, escaped −2.4·10⁻⁴; 534 k links against 1 049 k.
/// (At 10⁻⁴ the second room was 14 % bright while unsure cluster links
/// stopped at a tenth of the limit, as element links do, and is 4 % bright
/// at `clusters::UNSURE`'s hundredth: a dim room takes its light through
/// links each within the error limit, which is a share of the whole
/// scene's power.) Mutations: the cluster links' rays all taken as
/// arriving gives the second room 5.4× its light (0.0464) and fails; the
/// cluster links' light left out of the gather gives 0.0018 and fails; the
/// calibration left out puts the first room 1.5 % low and fails.
#[test]
fn clusters_match_the_pairs_behind_a_doorway() {
    let scene = tiled_rooms(0.25);
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    let solve = |above: usize| {
        let mut r = refine(&world, 4000, 1e-5);
        r.cluster_above = above;
        let (mesh, sol) = hierarchical::solve(&world, &bvh, r, &mut |_, _| true).unwrap();
        let (second, first) = room_means(&mesh, &sol.radiosity);
        eprintln!(
            "tiled rooms, {}: {} elements, {} links, second room {second:.5}, first {first:.5}, escaped {:.2e}",
            if above == 0 { "clusters" } else { "pairs" },
            mesh.elements.len(),
            sol.links,
            sol.escaped / sol.injected
        );
        (second, first, sol.escaped / sol.injected)
    };
    let (second, first, _) = solve(usize::MAX);
    let (second_c, first_c, escaped) = solve(0);
    assert!(
        (second_c / second - 1.0).abs() < 0.08,
        "second room {second_c} against {second}"
    );
    assert!(
        (first_c / first - 1.0).abs() < 0.01,
        "first room {first_c} against {first}"
    );
    assert!(escaped.abs() < 1e-3, "escaped {escaped}");
}
