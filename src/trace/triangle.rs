//! Watertight ray/triangle intersection (Woop, Benthin & Wald, JCGT 2013).
//! Edge functions are evaluated in a ray-aligned sheared space, and exactly
//! zero values are recomputed in f64, so a ray through a shared edge or vertex
//! hits at least one of the triangles that share it.

use super::Ray;
use glam::{Vec2, Vec3};

/// Per-ray constants of the watertight test, computed once per ray.
#[derive(Clone, Copy, Debug)]
pub struct RayPrep {
    pub origin: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl RayPrep {
    pub fn new(ray: &Ray) -> Self {
        let d = ray.dir;
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self {
            origin: ray.origin,
            kx,
            ky,
            kz,
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
            sz: 1.0 / d[kz],
        }
    }
}

/// Hit distance in [0, t_max) and barycentrics (b1, b2), or `None`.
/// Both faces are hit.
#[inline]
pub fn intersect_triangle(r: &RayPrep, tri: &[Vec3; 3], t_max: f32) -> Option<(f32, Vec2)> {
    // Arrays, so that the per-ray axis permutation is a plain indexed load.
    let a = (tri[0] - r.origin).to_array();
    let b = (tri[1] - r.origin).to_array();
    let c = (tri[2] - r.origin).to_array();
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let ax = a[kx] - r.sx * a[kz];
    let ay = a[ky] - r.sy * a[kz];
    let bx = b[kx] - r.sx * b[kz];
    let by = b[ky] - r.sy * b[kz];
    let cx = c[kx] - r.sx * c[kz];
    let cy = c[ky] - r.sy * c[kz];
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let az = r.sz * a[kz];
    let bz = r.sz * b[kz];
    let cz = r.sz * c[kz];
    let t_scaled = u * az + v * bz + w * cz;
    let (t_scaled, det_abs) = if det < 0.0 {
        (-t_scaled, -det)
    } else {
        (t_scaled, det)
    };
    // t = 0 counts (as in the paper): a ray that starts exactly on a
    // neighbouring face, at an edge, must not slip out through it.
    if t_scaled < 0.0 || t_scaled >= t_max * det_abs {
        return None;
    }
    let inv = 1.0 / det;
    Some((t_scaled / det_abs, Vec2::new(v * inv, w * inv)))
}
