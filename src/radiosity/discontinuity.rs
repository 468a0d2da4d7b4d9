//! Discontinuity meshing (`--mesh discontinuity`): elements cut *along* the
//! boundaries of direct light, so that no element straddles a shadow's edge
//! or a contact, and vertices lie on those lines (where the display
//! evaluates the direct light, `nodal`).
//!
//! - **Sources:** the emitters' vertices (up to [`MAX_SOURCES`], the
//!   brightest first), punctual lights' positions and directional lights'
//!   directions.
//! - **Boundaries** (Heckbert's D0 and D1, the vertex–edge events of direct
//!   light): for each source and each occluder edge that is a silhouette
//!   from it (its faces face the source differently, or it has one face),
//!   the wedge from the source through the edge is intersected with every
//!   receiving triangle. A boundary is kept where the source sees the edge
//!   and the edge sees the receiver (16 rays along it), clipped to where it
//!   does. Edges that lie in a receiver's plane are **contacts** (a block's
//!   foot on the floor), found from every edge whatever the light.
//! - **Cutting:** each triangle's quadtree leaves (as a uniform mesh makes
//!   them) are cut. First every corner within [`SNAP`] of its leaf's size
//!   of a boundary, near it, is moved onto it: an inner corner within the
//!   triangle's plane, a corner on an input edge along that edge (so the
//!   neighbour's leaves stay welded), an input triangle's corner not at
//!   all, nor one whose move would fold a leaf. Then the leaves and pieces
//!   each boundary crosses are split along its plane, none below
//!   [`MIN_AREA`] of its leaf. A crossing on an edge is computed from that
//!   edge's ends in a fixed order (on an input triangle's edge, from that
//!   edge's), so the two triangles or leaves that share it get the same
//!   point, bit for bit.
//! - **Count:** each convex piece is fanned into triangles from its best
//!   corner. The base is the uniform mesh's levels for (1 − [`CUT_SHARE`])
//!   of `--elements` (per triangle, the coarsest a level finer while the
//!   budget allows, so the count is not held to steps of ×4); then the
//!   boundaries are cut best first (seams, then the longest) as many as
//!   the count allows, no leaf into more than [`MAX_PIECES`]; what is left
//!   goes back to the base, once.
//! - **Seams:** D0 boundaries (contacts, and the shadows of punctual lights)
//!   are seams: the radiosity jumps across them, so vertices there are not
//!   shared by the leaves on the two sides ([`Seams`]); D1 boundaries (the
//!   penumbrae of area lights) are smooth, and shared.
//!
//! The leaves are not a quadtree, so the mesh finds T-junctions anywhere on
//! an edge (`Mesh::build` with seams) and the stochastic solver finds hits by
//! a grid (`locate`); the hierarchical solver builds its own hierarchy and
//! refuses this mesh.

use super::mesh::{self, Leaf, Mesh, MeshError, Seams};
use crate::scene::{World, WorldLightKind};
use crate::trace::{Bvh, Ray, geometric_normal, triangle_area};
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// Most emitter vertices that cast boundaries (the brightest).
pub const MAX_SOURCES: usize = 64;
/// Most boundaries cut into one triangle (contacts first, then the
/// longest).
pub const MAX_CUTS: usize = 32;
/// Most source × edge × triangle tests the boundary search may make.
pub const MAX_TESTS: f64 = 4e9;
/// An edge this close to a receiver's plane (a share of the scene's
/// diagonal: 0.34 mm in the Cornell box, whose lamp hangs 0.1 mm below the
/// ceiling) is a contact.
pub const CONTACT: f64 = 2e-4;
/// A quadtree corner within this share of its leaf's longest edge of a
/// boundary, near it, is moved onto it (`moves`), so that cuts run through
/// corners instead of leaving slivers beside them. On the hard-shadow test
/// 0.15, 0.25 and 0.35 gave relative errors 0.027, 0.024 and 0.039 (uniform
/// 0.107).
pub const SNAP: f64 = 0.25;
/// No piece is cut smaller than this share of its leaf.
pub const MIN_AREA: f32 = 0.02;
/// The share of the element count the base leaves give up to the cuts
/// (boundaries are cut best first while the count allows). Tried on the
/// Cornell box at 4 240 elements and `hall_coarse` at 9 272 (relMSE
/// against uniform's): 0.25 gave 0.76× and 1.48×, 0.4 0.59× and 0.96×,
/// 0.6 0.58× and 1.37×.
pub const CUT_SHARE: f64 = 0.4;
/// Most pieces one quadtree leaf is cut into.
pub const MAX_PIECES: usize = 4;
/// A corner this share of its leaf's size from a plane, once moved, is on
/// it (rounding).
const ON: f64 = 1e-5;
/// Rays along a boundary that decide where it is seen.
const SAMPLES: usize = 16;

