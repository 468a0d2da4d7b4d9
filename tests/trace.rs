//! The BVH against brute force, watertightness, refitting and robust origins.

mod common;

use bounce::sampling::{self, uniform, uniform2};
use bounce::scene::{generate, open};
use bounce::trace::{
    Bvh, LEAF_BITS, Ray, brute_force, geometric_normal, offset_origin, point_on, surface_origin,
};
use common::*;
use glam::{Vec2, Vec3};

fn random_soup(n: usize, seed: u64) -> Vec<[Vec3; 3]> {
    let mut rng = sampling::seeded(seed);
    let mut p = || Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
    (0..n)
        .map(|_| {
            let c = p() * 10.0;
            [c + p() - 0.5, c + p() - 0.5, c + p() - 0.5]
        })
        .collect()
}

fn random_dir(rng: &mut sampling::Rng) -> Vec3 {
    loop {
        let v = Vec3::new(uniform(rng), uniform(rng), uniform(rng)) * 2.0 - 1.0;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

#[test]
fn bvh_matches_brute_force_on_random_rays() {
    for (n, seed) in [(1, 1), (7, 2), (500, 3), (3000, 4)] {
        let tris = random_soup(n, seed);
        let bvh = Bvh::build(&tris);
        let mut rng = sampling::seeded(seed + 100);
        let mut hits = 0;
        for _ in 0..4000 {
            let o = Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng)) * 14.0 - 2.0;
            let ray = Ray::new(o, random_dir(&mut rng));
            let a = bvh.intersect(&ray, f32::INFINITY);
            let b = brute_force(&tris, &ray, f32::INFINITY);
            match (a, b) {
                (Some(a), Some(b)) => {
                    // Equal distance; the triangle may differ only on an exact tie.
                    assert!((a.t - b.t).abs() <= 1e-6 * b.t.max(1.0), "{a:?} {b:?}");
                    if a.tri != b.tri {
                        assert_eq!(a.t, b.t);
                    }
                    hits += 1;
                }
                (None, None) => {}
                _ => panic!("n = {n}: bvh {a:?}, brute force {b:?}"),
            }
            assert_eq!(bvh.occluded(&ray, f32::INFINITY), b.is_some());
            if let Some(b) = b {
                // A shorter segment stops before the hit.
                assert!(
                    !bvh.occluded(&ray, b.t * 0.999)
                        || brute_force(&tris, &ray, b.t * 0.999).is_some()
                );
            }
        }
        assert!(
            n < 100 || hits > 200,
            "the test rays should mostly hit ({hits})"
        );
    }
}

/// `shaders/bvh.wgsl`'s stackless traversal over `Bvh::threaded`, in Rust:
/// the closest hit's t.
fn threaded_closest(nodes: &[[f32; 8]], tris: &[[Vec3; 3]], ray: &Ray) -> Option<f32> {
    let (mut i, mut reach, mut best) = (0usize, f32::INFINITY, None);
    let inv = ray.dir.recip();
    while i < nodes.len() {
        let n = nodes[i];
        let (lo, hi) = (Vec3::new(n[0], n[1], n[2]), Vec3::new(n[4], n[5], n[6]));
        let (escape, leaf) = (n[3].to_bits() as usize, n[7].to_bits());
        let (t0, t1) = ((lo - ray.origin) * inv, (hi - ray.origin) * inv);
        let tmin = t0.min(t1).max_element().max(0.0);
        let tmax = t0.max(t1).min_element().min(reach) * 1.000_000_4;
        if tmin > tmax {
            i = escape;
        } else if leaf == 0 {
            i += 1;
        } else {
            let first = (leaf >> LEAF_BITS) as usize;
            let count = (leaf & ((1 << LEAF_BITS) - 1)) as usize;
            if let Some(h) = brute_force(&tris[first..first + count], ray, reach) {
                reach = h.t;
                best = Some(h.t);
            }
            i = escape;
        }
    }
    best
}

