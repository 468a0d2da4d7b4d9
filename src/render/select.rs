//! The renderer's CPU half of a frame: photons, view importance and the
//! selection (`vpl::stage`), with what [`super::reuse`] lets it keep.
//!
//! Accumulating, every frame shoots new light paths, and the next frame's
//! photons and importance depend on nothing this frame's image does: they
//! are computed while the device renders this frame ([`Renderer::prefetch`],
//! between submit and readback) and kept as a shot for the next call, which
//! takes it only if its light paths, lights, assets and view are the same
//! (moved geometry makes `reuse` forget it). The frames are bit for bit
//! those computed in turn; only the time moves, from `photons` and
//! `importance` to `gpu + readback`.

use super::plan::FramePlan;
use super::stats::Laps;
use super::{Renderer, reuse, settings};
use crate::scene::{Camera, World};
use crate::vpl::stage::{self, Selection};

impl Renderer {
    /// Photons and importance for the frame whose light paths start at
    /// `first_path`: the kept shot's where it matches, computed otherwise.
    fn shot(
        &mut self,
        world: &World,
        camera: &Camera,
        first_path: u64,
        laps: &mut Laps,
    ) -> reuse::Shot {
        let s = &self.settings;
        // The same light paths through the same scene: the same photons.
        let key = reuse::ShotKey::of(world, first_path);
        let kept = self.reuse.take_shot(&key);
        let pool = match &kept {
            Some(c) => c.pool.clone(),
            None => stage::shoot(world, &self.bvh, s.paths(), s.seed, first_path),
        };
        laps.lap("photons");
        // With the clamp off, importance still clamps (at the default) so
        // that selection never chases singular VPLs.
        let clamp = if s.clamp > 0.0 {
            s.clamp
        } else {
            settings::DEFAULT_CLAMP
        };
        let view = (
            *camera,
            (s.width, s.height),
            s.view_points,
            self.g_max(clamp),
        );
        // and seen from the same view, the same importance.
        let (points, importance) = match kept.filter(|c| c.view == view) {
            Some(c) => (c.points, c.importance),
            None => stage::view_importance(world, &self.bvh, camera, view.1, view.2, &pool, view.3),
        };
        laps.lap("importance");
        reuse::Shot {
            key,
            pool,
            view,
            points,
            importance,
        }
    }

    /// CPU preparation: photons, importance and selection. Returns the
    /// selection and each chosen VPL's importance to the view.
    pub(super) fn select(
        &mut self,
        world: &World,
        camera: &Camera,
        laps: &mut Laps,
    ) -> (Selection, Vec<f64>) {
        let first_path = FramePlan::first_path(&self.settings, self.frames);
        let shot = self.shot(world, camera, first_path, laps);
        // A coherent sequence keeps its shot for the next frame; an
        // accumulating one has the next frame's from `prefetch`.
        if !self.settings.accumulate {
            self.reuse.keep_shot(reuse::Shot {
                pool: shot.pool.clone(),
                points: shot.points.clone(),
                importance: shot.importance.clone(),
                ..shot
            });
        }
        let s = &self.settings;
        let sel = self.vpl.select(
            world,
            &self.bvh,
            shot.pool,
            &shot.importance,
            &shot.points,
            s.vpls,
            self.frames,
            s.accumulate,
        );
        laps.lap("selection");
        let chosen = sel
            .chosen
            .iter()
            .map(|c| shot.importance[c.candidate])
            .collect();
        (sel, chosen)
    }

    /// Accumulating: the next frame's shot, while the device renders this
    /// frame (see the module's comment).
    pub(super) fn prefetch(&mut self, world: &World, camera: &Camera) {
        if self.settings.accumulate {
            let next = FramePlan::first_path(&self.settings, self.frames + 1);
            let shot = self.shot(world, camera, next, &mut Laps::start());
            self.reuse.keep_shot(shot);
        }
    }
}