/// What the mesher found, for the summary.
#[derive(Clone, Copy, Debug, Default)]
pub struct Found {
    pub sources: usize,
    /// Boundaries that cut a triangle (one crossing two triangles counts
    /// twice).
    pub boundaries: usize,
    /// Seam planes (D0) that some piece touches.
    pub seams: usize,
    /// Pieces the triangles were cut into.
    pub pieces: usize,
}

#[derive(Clone, Copy, Debug)]
enum Source {
    /// A point, and whether its shadows are hard (a punctual light) or the
    /// corner of an area light's.
    Point(Vec3, bool),
    /// Light travelling along this unit direction.
    Along(Vec3),
}

/// A boundary on one triangle: the plane it cuts along, its ends, and
/// whether it is a seam (D0).
#[derive(Clone, Copy, Debug)]
struct Boundary {
    plane: (DVec3, f64),
    ends: [Vec3; 2],
    seam: bool,
}

/// A corner of a piece: position, barycentrics, and the input triangle's
/// edges it lies on (bits 0–2, edge i from corner i to i + 1).
#[derive(Clone, Copy, Debug)]
struct Corner {
    p: Vec3,
    b: Vec2,
    on: u8,
}

fn bits(p: Vec3) -> [u32; 3] {
    (p + Vec3::ZERO).to_array().map(f32::to_bits)
}

fn plane_of(n: DVec3, through: Vec3) -> Option<(DVec3, f64)> {
    let len = n.length();
    if len <= 0.0 || !len.is_finite() {
        return None;
    }
    let n = n / len;
    Some((n, n.dot(through.as_dvec3())))
}

fn sigma(plane: (DVec3, f64), p: Vec3) -> f64 {
    plane.0.dot(p.as_dvec3()) - plane.1
}

/// The scene's sources, brightest emitter vertices first.
fn sources(world: &World) -> Vec<Source> {
    let mut power: HashMap<[u32; 3], (Vec3, f64)> = HashMap::new();
    for t in 0..world.triangles.len() {
        let e = world.mean_emission(t).max_element() as f64;
        let area = triangle_area(&world.triangles[t]) as f64;
        if e > 0.0 && area > 0.0 {
            for p in world.triangles[t] {
                power.entry(bits(p)).or_insert((p, 0.0)).1 += e * area;
            }
        }
    }
    let mut corners: Vec<(Vec3, f64)> = power.into_values().collect();
    corners.sort_by(|a, b| b.1.total_cmp(&a.1).then(bits(a.0).cmp(&bits(b.0))));
    let mut out: Vec<Source> = corners
        .into_iter()
        .take(MAX_SOURCES)
        .map(|(p, _)| Source::Point(p, false))
        .collect();
    for l in &world.lights {
        out.push(match l.kind {
            WorldLightKind::Directional => Source::Along(l.direction.normalize()),
            WorldLightKind::Point | WorldLightKind::Spot { .. } => Source::Point(l.position, true),
        });
    }
    out
}

/// Edges by their ends' bits (lower first): the ends and their faces.
type Edges = Vec<([Vec3; 2], Vec<u32>)>;
type EdgeMap = HashMap<([u32; 3], [u32; 3]), ([Vec3; 2], Vec<u32>)>;
/// Where the wedge carries an edge's point p(u): (p, its landing point).
type Land = Box<dyn Fn(f64) -> Option<(DVec3, DVec3)>>;
/// A triangle's pieces and the boundaries that cut it.
type Cut = (Vec<Vec<Corner>>, Vec<Boundary>);

fn edges(world: &World) -> Edges {
    let mut map: EdgeMap = HashMap::new();
    for (t, tri) in world.triangles.iter().enumerate() {
        if triangle_area(tri) <= 0.0 {
            continue;
        }
        for i in 0..3 {
            let (mut a, mut b) = (tri[i], tri[(i + 1) % 3]);
            if bits(b) < bits(a) {
                std::mem::swap(&mut a, &mut b);
            }
            map.entry((bits(a), bits(b)))
                .or_insert(([a, b], Vec::new()))
                .1
                .push(t as u32);
        }
    }
    let mut out: Edges = map.into_values().collect();
    out.sort_by_key(|(e, _)| (bits(e[0]), bits(e[1])));
    out
}

/// Whether the segment from `from` to `to` is clear, its ends excluded.
fn clear(bvh: &Bvh, from: Vec3, to: Vec3) -> bool {
    let d = to - from;
    !bvh.occluded(&Ray::new(from + d * 1e-4, d * (1.0 - 2e-4)), 1.0)
}

/// The cutting job for one world: its sources, edges and the silhouettes.
struct Search<'a> {
    world: &'a World,
    bvh: &'a Bvh,
    edges: Edges,
    /// Per source: indices of its silhouette edges.
    silhouettes: Vec<(Source, Vec<u32>)>,
    /// Distance under which a point is on a plane.
    eps: f64,
    /// Distance under which an edge touches a receiver.
    contact: f64,
}

