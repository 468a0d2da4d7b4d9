//! Classical radiosity (`src/radiosity/`): hemicube form factors against
//! analytic values, reciprocity, the furnace, the power books, and the
//! Cornell box against the path tracer, improving as the elements shrink.
//! Every bound is a measured value with margin; each test says which
//! mutation it was checked to catch.

mod common;

use bounce::radiosity::hemicube::{Hemicube, Row, Shooter};
use bounce::radiosity::mesh::Mesh;
use bounce::radiosity::{self, MeshKind, Options, Solver, display::Display};
use bounce::scene::generate::{self, Builder};
use glam::{Quat, Vec3};

/// F from the points to the elements in `ids` (a row's sum over them),
/// averaged over the points.
fn mean_factor(rows: &[Row], ids: &[u32]) -> f64 {
    let total: f64 = rows
        .iter()
        .map(|r| {
            r.iter()
                .filter(|(j, _)| ids.contains(j))
                .map(|&(_, f)| f as f64)
                .sum::<f64>()
        })
        .sum();
    total / rows.len() as f64
}

/// An n × n grid of cell centres on the unit square [0,1]² at z = 0,
/// facing +z.
fn grid(n: usize) -> Vec<Shooter> {
    (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let p = Vec3::new(
                (i as f32 + 0.5) / n as f32,
                (j as f32 + 0.5) / n as f32,
                0.0,
            );
            Shooter {
                centre: p,
                normal: Vec3::Z,
                leaf: None,
            }
        })
        .collect()
}

/// The two triangles of the quad a, b, c, d, wound so that their
/// geometric normal points to `towards` (their front elements face it).
fn quad(q: [Vec3; 4], towards: Vec3) -> Vec<[Vec3; 3]> {
    let t = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
    let n = (q[1] - q[0]).cross(q[2] - q[0]);
    if n.dot(towards - q[0]) >= 0.0 {
        t.to_vec()
    } else {
        t.iter().map(|t| [t[0], t[2], t[1]]).collect()
    }
}

/// Triangles as leaves 0, 1, 2, … (front ids 2k).
fn leaves(t: &[[Vec3; 3]]) -> Vec<(u32, [Vec3; 3])> {
    t.iter().enumerate().map(|(k, t)| (k as u32, *t)).collect()
}

/// Hemicube form factors within their discretisation error of the
/// analytic values: differential area to a coaxial disc (a 64-gon,
/// F = r²/(h² + r²) = 0.5 with r = h, less the polygon's 0.16 %), parallel
/// unit squares a unit apart (0.19982) and perpendicular unit squares on a
/// common edge (0.20004), the last two averaged over an 8 × 8 grid of
/// shooters. Each receiver is fronted towards the shooter, so the front ids
/// (even) must collect the factor: this also checks the front/back sides.
/// Measured at R = 128: disc 0.50014 (error 5.4·10⁻⁴), parallel 0.20030
/// (4.8·10⁻⁴), perpendicular 0.20000 (4·10⁻⁵); the bound is 0.002 each.
/// Mutations: the delta form factors without their cosine terms
/// (ΔF = ΔA / π, normalised) give 0.262, 0.083 and 0.231: all three fail;
/// front and back ids swapped in the shader give 0.
#[test]
fn hemicube_form_factors_match_analytic_values() {
    let gpu = common::gpu();
    // Disc: centre (0, 0, 1), radius 1, facing down; the shooter at origin.
    let n = 64;
    let disc: Vec<[Vec3; 3]> = (0..n)
        .map(|k| {
            let a = |k: usize| 2.0 * std::f32::consts::PI * k as f32 / n as f32;
            let p = |k: usize| Vec3::new(a(k).cos(), a(k).sin(), 1.0);
            [Vec3::Z, p(k + 1), p(k)]
        })
        .collect();
    let polygon =
        0.5 * (n as f64 / std::f64::consts::PI) * (2.0 * std::f64::consts::PI / n as f64).sin();
    let want = polygon / (1.0 + polygon);
    let cube = Hemicube::new(&gpu, &leaves(&disc), 2 * disc.len(), 128).unwrap();
    let rows = cube
        .rows(
            &gpu,
            &[Shooter {
                centre: Vec3::ZERO,
                normal: Vec3::Z,
                leaf: None,
            }],
        )
        .unwrap();
    let fronts: Vec<u32> = (0..n as u32).map(|k| 2 * k).collect();
    let got = mean_factor(&rows, &fronts);
    eprintln!("disc: {got:.5} vs {want:.5}");
    let disc = (got - want).abs();

    // Unit squares above the shooters' unit square: parallel at distance 1,
    // and perpendicular along an edge (both factors by Hottel's formulas).
    let shooters = grid(8);
    let square = |corners: [[f32; 3]; 4], towards: [f32; 3], want: f64, name: &str| {
        let q = quad(corners.map(Vec3::from), Vec3::from(towards));
        let cube = Hemicube::new(&gpu, &leaves(&q), 2 * q.len(), 128).unwrap();
        let got = mean_factor(&cube.rows(&gpu, &shooters).unwrap(), &[0, 2]);
        eprintln!("{name}: {got:.5} vs {want}");
        (got - want).abs()
    };
    const PARALLEL: [[f32; 3]; 4] = [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]];
    const PERPENDICULAR: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]];
    let parallel = square(PARALLEL, [0.5, 0.5, 0.0], 0.199_82, "parallel");
    let perpendicular = square(PERPENDICULAR, [0.5, 0.5, 0.5], 0.200_04, "perpendicular");
    // All three measured before any assertion, so a mutation shows in each.
    assert!(
        disc < 0.002 && parallel < 0.002 && perpendicular < 0.002,
        "errors: disc {disc}, parallel {parallel}, perpendicular {perpendicular}"
    );
}

