//! Meshing: every triangle of the world split into elements by repeated
//! midpoint subdivision (one triangle → four), uniformly to an edge length
//! or adaptively where the solution's gradient is steep.
//!
//! - **Two sides.** The path tracer reflects on both sides of a triangle and
//!   emits from its front, so every leaf is two elements, front (along the
//!   geometric normal) and back, each with its own radiosity. A closed
//!   room's outer sides receive nothing and cost only their ids.
//! - **Shared vertices.** Midpoints are computed from their parents'
//!   positions, `(a + b) / 2`, which is symmetric in floating point, so a
//!   subdivided edge shared by two triangles yields bit-identical points on
//!   both. Corners weld by those bits and by side (normals within 37°), so
//!   a smooth mesh is shaded smoothly and a crease or a room's corner is
//!   not blended.
//! - **T-junctions** (a leaf beside a finer one) are handled, not avoided: a
//!   vertex at the midpoint of a coarser leaf's edge takes the mean of that
//!   edge's ends (`Mesh::t_junctions`, coarsest edges first), so Gouraud
//!   shading stays continuous; and for rasterisation (hemicube and display)
//!   a leaf with such vertices on its edges is drawn as a fan around its
//!   centroid through them (`Mesh::fans`), so every drawn edge is shared
//!   exactly and no texel sees through a crack.
//! - **Albedo and emission** are each element's means over 16 stratified
//!   points (base colour × texture × COLOR_0). The solve sees one albedo per
//!   element; the display multiplies texture detail back in, per pixel
//!   (`display.rs`): an approximation that is exact where the albedo is
//!   constant over an element.
//! - Alpha-tested holes are not cut out of the elements: a cut-out is solved
//!   as opaque.

use crate::scene::World;
use crate::trace::geometric_normal;
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::sync::Arc;

mod cut;
pub use cut::{Region, SeamSide, Seams, on_seam};
use cut::{cut_junctions, on_edges};

/// Deepest subdivision of one input triangle (4⁹ leaves).
pub const MAX_LEVEL: u8 = 9;
/// Most elements a mesh may have (front and back counted).
pub const MAX_ELEMENTS: usize = 2_000_000;

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error(
        "the mesh would have {0} elements, more than the {MAX_ELEMENTS} allowed; use a larger --element-size or fewer --elements"
    )]
    TooMany(usize),
    #[error("the scene has no triangle with an area")]
    Empty,
    #[error(
        "discontinuity meshing would make {0:.2e} wedge and contact tests, more than the {max:.0e} allowed; use --mesh uniform on a scene this large",
        max = crate::radiosity::discontinuity::MAX_TESTS
    )]
    TooManyWedges(f64),
}

/// One leaf of an input triangle's subdivision.
#[derive(Clone, Copy, Debug)]
pub struct Leaf {
    pub tri: u32,
    pub level: u8,
    /// Corner positions.
    pub p: [Vec3; 3],
    /// Corner barycentrics (b1, b2) in the input triangle.
    pub b: [Vec2; 3],
    /// Its piece of a cut mesh ([`Seams::regions`]); 0 in a quadtree mesh.
    pub region: u32,
}

impl Leaf {
    pub(crate) fn split(&self) -> [Leaf; 4] {
        let mp = |i: usize, j: usize| (self.p[i] + self.p[j]) * 0.5;
        let mb = |i: usize, j: usize| (self.b[i] + self.b[j]) * 0.5;
        let (p01, p12, p20) = (mp(0, 1), mp(1, 2), mp(2, 0));
        let (b01, b12, b20) = (mb(0, 1), mb(1, 2), mb(2, 0));
        let l = |p: [Vec3; 3], b: [Vec2; 3]| Leaf {
            tri: self.tri,
            level: self.level + 1,
            p,
            b,
            region: self.region,
        };
        [
            l([self.p[0], p01, p20], [self.b[0], b01, b20]),
            l([p01, self.p[1], p12], [b01, self.b[1], b12]),
            l([p20, p12, self.p[2]], [b20, b12, self.b[2]]),
            l([p01, p12, p20], [b01, b12, b20]),
        ]
    }

    /// Input triangle `t` whole.
    pub fn root(world: &World, t: usize) -> Leaf {
        Leaf {
            tri: t as u32,
            level: 0,
            p: world.triangles[t],
            b: [Vec2::ZERO, Vec2::X, Vec2::Y],
            region: 0,
        }
    }

    pub fn area(&self) -> f32 {
        crate::trace::triangle_area(&self.p)
    }

