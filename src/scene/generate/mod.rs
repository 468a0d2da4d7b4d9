//! The built-in scenes, written as glTF so that they travel the same loader
//! as any user file. `cargo run --example make_scenes` writes them to
//! `scenes/`; a test checks that the committed files match this code.

mod bias;
pub mod family;
mod large;
mod rooms;

pub use bias::{corridor, lamp_in_corner, tiny_lamp};
pub use large::{hall, hall_coarse, louvres, louvres_with, terrain};
pub use rooms::{cove_room, sunlit_room, two_rooms, two_rooms_door};

use base64::Engine;
use glam::{Quat, Vec3};
use serde_json::{Value, json};

/// Names of the built-in scenes.
pub const BUILTIN: &[&str] = &[
    "cornell_box",
    "cornell_box_animated",
    "cornell_room",
    "furnace",
    "two_rooms",
    "corridor",
    "tiny_lamp",
];

/// Built-in scenes generated when loaded, not committed: `hall` (about 10⁵
/// triangles) and `terrain` (about 10⁶), with `hall_coarse` (about 10³)
/// beside them for the scaling measurements, `louvres`, the thin-occluder
/// case of the visibility tests, and `sunlit_room`, a room lit by the
/// default sky and sun through a window with blinds, and `cove_room`, a
/// room lit only by an LED strip hidden in a cove.
pub const GENERATED: &[&str] = &[
    "hall_coarse",
    "hall",
    "terrain",
    "louvres",
    "sunlit_room",
    "cove_room",
];

/// The glTF text of a built-in scene.
pub fn builtin(name: &str) -> Option<String> {
    match name {
        "cornell_box" => Some(cornell_box(false, false)),
        "cornell_box_animated" => Some(cornell_box(true, false)),
        "cornell_room" => Some(cornell_room()),
        "furnace" => Some(furnace(0.5, 1.0)),
        "two_rooms" => Some(two_rooms_door()),
        "corridor" => Some(corridor()),
        "tiny_lamp" => Some(tiny_lamp()),
        "hall" => Some(hall()),
        "hall_coarse" => Some(hall_coarse()),
        "terrain" => Some(terrain()),
        "louvres" => Some(louvres()),
        "sunlit_room" => Some(sunlit_room()),
        "cove_room" => Some(cove_room()),
        _ => None,
    }
}

/// Emitted radiance of the Cornell box light (W·sr⁻¹·m⁻²).
pub const CORNELL_LIGHT: Vec3 = Vec3::new(17.0, 12.0, 4.0);

/// A glTF document under construction, with one embedded buffer.
#[derive(Default)]
pub struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
    channels: Vec<Value>,
    samplers: Vec<Value>,
    /// Triangles of the mesh being built.
    pos: Vec<Vec3>,
    nrm: Vec<Vec3>,
    /// Their TEXCOORD_0 and COLOR_0, if any quad of the mesh has them.
    uv: Vec<[f32; 2]>,
    col: Vec<[f32; 4]>,
    images: Vec<Value>,
    textures: Vec<Value>,
    samplers_tex: Vec<Value>,
}

