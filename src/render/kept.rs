//! The shadow pass's kept VPL maps (`shadow.rs`): which slot of the atlas
//! holds which VPL's hemicube, and what moved geometry invalidates (the
//! rules are in `shadow.rs`'s module doc).

use crate::vpl::VplFrame;
use glam::Vec3;
use std::collections::HashMap;

/// A VPL map's identity: its eye and normal, bit for bit (the tangent frame
/// follows from the normal: `sampling::basis`).
pub type MapKey = [u32; 6];

pub fn map_key(v: &VplFrame) -> MapKey {
    let (e, n) = (v.eye, v.n);
    [e.x, e.y, e.z, n.x, n.y, n.z].map(f32::to_bits)
}

/// The VPL maps kept in the atlas: slot s holds the map of `slots[s]`.
#[derive(Default)]
pub struct Kept {
    /// Face size the slots were drawn at.
    pub res: u32,
    pub slots: Vec<Option<(MapKey, VplFrame)>>,
    pub by_key: HashMap<MapKey, usize>,
    /// The lights' views as last uploaded (their bytes), or none: redraw.
    pub lights: Option<Vec<u8>>,
}

impl Kept {
    pub fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = None);
        self.by_key.clear();
        self.lights = None;
    }

    pub fn drop_slot(&mut self, s: usize) {
        if let Some((k, _)) = self.slots[s].take() {
            self.by_key.remove(&k);
        }
    }
}

/// Where this frame's VPLs' maps are ([`Kept::assign`]).
pub struct Assignment {
    /// Each VPL's slot, or none: it waits (rays this frame).
    pub slot_of: Vec<Option<usize>>,
    /// The maps to draw now: (VPL, slot).
    pub drawn: Vec<(usize, usize)>,
    /// VPLs whose map was kept.
    pub kept: usize,
}

impl Kept {
    /// Gives each of `vpls` its kept slot, and new slots (emptied ones
    /// first) to at most `budget` of the rest, in order of `priority`
    /// (most first); a VPL chosen twice shares its map.
    pub fn assign(&mut self, vpls: &[VplFrame], priority: &[f64], budget: usize) -> Assignment {
        let mut slot_of: Vec<Option<usize>> = vec![None; vpls.len()];
        let mut used = vec![false; self.slots.len()];
        for (i, v) in vpls.iter().enumerate() {
            if let Some(&s) = self.by_key.get(&map_key(v)) {
                slot_of[i] = Some(s);
                used[s] = true;
            }
        }
        let kept = slot_of.iter().filter(|s| s.is_some()).count();
        // Free slots, empty ones first (a stale map may yet come back).
        let mut free: Vec<usize> = (0..self.slots.len()).filter(|&s| !used[s]).collect();
        free.sort_by_key(|&s| std::cmp::Reverse((self.slots[s].is_some(), s)));
        let mut waiting: Vec<usize> = (0..vpls.len()).filter(|&i| slot_of[i].is_none()).collect();
        waiting.sort_by(|&a, &b| priority[b].total_cmp(&priority[a]).then(a.cmp(&b)));
        let mut drawn = Vec::new();
        for i in waiting {
            let key = map_key(&vpls[i]);
            if let Some(&s) = self.by_key.get(&key) {
                // The same VPL twice: its first copy's new map.
                slot_of[i] = Some(s);
                continue;
            }
            if drawn.len() >= budget {
                continue;
            }
            let Some(s) = free.pop() else {
                break;
            };
            self.drop_slot(s);
            self.slots[s] = Some((key, vpls[i]));
            self.by_key.insert(key, s);
            slot_of[i] = Some(s);
            drawn.push((i, s));
        }
        Assignment {
            slot_of,
            drawn,
            kept,
        }
    }
}

/// Does any part of the box [lo, hi] lie in front of the plane through
/// `eye` with normal `n` (or on it)? Non-finite boxes always do.
pub fn box_in_front(lo: Vec3, hi: Vec3, eye: Vec3, n: Vec3) -> bool {
    // The corner farthest along n.
    let c = Vec3::select(n.cmpge(Vec3::ZERO), hi, lo);
    let d = (c - eye).dot(n);
    d >= 0.0 || d.is_nan()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moved_geometry_invalidates_what_it_can_reach() {
        let (lo, hi) = (Vec3::new(0.0, 0.0, 5.0), Vec3::new(1.0, 1.0, 6.0));
        // A VPL at z = 1 facing +z sees the box; facing -z it does not.
        assert!(box_in_front(lo, hi, Vec3::Z, Vec3::Z));
        assert!(!box_in_front(lo, hi, Vec3::Z, -Vec3::Z));
        // A box that reaches the plane counts.
        assert!(box_in_front(lo, hi, Vec3::new(0.0, 0.0, 6.0), Vec3::Z));
        let nan = Vec3::splat(f32::NAN);
        assert!(box_in_front(nan, nan, Vec3::ZERO, Vec3::Z));
    }
}