    /// The weights of the leaf's corners at [`Leaf::point`] `k` of `n`.
    pub fn weights(&self, k: usize, n: usize) -> [f32; 3] {
        let u = Vec2::new(
            (k as f32 + 0.5) / n as f32,
            super::form_factor::radical_inverse(k as u32),
        );
        let w = crate::sampling::uniform_triangle(u);
        [1.0 - w.x - w.y, w.x, w.y]
    }

    /// Point k of `n` stratified ones (a Hammersley set) on the leaf: its
    /// position and its barycentrics in the input triangle.
    pub fn point(&self, k: usize, n: usize) -> (Vec3, Vec2) {
        let [a, b, c] = self.weights(k, n);
        (
            self.p[0] * a + self.p[1] * b + self.p[2] * c,
            self.b[0] * a + self.b[1] * b + self.b[2] * c,
        )
    }
}

/// An element: one side of a leaf.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    pub leaf: u32,
    /// Unit normal of the side it faces.
    pub normal: Vec3,
    pub centroid: Vec3,
    pub area: f32,
    /// Mean albedo over the element.
    pub albedo: Vec3,
    /// Mean emitted radiance (front sides only).
    pub emission: Vec3,
    /// Welded vertex ids of its corners.
    pub vertices: [u32; 3],
}

#[derive(Clone, Debug)]
pub struct Mesh {
    pub leaves: Vec<Leaf>,
    /// Elements 2k (front) and 2k + 1 (back) are leaf k's sides.
    pub elements: Vec<Element>,
    pub vertex_count: usize,
    /// T-junctions: vertex m on a coarser leaf's edge a–b, in the order
    /// they must be resolved (at midpoints in a quadtree mesh; anywhere
    /// on the edge in a cut one).
    pub t_junctions: Vec<TJunction>,
    /// A cut mesh's seams (`--mesh discontinuity`); `None`: every leaf is
    /// a node of its triangle's quadtree.
    pub cut: Option<Arc<Seams>>,
    /// The direct light at each vertex, computed once (`nodal::direct`).
    pub lit: std::sync::OnceLock<Arc<Vec<Vec3>>>,
}

/// Vertex `m` on the edge `a`–`b` at `t` from `a`: its Gouraud value is
/// the edge's there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TJunction {
    pub a: u32,
    pub b: u32,
    pub m: u32,
    pub t: f32,
}

/// The subdivision level that brings a triangle's longest edge to `size`.
pub(crate) fn level_for(t: &[Vec3; 3], size: f32) -> u8 {
    let e = (0..3)
        .map(|i| t[i].distance(t[(i + 1) % 3]))
        .fold(0.0f32, f32::max);
    let mut level = 0;
    let mut len = e;
    while len > size && level < MAX_LEVEL {
        len *= 0.5;
        level += 1;
    }
    level
}

fn live(world: &World) -> impl Iterator<Item = usize> + '_ {
    (0..world.triangles.len()).filter(|&t| crate::trace::triangle_area(&world.triangles[t]) > 0.0)
}

/// Elements a uniform mesh at `size` would have.
pub fn count_at(world: &World, size: f32) -> usize {
    live(world)
        .map(|t| 2 * 4usize.pow(level_for(&world.triangles[t], size) as u32))
        .sum()
}

/// The element size whose uniform mesh comes closest to `n` elements (the
/// count is a step function of the size, so it is the nearest step).
pub fn size_for_count(world: &World, n: usize) -> f32 {
    let (lo, hi) = world.bounds;
    let diag = (hi - lo).length().max(1e-6);
    // Sizes in [diag / 2¹², 2 diag], bisected in log space.
    let (mut a, mut b) = ((diag / 4096.0).ln(), (2.0 * diag).ln());
    for _ in 0..48 {
        let m = 0.5 * (a + b);
        if count_at(world, m.exp()) > n {
            a = m;
        } else {
            b = m;
        }
    }
    let (ca, cb) = (count_at(world, a.exp()), count_at(world, b.exp()));
    if ca.abs_diff(n) < cb.abs_diff(n) {
        a.exp()
    } else {
        b.exp()
    }
}

impl Mesh {
    /// Every triangle subdivided until its edges are at most `size` long
    /// (or `MAX_LEVEL` is reached).
    pub fn uniform(world: &World, size: f32) -> Result<Self, MeshError> {
        let n = count_at(world, size);
        if n > MAX_ELEMENTS {
            return Err(MeshError::TooMany(n));
        }
        let mut leaves = Vec::with_capacity(n / 2);
        for t in live(world) {
            let root = Leaf::root(world, t);
            subdivide(root, level_for(&root.p, size), &mut leaves);
        }
        Self::from_leaves(world, leaves)
    }

