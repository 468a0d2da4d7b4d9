//! A binary BVH built with binned SAH (16 bins over centroid bounds), stored
//! flat in depth-first order with both children of a node side by side.

use super::triangle::{RayPrep, intersect_triangle};
use super::{Hit, Mask, Ray};
use glam::{Vec2, Vec3, Vec3A};

const BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Bits of a threaded leaf's triangle count (`Bvh::threaded`).
pub const LEAF_BITS: u32 = 3;
const _: () = assert!(MAX_LEAF < 1 << LEAF_BITS);
const TRAVERSAL_COST: f32 = 1.0;
const STACK: usize = 64;

#[derive(Clone, Copy, Debug, Default)]
struct Node {
    lo: Vec3,
    /// Leaf: first triangle; interior: index of the left child (right = +1).
    first: u32,
    hi: Vec3,
    /// Triangles in a leaf; 0 for interior nodes.
    count: u32,
}

#[derive(Clone, Copy, Debug, Default)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: Vec3::INFINITY,
        hi: Vec3::NEG_INFINITY,
    };
    fn grow(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }
    fn join(&mut self, o: &Aabb) {
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
    }
    fn area(&self) -> f32 {
        let d = (self.hi - self.lo).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

fn tri_bounds(t: &[Vec3; 3]) -> Aabb {
    Aabb {
        lo: t[0].min(t[1]).min(t[2]),
        hi: t[0].max(t[1]).max(t[2]),
    }
}

/// Size and shape of a built BVH.
#[derive(Clone, Copy, Debug)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    pub max_depth: usize,
    pub sah_cost: f32,
}

/// The BVH keeps its own copy of the triangles in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<[Vec3; 3]>,
    /// Leaf order → input index.
    prims: Vec<u32>,
    /// Alpha-tested triangles: a hit on a hole is no hit.
    mask: Option<std::sync::Arc<dyn Mask>>,
}

