//! Solvers of B_i = E_i + ρ_i (D_i + Σ_j F_ij B_j) over a mesh's elements,
//! in radiance units (B/π): E the emitted radiance, D the incident radiance
//! the punctual lights and the sky deliver directly (`direct`), the rest
//! the incident radiance H_i gathered from the other elements.
//!
//! - **Progressive refinement** (`shoot`, Cohen et al. 1988): the elements
//!   with the most unshot power shoot it to every element their hemicube
//!   sees, through reciprocity, ΔH_j = ΔB_i F_ij A_i / A_j; a batch of
//!   them at a time (one GPU submission of hemicubes). Power is booked as
//!   it goes: absorbed (1 − ρ_j) ΔH_j A_j, escaped ΔB_i A_i (1 − Σ_j F_ij),
//!   so injected = absorbed + escaped + unshot holds at every step. Until
//!   it converges, the display adds the ambient term: the unshot power
//!   spread over the area and interreflected, R Σ U_i A_i / Σ A_i with
//!   R = 1 / (1 − ρ̄).
//! - **Jacobi** gathering (`jacobi`), every row held, for small scenes as
//!   a cross-check: it uses each element's own row, F_ij from i's hemicube,
//!   where shooting uses the shooter's row transposed by reciprocity.

use super::hemicube::Row;
use super::mesh::{Leaf, Mesh};
use crate::sampling::cosine_hemisphere;
use crate::scene::World;
use crate::trace::{Bvh, Ray, offset_origin};
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// Anything that gives form-factor rows for elements.
pub trait FormFactors {
    /// Row i: F_ij for every element j that element i sees.
    fn rows(&mut self, elements: &[u32]) -> Result<Vec<Row>, super::RadiosityError>;
    /// Rows computed per call (the natural batch).
    fn batch(&self) -> usize;
}

/// When a solver stops.
#[derive(Clone, Copy, Debug)]
pub struct Stop {
    /// Share of the injected power left unshot (shooting), or largest
    /// relative change of an iteration (Jacobi).
    pub tolerance: f64,
    /// Most shots (shooting) or sweeps (Jacobi).
    pub iterations: usize,
}

#[derive(Clone, Debug, Default)]
pub struct Solution {
    /// B per element, radiance units.
    pub radiosity: Vec<Vec3>,
    /// Incident radiance per element, D + Σ F B.
    pub incident: Vec<Vec3>,
    /// Ambient incident radiance for display, added where the incident
    /// radiance is positive (it shrinks with the unshot power).
    pub ambient: Vec3,
    /// Shots (shooting) or sweeps (Jacobi) taken.
    pub steps: usize,
    /// Unshot share of the injected power at the end (shooting).
    pub unshot: f64,
    /// Power books, W/π per channel summed: injected (emitted plus direct
    /// light arriving), absorbed, escaped, unshot.
    pub injected: f64,
    pub absorbed: f64,
    pub escaped: f64,
    pub left: f64,
    /// Links of the hierarchical solver (0 for the others).
    pub links: usize,
    /// Of those, the links between clusters of triangles.
    pub cluster_links: usize,
    /// Standard error of each element's B (stochastic solvers; empty for
    /// the deterministic ones).
    pub std_error: Vec<Vec3>,
}

fn sum(v: Vec3) -> f64 {
    (v.x + v.y + v.z) as f64
}

/// Incident radiance (irradiance / π) from the punctual lights and the sky
/// at every element: the mean over 16 stratified points (sky: one
/// cosine-distributed direction per point) with BVH shadow rays. These are
/// direct-only emitters: their light enters the solve here, once.
pub fn direct(world: &World, bvh: &Bvh, mesh: &Mesh) -> Vec<Vec3> {
    direct_leaves(world, bvh, &mesh.leaves)
}

/// Incident radiance from the punctual lights at `p` (normal `n`), each
/// seen by one shadow ray from `o` (`p` moved off its surface).
pub fn punctual(world: &World, bvh: &Bvh, p: Vec3, o: Vec3, n: Vec3) -> Vec3 {
    let mut acc = Vec3::ZERO;
    for light in &world.lights {
        let (wi, dist, irr) = light.incident(p);
        let cos = wi.dot(n);
        if cos <= 0.0 || irr.max_element() <= 0.0 {
            continue;
        }
        let blocked = if dist.is_finite() {
            bvh.occluded(&Ray::new(o, light.position - o), 1.0)
        } else {
            bvh.occluded(&Ray::new(o, wi), f32::INFINITY)
        };
        if !blocked {
            acc += irr * cos * std::f32::consts::FRAC_1_PI;
        }
    }
    acc
}

