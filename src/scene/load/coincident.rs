//! Emitters that lie in another surface's plane and overlap it: a lamp
//! modelled flush with its ceiling. Which of the two a camera ray sees is
//! then decided by rounding, and differently by the rasterized G-buffer (a
//! line or nothing of the lamp) and the ray-traced reference (speckles):
//! the Cornell box with its light moved onto the ceiling reads 0.78 of the
//! reference in one real-time frame and 0.85 accumulated, all of it in the
//! lamp's own pixels (the room's light agrees to 1 %). The loader says so
//! instead of guessing which surface the user meant.

use crate::scene::World;
use glam::Vec3;

/// Planes within this fraction of the scene's diagonal count as one (a
/// lamp 0.1 mm under the 0.55 m Cornell box's ceiling is 10⁻⁴ of its
/// diagonal, and distinct).
const PLANE_TOLERANCE: f32 = 1e-5;
/// Normals this close to parallel (1 − |cos|) count as one orientation.
const PARALLEL: f32 = 1e-4;
/// At most this many emitter–triangle pairs are tested (bounded work on
/// any file; the prefilter leaves few).
const MAX_PAIRS: usize = 20_000_000;

/// The loader's note, if some emissive triangles are coincident with
/// another surface: how many, and their share of the emitted power.
pub(super) fn note(world: &World) -> Option<String> {
    let tris = &world.triangles;
    let power = |i: usize| {
        let l = world.mean_emission(i);
        let t = &tris[i];
        let p = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() * (l.x + l.y + l.z) / 3.0;
        if p.is_finite() { p.max(0.0) } else { 0.0 }
    };
    let emitters: Vec<usize> = (0..tris.len()).filter(|&i| power(i) > 0.0).collect();
    if emitters.is_empty() {
        return None;
    }
    let tol = PLANE_TOLERANCE * world.diagonal().max(f32::MIN_POSITIVE);
    let bbox = |t: &[Vec3; 3]| {
        (
            t[0].min(t[1]).min(t[2]) - tol,
            t[0].max(t[1]).max(t[2]) + tol,
        )
    };
    let overlap = |a: (Vec3, Vec3), b: (Vec3, Vec3)| a.0.cmple(b.1).all() && b.0.cmple(a.1).all();
    let boxes: Vec<(Vec3, Vec3)> = emitters.iter().map(|&e| bbox(&tris[e])).collect();
    let union = boxes
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |u, b| {
            (u.0.min(b.0), u.1.max(b.1))
        });
    let is_emitter = {
        let mut v = vec![false; tris.len()];
        emitters.iter().for_each(|&e| v[e] = true);
        v
    };
    let mut covered = vec![false; emitters.len()];
    let mut pairs = 0usize;
    'triangles: for (i, t) in tris.iter().enumerate() {
        let tb = bbox(t);
        if is_emitter[i] || !overlap(tb, union) {
            continue;
        }
        for (k, &e) in emitters.iter().enumerate() {
            pairs += 1;
            if pairs > MAX_PAIRS {
                break 'triangles;
            }
            if !covered[k] && overlap(tb, boxes[k]) && coincident(&tris[e], t, tol) {
                covered[k] = true;
            }
        }
    }
    let n = covered.iter().filter(|&&c| c).count();
    if n == 0 {
        return None;
    }
    let total: f32 = emitters.iter().map(|&e| power(e)).sum();
    let hidden: f32 = emitters
        .iter()
        .zip(&covered)
        .filter(|(_, c)| **c)
        .map(|(&e, _)| power(e))
        .sum();
    Some(format!(
        "{n} of {} emissive triangles ({:.0} % of the emitted power) lie in the plane of \
         another surface and overlap it, as a lamp modelled flush with its ceiling: which \
         of the two a camera ray sees is decided by rounding, differently in the rasterized \
         view and the path-traced reference, so the lamp may look hidden or speckled (its \
         light still reaches the room); move it off the surface (a millimetre is enough)",
        emitters.len(),
        100.0 * hidden / total.max(f32::MIN_POSITIVE)
    ))
}

/// Whether triangle `t` lies in emitter `e`'s plane (within `tol`, normals
/// parallel either way) and covers one of four points of `e`: its centroid
/// and the midpoints from it to the corners.
fn coincident(e: &[Vec3; 3], t: &[Vec3; 3], tol: f32) -> bool {
    let ne = (e[1] - e[0]).cross(e[2] - e[0]).normalize_or_zero();
    let nt = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
    if ne == Vec3::ZERO || nt == Vec3::ZERO || 1.0 - ne.dot(nt).abs() > PARALLEL {
        return false;
    }
    if t.iter().any(|v| ne.dot(*v - e[0]).abs() > tol) {
        return false;
    }
    let c = (e[0] + e[1] + e[2]) / 3.0;
    let samples = [c, 0.5 * (c + e[0]), 0.5 * (c + e[1]), 0.5 * (c + e[2])];
    samples.iter().any(|&p| inside(t, nt, p))
}

/// Whether `p` (in `t`'s plane, normal `n`) lies inside `t`.
fn inside(t: &[Vec3; 3], n: Vec3, p: Vec3) -> bool {
    (0..3).all(|i| {
        let (a, b) = (t[i], t[(i + 1) % 3]);
        (b - a).cross(p - a).dot(n) > 0.0
    })
}
