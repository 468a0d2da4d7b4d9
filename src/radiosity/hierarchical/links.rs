//! The links of the hierarchy: their form factors (Lambert's factor at
//! Gauss points of the receiver, times the kernel-weighted share of
//! visibility rays that arrive), the root links, and BF refinement.

use super::{FINE_RAYS, Hierarchy, HierarchyError, Link, MAX_LINKS, NEAR_RAYS, PARTIAL, RAYS, sum};
use crate::radiosity::mesh;
use crate::trace::{Ray, surface_origin};
use glam::Vec3;
use rayon::prelude::*;

impl Hierarchy<'_> {
    /// F from receiver side `p` to source side `q`: Lambert's factor at
    /// `RAYS` (or more for near pairs) Gauss points of p (`quadrature`),
    /// each with one visibility ray; and
    /// where that is unsure, an upper estimate (`Link::unsure`). `None`:
    /// the two cannot exchange light (one lies behind the other).
    pub(super) fn factor(&self, p: u32, q: u32, fine: bool) -> Option<(f32, f32, bool)> {
        let (np, nq) = (&self.nodes[(p / 2) as usize], &self.nodes[(q / 2) as usize]);
        if p / 2 == q / 2 || np.leaf.tri == nq.leaf.tri {
            return None;
        }
        let (sp, sq) = (self.side_normal(p), self.side_normal(q));
        let cp = (np.leaf.p[0] + np.leaf.p[1] + np.leaf.p[2]) / 3.0;
        let cq = (nq.leaf.p[0] + nq.leaf.p[1] + nq.leaf.p[2]) / 3.0;
        // Facing: some corner of each in front of the other's plane.
        let eps = 1e-6 * (np.edge + nq.edge);
        if nq.leaf.p.iter().all(|v| (*v - cp).dot(sp) <= eps)
            || np.leaf.p.iter().all(|v| (*v - cq).dot(sq) <= eps)
        {
            return None;
        }
        let (tp, tq) = (
            &self.world.triangles[np.leaf.tri as usize],
            &self.world.triangles[nq.leaf.tri as usize],
        );
        // Near pairs (as at a shared edge, where the point factor peaks at
        // the edge) take NEAR_RAYS points, so the quadrature does not miss
        // the peak.
        let gap = cp.distance(cq) / (np.edge + nq.edge);
        let near = gap < 2.0;
        let rays = if fine {
            FINE_RAYS
        } else if gap < 1.0 {
            NEAR_RAYS
        } else if near {
            NEAR_RAYS / 2
        } else {
            RAYS
        };
        // The unoccluded factor is each point's own (Lambert); visibility is
        // the share of the pairs' kernel cos cos / r² whose rays arrive,
        // pooled over the pairs, so a source seen through a gap near the
        // receiver is not judged by the share of its area in the gap.
        // The receiver's points: a Gauss product rule over the leaf
        // (`quadrature`).
        let points = quadrature(&np.leaf.p, rays);
        let rays = points.len();
        let mut open_sum = 0.0f64;
        let (mut seen_w, mut all_w) = (0.0f64, 0.0f64);
        let (mut seen, mut blocked) = (false, false);
        for (k, &(xp, weight)) in points.iter().enumerate() {
            if (xp - nq.leaf.p[0]).dot(sq) <= 0.0 {
                continue; // behind the source
            }
            let open = crate::radiosity::form_factor::lambert(xp, sp, &nq.leaf.p);
            if open <= 0.0 {
                continue;
            }
            open_sum += weight * open;
            // The source's points in another order, so pairs do not align.
            let (xq, _) = nq.leaf.point((k * 7 + 1) % rays, rays);
            let d = xq - xp;
            let r2 = d.length_squared();
            let w = weight * (d.dot(sp) * -d.dot(sq)).max(0.0) as f64
                / (r2 as f64 * r2 as f64).max(1e-30);
            if w <= 0.0 {
                continue;
            }
            all_w += w;
            let o = surface_origin(tp, xp, sp);
            let t = surface_origin(tq, xq, sq);
            if self.bvh.occluded(&Ray::new(o, t - o), 1.0) {
                blocked = true;
            } else {
                seen = true;
                seen_w += w;
            }
        }
        let open_mean = open_sum / rays as f64;
        let f = if all_w > 0.0 {
            open_mean * seen_w / all_w
        } else {
            0.0
        };
        let f = f as f32;
        let shadowed = blocked || !seen;
        if !(near || shadowed) {
            return Some((f, 0.0, false));
        }
        // Unsure: the points' unoccluded mean, or where no point saw any of
        // the source, the disc bound A_q / (π r² + A_q) at the centroids.
        let disc = nq.area / (std::f32::consts::PI * cp.distance_squared(cq) + nq.area);
        Some((f, (open_mean as f32).max(disc), shadowed))
    }

    /// The link receiver side `to` ← source side `from`, if they can
    /// exchange light (`factor`).
    pub(super) fn link(&self, to: u32, from: u32) -> Option<Link> {
        let (f, unsure, shadowed) = self.factor(to, from, false)?;
        Some(Link {
            to,
            from,
            f,
            unsure,
            shadowed,
        })
    }

    fn splittable(&self, s: u32, min_edge: f32) -> bool {
        let n = &self.nodes[(s / 2) as usize];
        n.edge > min_edge && n.leaf.level < mesh::MAX_LEVEL
    }

    /// The receiver sides of links: every root side against every other.
    pub(super) fn root_links(&self) -> Vec<Link> {
        let sides = 2 * self.roots as u32;
        (0..sides)
            .into_par_iter()
            .flat_map_iter(|p| (0..sides).filter_map(move |q| self.link(p, q)))
            .collect()
    }

    /// Refines `links` until none carries more than `limit` (W/π) or its
    /// nodes are the finest. `tick` hears the links so far after each
    /// level; false stops it (what it made is then incomplete).
    pub(super) fn refine(
        &mut self,
        links: Vec<Link>,
        limit: f64,
        min_edge: f32,
        tick: &mut dyn FnMut(usize) -> bool,
    ) -> Result<Vec<Link>, HierarchyError> {
        let mut done = Vec::with_capacity(links.len());
        let mut pending = links;
        while !pending.is_empty() && tick(done.len() + pending.len()) {
            if done.len() + 4 * pending.len() > MAX_LINKS {
                return Err(HierarchyError::TooManyLinks);
            }
            // 0: keep; 1: split the receiver; 2: split the source; 3: both
            // are the finest and the factor unsure: estimate it with
            // FINE_RAYS pairs instead.
            let choice: Vec<u8> = pending
                .par_iter()
                .map(|l| {
                    let power =
                        sum(self.b[l.from as usize]) * self.nodes[(l.to / 2) as usize].area as f64;
                    if l.f as f64 * power <= limit && l.unsure as f64 * power <= limit * PARTIAL {
                        return 0;
                    }
                    let (a_to, a_from) = (
                        self.nodes[(l.to / 2) as usize].area,
                        self.nodes[(l.from / 2) as usize].area,
                    );
                    let (st, sf) = (
                        self.splittable(l.to, min_edge),
                        self.splittable(l.from, min_edge),
                    );
                    match (st, sf) {
                        (true, true) if a_to >= a_from => 1,
                        (true, true) | (false, true) => 2,
                        (true, false) => 1,
                        (false, false) if l.shadowed => 3,
                        (false, false) => 0,
                    }
                })
                .collect();
            for (l, &c) in pending.iter().zip(&choice) {
                match c {
                    1 => self.split(l.to / 2),
                    2 => self.split(l.from / 2),
                    _ => {}
                }
            }
            let this = &*self;
            let next: Vec<Link> = pending
                .par_iter()
                .zip(&choice)
                .filter(|(_, c)| **c == 1 || **c == 2)
                .flat_map_iter(|(l, &c)| {
                    let node = if c == 1 { l.to / 2 } else { l.from / 2 };
                    let side = if c == 1 { l.to % 2 } else { l.from % 2 };
                    let first = this.nodes[node as usize].child;
                    (0..4).filter_map(move |k| {
                        let s = 2 * (first + k) + side;
                        let (to, from) = if c == 1 { (s, l.from) } else { (l.to, s) };
                        this.link(to, from)
                    })
                })
                .collect();
            let fine: Vec<Link> = pending
                .par_iter()
                .zip(&choice)
                .filter(|(_, c)| **c == 3)
                .filter_map(|(l, _)| {
                    let (f, _, _) = this.factor(l.to, l.from, true)?;
                    (f > 0.0).then_some(Link {
                        f,
                        unsure: 0.0,
                        shadowed: false,
                        ..*l
                    })
                })
                .collect();
            done.extend(fine);
            done.extend(
                pending
                    .iter()
                    .zip(&choice)
                    .filter(|(l, c)| **c == 0 && l.f > 0.0)
                    .map(|(l, _)| *l),
            );
            pending = next;
        }
        Ok(done)
    }
}