/// Jacobi against shooting on the Cornell box (relMSE of the two images):
/// measured 2.1·10⁻³, their rows differ by the hemicube's reciprocity error.
const JACOBI_GAP: f64 = 0.005;

/// 24 random parallelograms in a unit cube: skinny triangles of mixed
/// sizes at odd angles.
fn random_scene() -> bounce::scene::Scene {
    let mut b = Builder::default();
    let m = b.material("grey", Vec3::splat(0.5), Vec3::ZERO);
    let mut rng = bounce::sampling::seeded(17);
    let mut r = || bounce::sampling::uniform(&mut rng);
    for _ in 0..24 {
        let o = Vec3::new(r(), r(), r());
        let u = (Vec3::new(r(), r(), r()) - 0.5) * 0.6;
        let v = (Vec3::new(r(), r(), r()) - 0.5) * 0.6;
        b.quad([o, o + u, o + u + v, o + v], o + u.cross(v));
    }
    let node = b.finish_mesh(m);
    let node = b.node(serde_json::json!({ "mesh": node }));
    let cam = b.camera(1.0, Vec3::new(0.5, 0.5, 3.0), Quat::IDENTITY);
    common::scene_from(&b.finish(&[node, cam]))
}

/// Reciprocity, A_i F_ij = A_j F_ji, between the elements of a random
/// scene (24 random parallelograms in a unit cube, split to ~1500
/// elements), for every pair with both factors above 10⁻³ that stands at
/// least four element sizes apart (nearer, the hemicube's point-at-centre
/// approximation is not reciprocal, by design). Measured: median relative
/// gap 0.034, 90th percentile 0.115 over 1217 pairs. Mutation: the delta
/// form factors without their cosine terms give median 0.20 and 90th
/// percentile 0.40 (over 235 pairs): fails.
#[test]
fn hemicube_rows_are_reciprocal_on_a_random_scene() {
    let gpu = common::gpu();
    let scene = random_scene();
    let world = scene.world(0.0);
    let size = radiosity::mesh::size_for_count(&world, 1500);
    let mesh = Mesh::uniform(&world, size).unwrap();
    let cube = Hemicube::new(&gpu, &mesh.drawn(), mesh.elements.len(), 128).unwrap();
    let mut ff = radiosity::HemicubeFactors {
        gpu: &gpu,
        cube,
        mesh: &mesh,
    };
    let all: Vec<u32> = (0..mesh.elements.len() as u32).collect();
    let rows = radiosity::FormFactors::rows(&mut ff, &all).unwrap();
    let f = |i: usize, j: u32| {
        rows[i]
            .binary_search_by_key(&j, |&(k, _)| k)
            .map_or(0.0, |at| rows[i][at].1 as f64)
    };
    let el = &mesh.elements;
    let mut gaps = Vec::new();
    for i in 0..el.len() {
        for &(j, fij) in &rows[i] {
            let ju = j as usize;
            if ju <= i || fij < 1e-3 {
                continue;
            }
            let fji = f(ju, i as u32);
            let apart = el[i].centroid.distance(el[ju].centroid) > 4.0 * size;
            if fji < 1e-3 || !apart {
                continue;
            }
            let (a, b) = (el[i].area as f64 * fij as f64, el[ju].area as f64 * fji);
            gaps.push((a - b).abs() / a.max(b));
        }
    }
    gaps.sort_by(f64::total_cmp);
    assert!(gaps.len() > 200, "only {} pairs", gaps.len());
    let median = gaps[gaps.len() / 2];
    let p90 = gaps[gaps.len() * 9 / 10];
    eprintln!(
        "reciprocity: median {median:.4}, p90 {p90:.4} over {} pairs",
        gaps.len()
    );
    assert!(
        median < 0.06 && p90 < 0.2,
        "median {median}, p90 {p90} over {} pairs",
        gaps.len()
    );
}

