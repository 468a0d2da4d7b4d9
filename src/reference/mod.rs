//! The unbiased reference: a CPU path tracer over exactly the scene model,
//! light model and camera the GPU renderer uses.
//!
//! Lambertian surfaces only. At each vertex: emission (front faces only),
//! next-event estimation towards one area-light point chosen by power and
//! towards every punctual light (the sun among them), then a cosine-sampled
//! continuation; a ray that escapes sees the sky. Area
//! lights combine NEE and BSDF hits with the power heuristic (MIS). Russian
//! roulette from the fourth vertex keeps infinite-bounce paths unbiased.
//! Pixels are box-filtered: each sample is uniform over the pixel's area.

use crate::frame::{Frame, FrameError};
use crate::sampling::{self, Rng, cosine_hemisphere, uniform, uniform2};
use crate::scene::World;
use crate::scene::emitters::Emitters;
use crate::trace::{Bvh, Ray, geometric_normal, point_on, surface_origin};
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// How area lights are estimated. `BsdfOnly` (no NEE) is the slow, simple
/// estimator that tests hold the MIS estimator against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Estimator {
    #[default]
    Mis,
    BsdfOnly,
}

#[derive(Clone, Debug)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Diffuse reflections along a path: 0 = emitters only, 1 = direct light;
    /// `None` = unlimited (Russian roulette ends paths).
    pub max_bounces: Option<u32>,
    pub seed: u64,
    pub camera: Option<usize>,
    pub estimator: Estimator,
    /// Box-filter each pixel (uniform film positions over its area). False:
    /// every sample through the pixel centre, to compare with renders that
    /// point-sample (the GPU renderer without `--accumulate`).
    pub box_filter: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 256,
            height: 256,
            spp: 64,
            max_bounces: None,
            seed: 0,
            camera: None,
            estimator: Estimator::Mis,
            box_filter: true,
        }
    }
}

/// Everything a path needs to see the scene.
pub struct Context<'a> {
    pub world: &'a World,
    pub bvh: &'a Bvh,
    pub emitters: Emitters,
}

impl<'a> Context<'a> {
    pub fn new(world: &'a World, bvh: &'a Bvh) -> Self {
        Self {
            world,
            bvh,
            emitters: Emitters::new(world),
        }
    }

