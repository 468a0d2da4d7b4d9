//! The input-to-action layer of the window: which key does what, and the fly
//! camera. Nothing here touches a window, so it is unit-tested directly.

use crate::scene::Camera;
use glam::{Quat, Vec3};
use winit::keyboard::KeyCode;

/// A one-shot command from a key press.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Back to the scene's camera.
    ResetCamera,
    /// MH → CDF → stratified CDF → MH.
    ToggleSampler,
    /// VPL count ×2.
    MoreVpls,
    /// VPL count ÷2.
    FewerVpls,
    /// Geometry-term clamp on ⇄ off.
    ToggleClamp,
    /// Exposure ±½ stop.
    ExposureUp,
    ExposureDown,
    /// Play ⇄ pause the animation.
    TogglePlay,
    /// Step the (paused) animation by one frame of 1/30 s.
    ScrubForward,
    ScrubBack,
    /// Show ⇄ hide the VPLs as points.
    ToggleOverlay,
    /// Show ⇄ hide the panel.
    TogglePanel,
    /// PNG + linear EXR of the current frame.
    Screenshot,
    Quit,
}

/// The one-shot action bound to a key press, if any.
pub fn action_for(key: KeyCode) -> Option<Action> {
    use Action::*;
    Some(match key {
        KeyCode::KeyR => ResetCamera,
        KeyCode::KeyM => ToggleSampler,
        KeyCode::BracketRight => MoreVpls,
        KeyCode::BracketLeft => FewerVpls,
        KeyCode::KeyC => ToggleClamp,
        KeyCode::Equal | KeyCode::NumpadAdd => ExposureUp,
        KeyCode::Minus | KeyCode::NumpadSubtract => ExposureDown,
        KeyCode::Space => TogglePlay,
        KeyCode::ArrowRight => ScrubForward,
        KeyCode::ArrowLeft => ScrubBack,
        KeyCode::KeyV => ToggleOverlay,
        KeyCode::F1 | KeyCode::KeyH => TogglePanel,
        KeyCode::F12 | KeyCode::KeyP => Screenshot,
        KeyCode::Escape => Quit,
        _ => return None,
    })
}

/// The keys, as a literal (for `concat!` in `--help`).
#[macro_export]
macro_rules! keys_help {
    () => {
        "WASD move, Q/E down/up, drag with the left button to look, wheel: speed, \
         Shift: ×4, R reset camera, M sampler, [ ] VPLs ÷2/×2, C clamp on/off, \
         -/= exposure, Space play/pause, ←/→ scrub, V show VPLs, P/F12 screenshot, \
         H/F1 panel, Esc quit"
    };
}

/// Help text for the keys, shown in the panel and in `bounce view --help`.
pub const KEYS_HELP: &str = keys_help!();

/// Keys held down that move the camera.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Held {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub up: bool,
    pub down: bool,
    pub fast: bool,
}

impl Held {
    /// Records a press or release; false if the key does not move the camera.
    pub fn set(&mut self, key: KeyCode, down: bool) -> bool {
        let slot = match key {
            KeyCode::KeyW | KeyCode::ArrowUp => &mut self.forward,
            KeyCode::KeyS | KeyCode::ArrowDown => &mut self.back,
            KeyCode::KeyA => &mut self.left,
            KeyCode::KeyD => &mut self.right,
            KeyCode::KeyE | KeyCode::PageUp => &mut self.up,
            KeyCode::KeyQ | KeyCode::PageDown => &mut self.down,
            KeyCode::ShiftLeft | KeyCode::ShiftRight => &mut self.fast,
            _ => return false,
        };
        *slot = down;
        true
    }

    /// True if a movement key is down (Shift alone does not move).
    pub fn moving(&self) -> bool {
        self.forward || self.back || self.left || self.right || self.up || self.down
    }

    /// (right, up, forward) in −1..1 from the held keys.
    fn axes(&self) -> Vec3 {
        let a = |p: bool, n: bool| p as i32 as f32 - n as i32 as f32;
        Vec3::new(
            a(self.right, self.left),
            a(self.up, self.down),
            a(self.forward, self.back),
        )
    }
}

/// Radians of turn per pixel of mouse drag.
pub const LOOK_PER_PIXEL: f32 = 0.004;
/// Speed factor per notch of the scroll wheel.
pub const SPEED_PER_NOTCH: f32 = 1.25;
/// Closest the view may pitch to straight up or down, in radians.
const PITCH_MARGIN: f32 = 0.02;

/// A free-flying camera that starts at, and resets to, the scene's camera.
/// Until it moves it returns the scene camera unchanged, bit for bit, so a
/// still window renders exactly what `bounce render` does.
#[derive(Clone, Debug)]
pub struct FlyCamera {
    home: Camera,
    camera: Camera,
    /// The axis yaw turns about (the scene's up: +Y, as glTF has it, unless
    /// the scene camera looks along it).
    world_up: Vec3,
    home_speed: f32,
    /// World units per second.
    pub speed: f32,
}

