//! What a cut mesh (`--mesh discontinuity`) adds to the quadtree's: seams
//! in the weld key, and T-junctions anywhere on an edge.

use super::{Element, Leaf, TJunction, Weld, bits};
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// What a cut mesh adds: the planes of its D0 boundaries (contacts, hard
/// shadows), across which the radiosity jumps, so vertices there are not
/// shared by the leaves on the two sides; and each piece's sides of the
/// seams it borders.
#[derive(Clone, Debug, Default)]
pub struct Seams {
    /// (unit normal, offset): the plane n·x = w.
    pub planes: Vec<(DVec3, f64)>,
    /// Per region (`Leaf::region`; 0 touches none): the seams it touches
    /// as (plane, on its positive side, the seam's ends on its triangle),
    /// and the distance within which a point is on one.
    pub regions: Vec<Region>,
}

/// A seam a region touches: (plane, the region on its positive side, the
/// seam's ends on the region's triangle).
pub type SeamSide = (u32, bool, [Vec3; 2]);
/// A region's seams, and the distance within which a point is on one.
pub type Region = (Vec<SeamSide>, f64);

impl Seams {
    /// The seams through `p` that `region` borders, with its side of each,
    /// as one key (0: none).
    pub fn key(&self, region: u32, p: Vec3) -> u64 {
        let mut key = 0u64;
        let (seams, on) = &self.regions[region as usize];
        for &(k, side, ends) in seams {
            if on_seam(self.planes[k as usize], ends, *on, p) {
                key = crate::sampling::mix64(key ^ (((k as u64) << 1) | side as u64)) | 1;
            }
        }
        key
    }
}

/// Whether `p` lies on the seam of `plane` between `ends`: within `on` of
/// the plane, and along the seam within `on` of its ends.
pub fn on_seam(plane: (DVec3, f64), [a, b]: [Vec3; 2], on: f64, p: Vec3) -> bool {
    let d = b - a;
    let u = (p - a).dot(d) / d.length_squared().max(1e-30);
    let slack = on as f32 / d.length().max(1e-30);
    (plane.0.dot(p.as_dvec3()) - plane.1).abs() <= on && u >= -slack && u <= 1.0 + slack
}

/// Cut meshes: the leaf corners strictly inside each leaf edge (leaf,
/// edge i from corner i to i + 1), as (t from corner i, position), in
/// order. Found through a grid of cells as large as the longest edge.
pub(super) fn on_edges(leaves: &[Leaf]) -> HashMap<(u32, u8), Vec<(f32, Vec3)>> {
    let edge = |l: &Leaf, i: usize| (l.p[i], l.p[(i + 1) % 3]);
    let cell = leaves
        .iter()
        .flat_map(|l| (0..3).map(move |i| edge(l, i)))
        .map(|(a, b)| a.distance(b))
        .fold(0.0f32, f32::max)
        .max(1e-9);
    let at = |p: Vec3| (p / cell).floor().as_ivec3();
    let mut grid: HashMap<glam::IVec3, Vec<Vec3>> = HashMap::new();
    let mut seen = std::collections::HashSet::new();
    for l in leaves {
        for p in l.p {
            if seen.insert(bits(p)) {
                grid.entry(at(p)).or_default().push(p);
            }
        }
    }
    let mut out = HashMap::new();
    for (k, l) in leaves.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = edge(l, i);
            let d = b - a;
            let len2 = d.length_squared();
            if len2 <= 0.0 {
                continue;
            }
            let tol = 1e-5 * len2.sqrt();
            let (lo, hi) = (at(a.min(b) - tol), at(a.max(b) + tol));
            let mut found = Vec::new();
            for x in lo.x..=hi.x {
                for y in lo.y..=hi.y {
                    for z in lo.z..=hi.z {
                        for &p in grid.get(&glam::IVec3::new(x, y, z)).into_iter().flatten() {
                            let t = (p - a).dot(d) / len2;
                            if t > 1e-4 && t < 1.0 - 1e-4 && (a + d * t).distance(p) <= tol {
                                found.push((t, p));
                            }
                        }
                    }
                }
            }
            if !found.is_empty() {
                found.sort_by(|x, y| x.0.total_cmp(&y.0));
                out.insert((k as u32, i as u8), found);
            }
        }
    }
    out
}

/// [`t_junctions`] for a cut mesh: every corner on a leaf edge, on the same
/// side and on the same side of the seams through it, from the longest
/// edges down.
pub(super) fn cut_junctions(
    leaves: &[Leaf],
    elements: &[Element],
    weld: &Weld,
    seams: &Seams,
) -> Vec<TJunction> {
    let on = on_edges(leaves);
    let mut work: Vec<(f32, u32, u32, usize, u8, Vec3)> = Vec::new();
    for e in elements {
        let l = &leaves[e.leaf as usize];
        for i in 0..3 {
            if on.contains_key(&(e.leaf, i as u8)) {
                let len = l.p[i].distance(l.p[(i + 1) % 3]);
                let (a, b) = (e.vertices[i], e.vertices[(i + 1) % 3]);
                work.push((len, a, b, e.leaf as usize, i as u8, e.normal));
            }
        }
    }
    work.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut done = std::collections::HashSet::new();
    let mut out = Vec::new();
    for (_, a, b, k, i, n) in work {
        for &(t, p) in &on[&(k as u32, i)] {
            let key = (bits(p), seams.key(leaves[k].region, p));
            let Some(&(_, m)) = weld
                .get(&key)
                .and_then(|g| g.iter().find(|(v, _)| v.dot(n) > 0.8))
            else {
                continue;
            };
            if m != a && m != b && done.insert(m) {
                out.push(TJunction { a, b, m, t });
            }
        }
    }
    out
}