fn furnace_world(rho: f32, emission: f32) -> bounce::scene::World {
    common::scene_from(&generate::furnace(rho, emission)).world(0.0)
}

/// Shoots (or, with `rows`, gathers by Jacobi) on `mesh` at hemicube
/// resolution 64 until 10⁻⁶ is left.
fn solve_on(
    gpu: &bounce::gpu::Gpu,
    world: &bounce::scene::World,
    mesh: &Mesh,
    jacobi: bool,
) -> radiosity::Solution {
    let bvh = world.bvh();
    let direct = radiosity::solve::direct(world, &bvh, mesh);
    let cube = Hemicube::new(gpu, &mesh.drawn(), mesh.elements.len(), 64).unwrap();
    let mut ff = radiosity::HemicubeFactors { gpu, cube, mesh };
    let stop = radiosity::Stop {
        tolerance: 1e-6,
        iterations: 1_000_000,
    };
    if jacobi {
        let all: Vec<u32> = (0..mesh.elements.len() as u32).collect();
        let rows = radiosity::FormFactors::rows(&mut ff, &all).unwrap();
        radiosity::solve::jacobi(mesh, &direct, &rows, stop, &mut |_, _| true)
    } else {
        radiosity::solve::shoot(mesh, &direct, &mut ff, stop, &mut |_, _| true).unwrap()
    }
}

/// Largest relative error of the front elements' radiosity against `want`,
/// and the area-weighted mean's.
fn furnace_errors(mesh: &Mesh, sol: &radiosity::Solution, want: f32) -> (f32, f64) {
    let (mut worst, mut sum, mut area) = (0.0f32, 0.0f64, 0.0f64);
    for (k, e) in mesh.elements.iter().enumerate().step_by(2) {
        let b = sol.radiosity[k];
        worst = worst.max(((b - Vec3::splat(want)).abs() / want).max_element());
        sum += (b.x as f64) * e.area as f64;
        area += e.area as f64;
    }
    (worst, (sum / area / want as f64 - 1.0).abs())
}

/// The furnace: a closed cube of albedo ρ emitting E everywhere has
/// B = E / (1 − ρ) on every element, whatever the mesh. Gathering makes
/// that exact: every hemicube row of a closed scene sums to 1, so the
/// uniform B is the fixed point. The mesh is irregular on purpose (every
/// third leaf split once more: areas differ fourfold, and there are
/// T-junctions), and the Gouraud image from inside must be uniform too.
/// Stopping at a 10⁻⁶ change bounds the error at 10⁻⁶ / (1 − ρ):
/// tolerance 10⁻⁴. Measured: elements 1.7·10⁻⁶, image 1.1·10⁻⁶.
/// Mutations: ρ dropped from the update (it diverges: 4·10⁵), the side
/// faces left out of the hemicube's rows (error 0.40). (T-junctions cannot
/// show in a uniform solution; `gouraud_values_are_continuous_across_t_junctions`
/// tests them.)
#[test]
fn furnace_radiosity_is_emission_over_one_minus_albedo() {
    let gpu = common::gpu();
    let (rho, e) = (0.6, 0.5);
    let scene = common::scene_from(&generate::furnace(rho, e));
    let world = scene.world(0.0);
    let coarse = Mesh::uniform(&world, 0.5).unwrap();
    let split: Vec<bool> = (0..coarse.leaves.len()).map(|k| k % 3 == 0).collect();
    let mesh = coarse.refine(&world, &split).unwrap();
    assert!(!mesh.t_junctions.is_empty());
    let sol = solve_on(&gpu, &world, &mesh, true);
    let want = e / (1.0 - rho);
    let (worst, _) = furnace_errors(&mesh, &sol, want);
    eprintln!("furnace, gathering: worst element {worst:.2e}");
    assert!(worst < 1e-4, "element radiosity off by {worst} of E/(1-ρ)");
    let solved = radiosity::Solved {
        mesh,
        solution: sol,
        passes: vec![],
        cuts: None,
    };
    let img = Display::new(&gpu, &scene, &world, &solved)
        .unwrap()
        .render(&gpu, &world.camera(None), (32, 32))
        .unwrap();
    let worst_px = img
        .pixels
        .iter()
        .map(|p| ((*p - Vec3::splat(want)).abs() / want).max_element())
        .fold(0.0f32, f32::max);
    eprintln!("furnace, gathering: worst pixel {worst_px:.2e}");
    assert!(worst_px < 1e-4, "image off by {worst_px}");
}

