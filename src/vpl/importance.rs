//! View importance: how much each candidate lights what the camera sees.
//!
//! A fixed grid of camera rays finds up to K visible points; a candidate's
//! importance is its unshadowed contribution to them (luminance), with the
//! geometry term clamped so that a candidate lying next to a view point cannot
//! dominate.

use super::{Candidate, luminance};
use crate::scene::{Camera, World};
use crate::trace::{Bvh, Ray, geometric_normal, point_on};
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// A camera-visible surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewPoint {
    pub pos: Vec3,
    /// Shading normal facing the camera.
    pub normal: Vec3,
    pub albedo: Vec3,
}

/// Visible points through a √K × √K grid of film positions (pixel-grid
/// centres, the same every frame so that importance only changes when the
/// view or the scene does).
pub fn view_points(
    world: &World,
    bvh: &Bvh,
    cam: &Camera,
    width: u32,
    height: u32,
    count: usize,
) -> Vec<ViewPoint> {
    let aspect = width as f32 / height as f32;
    let ny = ((count as f32 / aspect).sqrt().round() as usize).max(1);
    let nx = (count / ny).max(1);
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let x = (i as f32 + 0.5) / nx as f32 * width as f32;
            let y = (j as f32 + 0.5) / ny as f32 * height as f32;
            let dir = cam.direction(x, y, width, height).normalize();
            let Some(hit) = bvh.intersect(&Ray::new(cam.position, dir), f32::INFINITY) else {
                continue;
            };
            let tri = hit.tri as usize;
            let t = &world.triangles[tri];
            let ng = geometric_normal(t);
            let ng_f = if dir.dot(ng) < 0.0 { ng } else { -ng };
            let mut ns = world.shading_normal(tri, hit.b, ng_f);
            if ns.dot(ng_f) < 0.0 {
                ns = -ns;
            }
            let albedo = world.albedo(tri, hit.b);
            out.push(ViewPoint {
                pos: point_on(t, hit.b),
                normal: ns,
                albedo,
            });
        }
    }
    out
}

/// The clamped geometry term G = cosθ_y cosθ_x / d², at most `g_max`.
#[inline]
pub fn geometry(c_pos: Vec3, c_n: Vec3, x: Vec3, x_n: Vec3, g_max: f32) -> f32 {
    let d = x - c_pos;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return 0.0;
    }
    let inv = d2.sqrt().recip();
    let cy = c_n.dot(d) * inv;
    let cx = -x_n.dot(d) * inv;
    if cy <= 0.0 || cx <= 0.0 {
        return 0.0;
    }
    (cy * cx / d2).min(g_max)
}

/// Unshadowed importance of every candidate for the view points.
///
/// The inner loop is `geometry` over the points with each point's
/// reflectance weight hoisted out (it runs for every candidate and point of
/// every accumulated frame: 2 900 × 256 on the Cornell box), summed in f32
/// per candidate (256 terms; the f64 sum it replaced differs by ~1e-7).
pub fn importance(cands: &[Candidate], points: &[ViewPoint], g_max: f32) -> Vec<f64> {
    if points.is_empty() {
        return vec![0.0; cands.len()];
    }
    // (position, normal, albedo luminance / π) of the points that reflect.
    let pts: Vec<(Vec3, Vec3, f32)> = points
        .iter()
        .map(|x| (x.pos, x.normal, luminance(x.albedo) as f32 * FRAC_1_PI))
        .filter(|p| p.2 > 0.0)
        .collect();
    let n = points.len() as f64;
    cands
        .par_iter()
        .with_min_len(64)
        .map(|c| {
            let p = luminance(c.power);
            if p <= 0.0 {
                return 0.0;
            }
            let s: f32 = pts
                .iter()
                .map(|&(x, xn, w)| geometry(c.pos, c.normal, x, xn, g_max) * w)
                .sum();
            p * s as f64 / n
        })
        .collect()
}

/// True if the candidate reaches at least one of (up to `tests`, evenly
/// strided) view points it faces, through the scene.
pub fn lights_any(
    world: &World,
    bvh: &Bvh,
    c: &Candidate,
    points: &[ViewPoint],
    tests: usize,
) -> bool {
    let facing: Vec<&ViewPoint> = points
        .iter()
        .filter(|x| geometry(c.pos, c.normal, x.pos, x.normal, f32::INFINITY) > 0.0)
        .collect();
    if facing.is_empty() {
        return false;
    }
    let step = facing.len().div_ceil(tests.max(1));
    let eps = world.ray_offset();
    let o = c.pos + c.normal * eps;
    facing.iter().step_by(step).any(|x| {
        let t = x.pos + x.normal * eps;
        !bvh.occluded(&Ray::new(o, t - o), 1.0)
    })
}
