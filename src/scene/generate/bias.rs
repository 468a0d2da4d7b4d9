//! The scenes of the clamp's bias (issue 13): light that reaches the view
//! only over short distances, where the VPL sum clamps its geometry term.

use super::Builder;
use glam::{Quat, Vec3};
use serde_json::json;

/// The inside faces of the axis-aligned box `lo`..`hi`, facing `inside`.
pub(super) fn box_faces(b: &mut Builder, lo: Vec3, hi: Vec3, inside: Vec3, skip: &[(usize, bool)]) {
    for axis in 0..3 {
        for (side, at) in [(false, lo[axis]), (true, hi[axis])] {
            if skip.contains(&(axis, side)) {
                continue;
            }
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |cu: f32, cv: f32| {
                let mut p = Vec3::ZERO;
                p[axis] = at;
                p[u] = cu;
                p[v] = cv;
                p
            };
            b.quad(
                [
                    corner(lo[u], lo[v]),
                    corner(hi[u], lo[v]),
                    corner(hi[u], hi[v]),
                    corner(lo[u], hi[v]),
                ],
                inside,
            );
        }
    }
}

/// A horizontal square of half-size `half` centred on `c`, facing down.
pub(super) fn lamp_facing_down(b: &mut Builder, c: Vec3, half: f32) {
    let at = |dx: f32, dz: f32| Vec3::new(c.x + dx, c.y, c.z + dz);
    b.quad(
        [
            at(-half, -half),
            at(half, -half),
            at(half, half),
            at(-half, half),
        ],
        Vec3::new(c.x, c.y - 1.0, c.z),
    );
}

/// Built-in `corridor`: an L-shaped corridor 1.2 m wide and 2.5 m high,
/// one arm along z (x ∈ [0, 1.2], z ∈ [0, 5]) and one along x (x ∈ [0, 5],
/// z ∈ [3.8, 5]), lit only by a 0.4 m square ceiling light (radiance 30)
/// at the far end of the x arm. The camera stands in the z arm near the
/// corner and looks down it, away from the light: nothing it sees is lit
/// directly, every path to it has two bounces or more, and much of what
/// reaches it crosses the corner's short distances, where the clamp acts.
pub fn corridor() -> String {
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.75), Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::splat(0.78), Vec3::splat(30.0));
    let (w, h, len) = (1.2f32, 2.5f32, 5.0f32);
    let v = Vec3::new;
    // The z arm without its face towards the corner square, the corner
    // square without its faces to either arm, the x arm without its face
    // towards the corner square.
    let z_lo = v(0.0, 0.0, 0.0);
    let z_hi = v(w, h, len - w);
    box_faces(&mut b, z_lo, z_hi, 0.5 * (z_lo + z_hi), &[(2, true)]);
    let c_lo = v(0.0, 0.0, len - w);
    let c_hi = v(w, h, len);
    box_faces(
        &mut b,
        c_lo,
        c_hi,
        0.5 * (c_lo + c_hi),
        &[(2, false), (0, true)],
    );
    let x_lo = v(w, 0.0, len - w);
    let x_hi = v(len, h, len);
    box_faces(&mut b, x_lo, x_hi, 0.5 * (x_lo + x_hi), &[(0, false)]);
    let walls = b.finish_mesh(white);
    lamp_facing_down(&mut b, v(len - 0.5, h - 0.002, len - 0.5 * w), 0.2);
    let light = b.finish_mesh(lamp);
    let roots = vec![
        b.node(json!({ "name": "corridor", "mesh": walls })),
        b.node(json!({ "name": "light", "mesh": light })),
        b.camera(
            70f32.to_radians(),
            v(0.6, 1.4, 3.3),
            Quat::from_rotation_y(0.0),
        ),
    ];
    b.finish(&roots)
}

/// Built-in `tiny_lamp`: a 4 × 2.5 × 4 m white room lit only by a 2 × 2 cm
/// emitter of radiance 20 000 (about 25 W), facing down 30 cm above the
/// floor and 15 cm from two walls, by a 30 cm block. Most of its light
/// lands within the clamp's reach (1/√g_max = 0.6 m here), on the floor and
/// walls of the corner, which the camera looks into.
pub fn tiny_lamp() -> String {
    lamp_in_corner(0.02)
}

/// [`tiny_lamp`] with a lamp `size` metres square, its radiance scaled so
/// that it emits the same 8 W·sr⁻¹ (π · 8 ≈ 25 W).
pub fn lamp_in_corner(size: f32) -> String {
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.7), Vec3::ZERO);
    let radiance = 20000.0 * (0.02 / size).powi(2);
    let lamp = b.material("lamp", Vec3::splat(0.5), Vec3::splat(radiance));
    let v = Vec3::new;
    let (lo, hi) = (v(0.0, 0.0, 0.0), v(4.0, 2.5, 4.0));
    box_faces(&mut b, lo, hi, 0.5 * (lo + hi), &[]);
    // A 30 cm cube on the floor beside the lamp: a concave corner with the
    // floor and the near walls.
    let (x0, z0, s) = (0.4f32, 0.1f32, 0.3f32);
    b.block(
        [
            v(x0, 0.0, z0),
            v(x0 + s, 0.0, z0),
            v(x0 + s, 0.0, z0 + s),
            v(x0, 0.0, z0 + s),
        ],
        [
            v(x0, s, z0),
            v(x0 + s, s, z0),
            v(x0 + s, s, z0 + s),
            v(x0, s, z0 + s),
        ],
    );
    let room = b.finish_mesh(white);
    lamp_facing_down(&mut b, v(0.15, 0.3, 0.15), 0.5 * size);
    let light = b.finish_mesh(lamp);
    // From the room's far corner, looking at the lamp's corner.
    let eye = v(2.2, 1.4, 2.2);
    let at = v(0.3, 0.2, 0.3);
    let f = (at - eye).normalize();
    let yaw = (-f.x).atan2(-f.z);
    let pitch = f.y.asin();
    let roots = vec![
        b.node(json!({ "name": "room", "mesh": room })),
        b.node(json!({ "name": "lamp", "mesh": light })),
        b.camera(
            60f32.to_radians(),
            eye,
            Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch),
        ),
    ];
    b.finish(&roots)
}