/// The furnace by shooting: its books make the area-weighted mean exact
/// (each shot hands out all the power of a closed scene's row), within
/// 10⁻⁴; each element is off by the hemicube's reciprocity error, since a
/// shot transposes the shooter's row by A_i F_ij = A_j F_ji. That error is
/// the centre-point approximation near the cube's edges and aliasing of
/// elements a texel or two across; it is a property of the method, and
/// the bound is its measured size with margin. Measured at R = 64: on the
/// uniform mesh (0.35 m edges) mean 2.2·10⁻⁵, worst element 0.040; on the
/// irregular one mean 4.1·10⁻⁵, worst 0.138 (0.18 before the hemicube was
/// turned per shooter), bounded at 0.2. Mutation: the shot
/// scaled by A_j / A_i instead of A_i / A_j (irregular mean off by 1.87).
#[test]
fn furnace_by_shooting_is_exact_on_average() {
    let gpu = common::gpu();
    let (rho, e) = (0.6, 0.5);
    let world = furnace_world(rho, e);
    let coarse = Mesh::uniform(&world, 0.5).unwrap();
    let split: Vec<bool> = (0..coarse.leaves.len()).map(|k| k % 3 == 0).collect();
    let irregular = coarse.refine(&world, &split).unwrap();
    let want = e / (1.0 - rho);
    let (worst, mean) = furnace_errors(&coarse, &solve_on(&gpu, &world, &coarse, false), want);
    eprintln!("furnace, shooting, uniform: worst element {worst:.3}, mean {mean:.1e}");
    assert!(
        mean < 1e-4 && worst < 0.06,
        "uniform: worst {worst}, mean {mean}"
    );
    let (worst, mean) =
        furnace_errors(&irregular, &solve_on(&gpu, &world, &irregular, false), want);
    eprintln!("furnace, shooting, irregular: worst element {worst:.3}, mean {mean:.1e}");
    assert!(
        mean < 1e-4 && worst < 0.2,
        "irregular: worst {worst}, mean {mean}"
    );
}

/// Power: in the open Cornell box, emitted = absorbed + escaped + unshot
/// within 0.1 % after shooting (escaped is booked from the rows' sums,
/// absorbed from the shots, so each checks the other). Measured: balance
/// within 4·10⁻⁸, 0.306 escaped. Mutations: the shot scaled A_j / A_i instead of
/// A_i / A_j (balance off by 0.351); the escaped share booked as 0 (off by
/// 0.306).
#[test]
fn shooting_conserves_power() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let world = scene.world(0.0);
    let bvh = world.bvh();
    let mesh = Mesh::uniform(&world, radiosity::mesh::size_for_count(&world, 800)).unwrap();
    let direct = radiosity::solve::direct(&world, &bvh, &mesh);
    let cube = Hemicube::new(&gpu, &mesh.drawn(), mesh.elements.len(), 64).unwrap();
    let mut ff = radiosity::HemicubeFactors {
        gpu: &gpu,
        cube,
        mesh: &mesh,
    };
    let stop = radiosity::Stop {
        tolerance: 1e-3,
        iterations: 1_000_000,
    };
    let s = radiosity::solve::shoot(&mesh, &direct, &mut ff, stop, &mut |_, _| true).unwrap();
    let balance = (s.absorbed + s.escaped + s.left - s.injected).abs() / s.injected;
    eprintln!(
        "power: balance {balance:.2e}, escaped {:.4}",
        s.escaped / s.injected
    );
    assert!(balance < 1e-3, "books off by {balance}");
    assert!(s.escaped / s.injected > 0.1, "the open box lets light out");
}

/// The Cornell box: the converged radiosity image against the path tracer
/// (pixel centres, 48², 512 spp), and better with smaller elements; and
/// Jacobi gathering agrees with shooting. Measured relMSE (target counts
/// 150, 600, 2400): 0.071, 0.018, 0.0053 (0.113, 0.045, 0.0153 before the
/// display took the direct light at the vertices, `nodal`), bound 0.011 at
/// the finest; Jacobi
/// vs shooting at 600: relMSE between the two images 2.1·10⁻³, bound
/// `JACOBI_GAP`. Mutation: no
/// interreflection (the reflected light not re-shot) gives 0.192, 0.173,
/// 0.168: fails.
#[test]
fn cornell_box_converges_to_the_reference_as_elements_shrink() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    let size = 48;
    let reference = common::reference_centres(&world, &bvh, size, 512, 3);
    let camera = world.camera(None);
    let run = |elements: usize, solver: Solver| {
        let o = Options {
            elements,
            solver,
            max_unshot: 1e-4,
            hemicube: 64,
            ..Options::default()
        };
        let solved = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {}).unwrap();
        Display::new(&gpu, &scene, &world, &solved)
            .unwrap()
            .render(&gpu, &camera, (size, size))
            .unwrap()
    };
    let err: Vec<f64> = [150, 600, 2400]
        .iter()
        .map(|&n| bounce::metrics::relmse(&run(n, Solver::Shoot), &reference).unwrap())
        .collect();
    eprintln!("relMSE at 150, 600, 2400 elements: {err:?}");
    assert!(err[0] > err[1] && err[1] > err[2], "not improving: {err:?}");
    assert!(err[2] < 0.011, "{err:?}");
    let shoot = run(600, Solver::Shoot);
    let jacobi = run(600, Solver::Jacobi);
    let gap = bounce::metrics::relmse(&jacobi, &shoot).unwrap();
    eprintln!("Jacobi vs shooting at 600 elements: relMSE {gap:.2e}");
    assert!(gap < JACOBI_GAP, "Jacobi vs shooting: relMSE {gap}");
}

