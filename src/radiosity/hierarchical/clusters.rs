//! Clusters of input triangles, so that a scene of 10⁵ triangles does not
//! start from 10¹⁰ root links (after Smits, Arvo & Greenberg, "A clustering
//! algorithm for radiosity in complex environments", SIGGRAPH 1994, and
//! Sillion, "A unified hierarchical algorithm for global illumination with
//! scattering volumes and object clusters", 1995).
//!
//! - **The tree** is a binary volume hierarchy over the input triangles
//!   (the roots of the element hierarchy): each cluster splits its
//!   triangles at the median of their centroids along its box's longest
//!   axis, down to one triangle.
//! - **A cluster link** R ← S carries a separable far field: each side q
//!   of S sends B_q A_q |cos θ_q| / π(d_q² + ρ_R²) toward R's centre (d_q
//!   its distance, ρ_R R's radius; only the side facing that centre sends),
//!   each side p of R takes that sum times |cos θ_p| / π(d_p² + ρ_S²)
//!   toward S's centre (only the side facing it), and the link scales the
//!   product. The cosines are each side's own, summed exactly every sweep
//!   (no isotropic or spherical-harmonic approximation): a side facing
//!   away from the source takes nothing.
//! - **Calibration.** The scale is set so that with B = 1 the link carries
//!   an unbiased estimate of Σ_p Σ_q A_p A_q K(p, q) from `PAIRS`
//!   stratified point pairs (at most min(A_R, A_S), what the smaller can
//!   exchange). The far field alone over-delivers by its curvature (the
//!   centres' 1/r² against the pairs' mean); calibrated, only the spread
//!   of light among R's triangles is the far field's.
//! - **Visibility** scales the link by the kernel-weighted share of `RAYS`
//!   rays between stratified points of both that arrive. They are traced
//!   only once refinement would keep the link: one whose unoccluded
//!   transport is past the limit is split whatever its rays say.
//! - **Refinement** starts from the top cluster's link to itself; a
//!   cluster's link to itself becomes its children's four. A link is split
//!   (the larger cluster's two children, the other kept) when its
//!   unoccluded transport exceeds --link-error × the injected power, when
//!   its rays disagree (or all are blocked) and that exceeds `UNSURE` of
//!   the limit, or when its clusters are near (centres closer than `NEAR`
//!   × the sum of their radii) and the source's whole leaving power
//!   Σ B A (over both sides: no receiver can take more) exceeds `PARTIAL`
//!   of the limit. Two single-triangle clusters become the element links
//!   of their sides (`Hierarchy::factor`), which the element refinement
//!   then takes on. The cluster links are refined again on each round's
//!   solution.
//! - **Gather:** per sweep, each link's source sum, then each root triangle
//!   sums the links into it and its ancestors with its own sides' kernels;
//!   that is added to the roots' gathered light before the push-pull, so it
//!   reaches their leaves as the root links' light does.

use super::{Hierarchy, HierarchyError, Link, MAX_LINKS, PARTIAL, sum};
use crate::trace::{Ray, surface_origin};
use glam::Vec3;
use rayon::prelude::*;

/// Visibility rays per cluster link.
pub const RAYS: usize = 8;
/// Point pairs (no rays) per cluster link for its calibration.
pub const PAIRS: usize = 32;
/// A cluster link whose rays disagree (or all were blocked) is split until
/// its unoccluded transport is at most this share of the limit: its
/// visibility share applies to every triangle of the receiver, so a coarse
/// one leaks into the parts that cannot see. A tenth (the element links'
/// `PARTIAL`) put the dark room of the doorway test 14 % bright at
/// --link-error 10⁻⁴, a hundredth 4 %; on `hall` the hundredth gave 0.110
/// against 0.115 in the same time.
pub const UNSURE: f64 = 0.01;
/// Clusters whose centres are closer than this times the sum of their
/// radii are near: their far field is not trusted.
pub const NEAR: f32 = 2.0;