impl FlyCamera {
    /// `scale` is the scene's size (its bounds' diagonal): the default speed
    /// crosses it in four seconds.
    pub fn new(home: Camera, scale: f32) -> Self {
        let world_up = if home.forward.dot(Vec3::Y).abs() < 0.99 {
            Vec3::Y
        } else {
            home.up.normalize_or(Vec3::Y)
        };
        let speed = if scale.is_finite() && scale > 0.0 {
            0.25 * scale
        } else {
            1.0
        };
        Self {
            home,
            camera: home,
            world_up,
            home_speed: speed,
            speed,
        }
    }

    pub fn camera(&self) -> Camera {
        self.camera
    }

    /// Back to the scene camera and the default speed.
    pub fn reset(&mut self) {
        self.camera = self.home;
        self.speed = self.home_speed;
    }

    /// A new home (another scene camera); also moves there.
    pub fn set_home(&mut self, home: Camera) {
        self.home = home;
        self.camera = home;
    }

    /// Moves by `dt` seconds of the held keys. True if the camera moved.
    pub fn fly(&mut self, held: &Held, dt: f32) -> bool {
        let a = held.axes();
        if a == Vec3::ZERO || dt.is_nan() || dt <= 0.0 {
            return false;
        }
        let speed = self.speed * if held.fast { 4.0 } else { 1.0 };
        let c = &self.camera;
        let step = (c.right * a.x + self.world_up * a.y + c.forward * a.z) * speed * dt;
        if !step.is_finite() || step == Vec3::ZERO {
            return false;
        }
        self.camera.position += step;
        true
    }

    /// Turns by a mouse drag of (`dx`, `dy`) pixels: right turns right, down
    /// looks down. Pitch stops short of the poles. True if the view turned.
    pub fn look(&mut self, dx: f32, dy: f32) -> bool {
        if !(dx.is_finite() && dy.is_finite()) || (dx == 0.0 && dy == 0.0) {
            return false;
        }
        let c = self.camera;
        let yaw = Quat::from_axis_angle(self.world_up, -dx * LOOK_PER_PIXEL);
        // Pitch, limited so forward never reaches ±world_up.
        let elevation = c.forward.dot(self.world_up).clamp(-1.0, 1.0).asin();
        let limit = std::f32::consts::FRAC_PI_2 - PITCH_MARGIN;
        let target = (elevation - dy * LOOK_PER_PIXEL).clamp(-limit, limit);
        let pitch = Quat::from_axis_angle(c.right, target - elevation);
        let q = yaw * pitch;
        let forward = (q * c.forward).normalize();
        let right = forward.cross(self.world_up).normalize();
        if !right.is_finite() {
            return false;
        }
        self.camera.forward = forward;
        self.camera.right = right;
        self.camera.up = right.cross(forward);
        true
    }

    /// Scroll wheel: `notches` up speeds up, down slows down.
    pub fn scroll(&mut self, notches: f32) {
        if notches.is_finite() {
            let s = self.speed * SPEED_PER_NOTCH.powf(notches);
            if s.is_finite() && s > 0.0 {
                self.speed = s.clamp(1e-6 * self.home_speed, 1e6 * self.home_speed);
            }
        }
    }
}