/// `--elements N` means the same count for every mesh: the uniform mesh's
/// nearest step to N, which the discontinuity mesh is then given, so that
/// `--mesh` changes where the elements go and comparisons are at equal
/// count. Measured on the Cornell box at N = 1000 and 4000: 1 060 against
/// 1 060, 4 240 against 4 236. Mutation: the cut mesh given N itself (as
/// before 2026-12-24) has 998 against 1 060, and this fails.
#[test]
fn every_mesh_gets_the_uniform_meshs_count() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    for n in [1000, 4000] {
        let count = |mesh| {
            let o = Options {
                elements: n,
                mesh,
                max_unshot: 0.5,
                hemicube: 16,
                ..Options::default()
            };
            let solved = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {}).unwrap();
            solved.mesh.elements.len() as f64
        };
        let (uniform, cut) = (count(MeshKind::Uniform), count(MeshKind::Discontinuity));
        eprintln!("--elements {n}: uniform {uniform}, discontinuity {cut}");
        assert!(
            (cut / uniform - 1.0).abs() < 0.01,
            "--elements {n}: {cut} against {uniform}"
        );
    }
}

/// Gouraud shading is continuous across T-junctions: with an arbitrary
/// value per element, every drawn corner
/// (`Mesh::fans`) has the same value, on the same side, from every leaf
/// it belongs to, on the furnace cube and on the random scene, each split
/// irregularly twice so that T-junctions chain. Measured: 2160 and 3286
/// T-junctions, largest gap 6·10⁻⁸ (rounding). Mutations: the constraints
/// applied in one pass, longest edge first (the order bug this test was
/// extended for), gives 0.275 on the random scene; no constraint at all
/// gave 0.61 on the furnace.
#[test]
fn gouraud_values_are_continuous_across_t_junctions() {
    let furnace = furnace_world(0.5, 1.0);
    let random = random_scene().world(0.0);
    for (name, world, size) in [("furnace", &furnace, 0.5), ("random", &random, 0.15)] {
        let coarse = Mesh::uniform(world, size).unwrap();
        let split: Vec<bool> = (0..coarse.leaves.len()).map(|k| k % 3 == 0).collect();
        // Twice, so that T-junctions chain (an edge's end on a shorter
        // coarse edge) beside the skinny, mixed-size triangles.
        let once = coarse.refine(world, &split).unwrap();
        let split: Vec<bool> = (0..once.leaves.len()).map(|k| k % 5 == 0).collect();
        let mesh = once.refine(world, &split).unwrap();
        let (junctions, shared, worst) = gouraud_gaps(&mesh);
        eprintln!(
            "Gouraud, {name}: {junctions} T-junctions, {shared} shared corners, largest gap {worst:.2e}"
        );
        assert!(junctions > 100, "{name}");
        assert!(
            worst < 1e-5,
            "{name}: Gouraud values jump by {worst} at a shared corner"
        );
    }
}

/// Gouraud continuity on discontinuity meshes, whose leaves are cut
/// anywhere along an edge: the Cornell box (4 240 elements) and the hard
/// shadow. Measured: 94 and 38 T-junctions, largest gaps 4.5·10⁻⁸ and 0.
/// Mutation: the cut mesh's T-junctions found as a quadtree's (midpoints
/// only) leave a gap of 0.66 on the Cornell box.
#[test]
fn gouraud_values_are_continuous_on_a_discontinuity_mesh() {
    let cornell = common::scene_from(&generate::cornell_box(false, false)).world(0.0);
    let hard = hard_shadow_scene().world(0.0);
    for (name, world, n) in [
        ("cornell_box", &cornell, 4240),
        ("hard shadow", &hard, 1200),
    ] {
        let bvh = world.bvh();
        let (mesh, _) = radiosity::discontinuity::mesh(world, &bvh, n, true).unwrap();
        let (junctions, shared, worst) = gouraud_gaps(&mesh);
        eprintln!(
            "Gouraud on a cut mesh, {name}: {junctions} T-junctions, {shared} shared corners, largest gap {worst:.2e}"
        );
        assert!(junctions > 10, "{name}");
        assert!(
            worst < 1e-5,
            "{name}: Gouraud values jump by {worst} at a shared corner"
        );
    }
}

