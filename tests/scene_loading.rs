//! The glTF loader on Khronos' samples, on the built-in scenes, and on bad input.

mod common;

use base64::Engine;
use bounce::scene::generate::{self, Builder};
use bounce::scene::{LoadError, load_bytes, load_file, open};
use common::*;
use glam::{Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

fn sample(name: &str) -> bounce::scene::Scene {
    load_file(&samples_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_khronos_sample_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(samples_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "gltf") {
            let s = load_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let w = s.world(0.0);
            assert!(!w.triangles.is_empty(), "{}", path.display());
            assert!(w.triangles.iter().flatten().all(|v| v.is_finite()));
            n += 1;
        }
    }
    assert!(n >= 11, "found only {n} samples");
}

#[test]
fn sample_contents() {
    assert_eq!(sample("Box.gltf").world(0.0).triangles.len(), 12);
    assert_eq!(
        sample("TriangleWithoutIndices.gltf")
            .world(0.0)
            .triangles
            .len(),
        1
    );
    // UNSIGNED_BYTE indices, five meshes of two triangles.
    assert_eq!(
        sample("TextureCoordinateTest.gltf")
            .world(0.0)
            .triangles
            .len(),
        10
    );
    // 12,636 indices, with the root matrix's 0.01 scale applied.
    let duck = sample("Duck.gltf");
    let w = duck.world(0.0);
    assert_eq!(w.triangles.len(), 4212);
    assert_eq!(w.cameras.len(), 1);
    assert_eq!(duck.textures.len(), 1);
    let extent = w.bounds.1 - w.bounds.0;
    assert!(
        extent.max_element() > 1.0 && extent.max_element() < 3.0,
        "{extent}"
    );
    // Default scene 1 is the square (two triangles), not the triangle.
    let ms = sample("MultipleScenes.gltf");
    assert_eq!(ms.world(0.0).triangles.len(), 2);
    assert!(ms.report.notes.iter().any(|n| n.contains("using scene 1")));
}

#[test]
fn unsupported_features_are_reported_once_each() {
    let skin = sample("SimpleSkin.gltf");
    assert!(skin.report.ignored.contains_key("skins"));
    let morph = sample("SimpleMorph.gltf");
    assert!(morph.report.ignored.contains_key("morph targets"));
    assert!(morph.report.ignored.contains_key("morph-target animation"));
    assert!(
        morph
            .report
            .notes
            .iter()
            .any(|n| n.contains("no default scene"))
    );
    let line = morph.report.ignored_line().unwrap();
    assert_eq!(line.lines().count(), 1);
    let cams = sample("Cameras.gltf");
    assert_eq!(cams.report.ignored.get("orthographic cameras"), Some(&1));
    assert_eq!(cams.world(0.0).cameras.len(), 1);
}

#[test]
fn base_colour_texture_is_decoded_to_linear() {
    let s = sample("BoxTextured.gltf");
    let w = s.world(0.0);
    let tex = &s.textures[0];
    assert!(tex.width > 0);
    // The material's albedo comes through the texture.
    let m = w.material(0);
    assert!(m.albedo_texture.is_some());
    // Linear values: the texture's mean is below its sRGB-encoded mean.
    let enc = tex
        .texels
        .iter()
        .map(|t| bounce::frame::linear_to_srgb(t.x))
        .sum::<f32>();
    let lin = tex.texels.iter().map(|t| t.x).sum::<f32>();
    assert!(lin < enc);
}

#[test]
fn node_animation_is_sampled_on_one_clock() {
    let s = sample("BoxAnimated.gltf");
    assert!(s.is_animated());
    // Channels end at 2.5 s and about 3.708 s; the scene lasts as long as the longest.
    assert!((s.duration() - 3.708).abs() < 1e-2, "{}", s.duration());
    let a = s.world(0.0).triangles;
    let b = s.world(1.0).triangles;
    let c = s.world(100.0).triangles;
    assert_eq!(a.len(), b.len());
    assert_ne!(a, b);
    // After the end every channel holds its last value.
    assert_eq!(c, s.world(s.duration()).triangles);

    let tri = sample("AnimatedTriangle.gltf");
    assert_ne!(tri.world(0.0).triangles, tri.world(0.25).triangles);
    // No material: the glTF default (white, not emissive) is used.
    assert_eq!(tri.world(0.0).material(0).albedo, Vec3::ONE);
}

/// The small generated scenes (the two large ones have their own tests in
/// tests/visibility.rs and benches) load with nothing ignored.
#[test]
fn small_generated_scenes_load_cleanly() {
    for name in generate::GENERATED {
        if matches!(*name, "hall" | "terrain") {
            continue;
        }
        let s = open(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            s.report.ignored.is_empty(),
            "{name}: {:?}",
            s.report.ignored
        );
        assert!(!s.world(0.0).triangles.is_empty(), "{name}");
    }
}

#[test]
fn built_in_scenes_match_the_committed_files() {
    for name in generate::BUILTIN {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(format!("{name}.gltf"));
        let committed =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(
            committed,
            generate::builtin(name).unwrap(),
            "{name}: scenes/ is stale; run `cargo run --example make_scenes`"
        );
        let s = open(name).unwrap();
        assert!(
            s.report.ignored.is_empty(),
            "{name}: {:?}",
            s.report.ignored
        );
    }
}

#[test]
fn cornell_box_model() {
    let s = open("cornell_box").unwrap();
    let w = s.world(0.0);
    assert_eq!(w.triangles.len(), 2 * (5 + 1 + 5 + 5));
    assert_eq!(w.cameras.len(), 1);
    let cam = w.cameras[0];
    assert!((cam.forward - Vec3::Z).length() < 1e-5, "{}", cam.forward);
    let emissive: Vec<usize> = (0..w.triangles.len())
        .filter(|&t| w.material(t).is_emissive())
        .collect();
    assert_eq!(emissive.len(), 2);
    for t in emissive {
        // The light faces down.
        let n = bounce::trace::geometric_normal(&w.triangles[t]);
        assert!(n.y < -0.99);
        assert_eq!(w.emission(t, glam::Vec2::ZERO), generate::CORNELL_LIGHT);
    }
    let anim = open("cornell_box_animated").unwrap();
    assert!(anim.duration() > 2.0);
    let (a, b) = (anim.world(0.0), anim.world(1.5));
    let moved = a
        .triangles
        .iter()
        .zip(&b.triangles)
        .filter(|(x, y)| x != y)
        .count();
    assert_eq!(
        moved,
        2 + 10,
        "the light (2 triangles) and the short block (10) move"
    );
}

#[test]
fn negative_scale_keeps_the_front_face() {
    let mut b = Builder::default();
    let m = b.material("m", Vec3::splat(0.5), Vec3::ONE);
    b.quad(
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ],
        Vec3::Y,
    );
    let mesh = b.finish_mesh(m);
    let n = b.node(json!({ "mesh": mesh, "scale": [-1.0, 1.0, 1.0] }));
    let s = scene_from(&b.finish(&[n]));
    let w = s.world(0.0);
    for t in &w.triangles {
        assert!(bounce::trace::geometric_normal(t).y > 0.99);
    }
    for sh in &w.shading {
        assert!(sh.normals.iter().all(|n| n.y > 0.99));
    }
}