/// Next VPL count for [`Action::MoreVpls`] / [`Action::FewerVpls`], within 1..=`max`.
pub fn step_vpls(n: usize, more: bool, max: usize) -> usize {
    let n = if more { n.saturating_mul(2) } else { n / 2 };
    n.clamp(1, max.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn home() -> Camera {
        Camera::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::Y,
            0.8,
        )
    }

    #[test]
    fn keys_map_to_actions() {
        assert_eq!(action_for(KeyCode::KeyR), Some(Action::ResetCamera));
        assert_eq!(action_for(KeyCode::KeyM), Some(Action::ToggleSampler));
        // Tab moves egui's focus; it must not be bound.
        assert_eq!(action_for(KeyCode::Tab), None);
        assert_eq!(action_for(KeyCode::BracketRight), Some(Action::MoreVpls));
        assert_eq!(action_for(KeyCode::BracketLeft), Some(Action::FewerVpls));
        assert_eq!(action_for(KeyCode::KeyC), Some(Action::ToggleClamp));
        assert_eq!(action_for(KeyCode::Equal), Some(Action::ExposureUp));
        assert_eq!(action_for(KeyCode::Minus), Some(Action::ExposureDown));
        assert_eq!(action_for(KeyCode::Space), Some(Action::TogglePlay));
        assert_eq!(action_for(KeyCode::ArrowRight), Some(Action::ScrubForward));
        assert_eq!(action_for(KeyCode::ArrowLeft), Some(Action::ScrubBack));
        assert_eq!(action_for(KeyCode::KeyV), Some(Action::ToggleOverlay));
        assert_eq!(action_for(KeyCode::KeyP), Some(Action::Screenshot));
        assert_eq!(action_for(KeyCode::F12), Some(Action::Screenshot));
        assert_eq!(action_for(KeyCode::Escape), Some(Action::Quit));
        // Movement keys are held, not actions.
        for k in [KeyCode::KeyW, KeyCode::KeyA, KeyCode::KeyS, KeyCode::KeyD] {
            assert_eq!(action_for(k), None);
        }
    }

    #[test]
    fn held_keys_track_press_and_release() {
        let mut h = Held::default();
        assert!(h.set(KeyCode::KeyW, true));
        assert!(h.moving());
        assert!(h.set(KeyCode::KeyW, false));
        assert!(!h.moving());
        assert!(h.set(KeyCode::ShiftLeft, true));
        assert!(!h.moving(), "Shift alone does not move");
        assert!(!h.set(KeyCode::KeyR, true));
    }

    #[test]
    fn still_camera_is_the_scene_camera_bit_for_bit() {
        let mut c = FlyCamera::new(home(), 4.0);
        assert_eq!(c.camera(), home());
        assert!(!c.fly(&Held::default(), 0.1));
        assert!(!c.look(0.0, 0.0));
        assert_eq!(c.camera(), home());
    }

    #[test]
    fn wasd_qe_move_along_the_view_at_the_set_speed() {
        let mut c = FlyCamera::new(home(), 4.0);
        assert_eq!(c.speed, 1.0);
        let mut h = Held::default();
        h.set(KeyCode::KeyW, true);
        assert!(c.fly(&h, 0.5));
        // The home camera looks down −Z: W for ½ s at 1 unit/s.
        assert!((c.camera().position - Vec3::new(0.0, 1.0, 4.5)).length() < 1e-5);
        let mut h = Held::default();
        h.set(KeyCode::KeyD, true);
        h.set(KeyCode::KeyE, true);
        h.set(KeyCode::ShiftLeft, true);
        c.fly(&h, 0.25);
        // Right is +X, up is +Y; Shift is ×4.
        assert!((c.camera().position - Vec3::new(1.0, 2.0, 4.5)).length() < 1e-5);
        // Opposite keys cancel.
        let mut h = Held::default();
        h.set(KeyCode::KeyA, true);
        h.set(KeyCode::KeyD, true);
        assert!(!c.fly(&h, 1.0));
    }

    #[test]
    fn drag_turns_and_pitch_stops_short_of_the_pole() {
        let mut c = FlyCamera::new(home(), 4.0);
        // Drag right by a quarter turn: looks along +X.
        let px = std::f32::consts::FRAC_PI_2 / LOOK_PER_PIXEL;
        assert!(c.look(px, 0.0));
        assert!((c.camera().forward - Vec3::X).length() < 1e-4);
        // Drag far up: pitch stops below straight up, the frame stays orthonormal.
        c.look(0.0, -10.0 * px);
        let cam = c.camera();
        assert!(cam.forward.y > 0.99 && cam.forward.y < 1.0);
        assert!(cam.right.dot(cam.forward).abs() < 1e-4);
        assert!(cam.up.dot(cam.forward).abs() < 1e-4);
        assert!((cam.right.length() - 1.0).abs() < 1e-4);
        assert!(cam.up.y > 0.0, "the view never flips over");
    }

    #[test]
    fn reset_returns_home_and_scroll_sets_speed() {
        let mut c = FlyCamera::new(home(), 4.0);
        c.scroll(2.0);
        assert!((c.speed - 1.5625).abs() < 1e-5);
        c.scroll(-1.0);
        assert!((c.speed - 1.25).abs() < 1e-5);
        c.scroll(f32::NAN);
        assert!((c.speed - 1.25).abs() < 1e-5);
        let mut h = Held::default();
        h.set(KeyCode::KeyS, true);
        c.fly(&h, 1.0);
        c.look(30.0, 10.0);
        assert_ne!(c.camera(), home());
        c.reset();
        assert_eq!(c.camera(), home());
        assert_eq!(c.speed, 1.0);
    }

    #[test]
    fn vpl_steps_stay_in_range() {
        assert_eq!(step_vpls(256, true, 4096), 512);
        assert_eq!(step_vpls(256, false, 4096), 128);
        assert_eq!(step_vpls(1, false, 4096), 1);
        assert_eq!(step_vpls(4096, true, 4096), 4096);
    }
}
