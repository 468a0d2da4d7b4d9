//! Form factors on the CPU:
//!
//! ```text
//! F_ij = 1/A_i ∫_{A_i} F(dA_x → A_j) dA_x,
//! F(dA_x → A_j) = ∫_{A_j} cosθ_x cosθ_y / (π r²) V(x, y) dA_y
//! ```
//!
//! The inner, point-to-patch factor is Lambert's contour integral over the
//! part of each triangle in front of x's tangent plane (exact without
//! occluders, and bounded by 1, so patches that share an edge, where the
//! kernel is singular, converge), times the visible share of it: the
//! kernel-weighted fraction of shadow rays to stratified points of the patch
//! that arrive (ray casting). The outer integral is over stratified points
//! (a Hammersley set per triangle, in proportion to its area), so a form
//! factor is the same on every run. Visibility is a callback, so a caller can
//! use the CPU BVH (`trace::Bvh::occluded`) or nothing.

use crate::sampling::uniform_triangle;
use crate::trace::{geometric_normal, triangle_area};
use glam::{Vec2, Vec3};
use std::f64::consts::PI;

/// A planar patch: triangles in one plane, emitting and receiving on the
/// side of `normal`.
#[derive(Clone, Debug)]
pub struct Patch {
    pub triangles: Vec<[Vec3; 3]>,
    /// Unit normal of the side the patch faces.
    pub normal: Vec3,
    pub area: f64,
}

impl Patch {
    /// A patch of `triangles` facing the side `towards` points to (a point).
    pub fn new(triangles: Vec<[Vec3; 3]>, towards: Vec3) -> Self {
        let t = triangles[0];
        let mut normal = geometric_normal(&t);
        if normal.dot(towards - t[0]) < 0.0 {
            normal = -normal;
        }
        let area = triangles.iter().map(|t| triangle_area(t) as f64).sum();
        Self {
            triangles,
            normal,
            area,
        }
    }

    /// The quad a, b, c, d (in order around it) facing `towards`.
    pub fn quad(q: [Vec3; 4], towards: Vec3) -> Self {
        Self::new(vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]], towards)
    }

    /// About `n` stratified points on the patch, each with the area it
    /// stands for (the weights sum to the patch's area).
    pub fn points(&self, n: usize) -> Vec<(Vec3, f64)> {
        let mut out = Vec::with_capacity(n + self.triangles.len());
        for t in &self.triangles {
            let a = triangle_area(t) as f64;
            let m = ((n as f64 * a / self.area).round() as usize).max(1);
            for k in 0..m {
                let u = Vec2::new((k as f32 + 0.5) / m as f32, radical_inverse(k as u32));
                let b = uniform_triangle(u);
                let p = t[0] * (1.0 - b.x - b.y) + t[1] * b.x + t[2] * b.y;
                out.push((p, a / m as f64));
            }
        }
        out
    }
}

/// Van der Corput radical inverse in base 2 (the Hammersley set's second
/// coordinate).
pub(crate) fn radical_inverse(k: u32) -> f32 {
    (k.reverse_bits() as f64 / (1u64 << 32) as f64) as f32
}

/// Whether the segment between two surface points is free.
pub type Visible<'a> = &'a dyn Fn(Vec3, Vec3) -> bool;

/// The differential-area form factor from a point `x` with unit normal `n`
/// to patch `to`, its visibility from about `samples` shadow rays.
pub fn point_to_patch(x: Vec3, n: Vec3, to: &Patch, samples: usize, visible: Visible) -> f64 {
    if to.normal.dot(x - to.triangles[0][0]) <= 0.0 {
        return 0.0; // x is behind the patch
    }
    let open: f64 = to.triangles.iter().map(|t| lambert(x, n, t)).sum();
    if open <= 0.0 {
        return 0.0;
    }
    let (mut seen, mut all) = (0.0, 0.0);
    for (y, da) in to.points(samples) {
        let k = kernel(x, n, y, to.normal) * da;
        all += k;
        if k > 0.0 && visible(x, y) {
            seen += k;
        }
    }
    if all > 0.0 { open * seen / all } else { open }
}

/// Lambert's formula for the unoccluded form factor from dA at x (normal n)
/// to the part of triangle `t` in front of x's tangent plane:
/// (1/2π) Σ_edges γ_k n·(R_k × R_{k+1})/|R_k × R_{k+1}|.
pub(crate) fn lambert(x: Vec3, n: Vec3, t: &[Vec3; 3]) -> f64 {
    let n = n.as_dvec3();
    let rel: Vec<glam::DVec3> = t.iter().map(|v| (*v - x).as_dvec3()).collect();
    // Clip against the plane n·r ≥ 0 (Sutherland–Hodgman).
    let mut poly = Vec::with_capacity(4);
    for k in 0..3 {
        let (a, b) = (rel[k], rel[(k + 1) % 3]);
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            poly.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            poly.push(a + (b - a) * (da / (da - db)));
        }
    }
    let mut sum = 0.0;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let c = a.cross(b);
        let len = c.length();
        if len <= 0.0 || a.length_squared() <= 0.0 || b.length_squared() <= 0.0 {
            continue;
        }
        let gamma = a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos();
        sum += gamma * n.dot(c) / len;
    }
    sum.abs() / (2.0 * PI)
}

