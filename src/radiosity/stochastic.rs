//! Stochastic radiosity by random-walk shooting: no form factors, O(n)
//! memory. Particles leave the self-emitting elements in proportion to
//! their power, each carrying an equal share of it; they travel along
//! cosine-distributed rays through the BVH, land on elements, and are
//! reflected diffusely or absorbed. Each landing adds the particle's power
//! to the element's tally of incident power.
//!
//! - **Sources.** An element's source radiosity is S = E + ρ D: its own
//!   emission plus the reflection of the punctual lights' and the sky's
//!   direct light (`solve::direct`, deterministic), so every light enters
//!   the walk once, as in shooting.
//! - **The estimator is the collision estimator**: every landing scores,
//!   H_j = Σ Φ / A_j (incident radiance, irradiance / π), and
//!   B_j = S_j + ρ_j H_j. The absorption estimator scores only where a
//!   walk ends, weighted by 1 / (1 − ρ); it throws away the landings a walk
//!   survives and, at the albedos of real rooms (0.3–0.8), has the higher
//!   variance (Sbert 1997; Bekaert's thesis, 1999, ch. 4). The survival
//!   estimator scores the landings a walk survives, weighted by 1/ρ, and is
//!   worse still where ρ is small.
//! - **Reflection** survives with probability q = max(ρ) (capped at 0.99,
//!   so that a white box ends), the power scaled by ρ / q per channel:
//!   unbiased, and no channel's weight grows when ρ is coloured.
//! - **Variance.** The particles run in 16 independent batches; the
//!   spread of the batch estimates gives each element's standard error
//!   (`Solution::std_error`, of B).
//! - **Seeded and scheduling-free.** Particle k draws from its own stream
//!   (`stream(seed ^ salt::WALK, k)`), and the landings are added in
//!   particle order, so a solve reproduces bit for bit.
//! - **Power books** are kept per walk: what lands and does not go on is
//!   absorbed, what misses everything escaped. Injected = absorbed +
//!   escaped + lost holds to rounding; the estimate Σ (1 − ρ) H A +
//!   escaped matches it within the noise (`tests/stochastic_radiosity.rs`).

use super::locate::Locator;
use super::mesh::Mesh;
use super::solve::Solution;
use crate::sampling::{Distribution, cosine_hemisphere, salt, stream, uniform, uniform2};
use crate::scene::World;
use crate::trace::{Bvh, Ray, geometric_normal, surface_origin};
use glam::{DVec3, Vec3};
use rand::RngExt;
use rayon::prelude::*;

/// Independent batches, for the variance.
pub const BATCHES: u64 = 16;
/// Particles per unit of parallel work.
const CHUNK: u64 = 2048;
/// Chunks traced between two merges (bounds the landings held at once).
const GROUP: usize = 64;
/// A walk is cut here (ρ ≤ 0.99 leaves it 0.99¹⁰⁰⁰ = 4·10⁻⁵ of its power).
const MAX_BOUNCES: u32 = 1000;

fn sum(v: Vec3) -> f64 {
    (v.x + v.y + v.z) as f64
}

/// What one chunk of walks did: landings in particle order, and power
/// that left the walks (W/π, channels summed).
#[derive(Default)]
struct Chunk {
    landings: Vec<(u32, Vec3)>,
    absorbed: f64,
    escaped: f64,
    lost: f64,
}

struct Walker<'a> {
    world: &'a World,
    bvh: &'a Bvh,
    mesh: &'a Mesh,
    locate: Locator,
    source: Vec<Vec3>,
    sources: Distribution,
    seed: u64,
    /// No reflection: every walk ends where it first lands (the mutation
    /// the tests check fails them).
    reflect: bool,
}

