//! Hierarchical radiosity (Hanrahan, Salzman & Aupperle, SIGGRAPH 1991):
//! light moves between nodes of a hierarchy at whatever level its
//! transport needs, so the links grow as O(n) where form-factor rows grow
//! as O(n²).
//!
//! - **The hierarchy** is each input triangle's midpoint subdivision, the
//!   same quadtree the uniform and adaptive meshes cut (`Leaf::split`), so
//!   its leaves are a `Mesh` and the display, the Gouraud values and the
//!   T-junctions are those of the other solvers. Every node has two
//!   sides, front and back, as the elements do. Nodes are split lazily,
//!   never below the edge length a uniform mesh of `--elements` has.
//! - **Links** start between every pair of triangles that face each other
//!   where there are at most `Refine::cluster_above` of them. Above that,
//!   they start from a cluster tree over the triangles (`clusters`): links
//!   between clusters carry a far field, are refined like the others, and
//!   become the triangles' links where two single triangles meet.
//!   A link's form factor is the mean over `RAYS` Gauss points of the
//!   receiver (a conical product rule) of the exact point-to-triangle
//!   factor (Lambert's contour integral, clipped to the point's
//!   hemisphere: bounded where the kernel is singular, as at a shared
//!   edge), each times its visibility by one BVH ray to a stratified
//!   point of the source.
//! - **BF refinement:** a link whose estimated transport F_pq B_q A_p
//!   exceeds `--link-error` × the injected power is replaced by links
//!   from the larger node's four children (the other node kept), down to
//!   the finest level. Refinement runs three times: on the emitted and
//!   direct light, then on each solution.
//! - **Solve:** gather over every link (H_p = Σ F_pq B_q at p's level),
//!   then push-pull: a node's gathered H is pushed down and added to its
//!   descendants', leaves set B = E + ρ (D + H), and parents pull the
//!   area-weighted mean of their children's B. Iterated until the power
//!   leaving the surfaces, Σ |ΔB| A / Σ B A, changes by at most
//!   --max-unshot in a sweep.
//! - **Books.** The escaped power is what the links do not carry: Σ B A
//!   over the leaves' sides before the last sweep, less the power the
//!   links delivered from it. In a closed scene it is the error of the
//!   form factors' sums. Injected = absorbed + escaped up to the last
//!   sweep's change in that power.
//! - **Bounds.** The finest level's uniform mesh must be within
//!   `mesh::MAX_ELEMENTS`, nodes stop at `mesh::MAX_LEVEL`, and the links at
//!   `MAX_LINKS`; past either, one error, before memory runs out.

use super::mesh::{self, Leaf, Mesh};
use super::solve::Solution;
use crate::scene::World;
use crate::trace::{Bvh, geometric_normal, triangle_area};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

mod clusters;
mod links;

/// Point pairs (and visibility rays) per link.
pub const RAYS: usize = 4;
/// Points (and rays) for a link between nodes closer than the sum of their
/// longest edges (half as many up to twice that).
pub const NEAR_RAYS: usize = 32;
/// Points (and rays) for an unsure link between two nodes of the finest
/// level, which refinement cannot make surer.
pub const FINE_RAYS: usize = 64;
/// Above this many input triangles the links start from clusters (below it,
/// between every pair of triangles: the root links grow as their square).
pub const CLUSTER_ABOVE: usize = 2000;
/// Most links (20 bytes each: 2 GB).
pub const MAX_LINKS: usize = 100_000_000;
/// An unsure link (near, partly visible, or seeing nothing of a source it
/// faces) is refined until its upper estimate carries this share of
/// --link-error: light gathered at a node is pushed to all its
/// descendants, so a link whose rays disagree would carry light into the
/// parts that cannot see, and one whose rays all missed would drop the
/// light of the parts that can.
const PARTIAL: f64 = 0.1;
/// Refinement passes: on the direct light, then on each solution.
pub const ROUNDS: usize = 3;

fn sum(v: Vec3) -> f64 {
    (v.x + v.y + v.z) as f64
}

/// A node: a triangle of some input triangle's subdivision.
struct Node {
    leaf: Leaf,
    normal: Vec3,
    area: f32,
    albedo: Vec3,
    emission: Vec3,
    /// Longest edge.
    edge: f32,
    /// First of four children (0: none; the roots come first, so no child
    /// has index 0).
    child: u32,
}

