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

use super::Builder;
use crate::sampling::{self, Rng, uniform};
use glam::{EulerRot, Quat, Vec2, Vec3};
use serde_json::json;
use std::f32::consts::{PI, TAU};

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
    let tint = Vec3::new(
        1.0 + sat * hue.cos(),
        1.0 + sat * (hue - TAU / 3.0).cos(),
        1.0 + sat * (hue + TAU / 3.0).cos(),
    );
    (tint * g).min(Vec3::splat(0.95))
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
    build(seed, moving)
}

fn build(seed: u64, moving: Moving) -> (String, Draw) {
    let mut rng = sampling::seeded(sampling::mix64(seed ^ SALT));
    let r = &mut rng;
    let layout = match uniform(r) {
        u if u < 0.4 => Layout::Room,
        u if u < 0.7 => Layout::LShape,
        _ => Layout::Doorway,
    };
    let span = log_between(r, 2.0, 12.0);
    let height = between(r, 2.2, 3.0) + between(r, 0.0, 0.15) * span;
    let height = height.min(5.0);
    let mut b = Builder::default();
    // Rooms, and the wall quads of each (with the group each belongs to).
    let mut rooms = Vec::new();
    let mut walls: Vec<([Vec3; 4], Vec3)> = Vec::new();
    let v = Vec3::new;
    // The quad of the plane `axis` = `at` over [a0, a1] × [b0, b1] of the
    // other two axes in ascending order (y, z; x, z; or x, y). The caller
    // passes a point it faces.
    let face = |axis: usize, at: f32, (a0, a1): (f32, f32), (b0, b1): (f32, f32)| {
        let (p, q) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let pt = |a: f32, bb: f32| {
            let mut x = [0.0; 3];
            x[axis] = at;
            x[p] = a;
            x[q] = bb;
            Vec3::from_array(x)
        };
        [pt(a0, b0), pt(a1, b0), pt(a1, b1), pt(a0, b1)]
    };
    let mut wall_thickness = None;
    match layout {
        Layout::Room => {
            let (w, dz) = (span * between(r, 0.5, 1.0), span * between(r, 0.5, 1.0));
            let (w, dz) = if uniform(r) < 0.5 {
                (span, dz)
            } else {
                (w, span)
            };
            let room = Room {
                lo: Vec3::ZERO,
                hi: v(w, height, dz),
            };
            let c = room.centre();
            for x in [0.0, w] {
                walls.push((face(0, x, (0.0, height), (0.0, dz)), c));
            }
            for z in [0.0, dz] {
                walls.push((face(2, z, (0.0, w), (0.0, height)), c));
            }
            rooms.push(room);
        }
        Layout::LShape => {
            let w = span;
            let w2 = w * between(r, 0.35, 0.7);
            let d1 = span * between(r, 0.3, 0.6);
            let d2 = span * between(r, 0.3, 0.7);
            let a = Room {
                lo: Vec3::ZERO,
                hi: v(w, height, d1),
            };
            let bb = Room {
                lo: v(0.0, 0.0, d1),
                hi: v(w2, height, d1 + d2),
            };
            let (ca, cb) = (a.centre(), bb.centre());
            walls.push((face(0, 0.0, (0.0, height), (0.0, d1)), ca));
            walls.push((face(0, w, (0.0, height), (0.0, d1)), ca));
            walls.push((face(2, 0.0, (0.0, w), (0.0, height)), ca));
            walls.push((face(2, d1, (w2, w), (0.0, height)), ca));
            walls.push((face(0, 0.0, (0.0, height), (d1, d1 + d2)), cb));
            walls.push((face(0, w2, (0.0, height), (d1, d1 + d2)), cb));
            walls.push((face(2, d1 + d2, (0.0, w2), (0.0, height)), cb));
            rooms.extend([a, bb]);
        }
        Layout::Doorway => {
            let t = log_between(r, 0.02, 0.3);
            wall_thickness = Some(t);
            let wa = (span - t) * between(r, 0.35, 0.65);
            let dz = span * between(r, 0.4, 1.0);
            let door_w = between(r, 0.7, 1.2).min(0.8 * dz);
            let door_h = (height - 0.2).min(2.0).max(0.6 * height);
            let z0 = between(r, 0.1 * dz, 0.9 * dz - door_w);
            let z1 = z0 + door_w;
            let a = Room {
                lo: Vec3::ZERO,
                hi: v(wa, height, dz),
            };
            let bb = Room {
                lo: v(wa + t, 0.0, 0.0),
                hi: v(span, height, dz),
            };
            let (ca, cb) = (a.centre(), bb.centre());
            walls.push((face(0, 0.0, (0.0, height), (0.0, dz)), ca));
            walls.push((face(0, span, (0.0, height), (0.0, dz)), cb));
            for z in [0.0, dz] {
                walls.push((face(2, z, (0.0, wa), (0.0, height)), ca));
                walls.push((face(2, z, (wa + t, span), (0.0, height)), cb));
            }
            // The shared wall's two faces around the doorway.
            for (x, c) in [(wa, ca), (wa + t, cb)] {
                walls.push((face(0, x, (0.0, height), (0.0, z0)), c));
                walls.push((face(0, x, (0.0, height), (z1, dz)), c));
                walls.push((face(0, x, (door_h, height), (z0, z1)), c));
            }
            // Jambs, lintel and threshold, through the wall.
            let mid = v(wa + 0.5 * t, 0.5 * door_h, 0.5 * (z0 + z1));
            for z in [z0, z1] {
                walls.push((face(2, z, (wa, wa + t), (0.0, door_h)), mid));
            }
            walls.push((face(1, door_h, (wa, wa + t), (z0, z1)), mid));
            walls.push((face(1, 0.0, (wa, wa + t), (z0, z1)), mid));
            rooms.extend([a, bb]);
        }
    }
    // Floors and ceilings, one group each; walls in up to four groups.
    let floor_m = b.material("floor", albedo(r), Vec3::ZERO);
    let ceiling_m = b.material("ceiling", albedo(r), Vec3::ZERO);
    let wall_m: Vec<usize> = (0..4)
        .map(|i| b.material(&format!("wall {i}"), albedo(r), Vec3::ZERO))
        .collect();
    let mut roots = Vec::new();
    for room in &rooms {
        let c = room.centre();
        let (lo, hi) = (room.lo, room.hi);
        b.quad(face(1, 0.0, (lo.x, hi.x), (lo.z, hi.z)), c);
    }
    let m = b.finish_mesh(floor_m);
    roots.push(b.node(json!({ "name": "floor", "mesh": m })));
    for room in &rooms {
        let c = room.centre();
        let (lo, hi) = (room.lo, room.hi);
        b.quad(face(1, hi.y, (lo.x, hi.x), (lo.z, hi.z)), c);
    }
    let m = b.finish_mesh(ceiling_m);
    roots.push(b.node(json!({ "name": "ceiling", "mesh": m })));
    // Each wall quad to a random group (at least one quad per used group).
    let groups: Vec<usize> = walls
        .iter()
        .map(|_| (uniform(r) * 4.0) as usize % 4)
        .collect();
    for (g, &mat) in wall_m.iter().enumerate() {
        let mut any = false;
        for (q, gi) in walls.iter().zip(&groups) {
            if *gi == g {
                b.quad(q.0, q.1);
                any = true;
            }
        }
        if any {
            let m = b.finish_mesh(mat);
            roots.push(b.node(json!({ "name": format!("walls {g}"), "mesh": m })));
        }
    }

    // The camera: in a random room, inset, looking across it.
    let cam_room = rooms[(uniform(r) * rooms.len() as f32) as usize % rooms.len()];
    let cam_xz = cam_room.point(r, 0.12);
    let cam_y = between(r, 1.1, (height - 0.4).min(1.8));
    let cam = v(cam_xz.x, cam_y, cam_xz.y);
    // Look at the far side of the room (or through the L's or door's
    // opening to the other room, a third of the time).
    let look_room = if rooms.len() > 1 && uniform(r) < 0.33 {
        rooms[rooms.iter().position(|x| x.lo != cam_room.lo).unwrap_or(0)]
    } else {
        cam_room
    };
    let mut target = Vec3::ZERO;
    for _ in 0..16 {
        let t = look_room.point(r, 0.1);
        target = v(t.x, between(r, 0.3, height - 0.5), t.y);
        if (target - cam).length() > 0.35 * look_room.size().x.min(look_room.size().z) {
            break;
        }
    }
    let dir = (target - cam).normalize_or(Vec3::NEG_Z);
    let yaw = (-dir.x).atan2(-dir.z);
    let pitch = dir.y.clamp(-1.0, 1.0).asin();
    let yfov = between(r, 50.0, 75.0).to_radians();
    let cam_node = b.camera(yfov, cam, Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0));
    roots.push(cam_node);
    // Keep-out around the camera for blocks and panels.
    let clear = |p: Vec2, radius: f32| (p - cam_xz).length() > radius + 0.45;

    // Lights.
    let n_lights = match uniform(r) {
        u if u < 0.5 => 1,
        u if u < 0.8 => 2,
        _ => 3,
    };
    let mut light_sizes = Vec::new();
    let mut light_nodes = Vec::new();
    let mut light_rooms = Vec::new();
    for i in 0..n_lights {
        let room = rooms[(uniform(r) * rooms.len() as f32) as usize % rooms.len()];
        let rs = room.size();
        let side = log_between(r, 0.01, 1.5).min(0.6 * rs.x.min(rs.z).min(rs.y));
        let size = Vec2::new(side, side * between(r, 1.0, 2.0))
            .min(Vec2::splat(0.6 * rs.x.min(rs.z).min(rs.y)));
        let power = log_between(r, 20.0, 500.0) * (span / 4.0).powi(2);
        let hue = uniform(r) * TAU;
        let sat = between(r, 0.0, 0.4);
        let tint = Vec3::new(
            1.0 + sat * hue.cos(),
            1.0 + sat * (hue - TAU / 3.0).cos(),
            1.0 + sat * (hue + TAU / 3.0).cos(),
        );
        let radiance = tint * power / (PI * size.x * size.y);
        let near_wall = uniform(r) < 1.0 / 3.0;
        let gap = between(r, 0.01, 0.05);
        let on_ceiling = uniform(r) < 0.6;
        let (hx, hy) = (0.5 * size.x, 0.5 * size.y);
        // The quad in its own frame (centred at the origin), its facing
        // direction, and its centre.
        let (quad, facing, centre) = if on_ceiling {
            let mut p = room.point(r, 0.0);
            let lo = Vec2::new(room.lo.x + hx + gap, room.lo.z + hy + gap);
            let hi = Vec2::new(room.hi.x - hx - gap, room.hi.z - hy - gap);
            if near_wall {
                // Into a corner or against one wall.
                if uniform(r) < 0.5 {
                    p.x = if uniform(r) < 0.5 { lo.x } else { hi.x };
                }
                p.y = if uniform(r) < 0.5 { lo.y } else { hi.y };
            }
            let p = p.clamp(lo, hi.max(lo));
            (
                [
                    v(-hx, 0.0, -hy),
                    v(hx, 0.0, -hy),
                    v(hx, 0.0, hy),
                    v(-hx, 0.0, hy),
                ],
                Vec3::NEG_Y,
                v(p.x, room.hi.y - 0.002, p.y),
            )
        } else {
            // On one of the room's four walls, 2 mm off it.
            let wall = (uniform(r) * 4.0) as usize % 4;
            let (axis, at_lo) = (if wall < 2 { 0 } else { 2 }, wall.is_multiple_of(2));
            let along = if axis == 0 { 2 } else { 0 };
            let (a_lo, a_hi) = (room.lo[along] + hx + gap, room.hi[along] - hx - gap);
            let mut a = between(r, a_lo, a_hi.max(a_lo));
            if near_wall {
                a = if uniform(r) < 0.5 {
                    a_lo
                } else {
                    a_hi.max(a_lo)
                };
            }
            let y = between(r, 0.5 + hy, (room.hi.y - 0.3 - hy).max(0.5 + hy))
                .min(room.hi.y - hy - gap);
            let mut c = Vec3::ZERO;
            c[axis] = if at_lo {
                room.lo[axis] + 0.002
            } else {
                room.hi[axis] - 0.002
            };
            c[along] = a;
            c.y = y;
            let mut facing = Vec3::ZERO;
            facing[axis] = if at_lo { 1.0 } else { -1.0 };
            let mut e = Vec3::ZERO;
            e[along] = 1.0;
            let q = [
                -e * hx - Vec3::Y * hy,
                e * hx - Vec3::Y * hy,
                e * hx + Vec3::Y * hy,
                -e * hx + Vec3::Y * hy,
            ];
            (q, facing, c)
        };
        let m = b.material(&format!("light {i}"), Vec3::splat(0.78), radiance);
        b.quad(quad, facing);
        let mesh = b.finish_mesh(m);
        let node = b.node(
            json!({ "name": format!("light {i}"), "mesh": mesh, "translation": centre.to_array() }),
        );
        roots.push(node);
        light_sizes.push(size);
        light_nodes.push((node, centre, facing, size));
        light_rooms.push(room);
    }

    // Blocks and thin panels, on the floor, clear of the camera.
    let n_blocks = (uniform(r) * 5.0) as usize % 5;
    let n_panels = (uniform(r) * 3.0) as usize % 3;
    let mut placed: Vec<(Vec2, f32)> = Vec::new();
    let mut block_nodes = Vec::new();
    for k in 0..n_blocks + n_panels {
        let panel = k >= n_blocks;
        let room = rooms[(uniform(r) * rooms.len() as f32) as usize % rooms.len()];
        let rs = room.size();
        let small = rs.x.min(rs.z);
        let (w, dz, h) = if panel {
            (
                between(r, 0.3, 0.5) * small,
                log_between(r, 0.005, 0.03),
                between(r, 0.4, 0.9) * height,
            )
        } else {
            (
                (between(r, 0.15, 0.35) * small).min(1.5),
                (between(r, 0.15, 0.35) * small).min(1.5),
                between(r, 0.1, 0.5) * height,
            )
        };
        let yaw = uniform(r) * PI;
        let radius = 0.5 * Vec2::new(w, dz).length();
        let mut spot = None;
        for _ in 0..20 {
            let p = room.point(r, 0.0);
            let inside = p.x - radius > room.lo.x + 0.02
                && p.x + radius < room.hi.x - 0.02
                && p.y - radius > room.lo.z + 0.02
                && p.y + radius < room.hi.z - 0.02;
            let free = placed.iter().all(|(q, rq)| (p - *q).length() > radius + rq);
            if inside && free && clear(p, radius) {
                spot = Some(p);
                break;
            }
        }
        let Some(p) = spot else { continue };
        placed.push((p, radius));
        let rot = Quat::from_rotation_y(yaw);
        let corners = |y: f32| {
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(sx, sz)| rot * v(sx * 0.5 * w, y, sz * 0.5 * dz))
        };
        let m = b.material(if panel { "panel" } else { "block" }, albedo(r), Vec3::ZERO);
        b.block(corners(0.0), corners(h));
        let mesh = b.finish_mesh(m);
        let node = b.node(json!({
            "name": format!("{} {k}", if panel { "panel" } else { "block" }),
            "mesh": mesh,
            "translation": [p.x, 0.0, p.y],
        }));
        roots.push(node);
        if !panel {
            block_nodes.push((node, v(p.x, 0.0, p.y), room, radius));
        }
    }
    let (blocks, panels) = (block_nodes.len(), placed.len() - block_nodes.len());

    // Motion: peak speeds in fractions of the span per frame.
    let mut speeds = [0.0f32; 3];
    let fracs = [
        between(r, 0.005, 0.02),
        between(r, 0.005, 0.02),
        between(r, 0.005, 0.02),
    ];
    let angles = [uniform(r) * TAU, uniform(r) * TAU, uniform(r) * TAU];
    {
        let (node, centre, facing, size) = light_nodes[0];
        // Along the surface it hangs on.
        let (e1, e2) = if facing.y != 0.0 {
            (Vec3::X, Vec3::Z)
        } else {
            (Vec3::Y, facing.cross(Vec3::Y))
        };
        let dir = e1 * angles[0].cos() + e2 * angles[0].sin();
        let margin = Vec3::splat(0.5 * size.max_element() + 0.01);
        let (times, keys, peak) = sinusoid(
            centre,
            dir,
            fracs[0] * span * FPS,
            (&light_rooms[0], margin, f32::INFINITY),
        );
        speeds[0] = peak / (span * FPS);
        if moving.light {
            b.translate(node, &times, &keys);
        }
    }
    {
        let forward = Vec3::new(dir.x, 0.0, dir.z).normalize_or(Vec3::X);
        let side = forward.cross(Vec3::Y);
        let d = (side * angles[1].cos() + forward * 0.3 * angles[1].sin()).normalize();
        let (times, keys, peak) = sinusoid(
            cam,
            d,
            fracs[1] * span * FPS,
            (&cam_room, Vec3::splat(0.2), 0.4),
        );
        speeds[1] = peak / (span * FPS);
        if moving.camera {
            b.translate(cam_node, &times, &keys);
        }
    }
    if let Some(&(node, at, room, radius)) = block_nodes.first() {
        let d = Vec3::new(angles[2].cos(), 0.0, angles[2].sin());
        let (times, keys, peak) = sinusoid(
            at,
            d,
            fracs[2] * span * FPS,
            (
                &room,
                Vec3::new(radius + 0.02, 0.0, radius + 0.02),
                f32::INFINITY,
            ),
        );
        speeds[2] = peak / (span * FPS);
        if moving.block {
            b.translate(node, &times, &keys);
        }
    }
    let d = Draw {
        seed,
        layout,
        span,
        height,
        lights: light_sizes,
        blocks,
        panels,
        wall: wall_thickness,
        speeds,
    };
    (b.finish(&roots), d)
}