/// (T-junctions, shared drawn corners, largest gap between the values a
/// shared corner gets from its leaves) for arbitrary element values.
fn gouraud_gaps(mesh: &Mesh) -> (usize, usize, f32) {
    let values: Vec<Vec3> = (0..mesh.elements.len())
        .map(|i| Vec3::splat(bounce::sampling::mix64(i as u64) as f32 / u64::MAX as f32))
        .collect();
    let at = mesh.vertex_values(&values);
    // A corner's identity: its position and the side's plane (faces meet
    // at creases, where values differ by design).
    let mut seen: std::collections::HashMap<([u32; 3], [i32; 3], u64), f32> = Default::default();
    let mut worst = 0.0f32;
    let mut shared = 0;
    for (k, corners) in mesh.fans() {
        let k = k as usize;
        for e in [2 * k, 2 * k + 1] {
            let c = mesh.elements[e].vertices.map(|v| at[v as usize]);
            let side = (mesh.elements[e].normal * 1000.0)
                .round()
                .as_ivec3()
                .to_array();
            // Across a cut mesh's seams (D0) values differ by design: the
            // seam key is part of a corner's identity there.
            let leaf = &mesh.leaves[k];
            for v in &corners {
                let seam = mesh.cut.as_ref().map_or(0, |c| c.key(leaf.region, v.p));
                let key = (v.p.to_array().map(|x| (x + 0.0).to_bits()), side, seam);
                let x = v.value(c).x;
                if let Some(&y) = seen.get(&key) {
                    worst = worst.max((x - y).abs());
                    shared += 1;
                } else {
                    seen.insert(key, x);
                }
            }
        }
    }
    (mesh.t_junctions.len(), shared, worst)
}

/// A watched solve (`bounce view --radiosity`'s live display) on the
/// Cornell box, for every solver: looking at the solution does not change
/// it (the same B, bit for bit, as the unwatched solve), the last look is
/// the final solution's display values, the looks converge to it, and
/// shooting's looks (with the ambient term for the unshot power, from the
/// first batch of shots on) and the random walk's (running means) carry
/// the final energy. Measured, area-weighted relative L1 of the first
/// look against the final values → the last's: shoot 1.000 (emitters
/// only, before any shot) → 0, jacobi 0.479 → 0, stochastic 0.057 → 0,
/// hierarchical (its last round's leaves) 0.045 → 0; energy of the looks
/// 1.000–1.071 (shoot) and 0.997–1.001 (stochastic) of the final.
/// Mutations, each failing: shooting's look without the ambient term (the
/// last look 1.5·10⁻⁴ off), a look of the direct light alone (1.0 off),
/// the walk's running mean not rescaled by the batches in (energy 0.062).
/// Told to stop at its third report, each solver stops there with
/// `RadiosityError::Stopped` (mutation: shooting ignoring it fails; the
/// hierarchy's third report is one of its first refinement's).
#[test]
fn a_watched_solve_shows_the_solution_converging() {
    let gpu = common::gpu();
    let scene = common::scene_from(&generate::cornell_box(false, false));
    let (world, bvh) = common::world_and_bvh(&scene, 0.0);
    for solver in [
        Solver::Shoot,
        Solver::Jacobi,
        Solver::Stochastic,
        Solver::Hierarchical,
    ] {
        let o = Options {
            elements: 400,
            solver,
            hemicube: 32,
            particles: 1 << 18,
            max_unshot: 1e-4,
            ..Options::default()
        };
        let mut looks = Vec::new();
        let watched = radiosity::solve_watched(&gpu, &world, &bvh, &o, &mut |p, peek| {
            // The hierarchy's refinement reports carry no look.
            match peek() {
                Some(look) => looks.push(look),
                None => assert!(p.links > 0, "{solver:?}: a sweep's report without a look"),
            }
            true
        })
        .unwrap();
        // Told to stop at its third report, it stops there.
        let mut reports = 0;
        let stopped = radiosity::solve_watched(&gpu, &world, &bvh, &o, &mut |_, _| {
            reports += 1;
            reports < 3
        });
        assert!(
            matches!(stopped, Err(radiosity::RadiosityError::Stopped)) && reports == 3,
            "{solver:?}: not stopped ({reports} reports)"
        );
        let plain = radiosity::solve(&gpu, &world, &bvh, &o, &mut |_| {}).unwrap();
        assert!(
            watched.solution.radiosity == plain.solution.radiosity,
            "{solver:?}: watching changed the solution"
        );
        let last = looks.last().expect("looks");
        let want = watched.display_incident();
        // Area-weighted relative L1 of a look against the final values.
        let area: Vec<f64> = watched
            .mesh
            .elements
            .iter()
            .map(|e| e.area as f64)
            .collect();
        let sum = |v: Vec3| (v.x + v.y + v.z) as f64;
        let level: f64 = want.iter().zip(&area).map(|(h, a)| sum(*h) * a).sum();
        let off = |look: &radiosity::Snapshot| -> f64 {
            assert_eq!(look.incident.len(), want.len(), "{solver:?}: a look's mesh");
            look.incident
                .iter()
                .zip(&want)
                .zip(&area)
                .map(|((x, y), a)| sum((*x - *y).abs()) * a)
                .sum::<f64>()
                / level
        };
        // The hierarchy's looks before its last round have other leaves.
        let same: Vec<&radiosity::Snapshot> = looks
            .iter()
            .filter(|l| l.incident.len() == want.len())
            .collect();
        let (first, end) = (off(same[0]), off(last));
        eprintln!(
            "{solver:?}: {} looks, first {first:.3}, last {end:.2e}",
            looks.len()
        );
        assert!(
            end < 1e-5,
            "{solver:?}: the last look is {end} off the solution"
        );
        assert!(
            first > 10.0 * end.max(1e-4),
            "{solver:?}: no convergence ({first})"
        );
        // Shooting's looks (from the first batch of shots on, the ambient
        // term standing for the unshot power) and the random walk's (each
        // an unbiased running mean) carry the final energy.
        if matches!(solver, Solver::Shoot | Solver::Stochastic) {
            let energy = |l: &radiosity::Snapshot| -> f64 {
                l.incident
                    .iter()
                    .zip(&area)
                    .map(|(h, a)| sum(*h) * a)
                    .sum::<f64>()
                    / level
            };
            let from = usize::from(solver == Solver::Shoot);
            let ratios: Vec<f64> = looks[from..].iter().map(energy).collect();
            let (lo, hi) = ratios
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &r| (l.min(r), h.max(r)));
            eprintln!("{solver:?}'s looks: energy {lo:.3}..{hi:.3} of the final");
            assert!(lo > 0.9 && hi < 1.1, "{solver:?}: energy {lo}..{hi}");
        }
    }
}