// ---- bad input -------------------------------------------------------------

fn err_text(r: Result<bounce::scene::Scene, LoadError>) -> String {
    match r {
        Ok(_) => panic!("bad input was accepted"),
        Err(e) => e.to_string(),
    }
}

fn load_text(text: &str, base: &Path) -> Result<bounce::scene::Scene, LoadError> {
    load_bytes(text.as_bytes(), Path::new("bad.gltf"), base, "bad".into())
}

#[test]
fn missing_file_names_the_file() {
    let e = err_text(open("no/such/scene.gltf"));
    assert!(e.contains("no/such/scene.gltf"), "{e}");
    let e = err_text(open("no_such_builtin"));
    assert!(e.contains("cornell_box"), "lists the built-ins: {e}");
}

#[test]
fn truncated_and_malformed_files_are_errors() {
    let text = std::fs::read_to_string(samples_dir().join("Box.gltf")).unwrap();
    let dir = temp_dir("truncated");
    let path = dir.join("truncated.gltf");
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let e = err_text(load_file(&path));
    assert!(
        e.contains("truncated.gltf") && e.contains("not a valid glTF"),
        "{e}"
    );
    std::fs::write(&path, "").unwrap();
    assert!(err_text(load_file(&path)).contains("empty"));
    std::fs::write(
        &path,
        "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [{}]}",
    )
    .unwrap();
    err_text(load_file(&path));
    std::fs::write(&path, [0xffu8, 0xfe, 0x00, 0x42]).unwrap();
    err_text(load_file(&path));
}

