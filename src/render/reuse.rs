//! What a frame re-uses from the frame before, all of it exact (the
//! frames are the same bit for bit as recomputing; `tests/render.rs`):
//!
//! - the **G-buffer**, while the camera's uniform bytes (jitter included,
//!   so never when accumulating) and the geometry are unchanged;
//! - the **photons and their importance**, while the lights, sky,
//!   materials, textures, first light path and geometry are (the light
//!   paths are fixed by the seed, so re-tracing gives the same pool), and,
//!   for the importance, the view (camera, size, view points, g_max);
//! - and it measures how long VPLs live: the share of a frame's VPLs that
//!   the last frame had (`cost::Scale::survival`).
//!
//! Moved geometry, a settings change and a reset forget the first two.

use super::kept::{MapKey, map_key};
use crate::scene::texture::Texture;
use crate::scene::{Camera, Material, Sky, World, WorldLight};
use crate::vpl::importance::ViewPoint;
use crate::vpl::photons::Focus;
use crate::vpl::{Pool, VplFrame};
use std::collections::HashSet;
use std::sync::Arc;

/// What a frame's photons depend on besides the geometry.
pub struct ShotKey {
    lights: (Vec<WorldLight>, Option<Sky>),
    assets: (Arc<[Material]>, Arc<[Texture]>),
    first_path: u64,
    /// Where the sky's and suns' beams were aimed.
    focus: Option<Focus>,
}

impl ShotKey {
    pub fn of(world: &World, first_path: u64, focus: Option<Focus>) -> Self {
        Self {
            lights: (world.lights.clone(), world.sky),
            assets: (world.materials.clone(), world.textures.clone()),
            first_path,
            focus,
        }
    }

    /// The same world, lights and paths, whatever the focus: what the view
    /// points depend on besides the view and the geometry (the albedos).
    fn same_world(&self, o: &Self) -> bool {
        self.first_path == o.first_path
            && self.lights == o.lights
            && Arc::ptr_eq(&self.assets.0, &o.assets.0)
            && Arc::ptr_eq(&self.assets.1, &o.assets.1)
    }

    fn matches(&self, o: &Self) -> bool {
        self.same_world(o) && self.focus == o.focus
    }
}

/// The view an importance is for: camera, size, view points, g_max.
pub type View = (Camera, (u32, u32), usize, f32);

/// A frame's photons and their importance to the view.
pub struct Shot {
    pub key: ShotKey,
    pub pool: Pool,
    pub view: View,
    pub points: Vec<ViewPoint>,
    pub importance: Vec<f64>,
}

#[derive(Default)]
pub struct Reuse {
    /// The camera bytes the G-buffer holds; none: draw it.
    gbuffer_of: Option<Vec<u8>>,
    shot: Option<Shot>,
    /// The last frame's VPL map keys, and the smoothed share of a frame's
    /// VPLs found among them.
    last_keys: HashSet<MapKey>,
    survival: Option<f64>,
}

impl Reuse {
    /// Forgets everything: a reset.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Forgets the G-buffer and the photons (moved geometry, new settings).
    pub fn forget(&mut self) {
        self.gbuffer_of = None;
        self.shot = None;
    }

    /// Whether the G-buffer must be drawn for the camera bytes `cam`
    /// (which it then holds).
    pub fn draw_gbuffer(&mut self, cam: &[u8]) -> bool {
        let draw = self.gbuffer_of.as_deref() != Some(cam);
        if draw {
            self.gbuffer_of = Some(cam.to_vec());
        }
        draw
    }

    /// The last frame's view points, if it had this world (lights,
    /// materials, first path) and `view`.
    pub fn points(&self, world: &World, first_path: u64, view: &View) -> Option<Vec<ViewPoint>> {
        let key = ShotKey::of(world, first_path, None);
        self.shot
            .as_ref()
            .filter(|s| s.key.same_world(&key) && s.view == *view)
            .map(|s| s.points.clone())
    }

    /// The last frame's photons and importance, if shot with `key`.
    pub fn take_shot(&mut self, key: &ShotKey) -> Option<Shot> {
        self.shot.take().filter(|s| s.key.matches(key))
    }

    pub fn keep_shot(&mut self, shot: Shot) {
        self.shot = Some(shot);
    }

    /// The smoothed share of a frame's VPLs that the last frame had; none
    /// before a second frame.
    pub fn survival(&self) -> Option<f64> {
        self.survival
    }

    /// Updates [`Self::survival`] with this frame's VPLs (`first`: the
    /// first frame since a reset, which has no last frame).
    pub fn observe_vpls(&mut self, frames: &[VplFrame], first: bool) {
        if !first && !frames.is_empty() {
            let found = frames
                .iter()
                .filter(|f| self.last_keys.contains(&map_key(f)))
                .count();
            let s = found as f64 / frames.len() as f64;
            self.survival = Some(self.survival.map_or(s, |old| 0.5 * (old + s)));
        }
        // The set keeps its capacity: no allocation a frame.
        self.last_keys.clear();
        self.last_keys.extend(frames.iter().map(map_key));
    }
}
