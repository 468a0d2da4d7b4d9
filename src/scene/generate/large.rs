//! Large procedural scenes for the visibility stage's scaling (issue 14):
//! generated at load time, not committed (they are megabytes of glTF).

use super::Builder;
use super::bias::{box_faces, lamp_facing_down};
use glam::{Quat, Vec3};
use serde_json::json;

/// A camera at `eye` looking at `at`.
fn look(b: &mut Builder, yfov_deg: f32, eye: Vec3, at: Vec3) -> usize {
    let f = (at - eye).normalize();
    let yaw = (-f.x).atan2(-f.z);
    let pitch = f.y.asin();
    b.camera(
        yfov_deg.to_radians(),
        eye,
        Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch),
    )
}

/// A vertical cylinder's side, `segments` around and `rings` up.
fn column(b: &mut Builder, base: Vec3, radius: f32, height: f32, segments: u32, rings: u32) {
    let at = |s: u32, r: u32| {
        let a = std::f32::consts::TAU * s as f32 / segments as f32;
        base + Vec3::new(
            radius * a.cos(),
            height * r as f32 / rings as f32,
            radius * a.sin(),
        )
    };
    for r in 0..rings {
        for s in 0..segments {
            let q = [at(s, r), at(s + 1, r), at(s + 1, r + 1), at(s, r + 1)];
            let c = (q[0] + q[2]) * 0.5;
            // Face away from the axis.
            let out = c + (c - Vec3::new(base.x, c.y, base.z));
            b.quad(q, out);
        }
    }
}

/// An axis-aligned block from `lo` to `hi` (top and four sides).
pub(super) fn cuboid(b: &mut Builder, lo: Vec3, hi: Vec3) {
    let v = Vec3::new;
    b.block(
        [
            v(lo.x, lo.y, lo.z),
            v(hi.x, lo.y, lo.z),
            v(hi.x, lo.y, hi.z),
            v(lo.x, lo.y, hi.z),
        ],
        [
            v(lo.x, hi.y, lo.z),
            v(hi.x, hi.y, lo.z),
            v(hi.x, hi.y, hi.z),
            v(lo.x, hi.y, hi.z),
        ],
    );
}

/// Built-in `hall` (100 380 triangles): a 24 × 8 × 14 m hall with two
/// rows of eight finely tessellated columns (6144 triangles each), a 6 × 3 m
/// skylight of radiance 12 under louvres that stripe its light across the
/// floor, and two walls of shelves with 180 small boxes.
pub fn hall() -> String {
    hall_with(96, 32, 30)
}

/// Built-in `hall_coarse` (about 10³ triangles): [`hall`] with 8-sided
/// columns and 5 boxes a shelf board, for the scaling measurements.
pub fn hall_coarse() -> String {
    hall_with(8, 1, 5)
}

