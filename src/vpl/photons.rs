//! Photon shooting: M light paths from the scene's lights, each diffuse
//! vertex a candidate VPL.
//!
//! Path k draws from its own random stream keyed by (seed, k), so in a static
//! scene candidate (k, bounce) is the same every frame, and when the scene
//! moves it moves with it. A light is chosen by power (area emitters as one
//! group, then each punctual light, then the sky); paths continue by cosine sampling with
//! Russian roulette on albedo.

use super::{Candidate, Pool, luminance};
use crate::sampling::{self, Distribution, Rng, cosine_hemisphere, uniform, uniform2};
use crate::scene::emitters::Emitters;
use crate::scene::{World, WorldLightKind};
use crate::trace::{Bvh, Ray, geometric_normal, point_on, surface_origin};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::{FRAC_1_PI, PI, TAU};

/// A guard on vertices per path, not a depth limit: Russian roulette
/// survives a vertex with probability at most 0.95, so 0.95¹⁰²⁴ ≈ 10⁻²³ of
/// paths reach it. (It was 32, and cut the light of every path longer:
/// 0.9³³ ≈ 3 % of a closed white room's image at albedo 0.9, 18 % at 0.95;
/// `the_full_pool_solves_the_furnace` fails with it.)
pub const MAX_BOUNCES: u32 = 1024;

/// The lights a photon can start from, with their power.
pub struct LightTable {
    dist: Distribution,
    /// Radius and centre of the scene's bounding sphere (directional lights).
    radius: f32,
    centre: Vec3,
    /// Where the sky's and the directional lights' photons are aimed.
    focus: Option<Focus>,
}

/// A sphere that the sky's and the directional lights' photons are aimed
/// at, besides the whole scene: around what the camera sees. Their
/// beams enter the scene over its bounding sphere's cross-section; where
/// the camera sees a room lit through a window, a beam lands on the
/// window's part of that cross-section once in thousands of paths (the
/// rest light the roof or the ground), so few distinct VPLs light the room
/// and one frame is splotched. With a focus, a beam's origin is drawn from
/// a mixture: with probability [`UNFOCUSED`] uniformly over the whole
/// cross-section, and otherwise over the focus's; its flux is divided by
/// the mixture's density where it lands, so the estimate stays unbiased
/// whatever the focus (every point of the cross-section keeps a density).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Focus {
    pub centre: Vec3,
    pub radius: f32,
}

/// The share of the sky's and suns' beams drawn over the whole scene when
/// a focus is set.
pub const UNFOCUSED: f32 = 0.25;

/// Power of each light group (W, channel mean): area emitters first, then
/// each punctual light.
pub fn light_powers(world: &World, emitters: &Emitters) -> (Vec<f64>, f32, Vec3) {
    let (centre, radius) = world.bounding_sphere();
    let mut powers = vec![emitters.power()];
    for l in &world.lights {
        let i = luminance(l.intensity);
        powers.push(match l.kind {
            WorldLightKind::Point => 4.0 * std::f64::consts::PI * i,
            WorldLightKind::Spot {
                cos_inner,
                cos_outer,
            } => {
                // ∫ falloff dω = 2π [(1 − cos_i) + (cos_i − cos_o)/3] for glTF's squared ramp.
                let (ci, co) = (cos_inner as f64, cos_outer as f64);
                2.0 * std::f64::consts::PI * ((1.0 - ci) + (ci - co).max(0.0) / 3.0) * i
            }
            WorldLightKind::Directional => std::f64::consts::PI * (radius as f64).powi(2) * i,
        });
    }
    // The sky: every direction's radiance through a disk of the bounding
    // sphere's cross-section, πR² ∫ L dω.
    if let Some(sky) = &world.sky {
        powers.push(std::f64::consts::PI * (radius as f64).powi(2) * luminance(sky.integral()));
    }
    (powers, radius, centre)
}

