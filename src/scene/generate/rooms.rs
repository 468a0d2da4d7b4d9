//! The two-room scenes: a thin shared wall (issue 11's leak test) and the
//! doorway scene of the benchmarks.

use super::Builder;
use super::large::cuboid;
use glam::{Quat, Vec3};
use serde_json::json;

/// Two closed rooms, each 4 m × 2.5 m × 4 m, side by side along x and
/// sharing a wall `wall` metres thick (room A: x ∈ [−4, 0], room B:
/// x ∈ [wall, 4 + wall]). A 0.6 m square light (radiance 20) hangs 2 mm
/// below A's ceiling; A's face of the shared wall is red. With `window`,
/// B is lit too, by a dim 1 m square emitter (radiance 2) 1 mm in front of
/// its far wall. Camera 0 stands in B looking at the shared wall, camera 1
/// in A looking at it from the other side. The light in B is exactly zero
/// without the window: no light path crosses the wall.
pub fn two_rooms(wall: f32, window: bool) -> String {
    rooms(wall, window, false)
}

/// The door of [`two_rooms_door`]: z from `DOOR.0` to `DOOR.1`, 2 m high.
const DOOR: (f32, f32, f32) = (1.6, 2.4, 2.0);

/// Built-in `two_rooms`: [`two_rooms`] with a 10 cm shared wall and a
/// doorway in it (0.8 × 2 m, centred), no window. Room B, where camera 0
/// stands and looks at the door, has no light of its own: all it shows
/// came through the doorway, after one bounce or more in room A. A scene of
/// occlusion for benchmarks: most VPLs lie in A, and of those only the ones
/// that see through the door light B.
pub fn two_rooms_door() -> String {
    rooms(0.1, false, true)
}

/// The quads of a shared-wall face at `x` spanning `lo`..`hi` in y and z,
/// around the doorway if `door`.
fn wall_pieces(x: f32, lo: Vec3, hi: Vec3, door: bool) -> Vec<[Vec3; 4]> {
    let v = |y: f32, z: f32| Vec3::new(x, y, z);
    let rect = |y0: f32, y1: f32, z0: f32, z1: f32| [v(y0, z0), v(y1, z0), v(y1, z1), v(y0, z1)];
    if !door {
        return vec![rect(lo.y, hi.y, lo.z, hi.z)];
    }
    let (z0, z1, yd) = DOOR;
    vec![
        rect(lo.y, hi.y, lo.z, z0),
        rect(lo.y, hi.y, z1, hi.z),
        rect(yd, hi.y, z0, z1),
    ]
}