struct Cluster {
    center: Vec3,
    radius: f32,
    /// Its triangles: `order[first..first + count]`.
    first: u32,
    count: u32,
    /// The first of two children (adjacent); 0 for a single triangle (the
    /// top cluster is 0, so no child is).
    child: u32,
    parent: u32,
    /// Σ of its triangles' areas.
    area: f32,
}

/// The cluster tree over the hierarchy's root triangles.
pub(super) struct Clusters {
    nodes: Vec<Cluster>,
    /// Root nodes in tree order.
    order: Vec<u32>,
    /// Per root node: the single-triangle cluster that holds it.
    leaf_of: Vec<u32>,
}

/// Receiver cluster `to` takes the far field of source cluster `from`.
#[derive(Clone, Copy)]
pub(super) struct ClusterLink {
    to: u32,
    from: u32,
    /// The far field's scale with every ray arriving: π r² (r the distance
    /// between the clusters' centres) times the pairs' calibration.
    open: f32,
    /// The same with the rays that arrive.
    g: f32,
    /// Its rays disagreed, or all were blocked.
    unsure: bool,
    near: bool,
    /// Its rays have been traced (`g`, `unsure` are known).
    traced: bool,
}

impl Clusters {
    pub(super) fn new(h: &Hierarchy) -> Self {
        let roots = h.roots;
        let mut order: Vec<u32> = (0..roots as u32).collect();
        let centroid = |r: u32| {
            let p = &h.nodes[r as usize].leaf.p;
            (p[0] + p[1] + p[2]) / 3.0
        };
        let mut c = Self {
            nodes: Vec::with_capacity(2 * roots),
            order: Vec::new(),
            leaf_of: vec![0; roots],
        };
        c.nodes.push(Cluster {
            center: Vec3::ZERO,
            radius: 0.0,
            first: 0,
            count: roots as u32,
            child: 0,
            parent: 0,
            area: 0.0,
        });
        // Breadth-first, so that children are adjacent.
        let mut k = 0;
        while k < c.nodes.len() {
            let (first, count) = (c.nodes[k].first as usize, c.nodes[k].count as usize);
            let members = &mut order[first..first + count];
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            let mut area = 0.0;
            for &r in members.iter() {
                for v in &h.nodes[r as usize].leaf.p {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
                area += h.nodes[r as usize].area;
            }
            c.nodes[k].center = (lo + hi) / 2.0;
            c.nodes[k].radius = (hi - lo).length() / 2.0;
            c.nodes[k].area = area;
            if count == 1 {
                c.leaf_of[members[0] as usize] = k as u32;
            } else {
                let axis = (hi - lo).max_position();
                let half = count / 2;
                members.select_nth_unstable_by(half, |a, b| {
                    centroid(*a)[axis].total_cmp(&centroid(*b)[axis])
                });
                c.nodes[k].child = c.nodes.len() as u32;
                for (f, n) in [(first, half), (first + half, count - half)] {
                    c.nodes.push(Cluster {
                        center: Vec3::ZERO,
                        radius: 0.0,
                        first: f as u32,
                        count: n as u32,
                        child: 0,
                        parent: k as u32,
                        area: 0.0,
                    });
                }
            }
            k += 1;
        }
        c.order = order;
        c
    }

    fn members(&self, c: u32) -> &[u32] {
        let n = &self.nodes[c as usize];
        &self.order[n.first as usize..(n.first + n.count) as usize]
    }

    /// The top cluster's link to itself: where refinement starts.
    pub(super) fn top(&self) -> Vec<ClusterLink> {
        vec![ClusterLink {
            to: 0,
            from: 0,
            open: 0.0,
            g: 0.0,
            unsure: true,
            near: true,
            traced: false,
        }]
    }

    /// Σ_q B_q A_q max(0, n_q · ω_q) / (π d_q²) over cluster `c`'s sides,
    /// ω_q and d_q the direction and distance from side q to point `x`:
    /// the irradiance-like sum its sides send to `x`.
    fn sent(&self, h: &Hierarchy, c: u32, to: &Cluster) -> Vec3 {
        self.members(c).iter().fold(Vec3::ZERO, |acc, &r| {
            let node = &h.nodes[r as usize];
            let (k, side) = kernel(node, to);
            acc + h.b[2 * r as usize + side] * (k * node.area)
        })
    }

    /// The receiver's kernel: Σ_p A_p max(0, n_p · ω_p) / (π d_p²) over
    /// cluster `c`'s sides, toward point `x`.
    fn taken(&self, h: &Hierarchy, c: u32, from: &Cluster) -> f64 {
        self.members(c)
            .iter()
            .map(|&r| {
                let node = &h.nodes[r as usize];
                let (k, _) = kernel(node, from);
                (k * node.area) as f64
            })
            .sum()
    }

    /// The pair of members, and the points on them, that sample k of a
    /// link joins (stratified in the tree order, which is spatially
    /// coherent), with the point kernel's weight A_p A_q K(p, q).
    fn sample(
        &self,
        h: &Hierarchy,
        to: u32,
        from: u32,
        k: usize,
        n: usize,
    ) -> (u32, Vec3, u32, Vec3, f64) {
        let (ma, mb) = (self.members(to), self.members(from));
        let ra = ma[(2 * k + 1) * ma.len() / (2 * n)];
        let rb = mb[((2 * ((k * 5 + 3) % n) + 1) * mb.len()) / (2 * n)];
        let (na, nb) = (&h.nodes[ra as usize], &h.nodes[rb as usize]);
        let (xa, _) = na.leaf.point((k * 37 + 11) % n, n);
        let (xb, _) = nb.leaf.point((k * 23 + 5) % n, n);
        let v = xb - xa;
        let d2 = v.length_squared();
        let kern = (na.normal.dot(v) * nb.normal.dot(v)).abs()
            / (std::f32::consts::PI * d2 * d2).max(1e-30);
        (ra, xa, rb, xb, (na.area * nb.area * kern) as f64)
    }

    /// A link's geometry: its calibrated scale with every ray arriving
    /// (`open`); its rays are traced only once refinement would keep it
    /// (`trace`).
    fn link(&self, h: &Hierarchy, to: u32, from: u32) -> ClusterLink {
        let (a, b) = (&self.nodes[to as usize], &self.nodes[from as usize]);
        let r = b.center.distance(a.center);
        let near = r < NEAR * (a.radius + b.radius);
        let mut l = ClusterLink {
            to,
            from,
            open: 0.0,
            g: 0.0,
            unsure: true,
            near,
            traced: false,
        };
        if to == from {
            return l;
        }
        // The separable far field's geometric sum with B = 1 (`taken` both
        // ways), and an unbiased estimate of the true one from the point
        // pairs the rays will join: their ratio calibrates the link, so
        // that its transport is not biased by the far field's curvature
        // (the centres' 1/r² against the pairs' mean); only its spread
        // among the receiver's triangles is the far field's.
        let open = std::f64::consts::PI * (r as f64).powi(2);
        let model = self.taken(h, to, b) * self.taken(h, from, a) * open;
        let pairs: f64 = (0..PAIRS)
            .map(|k| self.sample(h, to, from, k, PAIRS).4)
            .sum();
        // The pairs' estimate of Σ_p Σ_q A_p A_q K(p, q), at most
        // min(A_R, A_S) (a side's form factors sum to at most 1), so that a
        // near pair's noisy estimate cannot exceed what it could carry.
        let count = (self.members(to).len() * self.members(from).len()) as f64 / PAIRS as f64;
        let estimate = (count * pairs).min(a.area.min(b.area) as f64);
        if model > 0.0 {
            l.open = (open * estimate / model) as f32;
        }
        l
    }

    /// Traces a link's rays: `g` is `open` times the kernel-weighted share
    /// of the pairs whose ray arrives (each from the side facing the other
    /// point).
    fn trace(&self, h: &Hierarchy, l: &mut ClusterLink) {
        if l.traced || l.open == 0.0 {
            l.traced = true;
            return;
        }
        let (mut all, mut arrive) = (0.0f64, 0.0f64);
        let mut seen = 0;
        for k in 0..RAYS {
            let (ra, xa, rb, xb, w) = self.sample(h, l.to, l.from, k, RAYS);
            let (na, nb) = (&h.nodes[ra as usize], &h.nodes[rb as usize]);
            let v = xb - xa;
            let sa = if na.normal.dot(v) >= 0.0 {
                na.normal
            } else {
                -na.normal
            };
            let sb = if nb.normal.dot(v) <= 0.0 {
                nb.normal
            } else {
                -nb.normal
            };
            let o = surface_origin(&h.world.triangles[na.leaf.tri as usize], xa, sa);
            let t = surface_origin(&h.world.triangles[nb.leaf.tri as usize], xb, sb);
            all += w;
            if !h.bvh.occluded(&Ray::new(o, t - o), 1.0) {
                seen += 1;
                arrive += w;
            }
        }
        l.g = if all > 0.0 {
            (l.open as f64 * arrive / all) as f32
        } else {
            0.0
        };
        l.unsure = seen != RAYS;
        l.traced = true;
    }

    /// Refines cluster links on the hierarchy's current B until each is
    /// within `limit`; returns the cluster links kept and the element
    /// links of the single-triangle pairs reached. `tick` hears the links
    /// so far after each level; false stops it (what it made is then
    /// incomplete).
    pub(super) fn refine(
        &self,
        h: &Hierarchy,
        links: Vec<ClusterLink>,
        limit: f64,
        elements: usize,
        tick: &mut dyn FnMut(usize) -> bool,
    ) -> Result<(Vec<ClusterLink>, Vec<Link>), HierarchyError> {
        let (mut kept, mut out) = (Vec::new(), Vec::new());
        let mut pending = links;
        // Σ B A over both sides of each cluster's triangles (the most any
        // receiver could take from it), bottom-up.
        let mut leaving = vec![0.0f64; self.nodes.len()];
        for k in (0..self.nodes.len()).rev() {
            let c = &self.nodes[k];
            leaving[k] = if c.child == 0 {
                let r = self.order[c.first as usize] as usize;
                (sum(h.b[2 * r]) + sum(h.b[2 * r + 1])) * h.nodes[r].area as f64
            } else {
                leaving[c.child as usize] + leaving[c.child as usize + 1]
            };
        }
        while !pending.is_empty() && tick(kept.len() + out.len() + elements + pending.len()) {
            if kept.len() + out.len() + elements + 2 * pending.len() > MAX_LINKS {
                return Err(HierarchyError::TooManyLinks);
            }
            // 0: keep; 2: split `to`; 3: split `from`; 4: both single
            // triangles: their element links; 5: drop (a single triangle's
            // link to itself).
            let leaving = &leaving;
            let choice: Vec<u8> = pending
                .par_iter_mut()
                .map(|l| {
                    let (a, b) = (&self.nodes[l.to as usize], &self.nodes[l.from as usize]);
                    let (la, lb) = (a.child == 0, b.child == 0);
                    if l.to == l.from {
                        return if la { 5 } else { 2 };
                    }
                    let split = || match (la, lb) {
                        (true, true) => 4,
                        (false, true) => 2,
                        (true, false) => 3,
                        (false, false) if a.radius >= b.radius => 2,
                        (false, false) => 3,
                    };
                    if l.near {
                        if la && lb {
                            return 4;
                        }
                        if leaving[l.from as usize] > limit * PARTIAL {
                            return split();
                        }
                        self.trace(h, l);
                        return 0;
                    }
                    let p = sum(self.sent(h, l.from, a)) * self.taken(h, l.to, b);
                    let t_open = p * l.open as f64;
                    // Past the limit unoccluded, it is split whatever its
                    // rays say; only a link that may stay needs them.
                    if t_open > limit {
                        return split();
                    }
                    self.trace(h, l);
                    if l.unsure && t_open > limit * UNSURE {
                        split()
                    } else {
                        0
                    }
                })
                .collect();
            let next: Vec<ClusterLink> = pending
                .par_iter()
                .zip(&choice)
                .filter(|(_, c)| **c == 2 || **c == 3)
                .flat_map_iter(|(l, &c)| {
                    let n = if c == 2 { l.to } else { l.from };
                    let first = self.nodes[n as usize].child;
                    let pairs: Vec<(u32, u32)> = if l.to == l.from {
                        (0..2)
                            .flat_map(|i| (0..2).map(move |j| (first + i, first + j)))
                            .collect()
                    } else if c == 2 {
                        (0..2).map(|i| (first + i, l.from)).collect()
                    } else {
                        (0..2).map(|i| (l.to, first + i)).collect()
                    };
                    pairs.into_iter().map(|(t, f)| self.link(h, t, f))
                })
                .collect();
            let elems: Vec<Link> = pending
                .par_iter()
                .zip(&choice)
                .filter(|(_, c)| **c == 4)
                .flat_map_iter(|(l, _)| {
                    let p = self.members(l.to)[0];
                    let q = self.members(l.from)[0];
                    (0..4).filter_map(move |k| h.link(2 * p + k / 2, 2 * q + k % 2))
                })
                .collect();
            out.extend(elems);
            for (l, &c) in pending.iter().zip(&choice) {
                if c == 0 {
                    kept.push(*l);
                }
            }
            pending = next;
        }
        kept.sort_unstable_by_key(|l| l.to);
        Ok((kept, out))
    }

    /// The light the cluster links deliver to each root side this sweep
    /// (indexed 2 × root + side), from the hierarchy's current B.
    pub(super) fn gather(&self, h: &Hierarchy, links: &[ClusterLink]) -> Vec<Vec3> {
        // Each link's V P_S(−ω) / (π r²), and where each cluster's links start.
        let power: Vec<Vec3> = links
            .par_iter()
            .map(|l| {
                if l.g == 0.0 {
                    Vec3::ZERO
                } else {
                    self.sent(h, l.from, &self.nodes[l.to as usize]) * l.g
                }
            })
            .collect();
        let mut starts = vec![0usize; self.nodes.len() + 1];
        for l in links {
            starts[l.to as usize + 1] += 1;
        }
        for i in 0..self.nodes.len() {
            starts[i + 1] += starts[i];
        }
        (0..2 * h.roots)
            .into_par_iter()
            .map(|s| {
                let r = s / 2;
                let mut c = self.leaf_of[r];
                let mut acc = Vec3::ZERO;
                loop {
                    for k in starts[c as usize]..starts[c as usize + 1] {
                        let (w, side) = kernel(&h.nodes[r], &self.nodes[links[k].from as usize]);
                        if side == s % 2 {
                            acc += power[k] * w;
                        }
                    }
                    if c == 0 {
                        break;
                    }
                    c = self.nodes[c as usize].parent;
                }
                acc
            })
            .collect()
    }
}

/// max(0, n_s · ω) / (π d²) from `node`'s centroid to `x`, for the side s
/// that faces `x` (0 front, 1 back).
fn kernel(node: &super::Node, other: &Cluster) -> (f32, usize) {
    let p = &node.leaf.p;
    let v = other.center - (p[0] + p[1] + p[2]) / 3.0;
    let d2 = v.length_squared();
    let cos = node.normal.dot(v) / d2.sqrt().max(1e-30);
    let soft = d2 + other.radius * other.radius;
    (
        cos.abs() / (std::f32::consts::PI * soft).max(1e-30),
        if cos >= 0.0 { 0 } else { 1 },
    )
}