impl LightTable {
    pub fn new(world: &World, emitters: &Emitters) -> Self {
        Self::focused(world, emitters, None)
    }

    /// The lights, with the sky's and the directional lights' beams aimed
    /// at `focus` too (see [`Focus`]).
    pub fn focused(world: &World, emitters: &Emitters, focus: Option<Focus>) -> Self {
        let (powers, radius, centre) = light_powers(world, emitters);
        Self {
            dist: Distribution::new(powers),
            radius,
            centre,
            focus,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.dist.is_empty()
    }
}

/// Shoots `paths` light paths (numbered from `first_path`) and returns every
/// diffuse vertex. Deterministic for a given seed, whatever the thread count.
pub fn shoot(
    world: &World,
    bvh: &Bvh,
    emitters: &Emitters,
    paths: usize,
    seed: u64,
    first_path: u64,
) -> Pool {
    shoot_focused(world, bvh, emitters, (paths, None), seed, first_path)
}

/// [`shoot`] with the sky's and the directional lights' beams aimed at
/// `focus` too (see [`Focus`]).
pub fn shoot_focused(
    world: &World,
    bvh: &Bvh,
    emitters: &Emitters,
    (paths, focus): (usize, Option<Focus>),
    seed: u64,
    first_path: u64,
) -> Pool {
    let lights = LightTable::focused(world, emitters, focus);
    if lights.is_empty() || paths == 0 {
        return Pool {
            candidates: Vec::new(),
            paths,
        };
    }
    let per_path: Vec<Vec<Candidate>> = (0..paths)
        .into_par_iter()
        .with_min_len(64)
        .map(|k| {
            let id = first_path + k as u64;
            let mut rng = sampling::stream(seed ^ sampling::salt::PHOTONS, id);
            trace_path(world, bvh, emitters, &lights, &mut rng, k as u32)
        })
        .collect();
    Pool {
        candidates: per_path.into_iter().flatten().collect(),
        paths,
    }
}

fn trace_path(
    world: &World,
    bvh: &Bvh,
    emitters: &Emitters,
    lights: &LightTable,
    rng: &mut Rng,
    k: u32,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    // Every path draws the same number of start-up numbers, whatever light it
    // picks, so that a change of light choice does not shift later numbers.
    let u_light = uniform(rng);
    let u_a = uniform(rng);
    let u_b = uniform2(rng);
    let u_dir = uniform2(rng);
    let Some((li, p_light)) = lights.dist.sample(u_light) else {
        return out;
    };
    let p_light = p_light as f32;
    // (origin, direction, flux α carried by the ray, origin triangle for the offset)
    let (origin, dir, mut alpha) = if li == 0 {
        let Some(s) = emitters.sample(world, u_a, u_b) else {
            return out;
        };
        let p0 = s.radiance / (p_light * s.pdf_area);
        if !p0.is_finite() {
            return out;
        }
        out.push(Candidate {
            pos: s.point,
            normal: s.normal,
            power: p0,
            path: k,
            bounce: 0,
        });
        let dir = cosine_hemisphere(s.normal, u_dir);
        let o = surface_origin(&world.triangles[s.tri as usize], s.point, s.normal);
        (o, dir, p0 * PI)
    } else if li > world.lights.len() {
        // The sky: a direction ω towards it by its radiance, then a point on
        // the disk of radius R across ω, beyond the bounding sphere.
        let Some(sky) = &world.sky else {
            return out;
        };
        let (w, pdf) = sky.sample(u_dir);
        let (o, per_area) = beam_origin(lights, -w, u_a, u_b);
        (o, -w, sky.radiance(w) * per_area / (pdf * p_light))
    } else {
        let l = &world.lights[li - 1];
        match l.kind {
            WorldLightKind::Point => {
                let dir = uniform_sphere(u_dir);
                (l.position, dir, l.intensity * (4.0 * PI) / p_light)
            }
            WorldLightKind::Spot {
                cos_inner,
                cos_outer,
            } => {
                // Uniform in the outer cone.
                let cos = 1.0 - u_dir.x * (1.0 - cos_outer);
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = TAU * u_dir.y;
                let (t, b) = sampling::basis(l.direction);
                let dir =
                    (t * (sin * phi.cos()) + b * (sin * phi.sin()) + l.direction * cos).normalize();
                let pdf = 1.0 / (TAU * (1.0 - cos_outer).max(1e-7));
                let f = crate::scene::spot_falloff(cos, cos_inner, cos_outer);
                (l.position, dir, l.intensity * f / (p_light * pdf))
            }
            WorldLightKind::Directional => {
                let d = l.direction;
                let (o, per_area) = beam_origin(lights, d, u_a, u_b);
                (o, d, l.intensity * per_area / p_light)
            }
        }
    };
    if alpha.max_element() <= 0.0 {
        return out;
    }
    let mut ray = Ray::new(origin, dir);
    for bounce in 1..=MAX_BOUNCES {
        let Some(hit) = bvh.intersect(&ray, f32::INFINITY) else {
            break;
        };
        let tri = hit.tri as usize;
        let t = &world.triangles[tri];
        let ng = geometric_normal(t);
        let ng_f = if ray.dir.dot(ng) < 0.0 { ng } else { -ng };
        let mut ns = world.shading_normal(tri, hit.b, ng_f);
        if ns.dot(ng_f) < 0.0 {
            ns = -ns;
        }
        let p = point_on(t, hit.b);
        let albedo = world.albedo(tri, hit.b);
        if albedo.max_element() <= 0.0 {
            break;
        }
        out.push(Candidate {
            pos: p,
            normal: ns,
            power: alpha * albedo * FRAC_1_PI,
            path: k,
            bounce,
        });
        let q = albedo.max_element().min(0.95);
        if uniform(rng) >= q {
            break;
        }
        let wi = cosine_hemisphere(ns, uniform2(rng));
        if wi.dot(ng_f) <= 0.0 {
            break;
        }
        alpha *= albedo / q;
        ray = Ray::new(surface_origin(t, p, ng_f), wi);
    }
    out
}

/// Where a parallel beam travelling along `d` enters the scene, and the
/// area it stands for (one over the density per unit area): uniformly on
/// the disk of the bounding sphere's radius across `d`, two radii back from
/// the centre; with a focus, from the mixture of that disk and the
/// focus's disk on the same plane that [`Focus`] describes (`u_pick`
/// chooses the part).
fn beam_origin(lights: &LightTable, d: Vec3, u_pick: f32, u: Vec2) -> (Vec3, f32) {
    let (t, b) = sampling::basis(d);
    let back = lights.centre - d * (2.0 * lights.radius);
    let on = |c: Vec3, r: f32| {
        let phi = TAU * u.y;
        c + (t * phi.cos() + b * phi.sin()) * (r * u.x.sqrt())
    };
    let area = |r: f32| PI * r * r;
    let Some(f) = lights.focus else {
        return (on(back, lights.radius), area(lights.radius));
    };
    let rel = f.centre - back;
    let fc = back + t * rel.dot(t) + b * rel.dot(b);
    let full = u_pick < UNFOCUSED;
    let o = if full {
        on(back, lights.radius)
    } else {
        on(fc, f.radius)
    };
    // The part drawn from holds its point by construction (no rounding at
    // its rim); the other is asked.
    let in_full = full || (o - back).length_squared() <= lights.radius * lights.radius;
    let in_focus = !full || (o - fc).length_squared() <= f.radius * f.radius;
    let density = UNFOCUSED * f32::from(u8::from(in_full)) / area(lights.radius)
        + (1.0 - UNFOCUSED) * f32::from(u8::from(in_focus)) / area(f.radius);
    (o, 1.0 / density)
}

fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}