/// The threaded layout the GPU traverses (`Bvh::threaded`) is the same
/// tree: preorder with exact escapes (an interior node's left child next,
/// its right child at the left's escape, both ending where it ends), every
/// triangle in exactly one leaf, children inside their parent's box, and a
/// traversal of it finds brute force's hits. Mutation checks: an escape one
/// past the node for interior nodes (`at + 1` never closed) fails the
/// structure; an off-by-one in the leaf's packed first triangle fails the
/// hits.
#[test]
fn the_threaded_bvh_is_the_same_tree() {
    for (n, seed) in [(1, 11), (7, 12), (500, 13), (3000, 14)] {
        let tris = random_soup(n, seed);
        let bvh = Bvh::build(&tris);
        let nodes = bvh.threaded();
        let (_, leaf_tris) = bvh.flat();
        assert_eq!(nodes.len(), bvh.stats().nodes);
        let esc = |i: usize| nodes[i][3].to_bits() as usize;
        let leaf = |i: usize| nodes[i][7].to_bits();
        assert_eq!(esc(0), nodes.len(), "the root's escape ends the walk");
        let mut seen = vec![0u32; leaf_tris.len()];
        for i in 0..nodes.len() {
            assert!(esc(i) > i && esc(i) <= nodes.len());
            if leaf(i) == 0 {
                let (l, r) = (i + 1, esc(i + 1));
                assert!(r < esc(i), "node {i}: a right child inside the subtree");
                assert_eq!(esc(r), esc(i), "node {i}: the right subtree ends with it");
                for c in [l, r] {
                    for k in 0..3 {
                        assert!(nodes[c][k] >= nodes[i][k] && nodes[c][4 + k] <= nodes[i][4 + k]);
                    }
                }
            } else {
                assert_eq!(esc(i), i + 1, "a leaf's escape is the next node");
                let first = (leaf(i) >> LEAF_BITS) as usize;
                let count = (leaf(i) & ((1 << LEAF_BITS) - 1)) as usize;
                assert!(count > 0);
                for s in &mut seen[first..first + count] {
                    *s += 1;
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every triangle in one leaf");
        let mut rng = sampling::seeded(seed + 100);
        for _ in 0..2000 {
            let o = Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng)) * 14.0 - 2.0;
            let ray = Ray::new(o, random_dir(&mut rng));
            let want = brute_force(&tris, &ray, f32::INFINITY).map(|h| h.t);
            let got = threaded_closest(&nodes, leaf_tris, &ray);
            match (got, want) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-6 * b.max(1.0), "{a} {b}"),
                (None, None) => {}
                _ => panic!("n = {n}: threaded {got:?}, brute force {want:?}"),
            }
        }
    }
}

#[test]
fn empty_bvh_hits_nothing() {
    let bvh = Bvh::build(&[]);
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert!(bvh.intersect(&ray, f32::INFINITY).is_none());
    assert!(!bvh.occluded(&ray, f32::INFINITY));
}

/// The closed box's world triangles and a point inside it (the world is
/// relative to the scene's anchor, so the file's interior point is shifted).
fn closed_cornell_box() -> (Vec<[Vec3; 3]>, Vec3) {
    let s = scene_from(&generate::cornell_box(false, true));
    let inside = Vec3::new(0.278, 0.2744, 0.2796) - s.anchor.as_vec3();
    (s.world(0.0).triangles, inside)
}

#[test]
fn no_ray_escapes_the_closed_cornell_box() {
    let (tris, inside) = closed_cornell_box();
    let bvh = Bvh::build(&tris);
    let mut rng = sampling::seeded(7);
    // Random rays from random interior points.
    for _ in 0..100_000 {
        let o = inside
            + (Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng)) - 0.5) * 0.5;
        let ray = Ray::new(o, random_dir(&mut rng));
        assert!(
            bvh.intersect(&ray, f32::INFINITY).is_some(),
            "escaped: {ray:?}"
        );
    }
    // Rays aimed exactly at shared edges and corners, where a non-watertight
    // test lets rays slip between two triangles.
    let mut aimed = 0;
    for t in &tris {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            for k in 0..=16 {
                let target = a.lerp(b, k as f32 / 16.0);
                for _ in 0..8 {
                    let o = inside
                        + (Vec3::new(uniform(&mut rng), uniform(&mut rng), uniform(&mut rng))
                            - 0.5)
                            * 0.3;
                    let ray = Ray::new(o, target - o);
                    assert!(
                        bvh.intersect(&ray, f32::INFINITY).is_some(),
                        "escaped through an edge: {ray:?}"
                    );
                    aimed += 1;
                }
            }
        }
    }
    assert!(aimed > 10_000);
}

