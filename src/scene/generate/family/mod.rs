//! The seeded scene family, `family:N`: scenes drawn from distributions, not
//! placed by hand, so that the renderer's figures can be measured on scenes
//! nobody tuned it for (docs/scene-family.md).
//!
//! Scene `N` is a pure function of `N`:
//! - a layout: one closed room, an L of two rooms open to each other, or two
//!   rooms joined by a doorway through a shared wall 2–30 cm thick; 2–12 m
//!   across (log-uniform), 2.2–5 m high;
//! - 1–3 rectangular area lights, 1 cm to 1.5 m across (log-uniform), of
//!   random power and tint, on a ceiling or a wall, a third of them pushed
//!   within 1–5 cm of a wall or into a corner;
//! - 0–4 blocks standing on the floor and 0–2 thin panels (5–30 mm) of
//!   random size and yaw;
//! - an albedo from 0.05 to 0.9 for every surface group, half of them
//!   coloured;
//! - a camera inside, looking across its room;
//! - motion, each part on request ([`Moving`]): the first light, the camera
//!   and a block each follow a sinusoid along a random direction whose peak
//!   speed is 0.5–2 % of the scene's span per frame at [`FPS`].

mod build;

use crate::sampling::{Rng, uniform};
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

/// The frame rate the family's motion is sized for.
pub const FPS: f32 = 12.0;
/// Length of the motion tracks, s (one period of every sinusoid).
pub const PERIOD: f32 = 4.0;
/// "family!!": the generator's stream.
const SALT: u64 = 0x6661_6d69_6c79_2121;

/// What moves in a family scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Moving {
    pub light: bool,
    pub camera: bool,
    pub block: bool,
}

impl Moving {
    pub const NONE: Self = Self {
        light: false,
        camera: false,
        block: false,
    };
    pub const ALL: Self = Self {
        light: true,
        camera: true,
        block: true,
    };
    pub const LIGHT: Self = Self {
        light: true,
        ..Self::NONE
    };
    pub const CAMERA: Self = Self {
        camera: true,
        ..Self::NONE
    };
    pub const BLOCK: Self = Self {
        block: true,
        ..Self::NONE
    };
}

/// The names `family:N[:MOTION]` accepts after the seed.
pub const MOTIONS: &str = "still, light, camera, block, all";

/// Parses `family:N[:still|light|camera|block|all]` (default: all move).
/// `None` if `spec` is not a family name; an error naming the problem if it
/// is one but malformed.
pub fn parse(spec: &str) -> Option<Result<(u64, Moving), String>> {
    let rest = spec.strip_prefix("family:")?;
    let (n, motion) = rest.split_once(':').unwrap_or((rest, "all"));
    let Ok(n) = n.parse::<u64>() else {
        return Some(Err(format!(
            "'{n}' is not a scene number (family:N with N a whole number from 0 to {})",
            u64::MAX
        )));
    };
    let m = match motion {
        "still" => Moving::NONE,
        "light" => Moving::LIGHT,
        "camera" => Moving::CAMERA,
        "block" => Moving::BLOCK,
        "all" => Moving::ALL,
        other => {
            return Some(Err(format!("unknown motion '{other}' (one of: {MOTIONS})")));
        }
    };
    Some(Ok((n, m)))
}

/// The layouts the family draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    Room,
    LShape,
    Doorway,
}

/// An axis-aligned room: the air of [lo, hi].
#[derive(Clone, Copy, Debug)]
struct Room {
    lo: Vec3,
    hi: Vec3,
}

impl Room {
    fn size(&self) -> Vec3 {
        self.hi - self.lo
    }
    fn centre(&self) -> Vec3 {
        0.5 * (self.lo + self.hi)
    }
    /// A point of the floor plan inset by `inset` (fraction of each side).
    fn point(&self, rng: &mut Rng, inset: f32) -> Vec2 {
        let s = self.size();
        Vec2::new(
            self.lo.x + s.x * (inset + (1.0 - 2.0 * inset) * uniform(rng)),
            self.lo.z + s.z * (inset + (1.0 - 2.0 * inset) * uniform(rng)),
        )
    }
}

