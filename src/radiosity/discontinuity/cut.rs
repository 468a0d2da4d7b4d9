//! Cutting a triangle's quadtree leaves along its boundaries: corners moved
//! onto them, leaves and pieces split along their planes, pieces fanned.

use super::boundaries::Boundary;
use super::{MAX_PIECES, MIN_AREA, ON, SNAP, bits, sigma};
use crate::radiosity::mesh::{self, Leaf};
use crate::scene::World;
use crate::trace::{geometric_normal, triangle_area};
use glam::{DVec3, Vec2, Vec3};
use std::collections::HashMap;

/// A corner of a piece: position, barycentrics, and the input triangle's
/// edges it lies on (bits 0–2, edge i from corner i to i + 1).
#[derive(Clone, Copy, Debug)]
pub(super) struct Corner {
    pub(super) p: Vec3,
    pub(super) b: Vec2,
    pub(super) on: u8,
}

/// A triangle's pieces and the boundaries that cut it.
pub(super) type Cut = (Vec<Vec<Corner>>, Vec<Boundary>);

/// Barycentrics (b1, b2) of a point in the triangle's plane.
pub(super) fn barycentrics(t: &[Vec3; 3], x: Vec3) -> Vec2 {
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

pub(super) fn area2(poly: &[Corner]) -> f32 {
    let mut s = 0.0;
    for i in 0..poly.len() {
        s += poly[i].b.perp_dot(poly[(i + 1) % poly.len()].b);
    }
    0.5 * s
}

/// Whether the segment (in barycentrics) crosses the convex, counter-
/// clockwise piece's inside for more than `tol` of its length.
pub(super) fn crosses(poly: &[Corner], s: [Vec2; 2]) -> bool {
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
pub(super) fn split(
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
pub(super) fn fan(poly: &[Corner]) -> Vec<[Corner; 3]> {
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
pub(super) fn piece_of(l: &Leaf) -> Vec<Corner> {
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
pub(super) fn snap_of(world: &World, tri: usize, level: u8) -> f64 {
    let t = world.triangles[tri];
    let e = (0..3)
        .map(|i| t[i].distance(t[(i + 1) % 3]))
        .fold(0.0f32, f32::max);
    SNAP * (e / (1u32 << level) as f32) as f64
}

/// Triangle `tri`'s quadtree leaves at `level` as pieces, their corners
/// moved as `moves` says.
pub(super) fn base_pieces(world: &World, tri: usize, level: u8, moves: &Moves) -> Vec<Vec<Corner>> {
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
pub(super) fn on_edges_of(mut b: Vec2, on: u8) -> Vec2 {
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
pub(super) type Moves = HashMap<[u32; 3], Vec3>;

/// Where corners of the quadtree leaves that lie within [`SNAP`] of a
/// leaf's size of a boundary's plane, near the boundary, move so that they
/// lie on it: an inner corner within its triangle's plane, a corner on an
/// input triangle's edge along that edge (so it stays on the neighbour's),
/// an input triangle's corner not at all. The first boundary to claim a
/// corner moves it (triangles in order, each's boundaries in order), so the
/// triangles that share a corner agree.
pub(super) fn moves(
    world: &World,
    live: &[usize],
    boundaries: &[Vec<Boundary>],
    levels: &[u8],
) -> Moves {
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
pub(super) fn cut_triangle(
    world: &World,
    tri: usize,
    found: &[Boundary],
    level: u8,
    moves: &Moves,
) -> Cut {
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