/// A black floor with a black block on it under a sun (direction
/// (−0.6, −1, −0.4)): a hard shadow (D0) and a contact on an evenly lit
/// floor, nothing interreflected, so every element's incident radiance is
/// its direct light, known exactly at any point.
fn hard_shadow_scene() -> bounce::scene::Scene {
    common::scene_from(&hard_shadow_gltf())
}

fn hard_shadow_gltf() -> String {
    let mut b = Builder::default();
    let black = b.material("black", Vec3::ZERO, Vec3::ZERO);
    b.square(1.0, 0.0, Vec3::Y);
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.block(
        [
            c(-0.3, 0.0, -0.2),
            c(0.2, 0.0, -0.3),
            c(0.3, 0.0, 0.2),
            c(-0.2, 0.0, 0.3),
        ],
        [
            c(-0.3, 0.35, -0.2),
            c(0.2, 0.35, -0.3),
            c(0.3, 0.35, 0.2),
            c(-0.2, 0.35, 0.3),
        ],
    );
    let mesh = b.finish_mesh(black);
    let node = b.node(serde_json::json!({ "mesh": mesh }));
    let l = b.light(serde_json::json!({ "type": "directional", "intensity": 3.0 }));
    let toward = Vec3::new(-0.6, -1.0, -0.4).normalize();
    let turn = Quat::from_rotation_arc(Vec3::NEG_Z, toward);
    let light = b.node(serde_json::json!({
        "rotation": turn.to_array(),
        "extensions": { "KHR_lights_punctual": { "light": l } }
    }));
    let down = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let cam = b.camera(1.0, Vec3::new(0.0, 2.5, 0.0), down);
    b.finish(&[node, light, cam])
}

/// Relative L2 error of the Gouraud values `at` (per vertex) against the
/// exact direct light, over 64 stratified points of every upward-facing
/// leaf side.
fn direct_error(
    world: &bounce::scene::World,
    bvh: &bounce::trace::Bvh,
    mesh: &Mesh,
    at: &[Vec3],
) -> f64 {
    let (e, n) = direct_errors(world, bvh, mesh, at);
    (e.iter().sum::<f64>() / n).sqrt()
}