fn with_json(text: &str, edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(text).unwrap();
    edit(&mut v);
    serde_json::to_string(&v).unwrap()
}

#[test]
fn missing_buffer_and_texture_are_errors() {
    let dir = temp_dir("missing");
    let furnace = generate::furnace(0.5, 1.0);
    let t = with_json(&furnace, |v| v["buffers"][0]["uri"] = json!("gone.bin"));
    let e = err_text(load_text(&t, &dir));
    assert!(e.contains("bad.gltf") && e.contains("gone.bin"), "{e}");

    // A buffer shorter than its byteLength.
    let t = with_json(&furnace, |v| {
        v["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,AAAA")
    });
    assert!(err_text(load_text(&t, &dir)).contains("truncated"));
    // Not base64.
    let t = with_json(&furnace, |v| {
        v["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@")
    });
    assert!(err_text(load_text(&t, &dir)).contains("base64"));
    // A malformed %-escape must not panic.
    let t = with_json(&furnace, |v| {
        v["buffers"][0]["uri"] = json!("bad%zzname.bin")
    });
    err_text(load_text(&t, &dir));

    let boxtex = std::fs::read_to_string(samples_dir().join("BoxTextured.gltf")).unwrap();
    let t = with_json(&boxtex, |v| v["images"][0]["uri"] = json!("missing.png"));
    let e = err_text(load_text(&t, &dir));
    assert!(e.contains("image") && e.contains("missing.png"), "{e}");
    // An image that is not an image.
    std::fs::write(dir.join("junk.png"), b"not a png").unwrap();
    let t = with_json(&boxtex, |v| v["images"][0]["uri"] = json!("junk.png"));
    assert!(err_text(load_text(&t, &dir)).contains("junk.png"));
}

/// The furnace with its first position component replaced by `x`.
fn furnace_with_first_coordinate(x: f32) -> String {
    let text = generate::furnace(0.5, 1.0);
    let v: Value = serde_json::from_str(&text).unwrap();
    let uri = v["buffers"][0]["uri"].as_str().unwrap();
    let b64 = uri.split_once(";base64,").unwrap().1;
    let mut bin = base64::engine::general_purpose::STANDARD
        .decode(b64)
        .unwrap();
    bin[..4].copy_from_slice(&x.to_le_bytes());
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    with_json(&text, |v| v["buffers"][0]["uri"] = json!(uri))
}

#[test]
fn non_finite_vertices_are_errors() {
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let e = err_text(load_text(&furnace_with_first_coordinate(x), Path::new(".")));
        assert!(
            e.contains("bad.gltf") && e.contains("non-finite position"),
            "{e}"
        );
    }
    // The unmodified file loads, so the error above is the vertex.
    load_text(&furnace_with_first_coordinate(-1.0), Path::new(".")).unwrap();
}