/// Receiver side `to` gathers F × B of source side `from` (side index:
/// 2 × node + 0 front, + 1 back).
#[derive(Clone, Copy)]
struct Link {
    to: u32,
    from: u32,
    f: f32,
    /// The factor's upper estimate where `f` is unsure (the pair is near,
    /// its rays disagree, or none saw the source although the two face
    /// each other); 0 where `f` is sure.
    unsure: f32,
    /// Some of its rays were blocked, or none saw the source.
    shadowed: bool,
}

/// Where the hierarchical solve stands, for progress reports.
#[derive(Clone, Copy, Debug)]
pub enum Step {
    /// Refining the links of round `round` (1 to `ROUNDS`): `links` made
    /// so far.
    Refining { round: usize, links: usize },
    /// A sweep of round `round` changed the leaving power by `change` of
    /// itself.
    Sweep { round: usize, change: f64 },
}

/// The hierarchical solver's knobs.
#[derive(Clone, Copy, Debug)]
pub struct Refine {
    /// Refine a link carrying more than this share of the injected power.
    pub link_error: f64,
    /// No node is split once its longest edge is at most this.
    pub min_edge: f32,
    /// Stop iterating when the power leaving the surfaces changes by at
    /// most this share of itself in a sweep (area-weighted L1 over every
    /// node's sides).
    pub tolerance: f64,
    /// Most gather sweeps per refinement round.
    pub iterations: usize,
    /// False only in tests: leaves take their own gathered light alone (the
    /// push-pull left out).
    pub push_pull: bool,
    /// Start from clusters above this many input triangles
    /// (`CLUSTER_ABOVE`; tests set 0 to cluster a small scene).
    pub cluster_above: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum HierarchyError {
    #[error(
        "hierarchical refinement would need more than {MAX_LINKS} links; use a larger --link-error or fewer --elements"
    )]
    TooManyLinks,
}

struct Hierarchy<'a> {
    world: &'a World,
    bvh: &'a Bvh,
    nodes: Vec<Node>,
    /// Per side: direct incident radiance, gathered H (this level), the
    /// total pushed to it, and B.
    direct: Vec<Vec3>,
    gathered: Vec<Vec3>,
    pushed: Vec<Vec3>,
    b: Vec<Vec3>,
    roots: usize,
}

impl<'a> Hierarchy<'a> {
    fn new(world: &'a World, bvh: &'a Bvh) -> Self {
        let leaves: Vec<Leaf> = (0..world.triangles.len())
            .filter(|&t| triangle_area(&world.triangles[t]) > 0.0)
            .map(|t| Leaf::root(world, t))
            .collect();
        let roots = leaves.len();
        let mut h = Self {
            world,
            bvh,
            nodes: Vec::new(),
            direct: Vec::new(),
            gathered: Vec::new(),
            pushed: Vec::new(),
            b: Vec::new(),
            roots,
        };
        h.add(leaves);
        h
    }

    /// Appends nodes, their direct light and their first B (E + ρ D).
    fn add(&mut self, leaves: Vec<Leaf>) {
        let direct = super::solve::direct_leaves(self.world, self.bvh, &leaves);
        for (k, l) in leaves.into_iter().enumerate() {
            let (albedo, emission) = mesh::means(self.world, &l);
            let edge = (0..3)
                .map(|i| l.p[i].distance(l.p[(i + 1) % 3]))
                .fold(0.0f32, f32::max);
            self.nodes.push(Node {
                normal: geometric_normal(&l.p),
                area: l.area(),
                albedo,
                emission,
                edge,
                child: 0,
                leaf: l,
            });
            for side in 0..2 {
                let d = direct[2 * k + side];
                let e = if side == 0 { emission } else { Vec3::ZERO };
                self.direct.push(d);
                self.gathered.push(Vec3::ZERO);
                self.pushed.push(Vec3::ZERO);
                self.b.push(e + albedo * d);
            }
        }
    }

    /// Splits `node` into four children (their B starts from the light
    /// pushed to the parent).
    fn split(&mut self, node: u32) {
        let n = node as usize;
        if self.nodes[n].child != 0 {
            return;
        }
        let first = self.nodes.len() as u32;
        self.nodes[n].child = first;
        let children = self.nodes[n].leaf.split().to_vec();
        self.add(children);
        for c in 0..4 {
            let ci = first as usize + c;
            for side in 0..2 {
                let h = self.pushed[2 * n + side] + self.gathered[2 * n + side];
                let s = 2 * ci + side;
                self.pushed[s] = h;
                let nd = &self.nodes[ci];
                let e = if side == 0 { nd.emission } else { Vec3::ZERO };
                self.b[s] = e + nd.albedo * (self.direct[s] + h);
            }
        }
    }