impl Builder {
    fn push_data(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view =
            json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    fn accessor_vec3(&mut self, v: &[Vec3], target: Option<u32>) -> usize {
        let view = self.push_data(bytemuck::cast_slice(v), target);
        let lo = v.iter().fold(Vec3::INFINITY, |a, &b| a.min(b));
        let hi = v.iter().fold(Vec3::NEG_INFINITY, |a, &b| a.max(b));
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array(),
        }));
        self.accessors.len() - 1
    }

    fn accessor_scalar(&mut self, v: &[f32]) -> usize {
        let view = self.push_data(bytemuck::cast_slice(v), None);
        let lo = v.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": v.len(), "type": "SCALAR",
            "min": [lo], "max": [hi],
        }));
        self.accessors.len() - 1
    }

    /// A Lambertian material; `emission` may exceed 1 (it is split into
    /// emissiveFactor × KHR_materials_emissive_strength).
    pub fn material(&mut self, name: &str, albedo: Vec3, emission: Vec3) -> usize {
        let mut m = json!({
            "name": name,
            "pbrMetallicRoughness": { "baseColorFactor": [albedo.x, albedo.y, albedo.z, 1.0],
                                      "metallicFactor": 0.0, "roughnessFactor": 1.0 },
        });
        let strength = emission.max_element();
        if strength > 0.0 {
            m["emissiveFactor"] = json!((emission / strength).to_array());
            if strength != 1.0 {
                m["extensions"] =
                    json!({ "KHR_materials_emissive_strength": { "emissiveStrength": strength } });
            }
        }
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Adds a planar quad (a, b, c, d in order around its edge), oriented so
    /// that its front faces the point `towards`.
    pub fn quad(&mut self, q: [Vec3; 4], towards: Vec3) {
        // Newell's normal: robust when one of the two triangles is degenerate.
        let newell = |q: &[Vec3; 4]| (0..4).map(|i| q[i].cross(q[(i + 1) % 4])).sum::<Vec3>();
        let c = q.iter().sum::<Vec3>() / 4.0;
        let q = if newell(&q).dot(towards - c) < 0.0 {
            [q[3], q[2], q[1], q[0]]
        } else {
            q
        };
        let n = newell(&q).normalize();
        for t in [[0, 1, 2], [0, 2, 3]] {
            for i in t {
                self.pos.push(q[i]);
                self.nrm.push(n);
            }
        }
    }

    /// A quad as [`Builder::quad`] with texture coordinates and vertex
    /// colours at its corners (in the order given).
    pub fn quad_with(
        &mut self,
        q: [Vec3; 4],
        towards: Vec3,
        uv: [[f32; 2]; 4],
        col: [[f32; 4]; 4],
    ) {
        let newell = |q: &[Vec3; 4]| (0..4).map(|i| q[i].cross(q[(i + 1) % 4])).sum::<Vec3>();
        let c = q.iter().sum::<Vec3>() / 4.0;
        let order = if newell(&q).dot(towards - c) < 0.0 {
            [3, 2, 1, 0]
        } else {
            [0, 1, 2, 3]
        };
        self.uv.resize(self.pos.len(), [0.0; 2]);
        self.col.resize(self.pos.len(), [1.0; 4]);
        self.quad(order.map(|i| q[i]), towards);
        for t in [[0, 1, 2], [0, 2, 3]] {
            for i in t {
                self.uv.push(uv[order[i]]);
                self.col.push(col[order[i]]);
            }
        }
    }

    /// An embedded PNG texture (nearest-neighbour sampling if `nearest`);
    /// returns its texture index.
    pub fn png_texture(&mut self, img: &image::RgbaImage, nearest: bool) -> usize {
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .expect("encoding a PNG in memory succeeds");
        let uri = format!(
            "data:image/png;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&png)
        );
        self.images.push(json!({ "uri": uri }));
        let filter = if nearest { 9728 } else { 9729 };
        self.samplers_tex
            .push(json!({ "magFilter": filter, "minFilter": filter }));
        self.textures.push(
            json!({ "source": self.images.len() - 1, "sampler": self.samplers_tex.len() - 1 }),
        );
        self.textures.len() - 1
    }

    /// A material given as glTF JSON.
    pub fn raw_material(&mut self, m: Value) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// A horizontal square of half-size `half` centred on the y axis at
    /// height `y`, facing `towards`.
    pub fn square(&mut self, half: f32, y: f32, towards: Vec3) {
        let (h, y) = (half, y);
        self.quad(
            [
                Vec3::new(-h, y, -h),
                Vec3::new(h, y, -h),
                Vec3::new(h, y, h),
                Vec3::new(-h, y, h),
            ],
            towards,
        );
    }

    /// An axis-free box given by its 8 corners: bottom face a..d, top e..h,
    /// each counter-clockwise; faces point away from the centre.
    pub fn block(&mut self, bottom: [Vec3; 4], top: [Vec3; 4]) {
        let c = (bottom.iter().sum::<Vec3>() + top.iter().sum::<Vec3>()) / 8.0;
        let away = |f: [Vec3; 4]| 2.0 * (f.iter().sum::<Vec3>() / 4.0) - c;
        self.quad(top, away(top));
        for i in 0..4 {
            let j = (i + 1) % 4;
            let f = [bottom[i], bottom[j], top[j], top[i]];
            self.quad(f, away(f));
        }
    }

    /// Turns the quads added since the last call into a mesh.
    pub fn finish_mesh(&mut self, material: usize) -> usize {
        let (pos, nrm) = (std::mem::take(&mut self.pos), std::mem::take(&mut self.nrm));
        let (mut uv, mut col) = (std::mem::take(&mut self.uv), std::mem::take(&mut self.col));
        let p = self.accessor_vec3(&pos, Some(34962));
        let n = self.accessor_vec3(&nrm, Some(34962));
        let mut attributes = json!({ "POSITION": p, "NORMAL": n });
        if !uv.is_empty() {
            uv.resize(pos.len(), [0.0; 2]);
            col.resize(pos.len(), [1.0; 4]);
            let view = self.push_data(bytemuck::cast_slice(&uv), Some(34962));
            self.accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": uv.len(), "type": "VEC2" }));
            attributes["TEXCOORD_0"] = json!(self.accessors.len() - 1);
            let view = self.push_data(bytemuck::cast_slice(&col), Some(34962));
            self.accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": col.len(), "type": "VEC4" }));
            attributes["COLOR_0"] = json!(self.accessors.len() - 1);
        }
        self.meshes
            .push(json!({ "primitives": [{ "attributes": attributes, "material": material }] }));
        self.meshes.len() - 1
    }

    pub fn node(&mut self, node: Value) -> usize {
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    pub fn camera(&mut self, yfov: f32, position: Vec3, rotation: Quat) -> usize {
        self.cameras
            .push(json!({ "type": "perspective", "perspective": { "yfov": yfov, "znear": 0.01 } }));
        let c = self.cameras.len() - 1;
        self.node(json!({ "camera": c, "translation": position.to_array(), "rotation": rotation.to_array() }))
    }

    /// A KHR_lights_punctual light; returns its index (attach it to a node).
    pub fn light(&mut self, light: Value) -> usize {
        self.lights.push(light);
        self.lights.len() - 1
    }

    /// A linear translation track for `node`.
    pub fn translate(&mut self, node: usize, times: &[f32], values: &[Vec3]) {
        let input = self.accessor_scalar(times);
        let output = self.accessor_vec3(values, None);
        self.samplers
            .push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
        self.channels.push(json!({ "sampler": self.samplers.len() - 1, "target": { "node": node, "path": "translation" } }));
    }

    pub fn finish(self, roots: &[usize]) -> String {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": "bounce scene generator (src/scene/generate.rs)" },
            "scene": 0,
            "scenes": [{ "nodes": roots }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{ "byteLength": self.bin.len(), "uri": uri }],
        });
        let mut used = vec![];
        if self.materials.iter().any(|m| m.get("extensions").is_some()) {
            used.push("KHR_materials_emissive_strength");
        }
        if !self.cameras.is_empty() {
            doc["cameras"] = json!(self.cameras);
        }
        if !self.textures.is_empty() {
            doc["images"] = json!(self.images);
            doc["samplers"] = json!(self.samplers_tex);
            doc["textures"] = json!(self.textures);
        }
        if !self.lights.is_empty() {
            doc["extensions"] = json!({ "KHR_lights_punctual": { "lights": self.lights } });
            used.push("KHR_lights_punctual");
        }
        if !self.channels.is_empty() {
            doc["animations"] =
                json!([{ "name": "motion", "channels": self.channels, "samplers": self.samplers }]);
        }
        if !used.is_empty() {
            doc["extensionsUsed"] = json!(used);
        }
        let mut s = serde_json::to_string_pretty(&doc).expect("JSON values always serialise");
        s.push('\n');
        s
    }
}