impl<'a> Search<'a> {
    fn new(world: &'a World, bvh: &'a Bvh) -> Self {
        let edges = edges(world);
        let normals: Vec<Vec3> = world.triangles.iter().map(geometric_normal).collect();
        let silhouettes = sources(world)
            .into_iter()
            .map(|s| {
                let facing = |t: u32| {
                    let n = normals[t as usize];
                    let f = match s {
                        Source::Point(p, _) => n.dot(p - world.triangles[t as usize][0]),
                        Source::Along(d) => -n.dot(d),
                    };
                    f > 0.0
                };
                let sil = (0..edges.len() as u32)
                    .filter(|&k| {
                        let (ends, faces) = &edges[k as usize];
                        if let Source::Point(p, _) = s
                            && (bits(p) == bits(ends[0]) || bits(p) == bits(ends[1]))
                        {
                            return false;
                        }
                        // Every corner of an area light: the wedges
                        // between the penumbra's outer and inner boundaries
                        // cut the penumbra finer (only the outer two gave
                        // 0.0059 instead of 0.0048 at 4 240 elements).
                        faces.len() != 2 || facing(faces[0]) != facing(faces[1])
                    })
                    .collect();
                (s, sil)
            })
            .collect();
        Self {
            world,
            bvh,
            edges,
            silhouettes,
            eps: 1e-5 * world.diagonal().max(1e-6) as f64,
            contact: CONTACT * world.diagonal().max(1e-6) as f64,
        }
    }

    fn tests(&self) -> f64 {
        let wedges: usize = self.silhouettes.iter().map(|(_, s)| s.len()).sum();
        (wedges + self.edges.len()) as f64 * self.world.triangles.len() as f64
    }

