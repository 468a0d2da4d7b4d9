//! Which mesh element a ray hit lies on: the hit's triangle and
//! barycentrics, descended through the triangle's midpoint subdivision
//! (the order of `Leaf::split`) until a leaf of the mesh is reached.
//! Used by the solvers that trace rays instead of computing form factors.

use super::mesh::{MAX_LEVEL, Mesh};
use glam::Vec2;
use std::collections::HashMap;

/// A cut mesh's leaves by (triangle, cell x, cell y), and each triangle's
/// grid resolution.
type Cells = (HashMap<(u32, u32, u32), Vec<u32>>, Vec<u32>);

/// Leaf ids by (input triangle, level, path of child indices).
pub struct Locator {
    leaves: HashMap<(u32, u8, u32), u32>,
    /// The shallowest leaf level per input triangle (`u8::MAX`: none).
    first: Vec<u8>,
    /// A cut mesh's leaves by (input triangle, cell of a grid over its
    /// barycentrics), with each triangle's grid resolution.
    cells: Option<Cells>,
    corners: Vec<[Vec2; 3]>,
}

/// Deepest level a refined leaf reaches (`Mesh::refine` stops at
/// `MAX_LEVEL + 3`).
const DEEPEST: u8 = MAX_LEVEL + 3;

/// One step down the subdivision: the child of the triangle (0,0), (1,0),
/// (0,1) in local coordinates (s, t) that holds the point, and the point in
/// that child's local coordinates. Children as `Leaf::split` makes them:
/// 0 at corner 0, 1 at corner 1, 2 at corner 2, 3 the middle one, whose
/// corners are the midpoints of edges 01, 12 and 20.
fn step(st: Vec2) -> (u32, Vec2) {
    let (s, t) = (st.x, st.y);
    if s >= 0.5 {
        (1, Vec2::new(2.0 * s - 1.0, 2.0 * t))
    } else if t >= 0.5 {
        (2, Vec2::new(2.0 * s, 2.0 * t - 1.0))
    } else if s + t < 0.5 {
        (0, Vec2::new(2.0 * s, 2.0 * t))
    } else {
        (3, Vec2::new(2.0 * s + 2.0 * t - 1.0, 1.0 - 2.0 * s))
    }
}

impl Locator {
    pub fn new(mesh: &Mesh, triangles: usize) -> Self {
        if mesh.cut.is_some() {
            return Self::cut(mesh, triangles);
        }
        let mut leaves = HashMap::with_capacity(mesh.leaves.len());
        let mut first = vec![u8::MAX; triangles];
        for (k, l) in mesh.leaves.iter().enumerate() {
            let mut st = (l.b[0] + l.b[1] + l.b[2]) / 3.0;
            let mut code = 0u32;
            for _ in 0..l.level {
                let (c, next) = step(st);
                code = code * 4 + c;
                st = next;
            }
            leaves.insert((l.tri, l.level, code), k as u32);
            let f = &mut first[l.tri as usize];
            *f = (*f).min(l.level);
        }
        Self {
            leaves,
            first,
            cells: None,
            corners: Vec::new(),
        }
    }

    /// A cut mesh's leaves have any shape: each is listed in the cells of
    /// its triangle's grid (about one leaf a cell) that its barycentric box
    /// touches, and found by the point's barycentrics within it.
    fn cut(mesh: &Mesh, triangles: usize) -> Self {
        let mut count = vec![0u32; triangles];
        for l in &mesh.leaves {
            count[l.tri as usize] += 1;
        }
        let res: Vec<u32> = count
            .iter()
            .map(|&n| ((n as f32).sqrt().ceil() as u32).clamp(1, 256))
            .collect();
        let mut cells: HashMap<(u32, u32, u32), Vec<u32>> = HashMap::new();
        for (k, l) in mesh.leaves.iter().enumerate() {
            let r = res[l.tri as usize];
            let lo = l.b[0].min(l.b[1]).min(l.b[2]);
            let hi = l.b[0].max(l.b[1]).max(l.b[2]);
            let c = |v: f32| ((v * r as f32).floor().max(0.0) as u32).min(r - 1);
            for x in c(lo.x)..=c(hi.x) {
                for y in c(lo.y)..=c(hi.y) {
                    cells.entry((l.tri, x, y)).or_default().push(k as u32);
                }
            }
        }
        Self {
            leaves: HashMap::new(),
            first: Vec::new(),
            cells: Some((cells, res)),
            corners: mesh.leaves.iter().map(|l| l.b).collect(),
        }
    }