fn rooms(wall: f32, window: bool, door: bool) -> String {
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.73), Vec3::ZERO);
    let red = b.material("red", Vec3::new(0.63, 0.065, 0.05), Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::splat(0.78), Vec3::splat(20.0));
    let glass = b.material("window", Vec3::splat(0.78), Vec3::splat(2.0));
    let (h, d) = (2.5f32, 4.0f32);
    // The six faces of the box [lo, hi], facing its centre, the shared wall's
    // face (at x = `shared`) given separately.
    let room = |b: &mut Builder, lo: Vec3, hi: Vec3, shared: f32| -> [Vec3; 4] {
        let c = 0.5 * (lo + hi);
        let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let mut shared_face = [Vec3::ZERO; 4];
        for x in [lo.x, hi.x] {
            let q = [
                v(x, lo.y, lo.z),
                v(x, hi.y, lo.z),
                v(x, hi.y, hi.z),
                v(x, lo.y, hi.z),
            ];
            if x == shared {
                shared_face = q;
            } else {
                b.quad(q, c);
            }
        }
        for y in [lo.y, hi.y] {
            b.quad(
                [
                    v(lo.x, y, lo.z),
                    v(hi.x, y, lo.z),
                    v(hi.x, y, hi.z),
                    v(lo.x, y, hi.z),
                ],
                c,
            );
        }
        for z in [lo.z, hi.z] {
            b.quad(
                [
                    v(lo.x, lo.y, z),
                    v(hi.x, lo.y, z),
                    v(hi.x, hi.y, z),
                    v(lo.x, hi.y, z),
                ],
                c,
            );
        }
        shared_face
    };
    let a_lo = Vec3::new(-4.0, 0.0, 0.0);
    let a_hi = Vec3::new(0.0, h, d);
    let a_shared = room(&mut b, a_lo, a_hi, 0.0);
    let a_white = b.finish_mesh(white);
    for q in wall_pieces(0.0, a_shared[0], a_shared[2], door) {
        b.quad(q, 0.5 * (a_lo + a_hi));
    }
    let a_red = b.finish_mesh(red);
    let b_lo = Vec3::new(wall, 0.0, 0.0);
    let b_hi = Vec3::new(4.0 + wall, h, d);
    let b_shared = room(&mut b, b_lo, b_hi, wall);
    for q in wall_pieces(wall, b_shared[0], b_shared[2], door) {
        b.quad(q, 0.5 * (b_lo + b_hi));
    }
    if door {
        // The doorway's jambs, lintel and floor, through the wall.
        let (z0, z1, yd) = DOOR;
        let v = Vec3::new;
        let mid = v(0.5 * wall, 0.5 * yd, 0.5 * (z0 + z1));
        for z in [z0, z1] {
            b.quad(
                [
                    v(0.0, 0.0, z),
                    v(wall, 0.0, z),
                    v(wall, yd, z),
                    v(0.0, yd, z),
                ],
                mid,
            );
        }
        for y in [0.0, yd] {
            b.quad(
                [v(0.0, y, z0), v(wall, y, z0), v(wall, y, z1), v(0.0, y, z1)],
                mid,
            );
        }
    }
    let b_white = b.finish_mesh(white);
    let y = h - 0.002;
    b.quad(
        [
            Vec3::new(-2.3, y, 1.7),
            Vec3::new(-1.7, y, 1.7),
            Vec3::new(-1.7, y, 2.3),
            Vec3::new(-2.3, y, 2.3),
        ],
        Vec3::new(-2.0, 0.0, 2.0),
    );
    let lamp_mesh = b.finish_mesh(lamp);
    let mut roots = vec![];
    for (name, mesh) in [
        ("room A", a_white),
        ("room A, shared wall", a_red),
        ("room B", b_white),
    ] {
        roots.push(b.node(json!({ "name": name, "mesh": mesh })));
    }
    roots.push(b.node(json!({ "name": "light", "mesh": lamp_mesh })));
    if window {
        let x = 4.0 + wall - 0.001;
        b.quad(
            [
                Vec3::new(x, 0.8, 1.5),
                Vec3::new(x, 1.8, 1.5),
                Vec3::new(x, 1.8, 2.5),
                Vec3::new(x, 0.8, 2.5),
            ],
            Vec3::new(0.0, 1.25, 2.0),
        );
        let window_mesh = b.finish_mesh(glass);
        roots.push(b.node(json!({ "name": "window", "mesh": window_mesh })));
    }
    let yfov = 70f32.to_radians();
    let turn = std::f32::consts::FRAC_PI_2;
    roots.push(b.camera(
        yfov,
        Vec3::new(3.6 + wall, 1.25, 2.0),
        Quat::from_rotation_y(turn),
    ));
    roots.push(b.camera(
        yfov,
        Vec3::new(-3.6, 1.25, 2.0),
        Quat::from_rotation_y(-turn),
    ));
    b.finish(&roots)
}

