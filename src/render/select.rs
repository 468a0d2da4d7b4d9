//! The CPU half of a frame for the renderer: photons, view importance and
//! the selection of VPLs (`vpl::stage`), each kept from the last frame
//! where nothing it depends on changed (`reuse.rs`).

use super::plan::FramePlan;
use super::stats::Laps;
use super::{Renderer, reuse, settings};
use crate::scene::{Camera, World};
use crate::vpl::importance;
use crate::vpl::stage::{self, Selection};

impl Renderer {
    /// CPU preparation: photons, importance and selection. Returns the
    /// selection and each chosen VPL's importance to the view.
    pub(super) fn select(
        &mut self,
        world: &World,
        camera: &Camera,
        laps: &mut Laps,
    ) -> (Selection, Vec<f64>) {
        let s = &self.settings;
        let first_path = FramePlan::first_path(s, self.frames);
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
        // What the camera sees, and where the sky's and suns' photons are
        // aimed (`photons::Focus`).
        let points = match self.reuse.points(world, first_path, &view) {
            Some(p) => p,
            None => importance::view_points(world, &self.bvh, camera, view.1.0, view.1.1, view.2),
        };
        let focus = self.vpl.fit_focus(world, camera.position, &points);
        // The same light paths through the same scene: the same photons.
        let key = reuse::ShotKey::of(world, first_path, focus);
        let shot = self.reuse.take_shot(&key);
        let on_emitters = !s.emitter_rays();
        let (base, seed) = (s.paths(), s.seed);
        let mut pool = match &shot {
            Some(c) => c.pool.clone(),
            None => stage::shoot(
                world,
                &self.bvh,
                (base, on_emitters, focus),
                seed,
                first_path,
            ),
        };
        laps.lap("photons");
        // and seen from the same view, the same importance. Without
        // `--paths`, as many paths as the view needs (`fit_paths`).
        let imp = match shot.filter(|c| c.view == view) {
            Some(c) => c.importance,
            None => {
                let mut imp = importance::importance(&pool.candidates, &points, view.3);
                if s.paths.is_none() {
                    let paths = (base, on_emitters, focus);
                    let at = (seed, first_path);
                    let view = (points.as_slice(), view.3);
                    self.vpl
                        .fit_paths(world, &self.bvh, (&mut pool, &mut imp), paths, at, view);
                }
                imp
            }
        };
        laps.lap("importance");
        // Accumulating, every frame shoots new light paths: a kept shot
        // could never match, so it is not copied.
        if !s.accumulate {
            self.reuse.keep_shot(reuse::Shot {
                key,
                pool: pool.clone(),
                view,
                points: points.clone(),
                importance: imp.clone(),
            });
        }
        let sel = self.vpl.select(
            world,
            &self.bvh,
            pool,
            &imp,
            &points,
            s.vpls,
            self.frames,
            s.accumulate,
        );
        laps.lap("selection");
        let chosen = sel.chosen.iter().map(|c| imp[c.candidate]).collect();
        (sel, chosen)
    }
}
