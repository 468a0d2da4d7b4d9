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
//!   corner. The base is the uniform mesh's levels for (1 − s) of
//!   `--elements` (per triangle, the coarsest a level finer while the
//!   budget allows, so the count is not held to steps of ×4); then the
//!   boundaries are cut best first (seams, then the longest) as many as
//!   the count allows, no leaf into more than [`MAX_PIECES`]; what is left
//!   goes back to the base, once. The cuts' share s is chosen from
//!   [`SHARES`] per scene and count: the mesh whose display of the direct
//!   light is nearest the direct light itself (`nodal::direct_error`).
//! - **Seams:** D0 boundaries (contacts, and the shadows of punctual lights)
//!   are seams: the radiosity jumps across them, so vertices there are not
//!   shared by the leaves on the two sides ([`Seams`]); D1 boundaries (the
//!   penumbrae of area lights) are smooth, and shared.
//!
//! The leaves are not a quadtree, so the mesh finds T-junctions anywhere on
//! an edge (`Mesh::build` with seams) and the stochastic solver finds hits by
//! a grid (`locate`); the hierarchical solver builds its own hierarchy and
//! refuses this mesh.

mod boundaries;
mod cut;

use super::mesh::{self, Leaf, Mesh, MeshError, Seams};
use crate::scene::World;
use crate::trace::{Bvh, triangle_area};
use boundaries::{Boundary, Search};
use cut::{Cut, cut_triangle, fan, moves, snap_of};
use glam::{DVec3, Vec3};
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
/// The shares of the element count the base leaves may give up to the
/// cuts (boundaries are cut best first while the count allows); the mesh
/// whose direct light is displayed best is kept. One fixed share did not
/// fit every count: on the Cornell box (64², relMSE against uniform's at
/// equal count) 0.4 gave 1.39× at 1 060 elements and 0.85× at 4 000, where
/// 0.1 gave 0.72×; `hall_coarse` at 9 272 elements gave 1.48×, 0.96× and
/// 1.37× at 0.25, 0.4 and 0.6 (docs/radiosity.md).
pub const SHARES: [f64; 5] = [0.0, 0.1, 0.2, 0.3, 0.4];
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
    /// The share of the count the cuts were given ([`SHARES`]).
    pub share: f64,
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
    let counted = |share: f64| -> (usize, Vec<u8>, Vec<Cut>) {
        // The base: the uniform mesh's levels for (1 − share) of the count;
        // then as many boundaries, best first, as the count allows (bisected);
        // then what is left of the count to the base, once more.
        let mut budget = ((1.0 - share) * elements as f64) as usize;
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
        best.expect("one round")
    };
    let assemble =
        |(n, levels, cuts): (usize, Vec<u8>, Vec<Cut>)| -> Result<(Mesh, Found), MeshError> {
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
            for (((&r, (pieces, used)), &level), all) in
                live.iter().zip(cuts).zip(&levels).zip(&boundaries)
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
                        let key =
                            [b.plane.0.x, b.plane.0.y, b.plane.0.z, b.plane.1].map(f64::to_bits);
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
                        .filter(|&&(_, pl, ends)| {
                            p.iter().any(|c| mesh::on_seam(pl, ends, on, c.p))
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
        };
    // The share whose mesh displays the direct light best (a mesh without
    // boundaries is the same at every share).
    let shares: &[f64] = if cut { &SHARES } else { &[0.0] };
    let mut chosen: Option<(f64, (Mesh, Found))> = None;
    for &share in shares {
        let mut m = assemble(counted(share))?;
        m.1.share = share;
        let e = super::nodal::direct_error(world, bvh, &m.0);
        if chosen.as_ref().is_none_or(|c| e < c.0) {
            chosen = Some((e, m));
        }
    }
    Ok(chosen.expect("one share").1)
}