impl Bvh {
    pub fn build(triangles: &[[Vec3; 3]]) -> Self {
        let n = triangles.len();
        if n == 0 {
            return Self::default();
        }
        let bounds: Vec<Aabb> = triangles.iter().map(tri_bounds).collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| 0.5 * (b.lo + b.hi)).collect();
        let mut prims: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n.div_ceil(MAX_LEAF).max(1));
        nodes.push(Node::default());
        // (node index, first prim, prim count)
        let mut work = vec![(0usize, 0usize, n)];
        while let Some((ni, first, count)) = work.pop() {
            let mut bb = Aabb::EMPTY;
            let mut cb = Aabb::EMPTY;
            for &p in &prims[first..first + count] {
                bb.join(&bounds[p as usize]);
                cb.grow(centroids[p as usize]);
            }
            nodes[ni].lo = bb.lo;
            nodes[ni].hi = bb.hi;
            let split = if count <= 1 {
                None
            } else {
                best_split(&prims[first..first + count], &bounds, &centroids, &cb, &bb)
            };
            let mid = match split {
                Some((axis, pos, cost)) if cost < count as f32 || count > MAX_LEAF => {
                    let slice = &mut prims[first..first + count];
                    let mut i = 0;
                    for j in 0..slice.len() {
                        if centroids[slice[j] as usize][axis] < pos {
                            slice.swap(i, j);
                            i += 1;
                        }
                    }
                    if i == 0 || i == count { count / 2 } else { i }
                }
                None if count > MAX_LEAF => count / 2, // all centroids coincide
                _ => {
                    nodes[ni].first = first as u32;
                    nodes[ni].count = count as u32;
                    continue;
                }
            };
            let left = nodes.len();
            nodes.push(Node::default());
            nodes.push(Node::default());
            nodes[ni].first = left as u32;
            nodes[ni].count = 0;
            work.push((left + 1, first + mid, count - mid));
            work.push((left, first, mid));
        }
        let tris = prims.iter().map(|&p| triangles[p as usize]).collect();
        Self {
            nodes,
            tris,
            prims,
            mask: None,
        }
    }

    /// Updates the bounds for moved triangles (same count and order as at
    /// build time). Faster than a rebuild; quality degrades if motion is large.
    pub fn refit(&mut self, triangles: &[[Vec3; 3]]) {
        assert_eq!(
            triangles.len(),
            self.prims.len(),
            "refit needs the triangles the BVH was built over"
        );
        for (dst, &p) in self.tris.iter_mut().zip(&self.prims) {
            *dst = triangles[p as usize];
        }
        // Children always come after their parent, so a reverse sweep works.
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let mut bb = Aabb::EMPTY;
            if n.count > 0 {
                for t in &self.tris[n.first as usize..(n.first + n.count) as usize] {
                    bb.join(&tri_bounds(t));
                }
            } else {
                for c in [n.first as usize, n.first as usize + 1] {
                    bb.join(&Aabb {
                        lo: self.nodes[c].lo,
                        hi: self.nodes[c].hi,
                    });
                }
            }
            self.nodes[i].lo = bb.lo;
            self.nodes[i].hi = bb.hi;
        }
    }

    /// The flat layout for a GPU traversal: per node `[lo.xyz, first,
    /// hi.xyz, count]` (first and count as f32 bit patterns; count 0 for
    /// interior nodes, whose children are `first` and `first + 1`), and the
    /// triangles in leaf order.
    pub fn flat(&self) -> (Vec<[f32; 8]>, &[[Vec3; 3]]) {
        let nodes = self
            .nodes
            .iter()
            .map(|n| {
                [
                    n.lo.x,
                    n.lo.y,
                    n.lo.z,
                    f32::from_bits(n.first),
                    n.hi.x,
                    n.hi.y,
                    n.hi.z,
                    f32::from_bits(n.count),
                ]
            })
            .collect();
        (nodes, &self.tris)
    }

    /// The tree threaded for a stackless traversal (`bvh_traverse` in
    /// `shaders/bvh.wgsl`): the nodes in depth-first preorder, each
    /// `[lo.xyz, escape, hi.xyz, leaf]` with `escape` and `leaf` as f32
    /// bit patterns. `escape` is the index of the first node after the
    /// node's subtree, where a traversal goes when its segment misses the
    /// node or it has tested a leaf (the root's is the node count);
    /// `leaf` is 0 for an interior node, whose left child is the next
    /// node, or `first << LEAF_BITS | count` for a leaf of `count` triangles
    /// from `first` in [`Bvh::flat`]'s triangle order. No stack, so no
    /// depth limit; on a CPU adapter a per-lane stack array is memory
    /// traffic on every push and pop.
    pub fn threaded(&self) -> Vec<[f32; 8]> {
        enum Step {
            Enter(usize),
            Close(usize),
        }
        debug_assert!(self.tris.len() < 1 << (32 - LEAF_BITS));
        let mut out: Vec<[f32; 8]> = Vec::with_capacity(self.nodes.len());
        let mut todo = Vec::new();
        if !self.nodes.is_empty() {
            todo.push(Step::Enter(0));
        }
        while let Some(step) = todo.pop() {
            match step {
                Step::Enter(i) => {
                    let n = self.nodes[i];
                    let at = out.len();
                    let leaf = if n.count > 0 {
                        (n.first << LEAF_BITS) | n.count
                    } else {
                        todo.push(Step::Close(at));
                        todo.push(Step::Enter(n.first as usize + 1));
                        todo.push(Step::Enter(n.first as usize));
                        0
                    };
                    out.push([
                        n.lo.x,
                        n.lo.y,
                        n.lo.z,
                        f32::from_bits(at as u32 + 1),
                        n.hi.x,
                        n.hi.y,
                        n.hi.z,
                        f32::from_bits(leaf),
                    ]);
                }
                Step::Close(at) => out[at][3] = f32::from_bits(out.len() as u32),
            }
        }
        out
    }

    /// Scene index of each of the tree's triangles, in the tree's order.
    pub fn prims(&self) -> &[u32] {
        &self.prims
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    pub fn stats(&self) -> BvhStats {
        let mut leaves = 0;
        let mut max_depth = 0;
        let mut cost = 0.0;
        if self.nodes.is_empty() {
            return BvhStats {
                nodes: 0,
                leaves: 0,
                max_depth: 0,
                sah_cost: 0.0,
            };
        }
        let root_area = Aabb {
            lo: self.nodes[0].lo,
            hi: self.nodes[0].hi,
        }
        .area()
        .max(f32::MIN_POSITIVE);
        let mut stack = vec![(0usize, 1usize)];
        while let Some((i, d)) = stack.pop() {
            let n = self.nodes[i];
            let a = Aabb { lo: n.lo, hi: n.hi }.area() / root_area;
            max_depth = max_depth.max(d);
            if n.count > 0 {
                leaves += 1;
                cost += a * n.count as f32;
            } else {
                cost += a * TRAVERSAL_COST;
                stack.push((n.first as usize, d + 1));
                stack.push((n.first as usize + 1, d + 1));
            }
        }
        BvhStats {
            nodes: self.nodes.len(),
            leaves,
            max_depth,
            sah_cost: cost,
        }
    }

    /// The BVH of `triangles` that sees through `mask`'s holes.
    pub fn with_mask(triangles: &[[Vec3; 3]], mask: Option<std::sync::Arc<dyn Mask>>) -> Self {
        let mut bvh = Self::build(triangles);
        bvh.mask = mask;
        bvh
    }

    /// Whether the hit at barycentrics `b` of leaf triangle `i` is a hole.
    #[inline]
    fn hole(&self, i: u32, b: Vec2) -> bool {
        self.mask
            .as_ref()
            .is_some_and(|m| m.is_hole(self.prims[i as usize], b))
    }

    /// The closest hit with t in (0, t_max).
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best = None;
        self.traverse(ray, t_max, false, |i, tri, prep, limit| {
            let (t, b) = intersect_triangle(prep, tri, limit)?;
            if self.hole(i, b) {
                return None;
            }
            best = Some(Hit { t, tri: i, b });
            Some(t)
        });
        best.map(|h: Hit| Hit {
            tri: self.prims[h.tri as usize],
            ..h
        })
    }

    /// True if anything lies on the ray with t in (0, t_max).
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let mut hit = false;
        self.traverse(ray, t_max, true, |i, tri, prep, limit| {
            let (t, b) = intersect_triangle(prep, tri, limit)?;
            if self.hole(i, b) {
                return None;
            }
            hit = true;
            Some(t)
        });
        hit
    }

    /// Front-to-back traversal. `test` returns the new limit on a hit; with
    /// `any`, the first hit ends the traversal.
    #[inline]
    fn traverse(
        &self,
        ray: &Ray,
        t_max: f32,
        any: bool,
        mut test: impl FnMut(u32, &[Vec3; 3], &RayPrep, f32) -> Option<f32>,
    ) {
        if self.nodes.is_empty()
            || !ray.origin.is_finite()
            || !ray.dir.is_finite()
            || ray.dir == Vec3::ZERO
        {
            return;
        }
        let prep = RayPrep::new(ray);
        let inv = Vec3A::from(ray.dir.recip());
        let origin = Vec3A::from(ray.origin);
        let mut limit = t_max;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut overflow: Vec<u32> = Vec::new();
        if slab(&self.nodes[0], origin, inv, limit).is_none() {
            return;
        }
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.first as usize;
                for i in first..first + n.count as usize {
                    if let Some(t) = test(i as u32, &self.tris[i], &prep, limit) {
                        if any {
                            return;
                        }
                        limit = t;
                    }
                }
            } else {
                let l = n.first as usize;
                let tl = slab(&self.nodes[l], origin, inv, limit);
                let tr = slab(&self.nodes[l + 1], origin, inv, limit);
                let next = match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (l, l + 1) } else { (l + 1, l) };
                        if sp < STACK {
                            stack[sp] = far as u32;
                            sp += 1;
                        } else {
                            overflow.push(far as u32); // pathological depth
                        }
                        Some(near)
                    }
                    (Some(_), None) => Some(l),
                    (None, Some(_)) => Some(l + 1),
                    (None, None) => None,
                };
                if let Some(c) = next {
                    node = c;
                    continue;
                }
            }
            // Pop the next node that is still in range.
            loop {
                let c = if let Some(c) = overflow.pop() {
                    c as usize
                } else if sp > 0 {
                    sp -= 1;
                    stack[sp] as usize
                } else {
                    return;
                };
                if slab(&self.nodes[c], origin, inv, limit).is_some() {
                    node = c;
                    break;
                }
            }
        }
    }
}