/// [`direct`] on both sides of each leaf: 2k the front (along the geometric
/// normal), 2k + 1 the back, the order of a mesh's elements.
pub fn direct_leaves(world: &World, bvh: &Bvh, leaves: &[Leaf]) -> Vec<Vec3> {
    const K: usize = 16;
    if world.lights.is_empty() && world.sky.is_none() {
        return vec![Vec3::ZERO; 2 * leaves.len()];
    }
    leaves
        .par_iter()
        .flat_map_iter(|leaf| {
            let front = crate::trace::geometric_normal(&leaf.p);
            [front, -front].map(|normal| {
                let mut acc = Vec3::ZERO;
                for k in 0..K {
                    let (p, _) = leaf.point(k, K);
                    let o = offset_origin(p, normal, crate::trace::magnitude(&leaf.p));
                    acc += punctual(world, bvh, p, o, normal);
                    if let Some(sky) = &world.sky {
                        // Cosine-distributed: the estimate of ∫ L cos dω / π is L.
                        let v = Vec2::new(
                            super::form_factor::radical_inverse(k as u32 ^ 0x5bd1),
                            (k as f32 + 0.37) / K as f32,
                        );
                        let d = cosine_hemisphere(normal, v);
                        if !bvh.occluded(&Ray::new(o, d), f32::INFINITY) {
                            acc += sky.radiance(d);
                        }
                    }
                }
                acc / K as f32
            })
        })
        .collect()
}

/// What a solver reports after every batch or sweep: its residual, and the
/// incident radiance so far per element, ambient term included (the
/// display's values), computed only if the caller asks for it. The caller
/// returns false to stop the solve there (it returns what it has).
pub type Report<'a> = &'a mut dyn FnMut(f64, &dyn Fn() -> Vec<Vec3>) -> bool;

/// `incident` with `ambient` added where light arrived: the display's
/// values while unshot power is left.
pub fn with_ambient(incident: &[Vec3], ambient: Vec3) -> Vec<Vec3> {
    incident
        .iter()
        .map(|h| {
            if h.max_element() > 0.0 {
                *h + ambient
            } else {
                *h
            }
        })
        .collect()
}

/// The ambient term: the unshot power spread over the elements that take
/// part, those that received light (a closed room's outer sides do not),
/// and interreflected by their mean albedo. Returns it and the unshot
/// power per channel.
fn ambient(mesh: &Mesh, h: &[Vec3], unshot: &[Vec3]) -> (Vec3, DVec3) {
    let el = &mesh.elements;
    let area = |i: usize| el[i].area as f64;
    let n = el.len();
    let part = |i: &usize| h[*i].max_element() > 0.0;
    let total_area: f64 = (0..n).filter(part).map(area).sum::<f64>().max(1e-30);
    let rho: f64 = (0..n)
        .filter(part)
        .map(|i| sum(el[i].albedo) / 3.0 * area(i))
        .sum::<f64>()
        / total_area;
    let left: DVec3 = unshot
        .iter()
        .enumerate()
        .map(|(i, u)| u.as_dvec3() * area(i))
        .sum();
    ((left / total_area / (1.0 - rho).max(1e-3)).as_vec3(), left)
}