/// Built-in `sunlit_room`: a closed room (4 × 2.8 × 5 m inside, walls 0.2 m
/// thick) on a 60 m ground, with no light of its own, so that the default
/// sky and sun light it through one window (1.3 × 2 m) behind
/// blinds: 16 horizontal slats 2 mm thick and 5 cm deep, 8 cm apart; the
/// window faces +z, towards the default sun. The camera stands at the
/// back, facing the window. Most of the sky's and the
/// sun's light paths land on the roof, the walls' outside and the ground,
/// and light nothing the camera sees: the case that the automatic path
/// count is for (`vpl::stage::VplStage::fit_paths`).
pub fn sunlit_room() -> String {
    let mut b = Builder::default();
    let white = b.material("plaster", Vec3::splat(0.7), Vec3::ZERO);
    let ground = b.material("ground", Vec3::new(0.3, 0.3, 0.25), Vec3::ZERO);
    let slat = b.material("blinds", Vec3::splat(0.8), Vec3::ZERO);
    let v = Vec3::new;
    let (w, h, d, t) = (4.0f32, 2.8f32, 5.0f32, 0.2f32);
    // The window in the x = w wall: y from WIN.0 to WIN.1, z from WIN.2 to WIN.3.
    let win = (0.9f32, 2.2f32, 1.5f32, 3.5f32);
    let inside = v(0.5 * w, 0.5 * h, 0.5 * d);
    // The faces of x = const walls with the window cut out where `hole`.
    let x_wall = |b: &mut Builder, x: f32, (lo, hi): (Vec3, Vec3), hole: bool, towards: Vec3| {
        let rect = |y0: f32, y1: f32, z0: f32, z1: f32| {
            [v(x, y0, z0), v(x, y1, z0), v(x, y1, z1), v(x, y0, z1)]
        };
        if hole {
            for q in [
                rect(lo.y, win.0, lo.z, hi.z),
                rect(win.1, hi.y, lo.z, hi.z),
                rect(win.0, win.1, lo.z, win.2),
                rect(win.0, win.1, win.3, hi.z),
            ] {
                b.quad(q, towards);
            }
        } else {
            b.quad(rect(lo.y, hi.y, lo.z, hi.z), towards);
        }
    };
    // The inner faces, facing the room.
    let (lo, hi) = (v(0.0, 0.0, 0.0), v(w, h, d));
    x_wall(&mut b, 0.0, (lo, hi), false, inside);
    x_wall(&mut b, w, (lo, hi), true, inside);
    for y in [0.0, h] {
        b.quad(
            [v(0.0, y, 0.0), v(w, y, 0.0), v(w, y, d), v(0.0, y, d)],
            inside,
        );
    }
    for z in [0.0, d] {
        b.quad(
            [v(0.0, 0.0, z), v(w, 0.0, z), v(w, h, z), v(0.0, h, z)],
            inside,
        );
    }
    // The outer faces, facing out (the shell's underside lies on the ground).
    let (olo, ohi) = (v(-t, -t, -t), v(w + t, h + t, d + t));
    let far = |p: Vec3| 2.0 * p - inside;
    x_wall(&mut b, -t, (olo, ohi), false, v(-10.0, 0.5 * h, 0.5 * d));
    x_wall(
        &mut b,
        w + t,
        (olo, ohi),
        true,
        v(w + 10.0, 0.5 * h, 0.5 * d),
    );
    b.quad(
        [
            v(-t, h + t, -t),
            v(w + t, h + t, -t),
            v(w + t, h + t, d + t),
            v(-t, h + t, d + t),
        ],
        far(v(0.5 * w, h + t, 0.5 * d)),
    );
    for z in [-t, d + t] {
        b.quad(
            [
                v(-t, -t, z),
                v(w + t, -t, z),
                v(w + t, h + t, z),
                v(-t, h + t, z),
            ],
            far(v(0.5 * w, 0.5 * h, z)),
        );
    }
    // The window's reveal, through the wall, facing the opening's axis.
    let axis = v(w + 0.5 * t, 0.5 * (win.0 + win.1), 0.5 * (win.2 + win.3));
    for y in [win.0, win.1] {
        b.quad(
            [
                v(w, y, win.2),
                v(w + t, y, win.2),
                v(w + t, y, win.3),
                v(w, y, win.3),
            ],
            axis,
        );
    }
    for z in [win.2, win.3] {
        b.quad(
            [
                v(w, win.0, z),
                v(w + t, win.0, z),
                v(w + t, win.1, z),
                v(w, win.1, z),
            ],
            axis,
        );
    }
    let shell = b.finish_mesh(white);
    let g = 30.0;
    b.quad(
        [v(-g, -t, -g), v(g, -t, -g), v(g, -t, g), v(-g, -t, g)],
        v(0.0, 1.0, 0.0),
    );
    let ground_mesh = b.finish_mesh(ground);
    // The blinds, inside the window's reveal.
    for i in 0..16 {
        let y = win.0 + 0.04 + 0.08 * i as f32;
        let (x0, x1, y0, y1) = (w + 0.05, w + 0.1, y - 0.001, y + 0.001);
        let (z0, z1) = (win.2 + 0.01, win.3 - 0.01);
        b.block(
            [v(x0, y0, z0), v(x1, y0, z0), v(x1, y0, z1), v(x0, y0, z1)],
            [v(x0, y1, z0), v(x1, y1, z0), v(x1, y1, z1), v(x0, y1, z1)],
        );
    }
    let blinds = b.finish_mesh(slat);
    // Built along +x, turned so that the window faces +z, towards the
    // default sun (azimuth 30° from +z).
    let turn = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2);
    let q = turn.to_array();
    let mut roots = vec![];
    for (name, mesh) in [("room", shell), ("ground", ground_mesh), ("blinds", blinds)] {
        roots.push(b.node(json!({ "name": name, "mesh": mesh, "rotation": q })));
    }
    // From the back wall, facing the window (the camera looks down −z:
    // turned −90° about y in the room's frame) and a little down.
    let look =
        turn * Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2) * Quat::from_rotation_x(-0.2);
    roots.push(b.camera(65f32.to_radians(), turn * v(0.4, 1.6, 2.5), look));
    b.finish(&roots)
}