fn mm(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z) * 0.001
}

/// The Cornell box from Cornell's published measurements (in millimetres,
/// converted to metres), with the light 0.1 mm below the ceiling. Albedos and
/// light radiance are the common RGB fit. `closed` adds a front wall (used by
/// the watertightness test); `animated` moves the light and the short block.
pub fn cornell_box(animated: bool, closed: bool) -> String {
    cornell_box_moving(
        Motion {
            light: animated,
            block: animated,
        },
        closed,
    )
}

/// What moves in the animated Cornell box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Motion {
    pub light: bool,
    pub block: bool,
}

/// The Cornell box with the light and/or the short block moving along their
/// paths (4 s, linear): the flicker tests move one thing at a time.
pub fn cornell_box_moving(motion: Motion, closed: bool) -> String {
    cornell_scaled(motion, closed, 1.0)
}

/// Speed of the light in [`cornell_room`], m/s: 4.4 cm a frame at 12 fps,
/// 1 % of the room's width.
pub const ROOM_LIGHT_SPEED: f32 = 0.53;

/// The Cornell box scaled to a room 4.4 m across (×8), whose ceiling light
/// sweeps along x at [`ROOM_LIGHT_SPEED`] (out 1.06 m in 2 s and back): the
/// hard moving-light flicker case.
pub fn cornell_room() -> String {
    cornell_scaled(
        Motion {
            light: true,
            block: false,
        },
        false,
        8.0,
    )
}