/// Progressive refinement. `progress(unshot share, …)` after every batch.
pub fn shoot(
    mesh: &Mesh,
    direct: &[Vec3],
    ff: &mut dyn FormFactors,
    stop: Stop,
    progress: Report<'_>,
) -> Result<Solution, super::RadiosityError> {
    let el = &mesh.elements;
    let n = el.len();
    let mut h: Vec<Vec3> = direct.to_vec();
    let mut b: Vec<Vec3> = (0..n)
        .map(|i| el[i].emission + el[i].albedo * h[i])
        .collect();
    let mut unshot = b.clone();
    let mut books = Solution::default();
    let area = |i: usize| el[i].area as f64;
    let mut absorbed = DVec3::ZERO;
    for i in 0..n {
        books.injected += (sum(el[i].emission) + sum(h[i])) * area(i);
        absorbed += ((Vec3::ONE - el[i].albedo) * h[i]).as_dvec3() * area(i);
    }
    let mut escaped = 0.0f64;
    // Rows held for re-shooting, up to a memory cap.
    let mut cache: HashMap<u32, Row> = HashMap::new();
    let mut cached = 0usize;
    const CACHE_ENTRIES: usize = 32 << 20;
    let power = |u: &[Vec3], i: usize| sum(u[i]) * area(i);
    let mut shots = 0;
    loop {
        let left: f64 = (0..n).map(|i| power(&unshot, i)).sum();
        let share = if books.injected > 0.0 {
            left / books.injected
        } else {
            0.0
        };
        books.unshot = share;
        let go = progress(share, &|| with_ambient(&h, ambient(mesh, &h, &unshot).0));
        if !go || share <= stop.tolerance || shots >= stop.iterations || left <= 0.0 {
            break;
        }
        // The batch: the elements with the most unshot power.
        let want = ff.batch().min(stop.iterations - shots).max(1);
        let mut order: Vec<u32> = (0..n as u32)
            .filter(|&i| power(&unshot, i as usize) > 0.0)
            .collect();
        let k = want.min(order.len());
        order.select_nth_unstable_by(k - 1, |&x, &y| {
            power(&unshot, y as usize).total_cmp(&power(&unshot, x as usize))
        });
        order.truncate(k);
        order.sort_unstable_by(|&x, &y| {
            power(&unshot, y as usize).total_cmp(&power(&unshot, x as usize))
        });
        let missing: Vec<u32> = order
            .iter()
            .copied()
            .filter(|i| !cache.contains_key(i))
            .collect();
        let mut fresh: HashMap<u32, Row> = HashMap::new();
        if !missing.is_empty() {
            for (i, row) in missing.iter().zip(ff.rows(&missing)?) {
                fresh.insert(*i, row);
            }
        }
        for &i in &order {
            let row = cache
                .get(&i)
                .or_else(|| fresh.get(&i))
                .expect("row computed");
            let iu = i as usize;
            let u = std::mem::take(&mut unshot[iu]);
            let ai = area(iu);
            let mut seen = 0.0f64;
            for &(j, f) in row {
                let j = j as usize;
                seen += f as f64;
                let dh = u * (f as f64 * ai / area(j)) as f32;
                h[j] += dh;
                let d = el[j].albedo * dh;
                b[j] += d;
                unshot[j] += d;
                absorbed += ((Vec3::ONE - el[j].albedo) * dh).as_dvec3() * area(j);
            }
            escaped += sum(u) * ai * (1.0 - seen).max(0.0);
            shots += 1;
        }
        for (i, row) in fresh {
            if cached + row.len() <= CACHE_ENTRIES {
                cached += row.len();
                cache.insert(i, row);
            }
        }
    }
    let (amb, left) = ambient(mesh, &h, &unshot);
    books.ambient = amb;
    books.left = left.element_sum();
    books.absorbed = absorbed.element_sum();
    books.escaped = escaped;
    books.steps = shots;
    books.radiosity = b;
    books.incident = h;
    Ok(books)
}

/// Jacobi gathering with every row: H_i = D_i + Σ_j F_ij B_j, then
/// B_i = E_i + ρ_i H_i, until no element changes by more than
/// `stop.tolerance` of the largest radiosity, or `stop.iterations` sweeps.
pub fn jacobi(
    mesh: &Mesh,
    direct: &[Vec3],
    rows: &[Row],
    stop: Stop,
    progress: Report<'_>,
) -> Solution {
    let el = &mesh.elements;
    let n = el.len();
    let mut b: Vec<Vec3> = (0..n)
        .map(|i| el[i].emission + el[i].albedo * direct[i])
        .collect();
    let mut h = direct.to_vec();
    let mut sweeps = 0;
    while sweeps < stop.iterations {
        h = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut acc = direct[i];
                for &(j, f) in &rows[i] {
                    acc += b[j as usize] * f;
                }
                acc
            })
            .collect();
        let next: Vec<Vec3> = (0..n)
            .map(|i| el[i].emission + el[i].albedo * h[i])
            .collect();
        let scale = next
            .iter()
            .map(|v| v.max_element())
            .fold(0.0f32, f32::max)
            .max(1e-30);
        let change = next
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x - *y).abs().max_element())
            .fold(0.0f32, f32::max)
            / scale;
        b = next;
        sweeps += 1;
        let go = progress(change as f64, &|| h.clone());
        if !go || (change as f64) <= stop.tolerance {
            break;
        }
    }
    Solution {
        radiosity: b,
        incident: h,
        steps: sweeps,
        ..Default::default()
    }
}