/// What one family scene drew (for notes and the docs' table).
#[derive(Clone, Debug)]
pub struct Draw {
    pub seed: u64,
    pub layout: Layout,
    /// Largest horizontal extent, m.
    pub span: f32,
    pub height: f32,
    /// Each light's side lengths, m.
    pub lights: Vec<Vec2>,
    pub blocks: usize,
    pub panels: usize,
    /// Thickness of the shared wall (doorway layout), m.
    pub wall: Option<f32>,
    /// Peak speed of each moving part, as a fraction of the span per frame
    /// at [`FPS`] (light, camera, block).
    pub speeds: [f32; 3],
}

impl Draw {
    /// One line: the layout and what is in it.
    pub fn describe(&self) -> String {
        let lights: Vec<String> = self
            .lights
            .iter()
            .map(|s| format!("{:.2}×{:.2} m", s.x, s.y))
            .collect();
        format!(
            "family:{}: {:?} {:.1} m across, {:.1} m high{}; lights {}; {} blocks, {} thin panels",
            self.seed,
            self.layout,
            self.span,
            self.height,
            self.wall.map_or(String::new(), |t| format!(
                ", shared wall {:.0} mm",
                t * 1e3
            )),
            lights.join(", "),
            self.blocks,
            self.panels
        )
    }
}

fn between(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * uniform(rng)
}

fn log_between(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    (lo.ln() + (hi.ln() - lo.ln()) * uniform(rng)).exp()
}

/// A random albedo of luminance 0.05–0.9, coloured half the time.
fn albedo(rng: &mut Rng) -> Vec3 {
    let g = between(rng, 0.05, 0.9);
    if uniform(rng) < 0.5 {
        return Vec3::splat(g);
    }
    let hue = uniform(rng) * TAU;
    let sat = between(rng, 0.3, 0.9);
    (tint(hue, sat) * g).min(Vec3::splat(0.95))
}

/// A colour of mean 1 at `hue` (radians), `sat` from grey (0) to fully
/// saturated (1).
fn tint(hue: f32, sat: f32) -> Vec3 {
    Vec3::new(
        1.0 + sat * hue.cos(),
        1.0 + sat * (hue - TAU / 3.0).cos(),
        1.0 + sat * (hue + TAU / 3.0).cos(),
    )
}

/// A sinusoid of peak speed `speed` (m/s) along `dir` from `start`, as key
/// positions every 1/16 of [`PERIOD`], clamped so that it stays within
/// `room` inset by `margin` and within `reach` of `start`. Returns the key
/// times, the keys and the peak speed kept.
fn sinusoid(
    start: Vec3,
    dir: Vec3,
    speed: f32,
    (room, margin, reach): (&Room, Vec3, f32),
) -> (Vec<f32>, Vec<Vec3>, f32) {
    let mut amp = (speed * PERIOD / TAU).min(reach);
    // How far `start` can go along ±dir inside the inset room.
    let (lo, hi) = (room.lo + margin, room.hi - margin);
    for axis in 0..3 {
        let d = dir[axis].abs();
        if d > 1e-6 {
            let room_left = (start[axis] - lo[axis])
                .min(hi[axis] - start[axis])
                .max(0.0);
            amp = amp.min(room_left / d);
        }
    }
    let times: Vec<f32> = (0..=64).map(|i| i as f32 * PERIOD / 64.0).collect();
    let keys = times
        .iter()
        .map(|&t| start + dir * amp * (TAU * t / PERIOD).sin())
        .collect();
    (times, keys, amp * TAU / PERIOD)
}

/// Scene `seed` of the family, with `moving` parts in motion: its glTF text
/// and what was drawn. Every random number is drawn in the same order
/// whatever moves, so the still and the moving scenes of one seed are the
/// same scene.
pub fn family(seed: u64, moving: Moving) -> (String, Draw) {
    build::build(seed, moving)
}