    /// This mesh with the leaves `split` names subdivided once more.
    pub fn refine(&self, world: &World, split: &[bool]) -> Result<Self, MeshError> {
        let mut leaves = Vec::with_capacity(self.leaves.len());
        for (k, l) in self.leaves.iter().enumerate() {
            if split[k] && l.level < MAX_LEVEL + 3 {
                leaves.extend(l.split());
            } else {
                leaves.push(*l);
            }
        }
        if 2 * leaves.len() > MAX_ELEMENTS {
            return Err(MeshError::TooMany(2 * leaves.len()));
        }
        Self::build(world, leaves, self.cut.clone())
    }

    /// A quadtree mesh from its leaves.
    pub fn from_leaves(world: &World, leaves: Vec<Leaf>) -> Result<Self, MeshError> {
        Self::build(world, leaves, None)
    }

    /// A mesh from its leaves; `cut`: leaves of any shape, with seams
    /// (`discontinuity`).
    pub fn build(
        world: &World,
        leaves: Vec<Leaf>,
        cut: Option<Arc<Seams>>,
    ) -> Result<Self, MeshError> {
        if leaves.is_empty() {
            return Err(MeshError::Empty);
        }
        let mut weld: Weld = HashMap::new();
        let mut vertex_count = 0u32;
        let mut vertex = |p: Vec3, n: Vec3, seam: u64| -> u32 {
            let group = weld.entry((bits(p), seam)).or_default();
            if let Some(&(_, id)) = group.iter().find(|(m, _)| m.dot(n) > 0.8) {
                return id;
            }
            group.push((n, vertex_count));
            vertex_count += 1;
            vertex_count - 1
        };
        let mut elements = Vec::with_capacity(2 * leaves.len());
        for (k, l) in leaves.iter().enumerate() {
            let n = geometric_normal(&l.p);
            let (albedo, emission) = means(world, l);
            for side in [n, -n] {
                elements.push(Element {
                    leaf: k as u32,
                    normal: side,
                    centroid: (l.p[0] + l.p[1] + l.p[2]) / 3.0,
                    area: l.area(),
                    albedo,
                    emission: if side == n { emission } else { Vec3::ZERO },
                    vertices: l.p.map(|p| {
                        let seam = cut.as_ref().map_or(0, |c| c.key(l.region, p));
                        vertex(p, side, seam)
                    }),
                });
            }
        }
        let t_junctions = match &cut {
            None => t_junctions(&leaves, &elements, &weld),
            Some(seams) => cut_junctions(&leaves, &elements, &weld, seams),
        };
        Ok(Self {
            leaves,
            elements,
            vertex_count: vertex_count as usize,
            t_junctions,
            cut,
            lit: Default::default(),
        })
    }

    /// Gouraud values at the vertices: each element's `value` averaged over
    /// the elements that share the vertex, by area, then T-junction vertices
    /// set on their coarser edge's line.
    pub fn vertex_values(&self, value: &[Vec3]) -> Vec<Vec3> {
        let mut out = self.vertex_means(value);
        self.resolve_t_junctions(&mut out);
        out
    }

    /// Each element's `value` averaged over the elements that share each
    /// vertex, by area (T-junctions not yet resolved).
    pub fn vertex_means(&self, value: &[Vec3]) -> Vec<Vec3> {
        let mut sum = vec![Vec3::ZERO; self.vertex_count];
        let mut weight = vec![0.0f32; self.vertex_count];
        for (e, v) in self.elements.iter().zip(value) {
            for &i in &e.vertices {
                sum[i as usize] += *v * e.area;
                weight[i as usize] += e.area;
            }
        }
        sum.iter()
            .zip(&weight)
            .map(|(s, w)| if *w > 0.0 { *s / *w } else { Vec3::ZERO })
            .collect()
    }