    /// Radiance arriving at `ray.origin` from direction `ray.dir` (unit length).
    pub fn radiance(&self, mut ray: Ray, rng: &mut Rng, settings: &Settings) -> Vec3 {
        let world = self.world;
        let max = settings.max_bounces.unwrap_or(u32::MAX);
        let nee = settings.estimator == Estimator::Mis;
        let mut l = Vec3::ZERO;
        let mut thr = Vec3::ONE;
        // Solid-angle pdf of the direction sampled at the previous vertex (None: camera).
        let mut prev_pdf: Option<f32> = None;
        let mut depth = 0u32;
        loop {
            let Some(hit) = self.bvh.intersect(&ray, f32::INFINITY) else {
                // Escaped: the sky. Camera rays see it; continuation rays
                // are cosine-sampled, so this is the sky's estimate by
                // cosine sampling (no NEE towards it).
                if let Some(sky) = &world.sky {
                    l += thr * sky.radiance(ray.dir.normalize());
                }
                break;
            };
            let tri = hit.tri as usize;
            let t = &world.triangles[tri];
            let ng = geometric_normal(t);
            let p = point_on(t, hit.b);
            let uv = world.uv(tri, hit.b);
            let front = ray.dir.dot(ng) < 0.0;
            let ng_f = if front { ng } else { -ng };
            let mut ns = world.shading_normal(tri, hit.b, ng_f);
            if ns.dot(ng_f) < 0.0 {
                ns = -ns;
            }

            if front {
                let le = world.emission(tri, uv);
                if le.max_element() > 0.0 {
                    let w = match prev_pdf {
                        Some(pb) if nee => {
                            let cos_l = -ray.dir.dot(ng);
                            let pl = self.emitters.pdf_area(hit.tri) * hit.t * hit.t / cos_l;
                            power_heuristic(pb, pl)
                        }
                        _ => 1.0,
                    };
                    l += thr * le * w;
                }
            }
            if depth >= max {
                break;
            }
            let albedo = world.albedo(tri, hit.b);
            if albedo.max_element() <= 0.0 {
                break;
            }
            let origin = surface_origin(t, p, ng_f);
            let brdf = albedo * FRAC_1_PI;

            if nee && let Some(s) = self.emitters.sample(world, uniform(rng), uniform2(rng)) {
                let target = surface_origin(&world.triangles[s.tri as usize], s.point, s.normal);
                let d = target - origin;
                let dist2 = d.length_squared();
                let wi = d / dist2.sqrt();
                let cos_l = -wi.dot(s.normal);
                let cos_s = wi.dot(ns);
                if cos_l > 0.0
                    && cos_s > 0.0
                    && wi.dot(ng_f) > 0.0
                    && !self.bvh.occluded(&Ray::new(origin, d), 1.0)
                {
                    let pl = s.pdf_area * dist2 / cos_l;
                    let w = power_heuristic(pl, cos_s * FRAC_1_PI);
                    l += thr * brdf * s.radiance * (cos_s * w / pl);
                }
            }
            for light in &world.lights {
                let (wi, dist, e) = light.incident(p);
                let cos_s = wi.dot(ns);
                if cos_s <= 0.0 || wi.dot(ng_f) <= 0.0 || e.max_element() <= 0.0 {
                    continue;
                }
                let occluded = if dist.is_finite() {
                    self.bvh
                        .occluded(&Ray::new(origin, light.position - origin), 1.0)
                } else {
                    self.bvh.occluded(&Ray::new(origin, wi), f32::INFINITY)
                };
                if !occluded {
                    l += thr * brdf * e * cos_s;
                }
            }

            let wi = cosine_hemisphere(ns, uniform2(rng));
            let cos_s = wi.dot(ns);
            if wi.dot(ng_f) <= 0.0 || cos_s <= 0.0 {
                break;
            }
            thr *= albedo; // brdf · cos / pdf = albedo
            depth += 1;
            if depth >= 3 {
                let q = thr.max_element().min(0.95);
                if uniform(rng) >= q {
                    break;
                }
                thr /= q;
            }
            prev_pdf = Some(cos_s * FRAC_1_PI);
            ray = Ray::new(origin, wi);
        }
        l
    }
}

fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2.is_infinite() {
        1.0
    } else {
        a2 / (a2 + b2)
    }
}

/// Renders the linear radiance image. `progress` is called once per finished row.
pub fn render(
    world: &World,
    bvh: &Bvh,
    s: &Settings,
    progress: &(dyn Fn() + Sync),
) -> Result<Frame, FrameError> {
    let mut frame = Frame::new(s.width, s.height)?;
    let ctx = Context::new(world, bvh);
    let cam = world.camera(s.camera);
    let (w, h) = (s.width, s.height);
    let spp = s.spp.max(1);
    frame
        .pixels
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let pixel = (y * w as usize + x) as u64;
                let mut sum = Vec3::ZERO;
                for i in 0..spp {
                    // One stream per sample, not per pixel: a path's length
                    // varies, so a shared stream would shift every later
                    // sample's numbers. Keyed this way, sample i of a pixel
                    // draws the same numbers in every frame of a sequence
                    // (common random numbers), and the reference's noise
                    // stays put instead of flickering.
                    let mut rng = sampling::sample_stream(s.seed, pixel, i);
                    let j = uniform2(&mut rng);
                    let j = if s.box_filter {
                        j
                    } else {
                        glam::Vec2::splat(0.5)
                    };
                    let dir = cam
                        .direction(x as f32 + j.x, y as f32 + j.y, w, h)
                        .normalize();
                    let l = ctx.radiance(Ray::new(cam.position, dir), &mut rng, s);
                    if l.is_finite() {
                        sum += l;
                    }
                }
                *px = sum / spp as f32;
            }
            progress();
        });
    Ok(frame)
}