/// Finite but absurd numbers in a file are refused with a clear error, or
/// fall back as documented, before anything renders a NaN.
#[test]
fn absurd_numbers_in_files_are_refused_or_fall_back() {
    let furnace = generate::furnace(0.5, 1.0);
    let here = Path::new(".");
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: [(&str, Edit); 8] = [
        (
            "spans 3.464e30 m",
            Box::new(|v| v["nodes"][0]["scale"] = json!([1e30, 1e30, 1e30])),
        ),
        // Finite in f64, beyond f32 once relative to the anchor.
        (
            "to infinity",
            Box::new(|v| {
                v["nodes"][0]["scale"] = json!([1e30, 1e30, 1e30]);
                let n = v["nodes"].as_array().unwrap().len();
                v["nodes"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({ "scale": [1e30, 1e30, 1e30], "children": [0] }));
                v["scenes"][0]["nodes"] = json!([n, 1]);
            }),
        ),
        (
            "non-finite transform",
            Box::new(|v| v["nodes"][0]["scale"] = json!([1e308, 1, 1])),
        ),
        (
            "spans",
            Box::new(|v| v["nodes"][0]["scale"] = json!([1e-14, 1e-14, 1e-14])),
        ),
        (
            "invalid yfov 0",
            Box::new(|v| v["cameras"][0]["perspective"]["yfov"] = json!(0.0)),
        ),
        (
            "invalid yfov 3.14",
            Box::new(|v| v["cameras"][0]["perspective"]["yfov"] = json!(std::f64::consts::PI)),
        ),
        (
            "invalid clip planes",
            Box::new(|v| v["cameras"][0]["perspective"]["znear"] = json!(0.0)),
        ),
        (
            "emits 1000000",
            Box::new(|v| v["materials"][0]["emissiveFactor"] = json!([1e30, 1, 1])),
        ),
    ];
    for (want, edit) in &cases {
        let t = with_json(&furnace, |v| edit(v));
        let e = err_text(load_text(&t, here));
        assert!(e.contains("bad.gltf") && e.contains(want), "{want}: {e}");
    }
    // The unmodified file loads, so each error above is its edit.
    load_text(&furnace, here).unwrap();

    // A scene of zero size is refused.
    let t = with_json(&furnace, |v| v["nodes"][0]["scale"] = json!([0, 0, 0]));
    let e = err_text(load_text(&t, here));
    assert!(e.contains("spans 0.000e0 m"), "{e}");

    // An emitter of zero size (its node scaled to a point) adds no light
    // and no NaN: the floor it would light traces to finite black.
    let mut b = Builder::default();
    let white = b.material("white", Vec3::splat(0.5), Vec3::ZERO);
    let lamp = b.material("lamp", Vec3::splat(0.5), Vec3::splat(10.0));
    b.square(1.0, 0.0, Vec3::Y);
    let floor = b.finish_mesh(white);
    b.square(0.1, 1.0, Vec3::NEG_Y);
    let bulb = b.finish_mesh(lamp);
    let n0 = b.node(json!({ "mesh": floor }));
    let n1 = b.node(json!({ "mesh": bulb, "scale": [0, 0, 0], "translation": [0, 1, 0] }));
    let cam = b.node(json!({ "camera": 0, "translation": [0, 0.5, 3] }));
    let text =
        with_json(
            &b.finish(&[n0, n1, cam]),
            |v| {
                v["cameras"] =
                    json!([{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}])
            },
        );
    let s = scene_from(&text);
    let (w, bvh) = world_and_bvh(&s, 0.0);
    assert_eq!(bounce::scene::emitters::Emitters::new(&w).power(), 0.0);
    let rs = bounce::reference::Settings {
        width: 8,
        height: 8,
        spp: 4,
        ..Default::default()
    };
    let img = bounce::reference::render(&w, &bvh, &rs, &|| {}).unwrap();
    assert!(img.is_finite(), "no NaN from a zero-size emitter");
}