/// A Gauss–Legendre node on [0, 1] and its weight.
type Node1d = (f64, f64);

/// Gauss–Legendre nodes and weights on [0, 1]: 2, 4 and 8 of them.
const GAUSS2: [Node1d; 2] = [(0.21132486540518713, 0.5), (0.7886751345948129, 0.5)];
const GAUSS4: [Node1d; 4] = [
    (0.06943184420297371, 0.17392742256872679),
    (0.33000947820757187, 0.3260725774312732),
    (0.6699905217924281, 0.3260725774312732),
    (0.9305681557970262, 0.17392742256872679),
];
const GAUSS8: [Node1d; 8] = [
    (0.019855071751231912, 0.05061426814518853),
    (0.10166676129318664, 0.11119051722668721),
    (0.2372337950418355, 0.15685332293894344),
    (0.4082826787521751, 0.18134189168918083),
    (0.5917173212478248, 0.18134189168918083),
    (0.7627662049581645, 0.15685332293894344),
    (0.8983332387068134, 0.11119051722668721),
    (0.9801449282487681, 0.05061426814518853),
];

/// `n` (4, 16, 32 or 64) quadrature points on triangle `p`, with weights
/// that sum to `n` (so that each stands for one of `n` equal points): a
/// Gauss–Legendre product rule over the triangle swept from its edge
/// p0 p1 to the corner p2, x = (1 − h)(p0 + r (p1 − p0)) + h p2, dA ∝
/// (1 − h) dr dh (Stroud's conical product). It integrates low-order
/// polynomials exactly, where the leaf's Hammersley points
/// (`Leaf::point`) do not: on far pairs 4 of those put the area mean of
/// the point factor 1–12 % low, 2 × 2 Gauss points within 0.5 %; at a
/// right-angled shared edge, where the point factor peaks like −log of the
/// distance to the edge, 32 Hammersley points are 4.8 % low and 4 × 8
/// Gauss points within 0.35 % (docs/radiosity.md). A rule graded toward the
/// edge nearest the source (h = v²) was no better there and worse in the
/// furnace (2.4·10⁻⁴ of its power unaccounted for, against 4·10⁻⁶).
fn quadrature(p: &[Vec3; 3], n: usize) -> Vec<(Vec3, f64)> {
    let (along, up): (&[Node1d], &[Node1d]) = match n {
        0..=4 => (&GAUSS2, &GAUSS2),
        5..=16 => (&GAUSS4, &GAUSS4),
        17..=32 => (&GAUSS4, &GAUSS8),
        _ => (&GAUSS8, &GAUSS8),
    };
    let count = (along.len() * up.len()) as f64;
    let mut out = Vec::with_capacity(along.len() * up.len());
    for &(r, wr) in along {
        for &(h, wh) in up {
            // ∫∫ (1 − h) dr dh = 1/2.
            let w = wr * wh * (1.0 - h) * 2.0;
            let x = (p[0] + (p[1] - p[0]) * r as f32) * (1.0 - h as f32) + p[2] * h as f32;
            out.push((x, w * count));
        }
    }
    out
}