    /// The boundaries on triangle `r`.
    fn boundaries(&self, r: usize) -> Vec<Boundary> {
        let tri = self.world.triangles[r];
        let Some(rp) = plane_of(
            (tri[1] - tri[0])
                .as_dvec3()
                .cross((tri[2] - tri[0]).as_dvec3()),
            tri[0],
        ) else {
            return Vec::new();
        };
        let (lo, hi) = (
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        let pad = Vec3::splat(self.contact as f32);
        let mut out = Vec::new();
        // Contacts: edges in this triangle's plane, within its box, whose
        // faces leave the plane.
        for (ends, faces) in &self.edges {
            if faces.contains(&(r as u32))
                || ends.iter().any(|&e| sigma(rp, e).abs() > self.contact)
                || ends[0].max(ends[1]).cmplt(lo - pad).any()
                || ends[0].min(ends[1]).cmpgt(hi + pad).any()
            {
                continue;
            }
            // The cut: the plane of a face that leaves the receiver, or,
            // for a face parallel to it (a lamp just below a ceiling), the
            // plane through the edge along that face's normal; from the
            // face, so that both triangles of a floor get the same plane.
            let leaving = faces.iter().find_map(|&f| {
                let t = self.world.triangles[f as usize];
                let n = geometric_normal(&t).as_dvec3();
                if n.dot(rp.0).abs() < 0.999 {
                    plane_of(n, t[0])
                } else {
                    plane_of((ends[1] - ends[0]).as_dvec3().cross(n), ends[0])
                }
            });
            if let Some(plane) = leaving {
                out.push(Boundary {
                    plane,
                    ends: *ends,
                    seam: true,
                });
            }
        }
        for (source, sil) in &self.silhouettes {
            for &k in sil {
                let (ends, faces) = &self.edges[k as usize];
                if faces.contains(&(r as u32)) {
                    continue;
                }
                if let Some(b) = self.wedge(*source, *ends, r, rp) {
                    out.push(b);
                }
            }
        }
        out
    }

    /// The boundary that the wedge from `source` through the edge `ends`
    /// casts on triangle `r` (plane `rp`), where it is seen.
    fn wedge(
        &self,
        source: Source,
        ends: [Vec3; 2],
        r: usize,
        rp: (DVec3, f64),
    ) -> Option<Boundary> {
        let (sa, sb) = (sigma(rp, ends[0]), sigma(rp, ends[1]));
        if sa.abs() <= self.contact && sb.abs() <= self.contact {
            return None; // a contact
        }
        let (a, b) = (ends[0].as_dvec3(), ends[1].as_dvec3());
        // The edge's points p(u) that the wedge carries onto the plane, and
        // where they land.
        let (plane, land): (_, Land) = match source {
            Source::Point(s, hard) => {
                let s = s.as_dvec3();
                let ss = sigma(rp, s.as_vec3());
                if ss.abs() <= self.eps {
                    return None;
                }
                let plane = plane_of((a - s).cross(b - s), ends[0])?;
                let land = move |u: f64| {
                    let p = a + (b - a) * u;
                    let sp = sa + (sb - sa) * u;
                    // On the far side of the edge from s: sp between 0 and ss.
                    let t = ss / (ss - sp);
                    (sp * ss >= 0.0 && (1.0..1e4).contains(&t)).then(|| (p, s + (p - s) * t))
                };
                ((plane, hard), Box::new(land))
            }
            Source::Along(d) => {
                let d = d.as_dvec3();
                let nd = rp.0.dot(d);
                if nd.abs() < 1e-6 {
                    return None;
                }
                let plane = plane_of((b - a).cross(d), ends[0])?;
                let land = move |u: f64| {
                    let p = a + (b - a) * u;
                    let sp = sa + (sb - sa) * u;
                    let t = -sp / nd;
                    (t >= 0.0).then(|| (p, p + d * t))
                };
                ((plane, true), Box::new(land))
            }
        };
        let ((plane, hard), tri) = (plane, self.world.triangles[r]);
        let inside = |x: DVec3| {
            let b = barycentrics(&tri, x.as_vec3());
            b.x >= -1e-4 && b.y >= -1e-4 && b.x + b.y <= 1.0 + 1e-4
        };
        let seen = |p: DVec3, x: DVec3| {
            let (p, x) = (p.as_vec3(), x.as_vec3());
            let near = p.distance(x) <= self.eps as f32;
            let to_edge = match source {
                Source::Point(s, _) => clear(self.bvh, s, p),
                Source::Along(d) => !self.bvh.occluded(
                    &Ray::new(p - d * 1e-4 * self.world.diagonal(), -d),
                    f32::INFINITY,
                ),
            };
            to_edge && (near || clear(self.bvh, p, x))
        };
        let (mut first, mut last) = (None, None);
        for k in 0..=SAMPLES {
            let u = k as f64 / SAMPLES as f64;
            if let Some((p, x)) = land(u)
                && inside(x)
                && seen(p, x)
            {
                first.get_or_insert(u);
                last = Some(u);
            }
        }
        let (first, last) = (first?, last?);
        let h = 0.5 / SAMPLES as f64;
        // The landed ends: the seen span, half a step wider, within the part
        // of the edge that lands at all.
        let end = |u: f64, toward: f64| {
            let mut u = u.clamp(0.0, 1.0);
            for _ in 0..8 {
                if let Some((_, x)) = land(u) {
                    return Some(x.as_vec3());
                }
                u = 0.5 * (u + toward);
            }
            land(toward).map(|(_, x)| x.as_vec3())
        };
        let ends = [end(first - h, first)?, end(last + h, last)?];
        (ends[0].distance(ends[1]) > 0.0).then_some(Boundary {
            plane,
            ends,
            seam: hard,
        })
    }
}

/// Barycentrics (b1, b2) of a point in the triangle's plane.
fn barycentrics(t: &[Vec3; 3], x: Vec3) -> Vec2 {
    let (e1, e2, d) = (
        (t[1] - t[0]).as_dvec3(),
        (t[2] - t[0]).as_dvec3(),
        (x - t[0]).as_dvec3(),
    );
    let (a, b, c) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (p, q) = (d.dot(e1), d.dot(e2));
    let det = a * c - b * b;
    if det <= 0.0 {
        return Vec2::splat(-1.0);
    }
    Vec2::new(
        ((c * p - b * q) / det) as f32,
        ((a * q - b * p) / det) as f32,
    )
}

fn area2(poly: &[Corner]) -> f32 {
    let mut s = 0.0;
    for i in 0..poly.len() {
        s += poly[i].b.perp_dot(poly[(i + 1) % poly.len()].b);
    }
    0.5 * s
}

/// Whether the segment (in barycentrics) crosses the convex, counter-
/// clockwise piece's inside for more than `tol` of its length.
fn crosses(poly: &[Corner], s: [Vec2; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    let d = s[1] - s[0];
    for i in 0..poly.len() {
        let (a, b) = (poly[i].b, poly[(i + 1) % poly.len()].b);
        let e = b - a;
        // Inside: e.perp_dot(x - a) > 0.
        let f0 = e.perp_dot(s[0] - a);
        let fd = e.perp_dot(d);
        if fd == 0.0 {
            if f0 <= 0.0 {
                return false;
            }
        } else {
            let t = -f0 / fd;
            if fd > 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    t1 - t0 > 1e-3
}

/// The piece split by the plane, or `None` if the plane misses it or a part
/// would be thinner than `min_area` (world units).
fn split(
    poly: &[Corner],
    tri: &[Vec3; 3],
    plane: (DVec3, f64),
    snap: f64,
    min_area: f32,
    tri_area: f32,
) -> Option<[Vec<Corner>; 2]> {
    let s: Vec<f64> = poly
        .iter()
        .map(|c| {
            let v = sigma(plane, c.p);
            if v.abs() <= snap { 0.0 } else { v }
        })
        .collect();
    if s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0) {
        return None;
    }
    let (mut pos, mut neg) = (Vec::new(), Vec::new());
    for i in 0..poly.len() {
        let j = (i + 1) % poly.len();
        let (c, si, sj) = (poly[i], s[i], s[j]);
        if si >= 0.0 {
            pos.push(c);
        }
        if si <= 0.0 {
            neg.push(c);
        }
        if si * sj < 0.0 {
            let on = poly[i].on & poly[j].on;
            // On an input edge: from that edge's ends, in a fixed order, so
            // the neighbouring triangle gets the same point.
            let (mut a, mut b) = if on != 0 {
                let k = on.trailing_zeros() as usize;
                let b0 = [Vec2::ZERO, Vec2::X, Vec2::Y];
                (
                    Corner {
                        p: tri[k],
                        b: b0[k],
                        on,
                    },
                    Corner {
                        p: tri[(k + 1) % 3],
                        b: b0[(k + 1) % 3],
                        on,
                    },
                )
            } else {
                (poly[i], poly[j])
            };
            if bits(b.p) < bits(a.p) {
                std::mem::swap(&mut a, &mut b);
            }
            let (sa, sb) = (sigma(plane, a.p), sigma(plane, b.p));
            let t = (sa / (sa - sb)) as f32;
            let x = Corner {
                p: a.p.lerp(b.p, t),
                b: a.b.lerp(b.b, t),
                on,
            };
            pos.push(x);
            neg.push(x);
        }
    }
    let small = |p: &[Corner]| p.len() < 3 || 2.0 * area2(p) * tri_area < min_area;
    (!small(&pos) && !small(&neg)).then_some([pos, neg])
}

/// A convex piece as triangles: a fan from the corner whose fan's worst
/// triangle is best (area over longest edge squared).
fn fan(poly: &[Corner]) -> Vec<[Corner; 3]> {
    let n = poly.len();
    if n == 3 {
        return vec![[poly[0], poly[1], poly[2]]];
    }
    let total = area2(poly).abs();
    let quality = |t: &[Corner; 3]| {
        let a = (t[1].b - t[0].b).perp_dot(t[2].b - t[0].b).abs();
        let e = (0..3)
            .map(|i| t[i].p.distance_squared(t[(i + 1) % 3].p))
            .fold(0.0f32, f32::max);
        if a <= 1e-6 * total {
            -1.0
        } else {
            a / e.max(1e-30)
        }
    };
    let mut best: Option<(f32, Vec<[Corner; 3]>)> = None;
    for apex in 0..n {
        let tris: Vec<[Corner; 3]> = (1..n - 1)
            .map(|j| [poly[apex], poly[(apex + j) % n], poly[(apex + j + 1) % n]])
            .collect();
        let q = tris.iter().map(quality).fold(f32::INFINITY, f32::min);
        if q > 0.0 && best.as_ref().is_none_or(|(b, _)| q > *b) {
            best = Some((q, tris));
        }
    }
    if let Some((_, t)) = best {
        return t;
    }
    // Every corner sees a flat run: fan from the centroid instead.
    let c = Corner {
        p: poly.iter().map(|c| c.p).sum::<Vec3>() / n as f32,
        b: poly.iter().map(|c| c.b).sum::<Vec2>() / n as f32,
        on: 0,
    };
    (0..n).map(|i| [c, poly[i], poly[(i + 1) % n]]).collect()
}

/// The corners of a quadtree leaf as a piece.
fn piece_of(l: &Leaf) -> Vec<Corner> {
    (0..3)
        .map(|i| {
            let b = l.b[i];
            let on =
                (b.y == 0.0) as u8 | ((b.x + b.y == 1.0) as u8) << 1 | ((b.x == 0.0) as u8) << 2;
            Corner { p: l.p[i], b, on }
        })
        .collect()
}

/// Distance within which a corner of a triangle's pieces snaps onto a
/// cutting plane: [`SNAP`] of its leaves' longest edge.
fn snap_of(world: &World, tri: usize, level: u8) -> f64 {
    let t = world.triangles[tri];
    let e = (0..3)
        .map(|i| t[i].distance(t[(i + 1) % 3]))
        .fold(0.0f32, f32::max);
    SNAP * (e / (1u32 << level) as f32) as f64
}

/// Triangle `tri`'s quadtree leaves at `level` as pieces, their corners
/// moved as `moves` says.
fn base_pieces(world: &World, tri: usize, level: u8, moves: &Moves) -> Vec<Vec<Corner>> {
    let t = world.triangles[tri];
    let mut leaves = Vec::new();
    mesh::subdivide(Leaf::root(world, tri), level, &mut leaves);
    leaves
        .iter()
        .map(|l| {
            piece_of(l)
                .into_iter()
                .map(|mut c| {
                    if let Some(&p) = moves.get(&bits(c.p)) {
                        c.p = p;
                        c.b = on_edges_of(barycentrics(&t, p), c.on);
                    }
                    c
                })
                .collect()
        })
        .collect()
}

/// Barycentrics kept exactly on the input edges a corner lies on.
fn on_edges_of(mut b: Vec2, on: u8) -> Vec2 {
    if on & 1 != 0 {
        b.y = 0.0;
    }
    if on & 4 != 0 {
        b.x = 0.0;
    }
    if on & 2 != 0 {
        b.x = 1.0 - b.y;
    }
    b.clamp(Vec2::ZERO, Vec2::ONE)
}

/// Corner moves, by the bits of a corner's quadtree position.
type Moves = HashMap<[u32; 3], Vec3>;

/// Where corners of the quadtree leaves that lie within [`SNAP`] of a
/// leaf's size of a boundary's plane, near the boundary, move so that they
/// lie on it: an inner corner within its triangle's plane, a corner on an
/// input triangle's edge along that edge (so it stays on the neighbour's),
/// an input triangle's corner not at all. The first boundary to claim a
/// corner moves it (triangles in order, each's boundaries in order), so the
/// triangles that share a corner agree.
fn moves(world: &World, live: &[usize], boundaries: &[Vec<Boundary>], levels: &[u8]) -> Moves {
    let mut out = Moves::new();
    for ((&r, found), &level) in live.iter().zip(boundaries).zip(levels) {
        if found.is_empty() {
            continue;
        }
        let t = world.triangles[r];
        let rn = geometric_normal(&t).as_dvec3();
        let snap = snap_of(world, r, level);
        let mut leaves = Vec::new();
        mesh::subdivide(Leaf::root(world, r), level, &mut leaves);
        let mut corners: Vec<Corner> = leaves.iter().flat_map(piece_of).collect();
        corners.sort_by_key(|c| bits(c.p));
        corners.dedup_by_key(|c| bits(c.p));
        for bd in found {
            let (a, b) = (bd.ends[0].as_dvec3(), bd.ends[1].as_dvec3());
            let len = (b - a).length();
            if len <= 0.0 {
                continue;
            }
            let along = (b - a) / len;
            for c in &corners {
                let key = bits(c.p);
                if out.contains_key(&key) || c.on.count_ones() >= 2 {
                    continue;
                }
                let p = c.p.as_dvec3();
                let sg = sigma(bd.plane, c.p);
                let u = (p - a).dot(along);
                if sg.abs() > snap || sg == 0.0 || u < -snap || u > len + snap {
                    continue;
                }
                // The direction to move in: along the input edge, or within
                // the triangle's plane.
                let dir = if c.on != 0 {
                    let k = c.on.trailing_zeros() as usize;
                    (t[(k + 1) % 3] - t[k]).as_dvec3()
                } else {
                    bd.plane.0 - rn * bd.plane.0.dot(rn)
                };
                let rate = bd.plane.0.dot(dir);
                if rate.abs() < 1e-9 * dir.length() {
                    continue;
                }
                let to = (p - dir * (sg / rate)).as_vec3();
                // Not so far that a leaf around the corner folds or thins
                // below a fifth of its area.
                let keeps = |l: &Leaf| {
                    let q = l.p.map(|v| {
                        if bits(v) == key {
                            to
                        } else {
                            out.get(&bits(v)).copied().unwrap_or(v)
                        }
                    });
                    (q[1] - q[0]).cross(q[2] - q[0]).dot(rn.as_vec3()) > 0.4 * l.area()
                };
                if (to.as_dvec3() - p).length() <= snap
                    && leaves
                        .iter()
                        .filter(|l| l.p.iter().any(|&v| bits(v) == key))
                        .all(keeps)
                {
                    out.insert(key, to);
                }
            }
        }
    }
    out
}

/// Triangle `tri`'s quadtree leaves at `level` (corners moved onto the
/// boundaries near them), cut by its boundaries (those that cut anything
/// are returned too).
fn cut_triangle(world: &World, tri: usize, found: &[Boundary], level: u8, moves: &Moves) -> Cut {
    let t = world.triangles[tri];
    // Each piece with the quadtree leaf it came from, and how many pieces
    // each leaf is in: no leaf is cut into more than MAX_PIECES (boundaries
    // closer than an element, the shadows of louvre slats, would spend the
    // count on slivers).
    let mut pieces: Vec<(Vec<Corner>, usize)> = base_pieces(world, tri, level, moves)
        .into_iter()
        .enumerate()
        .map(|(k, p)| (p, k))
        .collect();
    let mut count = vec![1usize; pieces.len()];
    // Corners near a plane were moved onto it: what is left within this of
    // it is rounding.
    let on = ON * snap_of(world, tri, level) / SNAP;
    let min_area = MIN_AREA * 2.0 * area2(&pieces[0].0).abs() * triangle_area(&t);
    let area = triangle_area(&t);
    let mut used = Vec::new();
    for bd in found {
        let seg = bd.ends.map(|e| barycentrics(&t, e));
        let mut any = false;
        let mut next = Vec::with_capacity(pieces.len() + 1);
        for (p, k) in pieces {
            match (count[k] < MAX_PIECES && crosses(&p, seg))
                .then(|| split(&p, &t, bd.plane, on, min_area, area))
                .flatten()
            {
                Some([a, b]) => {
                    next.push((a, k));
                    next.push((b, k));
                    count[k] += 1;
                    any = true;
                }
                None => next.push((p, k)),
            }
        }
        pieces = next;
        if any {
            used.push(*bd);
        }
    }
    (pieces.into_iter().map(|(p, _)| p).collect(), used)
}

/// Quadtree levels per triangle for at most `budget` elements: the
/// uniform mesh's at the largest size within it, then, while the budget
/// allows, the triangles with the longest leaf edges one level finer (so
/// the count is not held to the uniform mesh's steps of ×4 per triangle).
fn levels_for(world: &World, live: &[usize], budget: usize) -> Vec<u8> {
    let longest = |t: usize| {
        let t = world.triangles[t];
        (0..3)
            .map(|i| t[i].distance(t[(i + 1) % 3]))
            .fold(0.0f32, f32::max)
    };
    let at = |s: f32| -> Vec<u8> {
        live.iter()
            .map(|&t| mesh::level_for(&world.triangles[t], s))
            .collect()
    };
    let count = |l: &[u8]| l.iter().map(|&l| 2 * 4usize.pow(l as u32)).sum::<usize>();
    let diag = world.diagonal().max(1e-6);
    let (mut a, mut b) = ((diag / 4096.0).ln(), (2.0 * diag).ln());
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if count(&at(m.exp())) > budget {
            a = m;
        } else {
            b = m;
        }
    }
    let mut levels = at(b.exp());
    let mut total = count(&levels);
    let mut heap: std::collections::BinaryHeap<(u32, usize)> = live
        .iter()
        .enumerate()
        .map(|(i, &t)| ((longest(t) / (1u32 << levels[i]) as f32).to_bits(), i))
        .collect();
    while let Some((_, i)) = heap.pop() {
        let cost = 6 * 4usize.pow(levels[i] as u32);
        if levels[i] < mesh::MAX_LEVEL && total + cost <= budget {
            levels[i] += 1;
            total += cost;
            heap.push(((longest(live[i]) / (1u32 << levels[i]) as f32).to_bits(), i));
        }
    }
    levels
}

/// A discontinuity mesh of about `elements` elements (both sides): each
/// triangle's uniform leaves at the size that gives that count, cut along
/// the boundaries of direct light that cross them. `cut: false` finds no
/// boundaries: the uniform mesh through the same code (the control the
/// tests and the docs compare with).
pub fn mesh(
    world: &World,
    bvh: &Bvh,
    elements: usize,
    cut: bool,
) -> Result<(Mesh, Found), MeshError> {
    let search = Search::new(world, bvh);
    if cut && search.tests() > MAX_TESTS {
        return Err(MeshError::TooManyWedges(search.tests()));
    }
    let live: Vec<usize> = (0..world.triangles.len())
        .filter(|&t| triangle_area(&world.triangles[t]) > 0.0)
        .collect();
    if live.is_empty() {
        return Err(MeshError::Empty);
    }
    let boundaries: Vec<Vec<Boundary>> = live
        .par_iter()
        .map(|&r| {
            let mut found = if cut {
                search.boundaries(r)
            } else {
                Vec::new()
            };
            found.sort_by(|a, b| {
                b.seam.cmp(&a.seam).then(
                    b.ends[0]
                        .distance(b.ends[1])
                        .total_cmp(&a.ends[0].distance(a.ends[1])),
                )
            });
            found.truncate(MAX_CUTS);
            found
        })
        .collect();
    // Every boundary ranked: seams first, then the longest.
    let mut ranked: Vec<(bool, f32, usize, usize)> = boundaries
        .iter()
        .enumerate()
        .flat_map(|(i, b)| {
            b.iter()
                .enumerate()
                .map(move |(k, x)| (x.seam, x.ends[0].distance(x.ends[1]), i, k))
        })
        .collect();
    ranked.sort_by(|a, b| {
        b.0.cmp(&a.0)
            .then(b.1.total_cmp(&a.1))
            .then((a.2, a.3).cmp(&(b.2, b.3)))
    });
    // The mesh with the best `keep` boundaries cut into the leaves at
    // `levels`.
    let cut_at = |levels: &[u8], keep: usize| -> Vec<Cut> {
        let mut kept: Vec<Vec<bool>> = boundaries.iter().map(|b| vec![false; b.len()]).collect();
        for &(_, _, i, k) in &ranked[..keep.min(ranked.len())] {
            kept[i][k] = true;
        }
        let kept: Vec<Vec<Boundary>> = boundaries
            .iter()
            .zip(&kept)
            .map(|(b, k)| b.iter().zip(k).filter(|x| *x.1).map(|x| *x.0).collect())
            .collect();
        let moves = moves(world, &live, &kept, levels);
        live.par_iter()
            .zip(&kept)
            .zip(levels)
            .map(|((&r, b), &l)| cut_triangle(world, r, b, l, &moves))
            .collect()
    };
    let count = |cuts: &[Cut]| -> usize {
        2 * cuts
            .iter()
            .flat_map(|(p, _)| p)
            .map(|p| p.len() - 2)
            .sum::<usize>()
    };
    // The base: the uniform mesh's levels for (1 − CUT_SHARE) of the count;
    // then as many boundaries, best first, as the count allows (bisected);
    // then what is left of the count to the base, once more.
    let mut budget = ((1.0 - CUT_SHARE) * elements as f64) as usize;
    let mut best: Option<(usize, Vec<u8>, Vec<Cut>)> = None;
    for _ in 0..2 {
        let levels = levels_for(world, &live, budget.max(2 * live.len()));
        let (mut lo, mut hi) = (0usize, ranked.len());
        let mut at_lo = cut_at(&levels, 0);
        if count(&at_lo) <= elements {
            while lo < hi {
                let mid = (lo + hi).div_ceil(2);
                let c = cut_at(&levels, mid);
                if count(&c) <= elements {
                    lo = mid;
                    at_lo = c;
                } else {
                    hi = mid - 1;
                }
            }
        }
        let n = count(&at_lo);
        let base: usize = levels.iter().map(|&l| 2 * 4usize.pow(l as u32)).sum();
        if best
            .as_ref()
            .is_none_or(|b| n.abs_diff(elements) < b.0.abs_diff(elements))
        {
            best = Some((n, levels, at_lo));
        }
        budget = base + elements.saturating_sub(n);
    }
    let (n, levels, cuts) = best.expect("one round");
    if n > mesh::MAX_ELEMENTS {
        return Err(MeshError::TooMany(n));
    }
    let diag = world.diagonal().max(1e-6);
    // Seam planes, one id each (the same wedge cut into two triangles is
    // one plane, bit for bit).
    let mut planes: Vec<(DVec3, f64)> = Vec::new();
    let mut ids: HashMap<[u64; 4], u32> = HashMap::new();
    let mut found = Found {
        sources: search.silhouettes.len(),
        ..Found::default()
    };
    let mut regions: Vec<mesh::Region> = vec![(Vec::new(), 0.0)];
    let mut leaves = Vec::with_capacity(n / 2);
    for (((&r, (pieces, used)), &level), all) in live.iter().zip(cuts).zip(&levels).zip(&boundaries)
    {
        let snap = ON * snap_of(world, r, level) / SNAP;
        found.boundaries += used.len();
        found.pieces += pieces.len();
        // Every seam, also those that cut nothing: moved corners may have
        // put leaf edges along it already.
        let seams: Vec<(u32, (DVec3, f64), [Vec3; 2])> = all
            .iter()
            .filter(|b| b.seam)
            .map(|b| {
                let key = [b.plane.0.x, b.plane.0.y, b.plane.0.z, b.plane.1].map(f64::to_bits);
                let id = *ids.entry(key).or_insert_with(|| {
                    planes.push(b.plane);
                    planes.len() as u32 - 1
                });
                (id, b.plane, b.ends)
            })
            .collect();
        let on = snap * 1.01 + 1e-6 * diag as f64;
        for p in pieces {
            let centre = p.iter().map(|c| c.p).sum::<Vec3>() / p.len() as f32;
            // The seams a piece touches (a corner on one, within its
            // ends): across them its corners are its own.
            let touched: Vec<mesh::SeamSide> = seams
                .iter()
                .filter(|(_, pl, ends)| {
                    let probe = Seams {
                        planes: vec![*pl],
                        regions: vec![(vec![(0, true, *ends)], on)],
                    };
                    p.iter().any(|c| probe.key(0, c.p) != 0)
                })
                .map(|&(id, pl, ends)| (id, sigma(pl, centre) > 0.0, ends))
                .collect();
            let region = if touched.is_empty() {
                0
            } else {
                regions.push((touched, on));
                regions.len() as u32 - 1
            };
            // A piece or fan triangle flattened by moved corners has no
            // area to solve for (and would divide by it).
            let tiny = 1e-9 * triangle_area(&world.triangles[r]);
            leaves.extend(
                fan(&p)
                    .into_iter()
                    .map(|c| Leaf {
                        tri: r as u32,
                        level: 0,
                        p: c.map(|c| c.p),
                        b: c.map(|c| c.b),
                        region,
                    })
                    .filter(|l| l.area() > tiny && l.p.iter().all(|p| p.is_finite())),
            );
        }
    }
    let touched: std::collections::HashSet<u32> = regions
        .iter()
        .flat_map(|(s, _)| s.iter().map(|x| x.0))
        .collect();
    found.seams = touched.len();
    let seams = Seams { planes, regions };
    Ok((Mesh::build(world, leaves, Some(Arc::new(seams)))?, found))
}