/// The hall with columns of `segments` × `rings` quads and `boxes` per board.
fn hall_with(segments: u32, rings: u32, boxes: u32) -> String {
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.7), Vec3::ZERO);
    let stone = b.material("stone", Vec3::new(0.6, 0.55, 0.45), Vec3::ZERO);
    let wood = b.material("wood", Vec3::new(0.5, 0.3, 0.15), Vec3::ZERO);
    let sky = b.material("skylight", Vec3::splat(0.8), Vec3::splat(12.0));
    let v = Vec3::new;
    let (lo, hi) = (v(0.0, 0.0, 0.0), v(24.0, 8.0, 14.0));
    box_faces(&mut b, lo, hi, 0.5 * (lo + hi), &[]);
    // Louvres: 20 slats 2 cm thick and 25 cm deep under the skylight.
    for i in 0..20 {
        let x = 9.0 + 0.3 * i as f32 + 0.14;
        cuboid(&mut b, v(x, 7.5, 5.5), v(x + 0.02, 7.75, 8.5));
    }
    let room = b.finish_mesh(white);
    for row in [4.0f32, 10.0] {
        for i in 0..8 {
            let x = 2.5 + 2.7 * i as f32;
            column(&mut b, v(x, 0.0, row), 0.35, 8.0, segments, rings);
        }
    }
    let columns = b.finish_mesh(stone);
    // Shelves along the two long walls: three boards, 30 boxes on each.
    for (z0, z1) in [(0.05f32, 0.55f32), (13.45, 13.95)] {
        for level in 0..3 {
            let y = 0.5 + 0.7 * level as f32;
            cuboid(&mut b, v(3.0, y, z0), v(21.0, y + 0.04, z1));
            for k in 0..boxes {
                let x = 3.2 + 18.0 / boxes as f32 * k as f32;
                let (w, h) = (
                    0.15 + 0.1 * ((k * 7 + level) % 3) as f32,
                    0.1 + 0.08 * ((k * 5 + level) % 4) as f32,
                );
                cuboid(
                    &mut b,
                    v(x, y + 0.04, z0 + 0.1),
                    v(x + w, y + 0.04 + h, z0 + 0.1 + w),
                );
            }
        }
    }
    let shelves = b.finish_mesh(wood);
    // The 6 × 3 m skylight: two 3 m squares side by side.
    lamp_facing_down(&mut b, v(10.5, 7.99, 7.0), 1.5);
    lamp_facing_down(&mut b, v(13.5, 7.99, 7.0), 1.5);
    let light = b.finish_mesh(sky);
    let camera = look(&mut b, 65.0, v(1.5, 2.5, 7.0), v(14.0, 1.5, 7.0));
    let roots = vec![
        b.node(json!({ "name": "hall", "mesh": room })),
        b.node(json!({ "name": "columns", "mesh": columns })),
        b.node(json!({ "name": "shelves", "mesh": shelves })),
        b.node(json!({ "name": "skylight", "mesh": light })),
        camera,
    ];
    b.finish(&roots)
}

/// Built-in `terrain` (about 10⁶ triangles): a 200 × 200 m displaced
/// heightfield of 708² vertices, lit by a 120 m square emitter of radiance
/// 5 facing down 60 m above it, seen from a hill.
pub fn terrain() -> String {
    let mut b = Builder::default();
    let ground = b.material("ground", Vec3::new(0.45, 0.4, 0.3), Vec3::ZERO);
    let sky = b.material("sky panel", Vec3::splat(0.8), Vec3::splat(5.0));
    let n = 708u32;
    let size = 200.0f32;
    let height = |x: f32, z: f32| {
        let (u, w) = (x / size * 6.0, z / size * 6.0);
        8.0 * (u.sin() * w.cos())
            + 3.0 * ((2.3 * u + 1.1).sin() * (1.7 * w).sin())
            + 0.8 * ((7.1 * u).sin() + (6.3 * w + 0.5).cos())
    };
    let at = |i: u32, j: u32| {
        let (x, z) = (
            size * i as f32 / (n - 1) as f32 - 0.5 * size,
            size * j as f32 / (n - 1) as f32 - 0.5 * size,
        );
        Vec3::new(x, height(x, z), z)
    };
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            let c = (q[0] + q[2]) * 0.5;
            b.quad(q, c + Vec3::Y);
        }
    }
    let land = b.finish_mesh(ground);
    lamp_facing_down(&mut b, Vec3::new(0.0, 60.0, 0.0), 60.0);
    let light = b.finish_mesh(sky);
    let camera = look(
        &mut b,
        60.0,
        Vec3::new(-60.0, 25.0, -60.0),
        Vec3::new(0.0, 0.0, 0.0),
    );
    let roots = vec![
        b.node(json!({ "name": "terrain", "mesh": land })),
        b.node(json!({ "name": "sky panel", "mesh": light })),
        camera,
    ];
    b.finish(&roots)
}

/// Built-in `louvres` (324 triangles): a closed 8 × 3.5 × 6 m room
/// lit only by a 2 × 2 m skylight (radiance 40) in a light well, under 14
/// tilted louvre slats 2 mm thick that overlap seen from straight below,
/// with four 16-sided columns. Light reaches the room between the slats at
/// a slant and off their faces: a scene of thin occluders where the
/// imperfect maps leak without bound and exact visibility must hold.
pub fn louvres() -> String {
    louvres_with(0.002, 16)
}

