//! CPU ray tracing: a binned-SAH BVH over world-space triangles with
//! closest-hit and any-hit queries, a watertight ray/triangle test, and
//! self-intersection-free ray origins.

mod bvh;
mod triangle;

pub use bvh::{Bvh, BvhStats};
pub use triangle::{RayPrep, intersect_triangle};

use glam::{Vec2, Vec3};

/// A ray `origin + t · dir`; `dir` need not be unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self { origin, dir }
    }
}

/// A ray/triangle hit: distance in units of `dir`, the triangle's index in
/// the input order, and barycentrics (b1, b2) of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub tri: u32,
    pub b: Vec2,
}

/// The geometric normal of a triangle (front = counter-clockwise), unit length.
pub fn geometric_normal(tri: &[Vec3; 3]) -> Vec3 {
    (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero()
}

/// A point on a triangle from barycentrics. Interpolating the vertices keeps
/// the error relative to the triangle, not to the ray's length; clamping to
/// the triangle's bounds keeps rounding from pushing a point near an edge
/// through the neighbouring face.
pub fn point_on(tri: &[Vec3; 3], b: Vec2) -> Vec3 {
    let p = tri[0] * (1.0 - b.x - b.y) + tri[1] * b.x + tri[2] * b.y;
    p.clamp(
        tri[0].min(tri[1]).min(tri[2]),
        tri[0].max(tri[1]).max(tri[2]),
    )
}

/// Moves `p` off its surface along the geometric normal `n` (pointing to the
/// side the new ray leaves from) by a few ulps, so a ray from it cannot hit
/// the surface it starts on (Wächter & Binder, Ray Tracing Gems, ch. 6). The
/// offset scales with |p|, so it holds far from the origin too.
pub fn offset_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 32.0;
    let f = |p: f32, n: f32| {
        let of = (INT_SCALE * n) as i32;
        let pi = f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            pi
        }
    };
    Vec3::new(f(p.x, n.x), f(p.y, n.y), f(p.z, n.z))
}

/// The origin of a ray that leaves triangle `tri` at `p` on the side of `n`:
/// off the surface along `n`, and a few ulps towards the triangle's centroid,
/// so that a point rounded onto an edge is not left lying in the plane of the
/// neighbouring face (a ray from there can slip out through that face).
pub fn surface_origin(tri: &[Vec3; 3], p: Vec3, n: Vec3) -> Vec3 {
    let inward = ((tri[0] + tri[1] + tri[2]) / 3.0 - p).normalize_or_zero();
    offset_origin(p, (n + inward).normalize_or(n))
}

/// Closest hit by testing every triangle: the oracle for BVH tests.
pub fn brute_force(triangles: &[[Vec3; 3]], ray: &Ray, t_max: f32) -> Option<Hit> {
    let prep = RayPrep::new(ray);
    let mut best: Option<Hit> = None;
    for (i, tri) in triangles.iter().enumerate() {
        let limit = best.map_or(t_max, |h| h.t);
        if let Some((t, b)) = intersect_triangle(&prep, tri, limit) {
            best = Some(Hit {
                t,
                tri: i as u32,
                b,
            });
        }
    }
    best
}