#[test]
fn refit_matches_rebuild_after_animation() {
    let s = open("cornell_box_animated").unwrap();
    let w0 = s.world(0.0);
    let mut bvh = Bvh::build(&w0.triangles);
    for t in [0.7f32, 1.9, 3.3] {
        let w = s.world(t);
        bvh.refit(&w.triangles);
        let fresh = w.bvh();
        let mut rng = sampling::seeded(t.to_bits() as u64);
        let cam = w.camera(None);
        for _ in 0..5000 {
            let j = uniform2(&mut rng);
            let ray = Ray::new(cam.position, cam.direction(j.x * 64.0, j.y * 64.0, 64, 64));
            let a = bvh.intersect(&ray, f32::INFINITY).map(|h| (h.t, h.tri));
            let b = fresh.intersect(&ray, f32::INFINITY).map(|h| (h.t, h.tri));
            assert_eq!(a, b);
        }
    }
}

/// Secondary rays from surface points, started at `surface_origin`, never hit
/// the surface they leave and never slip out of the closed cube at its edges:
/// near the origin, 10³ and 10⁵ units away from it (where an f32 ulp is 0.008
/// and the furnace's 2-unit cube is 256 ulps wide), and turned so that its
/// slanted faces cross the coordinate planes. Mutation check: the previous
/// per-component offset (Wächter & Binder's, 128× larger within 1/32 of a
/// coordinate's zero) left 1 ray in 300 of the turned cube behind its face.
#[test]
fn offset_origins_avoid_self_intersection_far_from_the_origin() {
    let cube = scene_from(&generate::furnace(0.5, 1.0))
        .world(0.0)
        .triangles;
    let turn = glam::Quat::from_euler(glam::EulerRot::YXZ, 0.3, 0.7, -0.2);
    for (rotation, shift) in [
        (glam::Quat::IDENTITY, Vec3::ZERO),
        (glam::Quat::IDENTITY, Vec3::new(1e3, -3e2, 2e3)),
        (glam::Quat::IDENTITY, Vec3::new(1e5, -3e4, 2e5)),
        (turn, Vec3::ZERO),
        (turn, Vec3::new(0.01, -0.3, 0.2)),
        (turn, Vec3::new(1e3, -3e2, 2e3)),
    ] {
        let tris: Vec<[Vec3; 3]> = cube
            .iter()
            .map(|t| t.map(|v| rotation * v + shift))
            .collect();
        let bvh = Bvh::build(&tris);
        let mut rng = sampling::seeded(11);
        let mut self_hits = 0;
        let mut escaped = 0;
        for _ in 0..50_000 {
            let ti = (uniform(&mut rng) * tris.len() as f32) as usize % tris.len();
            let b = sampling::uniform_triangle(uniform2(&mut rng));
            let p = point_on(&tris[ti], b);
            // The inside of the cube is the front of every face.
            let n = geometric_normal(&tris[ti]);
            let wi = sampling::cosine_hemisphere(n, uniform2(&mut rng));
            let o = surface_origin(&tris[ti], p, n);
            match bvh.intersect(&Ray::new(o, wi), f32::INFINITY) {
                // A hit on the same face (either of its triangles) is a self-hit.
                Some(h) if geometric_normal(&tris[h.tri as usize]).dot(n) > 0.9999 => {
                    self_hits += 1
                }
                Some(_) => {}
                None => escaped += 1,
            }
        }
        assert_eq!(self_hits, 0, "rotation {rotation}, shift {shift}");
        assert_eq!(
            escaped, 0,
            "rays escaped the closed cube at rotation {rotation}, shift {shift}"
        );
        // The offset stays within a few dozen ulps of the triangle's magnitude.
        let p = shift + Vec3::splat(0.3);
        let m = p.abs().max_element();
        assert!((offset_origin(p, Vec3::Y, m) - p).length() <= 64.0 * m * f32::EPSILON);
    }
}

#[test]
fn hits_report_barycentrics_of_the_hit_point() {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let bvh = Bvh::build(&[tri]);
    let h = bvh
        .intersect(
            &Ray::new(Vec3::new(0.25, 0.5, 1.0), Vec3::NEG_Z),
            f32::INFINITY,
        )
        .unwrap();
    assert!((h.t - 1.0).abs() < 1e-6);
    assert!((h.b - Vec2::new(0.25, 0.5)).length() < 1e-6);
    // Back faces are hit too.
    assert!(
        bvh.intersect(
            &Ray::new(Vec3::new(0.25, 0.25, -1.0), Vec3::Z),
            f32::INFINITY
        )
        .is_some()
    );
    // Grazing: a ray in the triangle's plane does not hit it.
    assert!(
        bvh.intersect(&Ray::new(Vec3::new(-1.0, 0.2, 0.0), Vec3::X), f32::INFINITY)
            .is_none()
    );
}