    /// A cut mesh's leaf holding `b`: the one of its cell whose smallest
    /// barycentric at the point is largest (inside, or nearest inside).
    fn find_cut(&self, tri: u32, b: Vec2) -> Option<u32> {
        let (cells, res) = self.cells.as_ref()?;
        let r = *res.get(tri as usize)?;
        let b = b.clamp(Vec2::ZERO, Vec2::ONE);
        let c = |v: f32| ((v * r as f32).floor().max(0.0) as u32).min(r - 1);
        let inside = |k: u32| {
            let [p, q, s] = self.corners[k as usize];
            let area = (q - p).perp_dot(s - p);
            if area == 0.0 {
                return f32::NEG_INFINITY;
            }
            let w1 = (s - q).perp_dot(b - q) / area;
            let w2 = (p - s).perp_dot(b - s) / area;
            w1.min(w2).min(1.0 - w1 - w2)
        };
        cells
            .get(&(tri, c(b.x), c(b.y)))?
            .iter()
            .copied()
            .max_by(|&x, &y| inside(x).total_cmp(&inside(y)))
    }

    /// The leaf of input triangle `tri` holding barycentrics `b` (of
    /// vertices 1 and 2); `None` if the triangle has no leaves (no area).
    pub fn find(&self, tri: u32, b: Vec2) -> Option<u32> {
        if self.cells.is_some() {
            return self.find_cut(tri, b);
        }
        let first = *self.first.get(tri as usize)?;
        if first == u8::MAX {
            return None;
        }
        let mut st = b.clamp(Vec2::ZERO, Vec2::ONE);
        let mut code = 0u32;
        for level in 0..=DEEPEST {
            if level >= first
                && let Some(&k) = self.leaves.get(&(tri, level, code))
            {
                return Some(k);
            }
            let (c, next) = step(st);
            code = code.wrapping_mul(4).wrapping_add(c);
            st = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn world_of(text: &str) -> crate::scene::World {
        crate::scene::load_bytes(
            text.as_bytes(),
            Path::new("<test>"),
            Path::new("."),
            "test".into(),
        )
        .unwrap()
        .world(0.0)
    }

    /// Every leaf of an irregular mesh (a uniform one with every third leaf
    /// split once more) is found from points inside it, and only from those.
    /// Mutation: children 1 and 2 swapped in `step` finds the wrong leaf.
    #[test]
    fn every_point_finds_its_own_leaf() {
        let world = world_of(&crate::scene::generate::furnace(0.5, 0.5));
        let coarse = Mesh::uniform(&world, 0.4).unwrap();
        let split: Vec<bool> = (0..coarse.leaves.len()).map(|k| k % 3 == 0).collect();
        let mesh = coarse.refine(&world, &split).unwrap();
        let at = Locator::new(&mesh, world.triangles.len());
        for (k, l) in mesh.leaves.iter().enumerate() {
            for j in 0..8 {
                let (_, b) = l.point(j, 8);
                assert_eq!(at.find(l.tri, b), Some(k as u32), "leaf {k} point {j}");
            }
        }
    }

    /// The same on a cut mesh (the Cornell box's discontinuity mesh),
    /// found through the grid. Mutation: the grid's cell from b.y for both
    /// coordinates finds wrong leaves.
    #[test]
    fn every_point_finds_its_own_leaf_of_a_cut_mesh() {
        let world = world_of(&crate::scene::generate::cornell_box(false, false));
        let bvh = world.bvh();
        let (mesh, _) = crate::radiosity::discontinuity::mesh(&world, &bvh, 1000, true).unwrap();
        assert!(mesh.cut.is_some());
        let at = Locator::new(&mesh, world.triangles.len());
        for (k, l) in mesh.leaves.iter().enumerate() {
            // Point 0 lies on an edge, which two leaves share.
            for j in 1..8 {
                let (_, b) = l.point(j, 8);
                assert_eq!(at.find(l.tri, b), Some(k as u32), "leaf {k} point {j}");
            }
        }
    }
}
