//! Building one family scene: the layout's walls, the camera, the lights,
//! the blocks and panels, and the motion, in that order (the order of the
//! random numbers, which is what makes scene N always the same scene).

use super::{Draw, FPS, Layout, Moving, Room, SALT, albedo, between, log_between, sinusoid, tint};
use crate::sampling::{self, uniform};
use crate::scene::generate::Builder;
use glam::{EulerRot, Quat, Vec2, Vec3};
use serde_json::json;
use std::f32::consts::{PI, TAU};

pub(super) fn build(seed: u64, moving: Moving) -> (String, Draw) {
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
        let radiance = tint(hue, sat) * power / (PI * size.x * size.y);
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