    /// Sets every T-junction vertex's value on its edge's line.
    pub fn resolve_t_junctions(&self, out: &mut [Vec3]) {
        // An edge's end may itself be a T-junction vertex (on a shorter
        // coarse edge, beside skinny or mixed-size triangles): repeat until
        // every constraint holds. The constraints form a chain towards
        // finer edges, so this ends after as many passes as the chain is
        // deep.
        // In a cut mesh two leaves along one line may each hold a corner on
        // the other's edge: the constraints then form a cycle, which this
        // (Gauss–Seidel) iteration converges on geometrically, so it stops
        // at a relative change of 10⁻⁶ instead.
        let (passes, still) = match self.cut {
            None => (4 * MAX_LEVEL as usize, 0.0),
            Some(_) => (400, 1e-6),
        };
        for _ in 0..=passes {
            let mut changed = false;
            for &TJunction { a, b, m, t } in &self.t_junctions {
                let v = out[a as usize] * (1.0 - t) + out[b as usize] * t;
                let old = out[m as usize];
                if v != old {
                    out[m as usize] = v;
                    changed |= (v - old).abs().max_element() > still * v.abs().max_element();
                }
            }
            if !changed {
                break;
            }
        }
    }

    /// Per vertex: a point for evaluating light there (the corner moved
    /// 10⁻³ of the way toward an element's centroid, so that it lies inside
    /// that element, off its edges) and the side's normal; and the direct
    /// light there, once computed (`nodal`).
    pub fn vertex_points(&self) -> Vec<(Vec3, Vec3)> {
        let mut out = vec![(Vec3::ZERO, Vec3::ZERO); self.vertex_count];
        for e in &self.elements {
            let l = &self.leaves[e.leaf as usize];
            for (k, &v) in e.vertices.iter().enumerate() {
                out[v as usize] = (l.p[k] + (e.centroid - l.p[k]) * 1e-3, e.normal);
            }
        }
        out
    }

    /// The leaves' corners, leaf by leaf.
    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        self.leaves.iter().map(|l| l.p).collect()
    }

    /// [`Mesh::fans`]' corners only, each with its leaf (the hemicube's
    /// input).
    pub fn drawn(&self) -> Vec<(u32, [Vec3; 3])> {
        self.fans()
            .into_iter()
            .map(|(k, t)| (k, t.map(|v| v.p)))
            .collect()
    }

    /// Watertight triangles to draw: each leaf as itself, or, with other
    /// leaves' corners on its edges (T-junctions, across creases too), as a
    /// fan from its centroid through its corners and those points in
    /// order. Each corner carries its weights over the leaf's three corners:
    /// a T-junction vertex's Gouraud value lies on its edge's line
    /// (`t_junctions`), so the fan shades exactly as the leaf would.
    pub fn fans(&self) -> Vec<(u32, [FanVertex; 3])> {
        let corners: std::collections::HashSet<[u32; 3]> =
            self.leaves.iter().flat_map(|l| l.p.map(bits)).collect();
        let on_edges = self.cut.as_ref().map(|_| on_edges(&self.leaves));
        let mut out = Vec::with_capacity(self.leaves.len());
        for (k, l) in self.leaves.iter().enumerate() {
            let corner = |i: usize| FanVertex {
                p: l.p[i],
                b: l.b[i],
                w: Vec3::AXES[i],
            };
            let mut ring = Vec::new();
            for i in 0..3 {
                let (a, z) = (corner(i), corner((i + 1) % 3));
                match &on_edges {
                    None => edge_points(&corners, a, z, 0, &mut ring),
                    Some(on) => {
                        ring.push(a);
                        for &(t, p) in on.get(&(k as u32, i as u8)).into_iter().flatten() {
                            ring.push(FanVertex {
                                p,
                                b: a.b.lerp(z.b, t),
                                w: a.w.lerp(z.w, t),
                            });
                        }
                    }
                }
            }
            if ring.len() == 3 {
                out.push((k as u32, [ring[0], ring[1], ring[2]]));
                continue;
            }
            let centre = FanVertex {
                p: (l.p[0] + l.p[1] + l.p[2]) / 3.0,
                b: (l.b[0] + l.b[1] + l.b[2]) / 3.0,
                w: Vec3::splat(1.0 / 3.0),
            };
            for i in 0..ring.len() {
                out.push((k as u32, [centre, ring[i], ring[(i + 1) % ring.len()]]));
            }
        }
        out
    }

    /// Whole surface area (one side of every leaf).
    pub fn area(&self) -> f64 {
        self.leaves.iter().map(|l| l.area() as f64).sum()
    }
}

/// A corner of a drawn triangle (`Mesh::fans`).
#[derive(Clone, Copy, Debug)]
pub struct FanVertex {
    pub p: Vec3,
    /// Barycentrics in the input triangle.
    pub b: Vec2,
    /// Weights over its leaf's corners (their Gouraud values).
    pub w: Vec3,
}