/// A room lit only by a cove: an LED strip on a ledge along one wall, 2 cm
/// from the wall and facing it, hidden from the room by the ledge's lip.
/// The strip lights a band of wall a few centimetres high, and that band
/// lights the ceiling and the room: every visible path has a bounce in it,
/// and the light that the view sees comes from VPLs packed into a thin,
/// very bright band beside the receivers around it (the wall above and
/// below the strip, the ledge, the ceiling over it). The common interior
/// lighting that the clamp and its compensation find hardest.
pub fn cove_room() -> String {
    let mut b = Builder::default();
    let white = b.material("plaster", Vec3::splat(0.75), Vec3::ZERO);
    let floor = b.material("floor", Vec3::new(0.45, 0.35, 0.25), Vec3::ZERO);
    let led = b.material(
        "led strip",
        Vec3::splat(0.2),
        Vec3::new(400.0, 380.0, 330.0),
    );
    let v = Vec3::new;
    let (w, h, d) = (5.0f32, 2.8f32, 4.0f32);
    let inside = v(0.5 * w, 0.5 * h, 0.5 * d);
    // The walls and the ceiling, facing the room.
    b.quad(
        [v(0.0, h, 0.0), v(w, h, 0.0), v(w, h, d), v(0.0, h, d)],
        inside,
    );
    for x in [0.0, w] {
        b.quad(
            [v(x, 0.0, 0.0), v(x, h, 0.0), v(x, h, d), v(x, 0.0, d)],
            inside,
        );
    }
    for z in [0.0, d] {
        b.quad(
            [v(0.0, 0.0, z), v(w, 0.0, z), v(w, h, z), v(0.0, h, z)],
            inside,
        );
    }
    // The ledge along x = 0, 30 cm under the ceiling: a 2 cm board 25 cm
    // deep and a lip 15 cm high at its front.
    let (y0, z0, z1) = (h - 0.3, 0.05f32, d - 0.05);
    cuboid(&mut b, v(0.0, y0, z0), v(0.25, y0 + 0.02, z1));
    cuboid(&mut b, v(0.23, y0 + 0.02, z0), v(0.25, y0 + 0.17, z1));
    let shell = b.finish_mesh(white);
    b.quad(
        [
            v(0.0, 0.0, 0.0),
            v(w, 0.0, 0.0),
            v(w, 0.0, d),
            v(0.0, 0.0, d),
        ],
        inside,
    );
    let floor_mesh = b.finish_mesh(floor);
    // The strip: 2 cm high, on the ledge, 2 cm from the wall, facing it.
    let (ly0, ly1) = (y0 + 0.03, y0 + 0.05);
    b.quad(
        [
            v(0.02, ly0, z0 + 0.1),
            v(0.02, ly1, z0 + 0.1),
            v(0.02, ly1, z1 - 0.1),
            v(0.02, ly0, z1 - 0.1),
        ],
        v(-1.0, ly0, 0.5 * d),
    );
    let strip = b.finish_mesh(led);
    let mut roots = vec![];
    for (name, mesh) in [("room", shell), ("floor", floor_mesh), ("strip", strip)] {
        roots.push(b.node(json!({ "name": name, "mesh": mesh })));
    }
    // From the far wall, facing the cove (−x) and looking up a little.
    let look = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2) * Quat::from_rotation_x(0.2);
    roots.push(b.camera(65f32.to_radians(), v(4.7, 1.4, 2.0), look));
    b.finish(&roots)
}
