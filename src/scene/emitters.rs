//! Area lights: every emissive triangle, selected in proportion to its power.
//! The reference tracer's next-event estimation and the photon shooter both
//! draw from this one distribution.

use super::World;
use crate::sampling::{Distribution, uniform_triangle};
use crate::trace::{geometric_normal, point_on};
use glam::{Vec2, Vec3};

/// A point sampled on an emitter.
#[derive(Clone, Copy, Debug)]
pub struct EmitterSample {
    pub tri: u32,
    pub point: Vec3,
    /// Front-facing geometric normal (the side that emits).
    pub normal: Vec3,
    pub uv: Vec2,
    /// Emitted radiance at the point (front side).
    pub radiance: Vec3,
    /// Probability density of the point, per unit area.
    pub pdf_area: f32,
}

#[derive(Clone, Debug, Default)]
pub struct Emitters {
    tris: Vec<u32>,
    dist: Distribution,
    /// Selection probability divided by area, per scene triangle (0 if not emissive).
    pdf_area: Vec<f32>,
    /// Total emitted power π Σ A·L̄ (W, channel mean).
    power: f64,
}

impl Emitters {
    pub fn new(world: &World) -> Self {
        let mut tris = Vec::new();
        let mut weights = Vec::new();
        for (i, t) in world.triangles.iter().enumerate() {
            let l = world.mean_emission(i);
            if l.max_element() > 0.0 {
                let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
                if area > 0.0 && area.is_finite() {
                    tris.push(i as u32);
                    weights.push(area as f64 * (l.x + l.y + l.z) as f64 / 3.0);
                }
            }
        }
        let dist = Distribution::new(weights);
        let mut pdf_area = vec![0.0; world.triangles.len()];
        for (k, &i) in tris.iter().enumerate() {
            let t = &world.triangles[i as usize];
            let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
            pdf_area[i as usize] = (dist.pmf(k) / area as f64) as f32;
        }
        let power = std::f64::consts::PI * dist.total();
        Self {
            tris,
            dist,
            pdf_area,
            power,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.dist.is_empty()
    }

    pub fn count(&self) -> usize {
        self.tris.len()
    }

    /// Total emitted power (channel mean, W).
    pub fn power(&self) -> f64 {
        self.power
    }

    /// Area density with which `sample` picks points on triangle `tri`.
    pub fn pdf_area(&self, tri: u32) -> f32 {
        self.pdf_area.get(tri as usize).copied().unwrap_or(0.0)
    }

    pub fn sample(&self, world: &World, u_select: f32, u_point: Vec2) -> Option<EmitterSample> {
        let (k, _) = self.dist.sample(u_select)?;
        let tri = self.tris[k];
        let t = &world.triangles[tri as usize];
        let b = uniform_triangle(u_point);
        let uv = world.uv(tri as usize, b);
        Some(EmitterSample {
            tri,
            point: point_on(t, b),
            normal: geometric_normal(t),
            uv,
            radiance: world.emission(tri as usize, uv),
            pdf_area: self.pdf_area[tri as usize],
        })
    }
}