impl Walker<'_> {
    /// Walks `first..end`, each particle carrying `power` (W/π, channels
    /// summed).
    fn chunk(&self, first: u64, end: u64, power: f64) -> Chunk {
        let el = &self.mesh.elements;
        let mut out = Chunk::default();
        for k in first..end {
            let mut rng = stream(self.seed ^ salt::WALK, k);
            // f64: on a mesh of millions of sources an f32's 2⁻²⁴ steps
            // would round each one's probability.
            let Some((i, _)) = self.sources.sample_f64(rng.random::<f64>()) else {
                continue;
            };
            let e = &el[i];
            let leaf = &self.mesh.leaves[e.leaf as usize];
            let w = crate::sampling::uniform_triangle(uniform2(&mut rng));
            let mut p = leaf.p[0] * (1.0 - w.x - w.y) + leaf.p[1] * w.x + leaf.p[2] * w.y;
            let s = self.source[i];
            let mut phi = s * (power / sum(s)) as f32;
            let mut normal = e.normal;
            let mut tri = leaf.tri;
            let mut bounces = 0;
            loop {
                let d = cosine_hemisphere(normal, uniform2(&mut rng));
                let o = surface_origin(&self.world.triangles[tri as usize], p, normal);
                let Some(hit) = self.bvh.intersect(&Ray::new(o, d), f32::INFINITY) else {
                    out.escaped += sum(phi);
                    break;
                };
                let Some(k) = self.locate.find(hit.tri, hit.b) else {
                    out.lost += sum(phi);
                    break;
                };
                let l = &self.mesh.leaves[k as usize];
                let j = 2 * k as usize + usize::from(d.dot(geometric_normal(&l.p)) > 0.0);
                out.landings.push((j as u32, phi));
                let rho = el[j].albedo;
                let q = rho.max_element().min(0.99);
                bounces += 1;
                if !self.reflect || q <= 0.0 || bounces >= MAX_BOUNCES || uniform(&mut rng) >= q {
                    out.absorbed += sum(phi);
                    break;
                }
                let next = phi * rho / q;
                out.absorbed += sum(phi) - sum(next);
                phi = next;
                p = o + d * hit.t;
                normal = el[j].normal;
                tri = hit.tri;
            }
        }
        out
    }
}

/// What a walk solve needs beyond the mesh.
#[derive(Clone, Copy, Debug)]
pub struct Walk {
    pub particles: u64,
    pub seed: u64,
    /// False only in tests: the walk without reflection.
    pub reflect: bool,
}