/// The Cornell box at `scale` times its size; at scale 1 the light follows
/// its 4 s loop, at any other scale it sweeps along x at [`ROOM_LIGHT_SPEED`].
fn cornell_scaled(motion: Motion, closed: bool, scale: f32) -> String {
    let mm = |x: f32, y: f32, z: f32| mm(x, y, z) * scale;
    let mut b = Builder::default();
    let white = b.material("white", Vec3::new(0.725, 0.71, 0.68), Vec3::ZERO);
    let red = b.material("red", Vec3::new(0.63, 0.065, 0.05), Vec3::ZERO);
    let green = b.material("green", Vec3::new(0.14, 0.45, 0.091), Vec3::ZERO);
    let light = b.material("light", Vec3::splat(0.78), CORNELL_LIGHT);
    let inside = mm(278.0, 274.4, 279.6);

    // floor, ceiling, back wall (white)
    b.quad(
        [
            mm(552.8, 0.0, 0.0),
            mm(0.0, 0.0, 0.0),
            mm(0.0, 0.0, 559.2),
            mm(549.6, 0.0, 559.2),
        ],
        inside,
    );
    b.quad(
        [
            mm(556.0, 548.8, 0.0),
            mm(556.0, 548.8, 559.2),
            mm(0.0, 548.8, 559.2),
            mm(0.0, 548.8, 0.0),
        ],
        inside,
    );
    b.quad(
        [
            mm(549.6, 0.0, 559.2),
            mm(0.0, 0.0, 559.2),
            mm(0.0, 548.8, 559.2),
            mm(556.0, 548.8, 559.2),
        ],
        inside,
    );
    if closed {
        b.quad(
            [
                mm(552.8, 0.0, 0.0),
                mm(0.0, 0.0, 0.0),
                mm(0.0, 548.8, 0.0),
                mm(556.0, 548.8, 0.0),
            ],
            inside,
        );
    }
    let walls = b.finish_mesh(white);
    b.quad(
        [
            mm(552.8, 0.0, 0.0),
            mm(549.6, 0.0, 559.2),
            mm(556.0, 548.8, 559.2),
            mm(556.0, 548.8, 0.0),
        ],
        inside,
    );
    let red_wall = b.finish_mesh(red);
    b.quad(
        [
            mm(0.0, 0.0, 559.2),
            mm(0.0, 0.0, 0.0),
            mm(0.0, 548.8, 0.0),
            mm(0.0, 548.8, 559.2),
        ],
        inside,
    );
    let green_wall = b.finish_mesh(green);
    let y = 548.7;
    b.quad(
        [
            mm(343.0, y, 227.0),
            mm(343.0, y, 332.0),
            mm(213.0, y, 332.0),
            mm(213.0, y, 227.0),
        ],
        mm(278.0, 0.0, 279.5),
    );
    let lamp = b.finish_mesh(light);
    let short = |y: f32| {
        [
            mm(130.0, y, 65.0),
            mm(82.0, y, 225.0),
            mm(240.0, y, 272.0),
            mm(290.0, y, 114.0),
        ]
    };
    b.block(short(0.0), short(165.0));
    let short_block = b.finish_mesh(white);
    let tall = |y: f32| {
        [
            mm(423.0, y, 247.0),
            mm(265.0, y, 296.0),
            mm(314.0, y, 456.0),
            mm(472.0, y, 406.0),
        ]
    };
    b.block(tall(0.0), tall(330.0));
    let tall_block = b.finish_mesh(white);

    let mut roots = vec![];
    for (name, mesh) in [
        ("walls", walls),
        ("red wall", red_wall),
        ("green wall", green_wall),
        ("tall block", tall_block),
    ] {
        roots.push(b.node(json!({ "name": name, "mesh": mesh })));
    }
    let lamp_node = b.node(json!({ "name": "light", "mesh": lamp }));
    let short_node = b.node(json!({ "name": "short block", "mesh": short_block }));
    roots.extend([lamp_node, short_node]);
    // Camera: film 25 mm × 25 mm at focal length 35 mm, looking down +z.
    let yfov = 2.0 * (12.5f32 / 35.0).atan();
    roots.push(b.camera(
        yfov,
        mm(278.0, 273.0, -800.0),
        Quat::from_rotation_y(std::f32::consts::PI),
    ));
    let times = [0.0, 1.0, 2.0, 3.0, 4.0];
    if motion.light && scale != 1.0 {
        let out = ROOM_LIGHT_SPEED * 2.0;
        let path = [Vec3::ZERO, Vec3::new(out, 0.0, 0.0), Vec3::ZERO];
        b.translate(lamp_node, &[0.0, 2.0, 4.0], &path);
    } else if motion.light {
        let light_path = [
            (0.0, 0.0),
            (110.0, 0.0),
            (0.0, -90.0),
            (-110.0, 0.0),
            (0.0, 0.0),
        ];
        b.translate(lamp_node, &times, &light_path.map(|(x, z)| mm(x, 0.0, z)));
    }
    if motion.block {
        let block_path = [
            (0.0, 0.0),
            (-60.0, -40.0),
            (0.0, -50.0),
            (40.0, -50.0),
            (0.0, 0.0),
        ];
        b.translate(short_node, &times, &block_path.map(|(x, z)| mm(x, 0.0, z)));
    }
    b.finish(&roots)
}