/// The patch-to-patch form factor F_ij: about `samples` points on `from`,
/// each with `samples` shadow rays to `to`.
pub fn patch_to_patch(from: &Patch, to: &Patch, samples: usize, visible: Visible) -> f64 {
    let total: f64 = from
        .points(samples)
        .into_iter()
        .map(|(x, dx)| dx * point_to_patch(x, from.normal, to, samples, visible))
        .sum();
    total / from.area
}

/// cosθ_x cosθ_y / (π r²), 0 behind either surface: the weight of a shadow
/// ray in the visible share.
fn kernel(x: Vec3, nx: Vec3, y: Vec3, ny: Vec3) -> f64 {
    let d = (y - x).as_dvec3();
    let r2 = d.length_squared();
    if r2 <= 0.0 {
        return 0.0;
    }
    let cx = nx.as_dvec3().dot(d);
    let cy = -ny.as_dvec3().dot(d);
    if cx <= 0.0 || cy <= 0.0 {
        return 0.0;
    }
    cx * cy / (PI * r2 * r2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn always(_: Vec3, _: Vec3) -> bool {
        true
    }

    /// A unit square in the plane y = h, facing down.
    fn ceiling(h: f32) -> Patch {
        Patch::quad(
            [
                Vec3::new(0.0, h, 0.0),
                Vec3::new(1.0, h, 0.0),
                Vec3::new(1.0, h, 1.0),
                Vec3::new(0.0, h, 1.0),
            ],
            Vec3::new(0.5, h - 1.0, 0.5),
        )
    }

    /// Analytic values (Howell's catalogue of configuration factors).
    /// Mutation check: with the receiver's cosine left out of Lambert's
    /// formula (n·(R_k × R_{k+1}) replaced by |R_k × R_{k+1}|), the parallel
    /// squares give 0.869 and the test fails. Measured: 0.20024 (parallel),
    /// 0.19793 (perpendicular: the outer integral's 256 points near the
    /// shared edge, where F(dA → A) climbs to 0.5), 0.49960 (the 64-gon).
    #[test]
    fn analytic_form_factors() {
        // Parallel unit squares one unit apart: F = 0.19982 (256 points).
        let floor = ceiling(0.0);
        let floor = Patch::new(floor.triangles.clone(), Vec3::new(0.5, 1.0, 0.5));
        let f = patch_to_patch(&floor, &ceiling(1.0), 256, &always);
        assert!((f - 0.19982).abs() < 0.002, "parallel squares: {f}");
        // Perpendicular unit squares sharing an edge: F = 0.20004.
        let wall = Patch::quad(
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            Vec3::new(0.5, 0.5, 1.0),
        );
        let f = patch_to_patch(&floor, &wall, 256, &always);
        assert!((f - 0.20004).abs() < 0.004, "perpendicular squares: {f}");
        // A differential area to a coaxial disc of radius R at height h:
        // F = R² / (R² + h²); the disc as a 64-gon.
        let (r, h) = (1.0f32, 1.0f32);
        let k = 64;
        let rim = |i: usize| {
            let a = std::f32::consts::TAU * i as f32 / k as f32;
            Vec3::new(r * a.cos(), h, r * a.sin())
        };
        let tris: Vec<[Vec3; 3]> = (0..k)
            .map(|i| [Vec3::new(0.0, h, 0.0), rim(i), rim(i + 1)])
            .collect();
        let disc = Patch::new(tris, Vec3::ZERO);
        let f = point_to_patch(Vec3::ZERO, Vec3::Y, &disc, 256, &always);
        // The 64-gon's area is 0.16 % short of the disc's.
        assert!((f - 0.5).abs() < 0.003, "point to disc: {f}");
    }

    /// A blocker between the parallel squares takes the form factor to 0.
    #[test]
    fn visibility_is_honoured() {
        let floor = Patch::new(ceiling(0.0).triangles, Vec3::new(0.5, 1.0, 0.5));
        let blocked = |_: Vec3, _: Vec3| false;
        assert_eq!(patch_to_patch(&floor, &ceiling(1.0), 64, &blocked), 0.0);
        // Facing away: nothing.
        let up = Patch::new(ceiling(1.0).triangles, Vec3::new(0.5, 2.0, 0.5));
        assert_eq!(patch_to_patch(&floor, &up, 64, &always), 0.0);
    }
}