    fn side_normal(&self, s: u32) -> Vec3 {
        let n = self.nodes[(s / 2) as usize].normal;
        if s.is_multiple_of(2) { n } else { -n }
    }

    /// Gathers over `links` (sorted by receiver) and push-pulls until the
    /// power leaving the surfaces changes by at most `tolerance` of itself
    /// in a sweep (area-weighted L1 over every node's sides). Returns the
    /// sweeps taken, and for the last sweep the power the links delivered
    /// and the power leaving the leaves they delivered it from.
    fn solve(
        &mut self,
        links: &[Link],
        far: Option<(&clusters::Clusters, &[clusters::ClusterLink])>,
        refine: &Refine,
        progress: &mut dyn FnMut(f64, &Self) -> bool,
    ) -> (usize, f64, f64) {
        let starts: Vec<usize> = {
            let mut s = vec![0usize; self.b.len() + 1];
            for l in links {
                s[l.to as usize + 1] += 1;
            }
            for i in 0..self.b.len() {
                s[i + 1] += s[i];
            }
            s
        };
        let mut sweeps = 0;
        let (mut delivered, mut left_from) = (0.0, 0.0);
        while sweeps < refine.iterations {
            let b = &self.b;
            self.gathered = (0..b.len())
                .into_par_iter()
                .map(|s| {
                    links[starts[s]..starts[s + 1]]
                        .iter()
                        .fold(Vec3::ZERO, |acc, l| acc + b[l.from as usize] * l.f)
                })
                .collect();
            if let Some((c, far)) = far {
                // The roots come first, so root side s is side s.
                for (s, h) in c.gather(self, far).into_iter().enumerate() {
                    self.gathered[s] += h;
                }
            }
            delivered = (0..self.b.len())
                .map(|s| sum(self.gathered[s]) * self.nodes[s / 2].area as f64)
                .sum();
            let before = self.b.clone();
            left_from = (0..self.b.len())
                .filter(|&s| self.nodes[s / 2].child == 0)
                .map(|s| sum(before[s]) * self.nodes[s / 2].area as f64)
                .sum();
            for root in 0..self.roots as u32 {
                for side in 0..2 {
                    self.push_pull(2 * root + side, Vec3::ZERO, refine.push_pull);
                }
            }
            // The L1 change of the leaving power, relative to it.
            let (mut moved, mut level) = (0.0f64, 0.0f64);
            for (s, (x, y)) in self.b.iter().zip(&before).enumerate() {
                let a = self.nodes[s / 2].area as f64;
                moved += sum((*x - *y).abs()) * a;
                level += sum(*x) * a;
            }
            let change = moved / level.max(1e-30);
            sweeps += 1;
            if !progress(change, self) || change <= refine.tolerance {
                break;
            }
        }
        (sweeps, delivered, left_from)
    }

    /// Pushes `down` and this side's gathered light to its leaves, sets
    /// their B, and pulls the area-weighted mean back up; returns B.
    fn push_pull(&mut self, s: u32, down: Vec3, push: bool) -> Vec3 {
        let si = s as usize;
        let down = if push { down } else { Vec3::ZERO };
        let h = down + self.gathered[si];
        self.pushed[si] = down;
        let node = &self.nodes[si / 2];
        let b = if node.child == 0 {
            let e = if s.is_multiple_of(2) {
                node.emission
            } else {
                Vec3::ZERO
            };
            e + node.albedo * (self.direct[si] + h)
        } else {
            let (first, area) = (node.child, node.area);
            let mut acc = Vec3::ZERO;
            let mut total = 0.0f32;
            for k in 0..4 {
                let c = 2 * (first + k) + s % 2;
                let a = self.nodes[(first + k) as usize].area;
                acc += self.push_pull(c, h, push) * a;
                total += a;
            }
            acc / total.max(area * 1e-6)
        };
        self.b[si] = b;
        b
    }

    fn leaves(&self) -> Vec<u32> {
        (0..self.nodes.len() as u32)
            .filter(|&n| self.nodes[n as usize].child == 0)
            .collect()
    }

    /// The hierarchy's leaves as a mesh, its elements in the order of
    /// `leaf_nodes`' sides.
    fn mesh(&self, world: &World, leaf_nodes: &[u32]) -> Result<Mesh, super::RadiosityError> {
        if 2 * leaf_nodes.len() > mesh::MAX_ELEMENTS {
            return Err(mesh::MeshError::TooMany(2 * leaf_nodes.len()).into());
        }
        let leaves = leaf_nodes.iter().map(|&n| self.nodes[n as usize].leaf);
        Ok(Mesh::from_leaves(world, leaves.collect())?)
    }