/// A closed cube [-1, 1]³ whose inner faces all have albedo `rho` and emit
/// `emission` (≤ 1). The radiance everywhere inside is `emission / (1 − rho)`.
pub fn furnace(rho: f32, emission: f32) -> String {
    furnace_tiled(rho, emission, 1)
}

/// `furnace` with each face cut into `tiles` × `tiles` quads (12 tiles²
/// triangles): many small triangles, as clustering needs.
pub fn furnace_tiled(rho: f32, emission: f32, tiles: u32) -> String {
    let mut b = Builder::default();
    let m = b.material("furnace", Vec3::splat(rho), Vec3::splat(emission));
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let step = 2.0 / tiles as f32;
    for axis in 0..3 {
        for s in [-1.0f32, 1.0] {
            let f = |u: f32, v: f32| {
                let mut p = [0.0; 3];
                p[axis] = s;
                p[(axis + 1) % 3] = u;
                p[(axis + 2) % 3] = v;
                c(p[0], p[1], p[2])
            };
            for i in 0..tiles {
                for j in 0..tiles {
                    let (u0, v0) = (-1.0 + i as f32 * step, -1.0 + j as f32 * step);
                    let (u1, v1) = (u0 + step, v0 + step);
                    b.quad([f(u0, v0), f(u1, v0), f(u1, v1), f(u0, v1)], Vec3::ZERO);
                }
            }
        }
    }
    let mesh = b.finish_mesh(m);
    let box_node = b.node(json!({ "name": "furnace", "mesh": mesh }));
    let cam = b.camera(60f32.to_radians(), Vec3::new(0.0, 0.0, 0.5), Quat::IDENTITY);
    b.finish(&[box_node, cam])
}