/// [`louvres`] with slats `thickness` m thick and columns of `segments`.
pub fn louvres_with(thickness: f32, segments: u32) -> String {
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.7), Vec3::ZERO);
    let stone = b.material("stone", Vec3::new(0.6, 0.55, 0.45), Vec3::ZERO);
    let sky = b.material("skylight", Vec3::splat(0.8), Vec3::splat(40.0));
    let v = Vec3::new;
    let (lo, hi) = (v(0.0, 0.0, 0.0), v(8.0, 3.5, 6.0));
    // The ceiling has a 2 × 2 m hole over the well; the rest of it in four
    // pieces around the hole.
    box_faces(&mut b, lo, hi, 0.5 * (lo + hi), &[(1, true)]);
    let (x0, x1, z0, z1) = (3.0f32, 5.0f32, 2.0f32, 4.0f32);
    let ceiling = |b: &mut Builder, xa: f32, xb: f32, za: f32, zb: f32| {
        let q = [
            v(xa, hi.y, za),
            v(xb, hi.y, za),
            v(xb, hi.y, zb),
            v(xa, hi.y, zb),
        ];
        b.quad(q, v(0.5 * (xa + xb), 0.0, 0.5 * (za + zb)));
    };
    ceiling(&mut b, lo.x, x0, lo.z, hi.z);
    ceiling(&mut b, x1, hi.x, lo.z, hi.z);
    ceiling(&mut b, x0, x1, lo.z, z0);
    ceiling(&mut b, x0, x1, z1, hi.z);
    // The well: 1 m high, walls facing in, the skylight its top.
    let top = hi.y + 1.0;
    let well = v(0.5 * (x0 + x1), hi.y + 0.5, 0.5 * (z0 + z1));
    for (a, c) in [
        (v(x0, hi.y, z0), v(x1, top, z0)),
        (v(x0, hi.y, z1), v(x1, top, z1)),
    ] {
        b.quad([a, v(c.x, a.y, a.z), c, v(a.x, c.y, c.z)], well);
    }
    for (a, c) in [
        (v(x0, hi.y, z0), v(x0, top, z1)),
        (v(x1, hi.y, z0), v(x1, top, z1)),
    ] {
        b.quad([a, v(a.x, a.y, c.z), c, v(a.x, c.y, a.z)], well);
    }
    // Slats: 14 across x, each 25 cm wide, tilted 45° about z, 15 cm apart
    // (so that they overlap by 2.7 cm seen from below), just under the hole.
    let (width, gap, tilt) = (0.25f32, 0.15f32, std::f32::consts::FRAC_PI_4);
    let across = Vec3::new(tilt.cos(), tilt.sin(), 0.0) * (0.5 * width);
    let normal = Vec3::new(-tilt.sin(), tilt.cos(), 0.0) * (0.5 * thickness);
    for i in 0..14 {
        let c = v(x0 - 0.05 + gap * i as f32, hi.y - 0.12, 0.0);
        let corner = |s: f32, t: f32, z: f32| c + across * s + normal * t + Vec3::Z * z;
        let face = |t: f32| {
            [
                corner(-1.0, t, z0 - 0.05),
                corner(1.0, t, z0 - 0.05),
                corner(1.0, t, z1 + 0.05),
                corner(-1.0, t, z1 + 0.05),
            ]
        };
        let bottom = face(-1.0);
        b.block(bottom, face(1.0));
        b.quad(bottom, c + across * 0.0 - normal * 4.0 + Vec3::Z * 3.0);
    }
    let room = b.finish_mesh(white);
    for (x, z) in [(1.5f32, 1.5f32), (6.5, 1.5), (1.5, 4.5), (6.5, 4.5)] {
        column(&mut b, v(x, 0.0, z), 0.12, hi.y, segments, 1);
    }
    let columns = b.finish_mesh(stone);
    lamp_facing_down(&mut b, v(4.0, top, 3.0), 1.0);
    let light = b.finish_mesh(sky);
    let camera = look(&mut b, 70.0, v(0.6, 1.6, 3.0), v(5.0, 0.6, 3.0));
    let roots = vec![
        b.node(json!({ "name": "room", "mesh": room })),
        b.node(json!({ "name": "columns", "mesh": columns })),
        b.node(json!({ "name": "skylight", "mesh": light })),
        camera,
    ];
    b.finish(&roots)
}
