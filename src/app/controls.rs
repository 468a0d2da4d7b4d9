//! The live switches, edited by keys and the panel. The renderer's options
//! are a [`Settings`] held here as they are (the window adds only the
//! render size); the rest is display state.

use super::input::{self, Action};
use crate::render::Settings;
use crate::vpl::SamplerKind;

pub use crate::frame::EXPOSURE_EV;
/// Exposure change of one key press, in stops.
const EXPOSURE_STEP: f32 = 0.5;
/// Scene seconds per scrub step.
pub const SCRUB_STEP: f32 = 1.0 / 30.0;

#[derive(Clone, Debug)]
pub struct Controls {
    /// The renderer's settings as the user set them; `settings.clamp` is
    /// the clamp value kept while the clamp is switched off.
    pub settings: Settings,
    pub clamp_on: bool,
    pub exposure: f32,
    pub time: f32,
    pub playing: bool,
    pub overlay: bool,
    pub panel: bool,
    /// The sun, if the scene has one (`--sun` or the default light): its
    /// direction is live in the panel.
    pub sun: Option<crate::scene::Sun>,
    /// Show the radiosity solution instead of live IR (None: the window
    /// was opened without `--radiosity`).
    pub radiosity: Option<bool>,
    /// The radiosity solver the panel's "solve again" uses.
    pub solver: crate::radiosity::Solver,
    /// The mesh the panel's "solve again" uses.
    pub mesh: crate::radiosity::MeshKind,
    /// Set by the panel's "solve again"; the window takes it.
    pub resolve: bool,
}

impl Controls {
    /// The switches at start-up: `settings` as given on the command line.
    pub fn new(settings: Settings, exposure: f32, time: f32, playing: bool) -> Self {
        let clamp_on = settings.clamp > 0.0;
        let settings = Settings {
            clamp: if clamp_on {
                settings.clamp
            } else {
                crate::render::settings::DEFAULT_CLAMP
            },
            ..settings
        };
        Self {
            settings,
            clamp_on,
            exposure: exposure.clamp(*EXPOSURE_EV.start(), *EXPOSURE_EV.end()),
            time,
            playing,
            overlay: false,
            panel: true,
            sun: None,
            radiosity: None,
            solver: crate::radiosity::Solver::Shoot,
            mesh: crate::radiosity::MeshKind::Uniform,
            resolve: false,
        }
    }

    /// The settings to render with at `size`.
    pub fn render_settings(&self, (width, height): (u32, u32)) -> Settings {
        Settings {
            width,
            height,
            clamp: self.clamp_value(),
            ..self.settings.clone()
        }
    }

    /// Applies a one-shot action; returns false for actions the window
    /// handles itself (reset, screenshot, quit).
    pub fn apply(&mut self, a: Action, duration: f32) -> bool {
        let max_vpls = *Settings::VPLS.end();
        let s = &mut self.settings;
        match a {
            Action::ToggleSampler => {
                s.sampler = match s.sampler {
                    SamplerKind::Mh => SamplerKind::Cdf,
                    SamplerKind::Cdf => SamplerKind::Stratified,
                    SamplerKind::Stratified => SamplerKind::Mh,
                }
            }
            Action::MoreVpls => s.vpls = input::step_vpls(s.vpls, true, max_vpls),
            Action::FewerVpls => s.vpls = input::step_vpls(s.vpls, false, max_vpls),
            Action::ToggleClamp => self.clamp_on = !self.clamp_on,
            Action::ExposureUp => {
                self.exposure = (self.exposure + EXPOSURE_STEP).min(*EXPOSURE_EV.end())
            }
            Action::ExposureDown => {
                self.exposure = (self.exposure - EXPOSURE_STEP).max(*EXPOSURE_EV.start())
            }
            Action::TogglePlay => self.playing = !self.playing && duration > 0.0,
            Action::ScrubForward | Action::ScrubBack if duration > 0.0 => {
                let step = if a == Action::ScrubForward {
                    SCRUB_STEP
                } else {
                    -SCRUB_STEP
                };
                self.playing = false;
                self.time = (self.time + step).clamp(0.0, duration);
            }
            Action::ScrubForward | Action::ScrubBack => {}
            Action::ToggleOverlay => self.overlay = !self.overlay,
            Action::TogglePanel => self.panel = !self.panel,
            Action::ResetCamera | Action::Screenshot | Action::Quit => return false,
        }
        true
    }

    /// Advances a playing animation by `dt` seconds, looping.
    pub fn advance(&mut self, dt: f32, duration: f32) {
        if self.playing && duration > 0.0 && dt > 0.0 {
            self.time = (self.time + dt) % duration;
        }
    }

    pub fn clamp_value(&self) -> f32 {
        if self.clamp_on {
            self.settings.clamp
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls() -> Controls {
        Controls::new(Settings::default(), 0.0, 0.0, false)
    }

    #[test]
    fn actions_change_the_switches() {
        let mut c = controls();
        assert!(c.apply(Action::ToggleSampler, 2.0));
        assert_eq!(c.settings.sampler, SamplerKind::Cdf);
        c.apply(Action::ToggleSampler, 2.0);
        assert_eq!(c.settings.sampler, SamplerKind::Stratified);
        c.apply(Action::ToggleSampler, 2.0);
        assert_eq!(c.settings.sampler, SamplerKind::Mh);
        c.apply(Action::MoreVpls, 2.0);
        assert_eq!(c.settings.vpls, 512);
        c.apply(Action::ToggleClamp, 2.0);
        assert_eq!(c.clamp_value(), 0.0);
        assert_eq!(c.render_settings((8, 8)).clamp, 0.0);
        c.apply(Action::ToggleClamp, 2.0);
        assert_eq!(c.clamp_value(), 100.0);
        c.apply(Action::ExposureDown, 2.0);
        assert_eq!(c.exposure, -0.5);
        c.apply(Action::ToggleOverlay, 2.0);
        assert!(c.overlay);
        assert!(!c.apply(Action::Screenshot, 2.0));
        assert!(!c.apply(Action::ResetCamera, 2.0));
        let s = c.render_settings((40, 30));
        assert_eq!((s.width, s.height, s.vpls), (40, 30, 512));
        assert_eq!(s.validate(), Ok(()));
    }

    #[test]
    fn a_clamp_given_as_off_starts_off_and_switches_on_at_the_default() {
        let mut c = Controls::new(
            Settings {
                clamp: 0.0,
                ..Settings::default()
            },
            0.0,
            0.0,
            false,
        );
        assert_eq!(c.clamp_value(), 0.0);
        c.apply(Action::ToggleClamp, 2.0);
        assert_eq!(c.clamp_value(), crate::render::settings::DEFAULT_CLAMP);
    }

    #[test]
    fn play_scrub_and_loop() {
        let mut c = controls();
        c.apply(Action::TogglePlay, 2.0);
        assert!(c.playing);
        c.advance(1.5, 2.0);
        c.advance(1.0, 2.0);
        assert!((c.time - 0.5).abs() < 1e-6, "loops at the end");
        c.apply(Action::ScrubForward, 2.0);
        assert!(!c.playing, "scrubbing pauses");
        assert!((c.time - (0.5 + SCRUB_STEP)).abs() < 1e-6);
        c.time = 0.0;
        c.apply(Action::ScrubBack, 2.0);
        assert_eq!(c.time, 0.0);
        // A still scene never plays.
        let mut s = controls();
        s.apply(Action::TogglePlay, 0.0);
        assert!(!s.playing);
    }
}
