//! Direct light at the vertices: what the display interpolates.
//!
//! An element's solved value is a mean over its area, and Gouraud shading
//! between the means of the elements around each vertex blurs whatever
//! varies within an element, above all the direct light: shadows, and the
//! fall-off under a lamp. So the display takes the direct light of the
//! emitters and the punctual lights *at each vertex*:
//!
//! - **Emitters:** for each emitting triangle, Lambert's exact unoccluded
//!   point-to-triangle factor times the share of 16 shadow rays to its
//!   stratified points that arrive (`form_factor::point_to_patch`), times
//!   its mean emitted radiance. Punctual lights: one shadow ray each.
//! - **The rest** of each element's incident radiance (interreflection,
//!   sky, and what the element mean of the direct light differs by) is
//!   averaged at the vertices as before: vertex value = mean of
//!   (H_e − D̄_e) over the elements around it + D(vertex), where D̄_e is the
//!   mean of D at the element's corners. A uniform field is unchanged; a
//!   field linear over each element is reproduced exactly.
//! - Computed once per mesh (`Mesh::lit`), so the window's looks at a
//!   converging solve pay it once.
//!
//! On the Cornell box (64², 8192-spp reference) this took the shooting
//! solver's relMSE from 0.0233 to 0.0057 at 1060 elements and from 0.0057
//! to 0.0014 at 4240 (docs/radiosity.md).

use super::form_factor::{Patch, point_to_patch};
use super::mesh::Mesh;
use crate::scene::World;
use crate::trace::{Bvh, Ray, geometric_normal, triangle_area};
use glam::Vec3;
use rayon::prelude::*;
use std::sync::Arc;

/// Shadow rays per vertex and emitting triangle.
pub const RAYS: usize = 16;
/// Most emitting triangles evaluated at the vertices (the brightest); the
/// others' light stays in the element means.
pub const MAX_EMITTERS: usize = 64;

/// Direct incident radiance (irradiance / π) at each vertex of `mesh`.
pub fn direct(world: &World, bvh: &Bvh, mesh: &Mesh) -> Vec<Vec3> {
    at_vertices(&DirectLight::new(world, bvh), mesh)
}

fn at_vertices(at: &DirectLight, mesh: &Mesh) -> Vec<Vec3> {
    mesh.vertex_points()
        .par_iter()
        .map(|&(p, n)| at.at(p, n))
        .collect()
}

/// The direct light of the emitters (the brightest [`MAX_EMITTERS`]) and
/// the punctual lights at any point: what [`direct`] takes at vertices.
struct DirectLight<'a> {
    world: &'a World,
    bvh: &'a Bvh,
    emitters: Vec<(Patch, Vec3, f32)>,
    offset: f32,
}

impl<'a> DirectLight<'a> {
    fn new(world: &'a World, bvh: &'a Bvh) -> Self {
        let mut emitters: Vec<(Patch, Vec3, f32)> = (0..world.triangles.len())
            .filter_map(|t| {
                let tri = world.triangles[t];
                let (e, a) = (world.mean_emission(t), triangle_area(&tri));
                (e.max_element() > 0.0 && a > 0.0).then(|| {
                    (
                        Patch::new(vec![tri], tri[0] + geometric_normal(&tri)),
                        e,
                        e.max_element() * a,
                    )
                })
            })
            .collect();
        emitters.sort_by(|a, b| b.2.total_cmp(&a.2));
        emitters.truncate(MAX_EMITTERS);
        Self {
            world,
            bvh,
            emitters,
            offset: 1e-5 * world.diagonal().max(1e-6),
        }
    }

    /// At `p`, normal `n` (zero: none).
    fn at(&self, p: Vec3, n: Vec3) -> Vec3 {
        if n == Vec3::ZERO {
            return Vec3::ZERO;
        }
        let visible =
            |x: Vec3, y: Vec3| !self.bvh.occluded(&Ray::new(x, (y - x) * (1.0 - 1e-4)), 1.0);
        let o = p + n * self.offset;
        let from: Vec3 = self
            .emitters
            .iter()
            .map(|(patch, e, _)| *e * point_to_patch(o, n, patch, RAYS, &visible) as f32)
            .sum();
        from + super::solve::punctual(self.world, self.bvh, p, o, n)
    }
}

/// How far the mesh's display of the direct light is from the direct
/// light itself: at 4 stratified points in each element, the squared
/// difference between the direct light and its linear interpolation from
/// the element's vertices, relative as relMSE weighs it (over its square
/// plus 10⁻² of the vertices' mean square), weighted by area. The discontinuity
/// mesher chooses its cuts' share by it. Caches the vertices' direct light
/// in `mesh.lit`, so a mesh chosen by it pays for that once.
pub fn direct_error(world: &World, bvh: &Bvh, mesh: &Mesh) -> f64 {
    const POINTS: usize = 4;
    let at = DirectLight::new(world, bvh);
    let d = mesh.lit.get_or_init(|| Arc::new(at_vertices(&at, mesh)));
    let floor = 1e-2 * d.iter().map(|v| v.length_squared() as f64).sum::<f64>()
        / d.len().max(1) as f64
        + 1e-30;
    mesh.elements
        .par_iter()
        .map(|e| {
            let l = &mesh.leaves[e.leaf as usize];
            let mut err = 0.0f64;
            for k in 0..POINTS {
                let w = l.weights(k, POINTS);
                let p = l.p[0] * w[0] + l.p[1] * w[1] + l.p[2] * w[2];
                let lerp: Vec3 = (0..3).map(|i| d[e.vertices[i] as usize] * w[i]).sum();
                let off = (e.centroid - p) * 1e-3;
                let exact = at.at(p + off, e.normal);
                let diff = lerp - exact;
                err += diff.length_squared() as f64 / (exact.length_squared() as f64 + floor);
            }
            err * e.area as f64 / POINTS as f64
        })
        .sum()
}

/// The mesh's direct light at its vertices, computed on first use.
pub fn lit<'a>(world: &World, mesh: &'a Mesh) -> &'a Arc<Vec<Vec3>> {
    mesh.lit
        .get_or_init(|| Arc::new(direct(world, &world.bvh(), mesh)))
}

/// Gouraud values at the vertices for the element values `incident`
/// (incident radiance): the rest averaged, the direct light at the vertex
/// added (see the module's text), T-junctions resolved.
pub fn gouraud(world: &World, mesh: &Mesh, incident: &[Vec3]) -> Vec<Vec3> {
    let d = lit(world, mesh);
    let rest: Vec<Vec3> = mesh
        .elements
        .iter()
        .zip(incident)
        .map(|(e, h)| *h - e.vertices.iter().map(|&v| d[v as usize]).sum::<Vec3>() / 3.0)
        .collect();
    let mut at = mesh.vertex_means(&rest);
    for (a, d) in at.iter_mut().zip(d.iter()) {
        *a = (*a + *d).max(Vec3::ZERO);
    }
    mesh.resolve_t_junctions(&mut at);
    at
}