#[test]
fn out_of_range_indices_and_accessors_are_errors() {
    let boxt = std::fs::read_to_string(samples_dir().join("Box.gltf")).unwrap();
    // Point the index accessor past the end of its buffer view.
    let t = with_json(&boxt, |v| {
        v["accessors"][0]["byteOffset"] = json!(1_000_000)
    });
    err_text(load_text(&t, Path::new(".")));
    let t = with_json(&boxt, |v| v["accessors"][0]["count"] = json!(0));
    err_text(load_text(&t, Path::new(".")));
    // A node that is its own child.
    let t = with_json(&boxt, |v| v["nodes"][0]["children"] = json!([0]));
    assert!(err_text(load_text(&t, Path::new("."))).contains("own ancestor"));
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let mut b = Builder::default();
    let m = b.material("m", Vec3::splat(0.5), Vec3::ZERO);
    // A proper quad, then a quad whose first triangle has three collinear corners.
    b.quad(
        [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        Vec3::Z,
    );
    b.quad([Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::Y], Vec3::Z);
    let mesh = b.finish_mesh(m);
    let n = b.node(json!({ "mesh": mesh }));
    let s = scene_from(&b.finish(&[n]));
    assert_eq!(s.report.degenerate_triangles, 1);
    assert_eq!(s.world(0.0).triangles.len(), 3);
}

#[test]
fn a_scene_without_light_is_allowed() {
    let s = sample("Box.gltf");
    assert!(!s.world(0.0).has_light());
}

#[test]
fn glb_files_load() {
    // Repackage the furnace as GLB: JSON chunk plus BIN chunk.
    let text = generate::furnace(0.9, 1.0);
    let v: Value = serde_json::from_str(&text).unwrap();
    let uri = v["buffers"][0]["uri"].as_str().unwrap();
    let bin = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(";base64,").unwrap().1)
        .unwrap();
    let json_text = with_json(&text, |v| {
        v["buffers"][0].as_object_mut().unwrap().remove("uri");
    });
    let mut j = json_text.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.clone();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(j.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&j);
    glb.extend_from_slice(&(b.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&b);
    let dir = temp_dir("glb");
    let path = dir.join("furnace.glb");
    std::fs::write(&path, &glb).unwrap();
    let s = load_file(&path).unwrap();
    assert_eq!(s.world(0.0).triangles.len(), 12);
    // A GLB cut short is an error, not a panic.
    std::fs::write(&path, &glb[..glb.len() - 40]).unwrap();
    err_text(load_file(&path));
}

#[test]
fn punctual_lights_and_units() {
    let mut b = Builder::default();
    let m = b.material("m", Vec3::splat(0.5), Vec3::ZERO);
    b.quad(
        [
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(-1.0, 0.0, 1.0),
        ],
        Vec3::Y,
    );
    let mesh = b.finish_mesh(m);
    let plane = b.node(json!({ "mesh": mesh }));
    let l = b.light(
        json!({ "type": "spot", "color": [1.0, 0.5, 0.25], "intensity": 8.0,
                            "spot": { "innerConeAngle": 0.2, "outerConeAngle": 0.5 } }),
    );
    let down = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let ln = b.node(
        json!({ "extensions": { "KHR_lights_punctual": { "light": l } },
                            "translation": [0.0, 2.0, 0.0], "rotation": down.to_array() }),
    );
    let s = scene_from(&b.finish(&[plane, ln]));
    let w = s.world(0.0);
    assert_eq!(w.lights.len(), 1);
    let light = w.lights[0];
    assert!((light.direction - Vec3::NEG_Y).length() < 1e-6);
    assert_eq!(light.intensity, Vec3::new(8.0, 4.0, 2.0));
    // Straight below: E = I / d².
    let (_, d, e) = light.incident(Vec3::ZERO);
    assert!((d - 2.0).abs() < 1e-6);
    assert!((e - Vec3::new(2.0, 1.0, 0.5)).length() < 1e-6);
    // Outside the outer cone: nothing.
    let (_, _, e) = light.incident(Vec3::new(1.9, 0.0, 0.0));
    assert_eq!(e, Vec3::ZERO);
}

/// glTF draws a double-sided material's back faces, emission and all;
/// bounce's emitters light from their front faces only, and the loader's
/// note says so for a double-sided emissive material (a lamp modelled
/// facing the ceiling would otherwise leave its room dark without a
/// word), and only for one. Mutation: the note removed fails it.
#[test]
fn back_face_emission_of_double_sided_materials_is_noted() {
    let text = generate::furnace(0.5, 1.0);
    let noted =
        |s: &bounce::scene::Scene| s.report.ignored.keys().any(|k| k.contains("double-sided"));
    assert!(!noted(&load_text(&text, Path::new(".")).unwrap()));
    let two = with_json(&text, |v| v["materials"][0]["doubleSided"] = json!(true));
    assert!(noted(&load_text(&two, Path::new(".")).unwrap()));
    let dark = with_json(&two, |v| {
        v["materials"][0]["emissiveFactor"] = json!([0.0, 0.0, 0.0])
    });
    assert!(!noted(&load_text(&dark, Path::new(".")).unwrap()));
}

/// A lamp modelled flush with its ceiling (emissive triangles in another
/// surface's plane, overlapping it) is noted: the rasterized view and the
/// path-traced reference then disagree on which of the two is seen (the
/// Cornell box with its light on the ceiling: 0.78 of the reference in one
/// frame, all in the lamp's pixels). The same lamp a millimetre below, the
/// Cornell box's 0.1 mm, or a lamp filling a hole in the ceiling, flush
/// with it, is not. Mutations: the plane tolerance 100× larger notes the
/// millimetre and fails; the overlap test dropped notes the lamp in the
/// hole and fails; the note removed fails.
#[test]
fn a_lamp_flush_with_its_ceiling_is_noted() {
    // A 2 m ceiling at y = 2 (with a hole for the lamp if `hole`), a floor,
    // and a 0.4 m lamp at `lamp_y`, both facing down.
    let scene = |lamp_y: f32, hole: bool| {
        let mut b = Builder::default();
        let white = b.material("white", Vec3::splat(0.7), Vec3::ZERO);
        let lamp = b.material("lamp", Vec3::splat(0.7), Vec3::splat(10.0));
        let v = Vec3::new;
        let down = v(0.0, 0.0, 0.0);
        let rect = |b: &mut Builder, (x0, x1): (f32, f32), (z0, z1): (f32, f32), y: f32| {
            b.quad(
                [v(x0, y, z0), v(x1, y, z0), v(x1, y, z1), v(x0, y, z1)],
                down,
            )
        };
        if hole {
            rect(&mut b, (-1.0, -0.2), (-1.0, 1.0), 2.0);
            rect(&mut b, (0.2, 1.0), (-1.0, 1.0), 2.0);
            rect(&mut b, (-0.2, 0.2), (-1.0, -0.2), 2.0);
            rect(&mut b, (-0.2, 0.2), (0.2, 1.0), 2.0);
        } else {
            rect(&mut b, (-1.0, 1.0), (-1.0, 1.0), 2.0);
        }
        b.quad(
            [
                v(-1.0, 0.0, -1.0),
                v(1.0, 0.0, -1.0),
                v(1.0, 0.0, 1.0),
                v(-1.0, 0.0, 1.0),
            ],
            v(0.0, 1.0, 0.0),
        );
        let room = b.finish_mesh(white);
        rect(&mut b, (-0.2, 0.2), (-0.2, 0.2), lamp_y);
        let light = b.finish_mesh(lamp);
        let roots = [
            b.node(json!({ "mesh": room })),
            b.node(json!({ "mesh": light })),
        ];
        load_text(&b.finish(&roots), Path::new(".")).unwrap()
    };
    let noted = |s: &bounce::scene::Scene| {
        s.report
            .notes
            .iter()
            .any(|n| n.contains("plane of another surface"))
    };
    let flush = scene(2.0, false);
    assert!(
        flush
            .report
            .notes
            .iter()
            .any(|n| n.starts_with("2 of 2 emissive triangles (100 %")),
        "{:?}",
        flush.report.notes
    );
    assert!(!noted(&scene(1.999, false)), "a millimetre below");
    assert!(!noted(&scene(2.0, true)), "flush in a hole of the ceiling");
    let cornell = open("cornell_box").unwrap();
    assert!(!noted(&cornell), "{:?}", cornell.report.notes);
}