impl FanVertex {
    /// The Gouraud value from the leaf's corner values.
    pub fn value(&self, corners: [Vec3; 3]) -> Vec3 {
        corners[0] * self.w.x + corners[1] * self.w.y + corners[2] * self.w.z
    }
}

/// Welded vertices by position bits and seam key: (side normal, id).
type Weld = HashMap<([u32; 3], u64), Vec<(Vec3, u32)>>;

/// A position's exact bits (−0 as +0), the welding key.
fn bits(p: Vec3) -> [u32; 3] {
    (p + Vec3::ZERO).to_array().map(f32::to_bits)
}

/// Pushes `a` and the leaf corners strictly between `a` and `z` (midpoints
/// of midpoints, as subdivision makes them), in order from `a`.
fn edge_points(
    corners: &std::collections::HashSet<[u32; 3]>,
    a: FanVertex,
    z: FanVertex,
    depth: u8,
    out: &mut Vec<FanVertex>,
) {
    let m = FanVertex {
        p: (a.p + z.p) * 0.5,
        b: (a.b + z.b) * 0.5,
        w: (a.w + z.w) * 0.5,
    };
    if depth < 2 * MAX_LEVEL && corners.contains(&bits(m.p)) {
        edge_points(corners, a, m, depth + 1, out);
        edge_points(corners, m, z, depth + 1, out);
    } else {
        out.push(a);
    }
}

pub(crate) fn subdivide(l: Leaf, levels: u8, out: &mut Vec<Leaf>) {
    if levels == 0 {
        out.push(l);
    } else {
        for c in l.split() {
            subdivide(c, levels - 1, out);
        }
    }
}

/// Mean albedo and front emission over 16 stratified points of a leaf.
pub(crate) fn means(world: &World, l: &Leaf) -> (Vec3, Vec3) {
    let tri = l.tri as usize;
    let (mut a, mut e) = (Vec3::ZERO, Vec3::ZERO);
    const K: usize = 16;
    for k in 0..K {
        let (_, b) = l.point(k, K);
        a += world.albedo(tri, b);
        e += world.emission(tri, world.uv(tri, b));
    }
    (a / K as f32, e / K as f32)
}

/// Each vertex at the midpoint of an element edge (a, b) on the same side,
/// found from the longest edges down so that a chain of midpoints resolves
/// in order; the virtual halves (a, m) and (m, b) are searched in turn.
fn t_junctions(leaves: &[Leaf], elements: &[Element], weld: &Weld) -> Vec<TJunction> {
    let find = |p: Vec3, n: Vec3| -> Option<u32> {
        weld.get(&(bits(p), 0))?
            .iter()
            .find(|(m, _)| m.dot(n) > 0.8)
            .map(|&(_, id)| id)
    };
    // Edges as (length, a, b, pa, pb, side normal), deduplicated.
    let mut seen = std::collections::HashSet::new();
    let mut work: Vec<(f32, u32, u32, Vec3, Vec3, Vec3)> = Vec::new();
    for e in elements {
        let l = &leaves[e.leaf as usize];
        for i in 0..3 {
            let (a, b) = (e.vertices[i], e.vertices[(i + 1) % 3]);
            if seen.insert((a.min(b), a.max(b))) {
                let (pa, pb) = (l.p[i], l.p[(i + 1) % 3]);
                work.push((pa.distance(pb), a, b, pa, pb, e.normal));
            }
        }
    }
    let mut out = Vec::new();
    let mut done = std::collections::HashSet::new();
    // Longest first; halves are pushed and re-sorted lazily by a heap.
    let mut heap: std::collections::BinaryHeap<(u32, usize)> = work
        .iter()
        .enumerate()
        .map(|(i, w)| (w.0.to_bits(), i))
        .collect();
    while let Some((_, i)) = heap.pop() {
        let (_, a, b, pa, pb, n) = work[i];
        let mid = (pa + pb) * 0.5;
        let Some(m) = find(mid, n) else { continue };
        // An edge that is an element's own edge with its midpoint a vertex
        // means a finer neighbour: a T-junction.
        if m != a && m != b && done.insert(m) {
            out.push(TJunction { a, b, m, t: 0.5 });
            for (p, q, pp, pq) in [(a, m, pa, mid), (m, b, mid, pb)] {
                work.push((pp.distance(pq), p, q, pp, pq, n));
                heap.push((work.last().unwrap().0.to_bits(), work.len() - 1));
            }
        }
    }
    out
}