    /// The incident radiance D + pushed + gathered of a leaf side.
    fn incident(&self, s: usize) -> Vec3 {
        self.direct[s] + self.pushed[s] + self.gathered[s]
    }

    /// The solution so far on the current leaves (a live display's look).
    fn snapshot(&self, world: &World) -> Option<super::Snapshot> {
        let leaf_nodes = self.leaves();
        let mesh = self.mesh(world, &leaf_nodes).ok()?;
        let incident = leaf_nodes
            .iter()
            .flat_map(|&n| (0..2).map(move |side| 2 * n as usize + side))
            .map(|s| self.incident(s))
            .collect();
        Some(super::Snapshot {
            mesh: std::sync::Arc::new(mesh),
            incident,
        })
    }
}

/// The hierarchical solve: refine, solve, refine on the solution, solve,
/// three times; the hierarchy's leaves become the mesh.
pub fn solve(
    world: &World,
    bvh: &Bvh,
    refine: Refine,
    progress: &mut dyn FnMut(Step, super::Peek<'_>) -> bool,
) -> Result<(Mesh, Solution), super::RadiosityError> {
    let roots = (0..world.triangles.len())
        .filter(|&t| triangle_area(&world.triangles[t]) > 0.0)
        .count();
    if roots == 0 {
        return Err(mesh::MeshError::Empty.into());
    }
    let finest = mesh::count_at(world, refine.min_edge);
    if finest > mesh::MAX_ELEMENTS {
        return Err(mesh::MeshError::TooMany(finest).into());
    }
    let mut h = Hierarchy::new(world, bvh);
    let injected_roots: f64 = (0..h.roots)
        .flat_map(|n| (0..2).map(move |s| (n, s)))
        .map(|(n, s)| {
            let node = &h.nodes[n];
            let e = if s == 0 { node.emission } else { Vec3::ZERO };
            (sum(e) + sum(h.direct[2 * n + s])) * node.area as f64
        })
        .sum();
    let limit = refine.link_error * injected_roots;
    let clusters = (roots > refine.cluster_above).then(|| clusters::Clusters::new(&h));
    let (mut links, mut far) = match &clusters {
        Some(c) => (Vec::new(), c.top()),
        None => (h.root_links(), Vec::new()),
    };
    let mut sweeps = 0;
    let (mut delivered, mut left_from) = (0.0, 0.0);
    for round in 1..=ROUNDS {
        // Refinement reports the links made so far (and may be stopped:
        // what it made is then discarded).
        let mut go = true;
        let mut tick = |links: usize| {
            go = go && progress(Step::Refining { round, links }, &|| None);
            go
        };
        if let Some(c) = &clusters {
            let (kept, reached) = c.refine(&h, far, limit, links.len(), &mut tick)?;
            far = kept;
            links.extend(reached);
        }
        let made = far.len();
        links = h.refine(links, limit, refine.min_edge, &mut |n| tick(made + n))?;
        links.sort_unstable_by_key(|l| l.to);
        if !go {
            break;
        }
        let far = clusters.as_ref().map(|c| (c, far.as_slice()));
        let (s, d, o) = h.solve(&links, far, &refine, &mut |change, h| {
            go = progress(Step::Sweep { round, change }, &|| h.snapshot(world));
            go
        });
        sweeps += s;
        delivered = d;
        left_from = o;
        if !go {
            break;
        }
    }
    let leaf_nodes = h.leaves();
    let mesh = h.mesh(world, &leaf_nodes)?;
    let mut sol = Solution {
        steps: sweeps,
        links: links.len() + far.len(),
        cluster_links: far.len(),
        ..Default::default()
    };
    let mut absorbed = DVec3::ZERO;
    for &n in &leaf_nodes {
        let node = &h.nodes[n as usize];
        for side in 0..2 {
            let s = 2 * n as usize + side;
            let incident = h.incident(s);
            sol.radiosity.push(h.b[s]);
            sol.incident.push(incident);
            let a = node.area as f64;
            absorbed += ((Vec3::ONE - node.albedo) * incident).as_dvec3() * a;
            let e = if side == 0 { node.emission } else { Vec3::ZERO };
            sol.injected += (sum(e) + sum(h.direct[s])) * a;
        }
    }
    // Escaped: what left the leaves before the last sweep and no link
    // delivered. The books then close up to the last sweep's change in the
    // leaving power (`left`, reported as unconverged).
    sol.absorbed = absorbed.element_sum();
    sol.escaped = left_from - delivered;
    sol.left = sol.injected - sol.absorbed - sol.escaped;
    Ok((mesh, sol))
}