/// Entry distance of the ray into the node's box, if it enters before `t_max`.
#[inline]
fn slab(n: &Node, o: Vec3A, inv: Vec3A, t_max: f32) -> Option<f32> {
    let t0 = (Vec3A::from(n.lo) - o) * inv;
    let t1 = (Vec3A::from(n.hi) - o) * inv;
    let tmin = t0.min(t1).max_element().max(0.0);
    // Conservative exit distance (PBRT's 1 + 2γ₃ factor) keeps the test watertight.
    let tmax = t0.max(t1).min_element() * 1.000_000_4;
    if tmin <= tmax.min(t_max) {
        Some(tmin)
    } else {
        None
    }
}

/// Best binned-SAH split: (axis, position, cost relative to one intersection).
fn best_split(
    prims: &[u32],
    bounds: &[Aabb],
    centroids: &[Vec3],
    cb: &Aabb,
    bb: &Aabb,
) -> Option<(usize, f32, f32)> {
    let mut best: Option<(usize, f32, f32)> = None;
    let parent_area = bb.area().max(f32::MIN_POSITIVE);
    #[allow(clippy::needless_range_loop)] // axis indexes vectors, not a slice
    for axis in 0..3 {
        let (lo, hi) = (cb.lo[axis], cb.hi[axis]);
        if hi - lo <= 0.0 || !(hi - lo).is_finite() {
            continue;
        }
        let scale = BINS as f32 / (hi - lo);
        let mut bin_box = [Aabb::EMPTY; BINS];
        let mut bin_n = [0u32; BINS];
        for &p in prims {
            let b = (((centroids[p as usize][axis] - lo) * scale) as usize).min(BINS - 1);
            bin_n[b] += 1;
            bin_box[b].join(&bounds[p as usize]);
        }
        let mut right_area = [0.0f32; BINS];
        let mut right_n = [0u32; BINS];
        let (mut acc, mut accn) = (Aabb::EMPTY, 0);
        for i in (1..BINS).rev() {
            acc.join(&bin_box[i]);
            accn += bin_n[i];
            right_area[i] = acc.area();
            right_n[i] = accn;
        }
        let (mut acc, mut accn) = (Aabb::EMPTY, 0);
        for i in 0..BINS - 1 {
            acc.join(&bin_box[i]);
            accn += bin_n[i];
            if accn == 0 || right_n[i + 1] == 0 {
                continue;
            }
            let cost = TRAVERSAL_COST
                + (acc.area() * accn as f32 + right_area[i + 1] * right_n[i + 1] as f32)
                    / parent_area;
            if best.is_none_or(|b| cost < b.2) {
                best = Some((axis, lo + (i + 1) as f32 / scale, cost));
            }
        }
    }
    best
}