/// Per leaf: the squared error of [`direct_error`], and the norm.
fn direct_errors(
    world: &bounce::scene::World,
    bvh: &bounce::trace::Bvh,
    mesh: &Mesh,
    at: &[Vec3],
) -> (Vec<f64>, f64) {
    let mut per = vec![0.0; mesh.leaves.len()];
    let exact = |p: Vec3, n: Vec3| -> f32 {
        let light = world.lights[0];
        let (wi, dist, irr) = light.incident(p);
        let o = p + n * 1e-4;
        let cos = wi.dot(n).max(0.0);
        let seen = if dist.is_finite() {
            !bvh.occluded(&bounce::trace::Ray::new(o, light.position - o), 1.0)
        } else {
            !bvh.occluded(&bounce::trace::Ray::new(o, wi), f32::INFINITY)
        };
        if seen {
            irr.x * cos / std::f32::consts::PI
        } else {
            0.0
        }
    };
    let mut norm = 0.0f64;
    for (k, l) in mesh.leaves.iter().enumerate() {
        for e in [2 * k, 2 * k + 1] {
            let el = &mesh.elements[e];
            if el.normal.y < 0.5 {
                continue;
            }
            let v = el.vertices.map(|v| at[v as usize].x);
            for j in 0..64 {
                let u = glam::Vec2::new(
                    (j as f32 + 0.5) / 64.0,
                    ((j * 37) % 64) as f32 / 64.0 + 0.5 / 64.0,
                );
                let w = bounce::sampling::uniform_triangle(u);
                let (a, b, c) = (1.0 - w.x - w.y, w.x, w.y);
                let p = l.p[0] * a + l.p[1] * b + l.p[2] * c;
                let g = v[0] * a + v[1] * b + v[2] * c;
                let x = exact(p, el.normal);
                let da = el.area as f64 / 64.0;
                per[k] += ((g - x) as f64).powi(2) * da;
                norm += (x as f64).powi(2) * da;
            }
        }
    }
    (per, norm)
}

/// The display's direct light at the vertices, and discontinuity meshing,
/// on a hard shadow (`hard_shadow_scene`, about 1 150 elements): relative
/// L2 error of the Gouraud values against the exact direct light.
/// Measured: element means at the vertices 0.120; the direct light at the
/// vertices 0.107 (uniform; the sun's light is even, so only the shadow's
/// edge gains); cut along the shadow and the contact 0.024. Mutations:
/// element means (the display before `nodal`) fail the first bound (1.0×);
/// the splitter off (`discontinuity::mesh(…, false)`: the same code, no
/// cuts) gives 0.107 and fails the second, as do the seams off (every
/// `Seams::key` 0: the two sides of a cut share their vertices), 0.135,
/// and a blind choice of the cuts' share (`nodal::direct_error` a
/// constant: the first share, 0, no cuts), 0.107.
#[test]
fn direct_light_at_the_vertices_and_cuts_along_a_hard_shadow() {
    use bounce::radiosity::{discontinuity, nodal, solve};
    let scene = hard_shadow_scene();
    let world = scene.world(0.0);
    let bvh = world.bvh();
    let n = 1200;
    let uniform = Mesh::uniform(&world, radiosity::mesh::size_for_count(&world, n)).unwrap();
    let (cut, found) = discontinuity::mesh(&world, &bvh, uniform.elements.len(), true).unwrap();
    let (control, _) = discontinuity::mesh(&world, &bvh, uniform.elements.len(), false).unwrap();
    let means = direct_error(
        &world,
        &bvh,
        &uniform,
        &uniform.vertex_values(&solve::direct(&world, &bvh, &uniform)),
    );
    let err = |m: &Mesh| {
        direct_error(
            &world,
            &bvh,
            m,
            &nodal::gouraud(&world, m, &solve::direct(&world, &bvh, m)),
        )
    };
    let (at_vertices, cuts, none) = (err(&uniform), err(&cut), err(&control));
    eprintln!(
        "hard shadow: {} / {} / {} elements ({} boundaries, {} seams); element means {means:.3}, direct at the vertices {at_vertices:.3}, cut {cuts:.3}, the control {none:.3}",
        uniform.elements.len(),
        cut.elements.len(),
        control.elements.len(),
        found.boundaries,
        found.seams
    );
    assert!(cut.elements.len().abs_diff(uniform.elements.len()) * 20 <= uniform.elements.len());
    assert!(
        at_vertices < 0.95 * means,
        "direct light at the vertices {at_vertices} against {means}"
    );
    assert!(
        cuts < 0.4 * at_vertices,
        "cut {cuts} against uniform {at_vertices}"
    );
    assert!(
        (none - at_vertices).abs() < 1e-3,
        "the control {none} is the uniform mesh {at_vertices}"
    );
}