/// The random-walk solve. `progress(noise)` after every batch: the
/// relative standard error of B so far (1 until two batches are in).
pub fn random_walk(
    world: &World,
    bvh: &Bvh,
    mesh: &Mesh,
    direct: &[Vec3],
    walk: Walk,
    progress: super::solve::Report<'_>,
) -> Solution {
    let el = &mesh.elements;
    let n = el.len();
    let area = |i: usize| el[i].area as f64;
    let source: Vec<Vec3> = (0..n)
        .map(|i| el[i].emission + el[i].albedo * direct[i])
        .collect();
    let sources = Distribution::new((0..n).map(|i| sum(source[i]) * area(i)));
    let total = sources.total();
    let mut books = Solution::default();
    let mut absorbed = 0.0f64;
    for i in 0..n {
        books.injected += (sum(el[i].emission) + sum(direct[i])) * area(i);
        absorbed += sum((Vec3::ONE - el[i].albedo) * direct[i]) * area(i);
    }
    let walker = Walker {
        world,
        bvh,
        mesh,
        locate: Locator::new(mesh, world.triangles.len()),
        source,
        sources,
        seed: walk.seed,
        reflect: walk.reflect,
    };
    let batches = BATCHES.min(walk.particles).max(1);
    let mut mean = vec![DVec3::ZERO; n];
    let mut square = vec![DVec3::ZERO; n];
    let (mut escaped, mut lost) = (0.0f64, 0.0f64);
    let mut first = 0u64;
    let mut weight = 0.0f64;
    for b in 0..batches {
        let count = walk.particles / batches + u64::from(b < walk.particles % batches);
        let share = count as f64 / walk.particles as f64;
        let mut tally = vec![DVec3::ZERO; n];
        if total > 0.0 && count > 0 {
            let power = total / count as f64;
            let chunks = count.div_ceil(CHUNK);
            for g in (0..chunks).step_by(GROUP) {
                let group: Vec<(u64, u64)> = (g..(g + GROUP as u64).min(chunks))
                    .map(|c| (first + c * CHUNK, first + ((c + 1) * CHUNK).min(count)))
                    .collect();
                let done: Vec<Chunk> = group
                    .par_iter()
                    .map(|&(a, e)| walker.chunk(a, e, power))
                    .collect();
                for c in done {
                    for (j, phi) in c.landings {
                        tally[j as usize] += phi.as_dvec3();
                    }
                    absorbed += share * c.absorbed;
                    escaped += share * c.escaped;
                    lost += share * c.lost;
                }
            }
        }
        first += count;
        for j in 0..n {
            // A zero-area element (a needle's child) takes no light.
            let h = if area(j) > 0.0 {
                tally[j] / area(j)
            } else {
                DVec3::ZERO
            };
            mean[j] += h * share;
            square[j] += h * h;
        }
        // The running mean, rescaled to the batches in so far.
        weight += share;
        let scale = 1.0 / weight;
        let go = progress(
            noise(mesh, &walker.source, &mean, &square, b + 1, share),
            &|| {
                (0..n)
                    .map(|j| direct[j] + (mean[j] * scale).as_vec3())
                    .collect()
            },
        );
        if !go {
            break;
        }
    }
    // The standard error of the mean of `batches` near-equal batches.
    let m = batches as f64;
    let se: Vec<Vec3> = (0..n)
        .map(|j| {
            if batches < 2 {
                return Vec3::ZERO;
            }
            let var = (square[j] / m - mean[j] * mean[j]).max(DVec3::ZERO) / (m - 1.0);
            (el[j].albedo.as_dvec3() * var.map(f64::sqrt)).as_vec3()
        })
        .collect();
    let incident: Vec<Vec3> = (0..n).map(|j| direct[j] + mean[j].as_vec3()).collect();
    books.radiosity = (0..n)
        .map(|j| el[j].emission + el[j].albedo * incident[j])
        .collect();
    books.incident = incident;
    books.std_error = se;
    books.steps = walk.particles as usize;
    books.absorbed = absorbed;
    books.escaped = escaped;
    books.left = lost;
    books
}

/// The area-weighted relative standard error of B after `done` batches:
/// √(Σ A σ² · Σ A) / Σ A B over the elements, with σ and B summed over
/// the channels (σ of a grey element is then 3σ, as B is 3B).
fn noise(
    mesh: &Mesh,
    source: &[Vec3],
    mean: &[DVec3],
    square: &[DVec3],
    done: u64,
    share: f64,
) -> f64 {
    if done < 2 {
        return 1.0;
    }
    // Each batch's estimate weighs `share`; the running mean is rescaled to
    // the batches in so far.
    let m = done as f64;
    let scale = 1.0 / (share * m);
    let (mut var, mut level, mut area) = (0.0f64, 0.0f64, 0.0f64);
    for (j, e) in mesh.elements.iter().enumerate() {
        let (mu, sq) = (mean[j], square[j]);
        let mu = mu * scale;
        let rho = e.albedo.as_dvec3();
        let v = ((sq / m - mu * mu).max(DVec3::ZERO) / (m - 1.0)) * rho * rho;
        let a = e.area as f64;
        let sd = v.x.sqrt() + v.y.sqrt() + v.z.sqrt();
        var += sd * sd * a;
        level += (source[j].as_dvec3() + rho * mu).element_sum() * a;
        area += a;
    }
    if level <= 0.0 {
        return 0.0;
    }
    (var * area).sqrt() / level
}
