//! Ray throughput of the BVH: `cargo bench --bench trace`.
//!
//! Incoherent rays (random origins inside the scene, uniform directions),
//! closest-hit and any-hit, on one thread, so the figures are per core.
//! Prints one Markdown table; numbers depend on the machine.

use bounce::sampling::{self, uniform};
use bounce::trace::{Bvh, Ray};
use glam::Vec3;
use std::time::Instant;

fn random_rays(n: usize, lo: Vec3, hi: Vec3, seed: u64) -> Vec<Ray> {
    let mut rng = sampling::seeded(seed);
    (0..n)
        .map(|_| {
            let o =
                lo + (hi - lo) * Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let d = loop {
                let v =
                    Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng)) * 2.0 - 1.0;
                if v.length_squared() <= 1.0 && v.length_squared() > 1e-6 {
                    break v.normalize();
                }
            };
            Ray::new(o, d)
        })
        .collect()
}

/// A rolling heightfield of about `n` triangles over [-1, 1]², y up.
fn terrain(n: usize) -> Vec<[Vec3; 3]> {
    let k = ((n / 2) as f64).sqrt() as usize;
    let h = |i: usize, j: usize| {
        let (x, z) = (
            i as f32 / k as f32 * 2.0 - 1.0,
            j as f32 / k as f32 * 2.0 - 1.0,
        );
        Vec3::new(
            x,
            0.1 * (7.0 * x).sin() * (5.0 * z).cos() + 0.03 * (31.0 * x + 17.0 * z).sin(),
            z,
        )
    };
    let mut t = Vec::with_capacity(2 * k * k);
    for i in 0..k {
        for j in 0..k {
            t.push([h(i, j), h(i, j + 1), h(i + 1, j + 1)]);
            t.push([h(i, j), h(i + 1, j + 1), h(i + 1, j)]);
        }
    }
    t
}

fn measure(name: &str, tris: &[[Vec3; 3]], rays: &[Ray]) {
    let t0 = Instant::now();
    let bvh = Bvh::build(tris);
    let build = t0.elapsed().as_secs_f64();
    let stats = bvh.stats();
    let mut hits = 0usize;
    let t0 = Instant::now();
    for r in rays {
        hits += bvh.intersect(r, f32::INFINITY).is_some() as usize;
    }
    let closest = rays.len() as f64 / t0.elapsed().as_secs_f64();
    let mut occ = 0usize;
    let t0 = Instant::now();
    for r in rays {
        occ += bvh.occluded(r, f32::INFINITY) as usize;
    }
    let any = rays.len() as f64 / t0.elapsed().as_secs_f64();
    assert_eq!(hits, occ);
    println!(
        "| {name} | {} | {:.3} | {} | {:.2} | {:.2} | {:.0}% |",
        tris.len(),
        build,
        stats.nodes,
        closest / 1e6,
        any / 1e6,
        100.0 * hits as f64 / rays.len() as f64
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let n_rays = if quick { 200_000 } else { 2_000_000 };
    println!(
        "| scene | triangles | build (s) | nodes | closest-hit (Mrays/s/core) | any-hit (Mrays/s/core) | rays that hit |"
    );
    println!("|---|---|---|---|---|---|---|");
    let cornell = bounce::scene::open("cornell_box")
        .expect("built-in scene")
        .world(0.0);
    let (lo, hi) = cornell.bounds;
    measure(
        "cornell_box",
        &cornell.triangles,
        &random_rays(n_rays, lo, hi, 1),
    );
    let n = if quick { 100_000 } else { 1_000_000 };
    let t = terrain(n);
    measure(
        "terrain (generated)",
        &t,
        &random_rays(
            n_rays,
            Vec3::new(-1.0, -0.2, -1.0),
            Vec3::new(1.0, 0.5, 1.0),
            2,
        ),
    );
}
