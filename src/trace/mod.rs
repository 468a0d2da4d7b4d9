//! CPU ray tracing: a binned-SAH BVH over world-space triangles with
//! closest-hit and any-hit queries, a watertight ray/triangle test, and
//! self-intersection-free ray origins.

mod bvh;
mod triangle;

pub use bvh::{Bvh, BvhStats, LEAF_BITS};
pub use triangle::{RayPrep, intersect_triangle};

use glam::{Vec2, Vec3};

/// Holes in the triangles a BVH is built over (alpha-tested surfaces): a
/// hit in a hole is no hit. The scene model implements it (`scene::AlphaMask`);
/// the ray layer asks only this.
pub trait Mask: Send + Sync + std::fmt::Debug {
    /// Whether the point at barycentrics `b` of triangle `tri` (input
    /// order) is a hole.
    fn is_hole(&self, tri: u32, b: Vec2) -> bool;
}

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

/// A triangle's area.
pub fn triangle_area(t: &[Vec3; 3]) -> f32 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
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

/// How far [`offset_origin`] moves a point, relative to the magnitude of the
/// coordinates it was computed from: 2⁻¹⁸, 32 ulps of that magnitude.
pub const OFFSET_ULPS: f32 = 1.0 / 262_144.0;

/// The largest coordinate magnitude of a triangle's vertices: a point
/// interpolated on it carries a rounding error of a few ulps of this in
/// every component, whatever the point's own coordinates are.
pub fn magnitude(tri: &[Vec3; 3]) -> f32 {
    tri[0]
        .abs()
        .max(tri[1].abs())
        .max(tri[2].abs())
        .max_element()
}

/// Moves `p` off its surface along the unit direction `n` (pointing to the
/// side the new ray leaves from) by [`OFFSET_ULPS`] of `magnitude` (the
/// coordinates `p` came from, see [`magnitude`]), so a ray from it cannot
/// hit the surface it starts on. One scale for all three components keeps
/// the step along `n`: a per-component scale (Wächter & Binder, Ray Tracing
/// Gems ch. 6, whose step near a coordinate's zero is 128× its step just
/// above 1/32) tilts the step, and for a slanted face crossing a coordinate
/// plane it put the origin behind the face. The step grows with distance
/// from the origin, as the rounding it must clear does.
pub fn offset_origin(p: Vec3, n: Vec3, magnitude: f32) -> Vec3 {
    let step = (magnitude * OFFSET_ULPS).max(f32::MIN_POSITIVE);
    p + n * step
}

/// The origin of a ray that leaves triangle `tri` at `p` on the side of `n`:
/// off the surface along `n`, and as far towards the triangle's centroid,
/// so that a point rounded onto an edge is not left lying in the plane of the
/// neighbouring face (a ray from there can slip out through that face). The
/// inward part lies in the plane, so the step off the surface is 1/√2 of the
/// whole: 22 ulps of the triangle's magnitude.
pub fn surface_origin(tri: &[Vec3; 3], p: Vec3, n: Vec3) -> Vec3 {
    let inward = ((tri[0] + tri[1] + tri[2]) / 3.0 - p).normalize_or_zero();
    offset_origin(p, (n + inward).normalize_or(n), magnitude(tri))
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
