//! Exact visibility at the defaults (issue 28): the thin-wall and louvre
//! cases with every default on (clamp, bias compensation, K = 4, `auto`),
//! and kept shadow maps, which must give the image drawn maps give.

mod common;

use bounce::frame::Frame;
use bounce::metrics;
use bounce::render::Settings;
use bounce::render::settings::Visibility;
use bounce::scene::generate::{self, Motion};
use bounce::scene::{Scene, open};
use common::*;

/// The defaults at `w`×`h` with `vpls` VPLs and `shadows`, accumulating.
fn defaults((w, h): (u32, u32), vpls: usize, shadows: Visibility) -> Settings {
    Settings {
        width: w,
        height: h,
        vpls,
        visibility: shadows,
        accumulate: true,
        ..Settings::default()
    }
}

/// The last of `frames` accumulated frames of `scene` from camera `camera`.
fn accumulated(scene: &Scene, camera: usize, s: Settings, frames: u32) -> Frame {
    let world = scene.world(0.0);
    let mut r = renderer(scene, &world, s);
    let cam = world.camera(Some(camera));
    last_frame(&mut r, &world, &cam, frames)
}

/// Two closed rooms sharing a 1 mm wall, the light in room A, the camera
/// in room B (whose true image is 0), at the defaults: clamp, bias
/// compensation and K = 4 on, 32 accumulated frames, in every exact mode
/// (and K = 1). The dark room must read a mean of at most 10⁻⁶ and no
/// pixel above 10⁻³ of the lit room's mean (the issue asked for 10⁻⁴ and
/// 10⁻²; tightened so that the leak below fails by far). The issue
/// measured 4.5·10⁻³ and 0.44 at the defaults: the compensation's
/// secondary gathers took the map's depth answer where it was undecided.
/// Mutation checks: with those gathers back on the map's answer
/// (`Undecided::Map` in `CompensatePass::new`) exact hemicubes read a mean
/// of 4.8·10⁻⁴ and a pixel of 1.7·10⁻², and this fails; with a texel of
/// another surface lit by depth decided lit by its plane alone, without a
/// texel of the receiver's own surface in the footprint (`(!lit || own)`
/// dropped in `vpl_shadow`), the texels at the wall's junction with the
/// lit room's side wall leak: a mean of 8.6·10⁻⁵ and a pixel of 1.0·10⁻²,
/// and this fails. Measured: 0 (auto and rays, which trace every pair),
/// 1.6·10⁻⁸ and 5.1·10⁻⁶ (exact hemicubes, kept or not), 8.5·10⁻⁸ and
/// 4.5·10⁻⁵ (K = 1).
#[test]
fn a_thin_wall_holds_at_the_defaults_in_every_exact_mode() {
    let _g = device();
    let scene = scene_from(&generate::two_rooms(0.001, false));
    let lit = reference_view(&scene, 1, (32, 24), 32).mean();
    assert!(lit > 0.01, "the lit room is dark: {lit}");
    for (shadows, k, keep) in [
        (Visibility::Auto, 4, true),
        (Visibility::Exact, 4, true),
        (Visibility::Exact, 4, false),
        (Visibility::Rays, 4, true),
        (Visibility::Exact, 1, true),
    ] {
        let s = Settings {
            interleave: k,
            keep_maps: keep,
            ..defaults((64, 48), 256, shadows)
        };
        assert!(s.compensate && s.clamp > 0.0);
        let img = accumulated(&scene, 0, s, 32);
        let (mean, max) = (img.mean() / lit, brightest(&img) / lit);
        let m = format!("{} K={k} keep={keep}", shadows.name());
        eprintln!("{m}: dark room mean {mean:.2e}, max {max:.2e}");
        assert!(
            mean <= 1e-6 && max <= 1e-3,
            "{m}: light leaks through the 1 mm wall: mean {mean:.2e}, max {max:.2e} of the lit room's mean"
        );
    }
}

fn reference_view(scene: &Scene, camera: usize, size: (u32, u32), spp: u32) -> Frame {
    common::reference_view(scene, camera, size, spp, 7)
}

/// A room lit only through 14 louvre slats 2 mm thick (built-in
/// `louvres`), at the defaults (accumulated, 256 VPLs, 48×36, 32 frames),
/// against the reference (2048 spp): energy within 3 % and relMSE within
/// 1.2× of exact hemicubes' (the target, no slack). The
/// issue's held-out louvred hall was 2.68× too bright at the defaults
/// (`auto` chose imperfect maps). Measured here: auto (rays) energy 0.996,
/// relMSE 0.046; exact hemicubes 1.010, 0.046 (the reference's noise
/// dominates). Mutation check: with `cost::choose` returning `Ism`,
/// auto's energy is 2.53× (relMSE 4.6) and this fails.
#[test]
fn a_louvred_room_is_right_at_the_defaults() {
    let _g = device();
    let scene = open("louvres").unwrap();
    let size = (48, 36);
    let truth = reference_view(&scene, 0, size, 2048);
    let run = |v| accumulated(&scene, 0, defaults(size, 256, v), 32);
    let exact = run(Visibility::Exact);
    let auto = run(Visibility::Auto);
    let e_exact = metrics::relmse(&exact, &truth).unwrap();
    for (name, img) in [("exact", &exact), ("auto", &auto)] {
        let e = metrics::relmse(img, &truth).unwrap();
        let ratio = img.mean() / truth.mean();
        eprintln!("{name}: energy {ratio:.4}, relMSE {e:.4}");
        assert!(
            (ratio - 1.0).abs() < 0.03,
            "{name}: energy ratio {ratio:.4}"
        );
        assert!(
            e <= 1.2 * e_exact,
            "{name}: relMSE {e:.4} against exact hemicubes' {e_exact:.4}"
        );
    }
}

/// The largest difference between two images, relative to `b`'s mean.
fn max_difference(a: &Frame, b: &Frame) -> f64 {
    let d = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0f32, f32::max);
    d as f64 / b.mean()
}

/// Renders `frames` frames of `scene` (times t = f / 12 s, the camera
/// turned by `turn(f)` radians about y) with exact hemicubes, `keep_maps`
/// on or off. Returns each frame and the maps it drew.
fn sequence(
    scene: &Scene,
    keep: bool,
    frames: u32,
    turn: &impl Fn(u32) -> f32,
) -> Vec<(Frame, usize)> {
    let world = scene.world(0.0);
    let s = Settings {
        width: 48,
        height: 48,
        vpls: 128,
        visibility: Visibility::Exact,
        keep_maps: keep,
        ..Settings::default()
    };
    let mut r = renderer(scene, &world, s);
    (0..frames)
        .map(|f| {
            let world = scene.world(f as f32 / 12.0);
            let mut cam = world.camera(None);
            let q = glam::Quat::from_rotation_y(turn(f));
            (cam.forward, cam.right, cam.up) = (q * cam.forward, q * cam.right, q * cam.up);
            let out = r.render(&world, &cam).unwrap();
            (out.image, out.stats.sources.drawn)
        })
        .collect()
}

/// Renders `scene` with kept maps and with every map drawn ([`sequence`]),
/// asserts that each frame matches (within 10⁻³ of the mean), and returns
/// the maps each drew per frame (kept, all).
fn kept_against_drawn(
    scene: &Scene,
    frames: u32,
    turn: impl Fn(u32) -> f32,
) -> Vec<(usize, usize)> {
    let kept = sequence(scene, true, frames, &turn);
    let drawn = sequence(scene, false, frames, &turn);
    let mut counts = Vec::new();
    for (f, ((a, na), (b, nb))) in kept.iter().zip(&drawn).enumerate() {
        let d = max_difference(a, b);
        eprintln!("frame {f}: {na} maps drawn (all: {nb}), largest difference {d:.2e}");
        assert!(
            d < 1e-3,
            "frame {f}: kept maps differ by {d:.3e} of the mean"
        );
        counts.push((*na, *nb));
    }
    counts
}

/// A kept map is the map that would be drawn: with the camera turning
/// (MH moves some chains to new VPLs every frame), frames with kept maps
/// match frames that draw every map, and after the first frame most maps
/// are kept. Measured: the largest difference 8·10⁻⁶ of the mean (the
/// same texels at another place in the atlas), 3 to 6 of 128–142 maps
/// drawn a frame (the count varies with MH's past states). A regression
/// this caught: the atlas grew when the count did, in frame 1, and growing
/// drops every kept map (131 of 131 drawn); it now leaves room. Mutation
/// check: a VPL taking any kept map of its normal (the
/// lookup in `Kept::assign` by normal alone), a moved VPL keeps its
/// old map: a difference of 0.41 of the mean, and this fails.
#[test]
fn a_moved_vpl_never_keeps_its_old_map() {
    let _g = device();
    let scene = open("cornell_box").unwrap();
    let counts = kept_against_drawn(&scene, 8, |f| 0.02 * f as f32);
    for (f, &(na, nb)) in counts.iter().enumerate() {
        // Without keeping, every map is drawn (two chains on one VPL
        // share one).
        assert!(nb > 120, "frame {f}: {nb} maps drawn without keeping");
        if f > 0 {
            assert!(
                na < nb / 4,
                "frame {f}: {na} of {nb} maps drawn: maps are not kept"
            );
        }
    }
}

/// `auto` weighs how long VPLs live, as the renderer sees it: the
/// Cornell room's light moves (every VPL moves with it, so a map lives one
/// frame) and it takes shadow rays from the second frame; the still
/// Cornell box keeps its hemicubes. 192×144, 256 VPLs, K = 4: kept maps by
/// the built-in constants. Measured: the room exact, then rays in frames
/// 1–3; the box exact in all four (256×192, 1024 VPLs: the room's frame
/// 556 → 241 ms, the box's still 200 ms). Mutation check: with the
/// survival never observed (`Reuse::observe_vpls` a no-op), the room
/// stays on hemicubes redrawn every frame, and this fails.
#[test]
fn moving_vpls_take_rays_and_still_ones_keep_maps() {
    let _g = device();
    for (name, moving) in [("cornell_room", true), ("cornell_box", false)] {
        let scene = open(name).unwrap();
        assert_eq!(scene.is_animated(), moving);
        let world = scene.world(0.0);
        let s = Settings {
            width: 192,
            height: 144,
            vpls: 256,
            ..Settings::default()
        };
        let mut r = renderer(&scene, &world, s);
        let modes: Vec<&str> = (0..4)
            .map(|f| {
                let world = scene.world(f as f32 / 12.0);
                r.render(&world, &world.camera(None)).unwrap().stats.shadows
            })
            .collect();
        let want = if moving {
            ["exact", "rays", "rays", "rays"]
        } else {
            ["exact"; 4]
        };
        assert_eq!(modes, want, "{name}");
    }
}

/// A changed mesh drops the maps it can affect: the short block of the
/// Cornell box moving (the light still), kept maps match drawn ones frame
/// for frame, and maps are drawn again after each move. Measured: the
/// largest difference 1.5·10⁻⁵ of the mean, 115 to 127 of 128 maps drawn
/// a frame (nearly every VPL sees the block's swept box). Mutation check:
/// with `ShadowPass::geometry_moved` dropping nothing, 12 maps are drawn
/// and the rest show the block where it was: a difference of 0.11 of the
/// mean, and this fails.
#[test]
fn a_changed_mesh_invalidates_the_maps_that_see_it() {
    let _g = device();
    let scene = scene_from(&generate::cornell_box_moving(
        Motion {
            light: false,
            block: true,
        },
        false,
    ));
    let counts = kept_against_drawn(&scene, 6, |_| 0.0);
    for (f, &(na, _)) in counts.iter().enumerate().skip(1) {
        assert!(na > 0, "frame {f}: the block moved and no map was drawn");
    }
}

/// Ray queries as detected, against the software BVH forced: the same
/// shadow rays, so the same frame (`--shadows rays`, one frame and after
/// an accumulated few, on the Cornell box and `louvres`). Where the adapter
/// has no ray queries (Debian 12's own Mesa), `on` falls back to the BVH.
/// Measured on Mesa 25.0.7's lavapipe: relMSE 0 between the two (every
/// ray's answer the same). Mutation check: a ray query that reports every
/// segment blocked (`segment_blocked` in shaders/segment_rq.wgsl
/// returning true) leaves only the light that needs no ray: relMSE 0.36
/// on the Cornell box, and this fails.
#[test]
fn ray_queries_give_the_software_bvh_answers() {
    use bounce::render::settings::RayQueries;
    let _g = device();
    for name in ["cornell_box", "louvres"] {
        let (scene, world, cam) = at_rest(name);
        let run = |q| {
            let s = Settings {
                width: 48,
                height: 36,
                vpls: 256,
                visibility: Visibility::Rays,
                ray_queries: q,
                accumulate: true,
                ..Settings::default()
            };
            let mut r = renderer(&scene, &world, s);
            let used = r.ray_queries();
            (last_frame(&mut r, &world, &cam, 4), used)
        };
        let (hw, used) = run(RayQueries::On);
        let (sw, none) = run(RayQueries::Off);
        assert!(!none, "off must take the software BVH");
        assert_eq!(
            used,
            common::gpu().caps.ray_queries,
            "on must use ray queries exactly where the adapter has them"
        );
        let e = metrics::relmse(&hw, &sw).unwrap();
        eprintln!("{name}: ray queries used: {used}; relMSE against the BVH {e:.2e}");
        assert!(
            e < 1e-4,
            "{name}: ray queries differ from the BVH: relMSE {e:.3e}"
        );
    }
}

/// The pair census (`Renderer::census`, `src/render/census.rs`) describes
/// the frame: it looks every (pixel, VPL) pair up again as the gather did,
/// and the undecided pairs it counts into the edge slots are the ones the
/// gather recorded there, pixel for pixel summed. Seen from the dark room
/// of two rooms sharing a 1 mm wall, the hemicubes' undecided pairs
/// include the coplanar floor beyond the wall; with rays every pair is a
/// ray; imperfect maps with edge rays (hybrid) have their own causes; and
/// a census between frames leaves the frames bit for bit as they were.
/// Mutation checks: the census reading every pixel's VPLs from subset 0
/// (`subsets[0u]` in shaders/census.wgsl) disagrees with the gather's
/// record and fails; the coplanar cause never noted (`CAUSE_CONTACT` for
/// both in `vpl_shadow`) fails.
#[test]
fn the_pair_census_agrees_with_the_gathers_edge_slots() {
    let _g = device();
    let scene = scene_from(&generate::two_rooms(0.001, false));
    let world = scene.world(0.0);
    let cam = world.camera(Some(0));
    for shadows in [Visibility::Exact, Visibility::Hybrid, Visibility::Rays] {
        let s = Settings {
            accumulate: false,
            ..defaults((64, 48), 256, shadows)
        };
        let mut r = renderer(&scene, &world, s);
        r.render(&world, &cam).unwrap();
        let c = r.census().unwrap();
        let m = shadows.name();
        eprintln!("{m}: {c}");
        assert!(c.pixels > 0 && c.pairs > 0, "{m}: {c:?}");
        assert_eq!(
            c.pairs,
            c.hemicube + c.imperfect + c.rays + c.undecided(),
            "{m}: the routes do not partition the pairs: {c:?}"
        );
        assert_eq!(
            c.recorded,
            Some((c.slots, c.regathered)),
            "{m}: the census's edge slots are not the gather's: {c:?}"
        );
        assert_eq!(c.slots + c.past_slots, c.undecided(), "{m}: {c:?}");
        match shadows {
            Visibility::Rays => assert_eq!(c.rays, c.pairs, "{m}: {c:?}"),
            Visibility::Exact => {
                assert_eq!(c.hemicube + c.undecided(), c.pairs, "{m}: {c:?}");
                assert!(
                    c.coplanar > 0 && c.coplanar <= c.undecided(),
                    "{m}: the floor beyond the wall is not a coplanar undecided pair: {c:?}"
                );
                assert!(c.resolution <= c.coplanar + c.contact, "{m}: {c:?}");
                assert!(c.contact_nearer <= c.contact, "{m}: {c:?}");
            }
            _ => assert!(c.imperfect > 0, "{m}: no pair took an imperfect map: {c:?}"),
        }
    }
    // Without the edges pass nothing is recorded, and the census says so.
    let s = Settings {
        exact_edges: false,
        accumulate: false,
        ..defaults((64, 48), 256, Visibility::Exact)
    };
    let mut r = renderer(&scene, &world, s);
    r.render(&world, &cam).unwrap();
    assert_eq!(r.census().unwrap().recorded, None);
    // A census between frames changes no frame.
    let s = defaults((48, 32), 128, Visibility::Auto);
    let (mut a, mut b) = (
        renderer(&scene, &world, s.clone()),
        renderer(&scene, &world, s),
    );
    for i in 0..3 {
        let fa = a.render(&world, &cam).unwrap().image;
        a.census().unwrap();
        let fb = b.render(&world, &cam).unwrap().image;
        assert!(fa.pixels == fb.pixels, "frame {i} changed by a census");
    }
}

/// A wall thinner than a texel of the VPL's map where the map sees it
/// edge-on: `family:4`'s 28 mm doorway wall, from one VPL on its ceiling
/// lamp (seed 182, one VPL, K = 1, no compensation, 128×96). Rasterising
/// at texel centres can miss the wall altogether, and the map then lights
/// the floor the wall hides; the band drawn around every thin triangle
/// (`vs_thin` in shaders/shadow.wgsl) records it, flagged, and the lookup
/// sends those pairs to exact rays. Hemicubes against rays for every pair,
/// as shares of the rays' image: the light the map adds (measured 0.0034;
/// what is left is the 2×2 lookup's blur of the shadow's edge, a texel
/// wide) and the light it takes away (0.018). Mutations: without the bands
/// the map adds 0.245 and fails the first bound; with the bands drawn but
/// their flag ignored by the lookup (decided by depth) it takes away
/// 0.191, a texel-wide false shadow around every thin triangle, and fails
/// the second.
#[test]
fn a_thin_wall_seen_edge_on_does_not_leak() {
    let _g = device();
    let (text, _) = generate::family::family(4, generate::family::Moving::NONE);
    let scene = scene_from(&text);
    let world = scene.world(0.0);
    let cam = world.camera(None);
    let render = |shadows| {
        let s = Settings {
            width: 128,
            height: 96,
            vpls: 1,
            interleave: 1,
            compensate: false,
            seed: 182,
            visibility: shadows,
            ..Settings::default()
        };
        renderer(&scene, &world, s)
            .render(&world, &cam)
            .unwrap()
            .image
    };
    let (maps, rays) = (render(Visibility::Exact), render(Visibility::Rays));
    let total: f64 = rays.pixels.iter().map(|p| p.element_sum() as f64).sum();
    let (mut added, mut removed) = (0.0, 0.0);
    for (m, r) in maps.pixels.iter().zip(&rays.pixels) {
        let d = (m.element_sum() - r.element_sum()) as f64;
        *(if d > 0.0 { &mut added } else { &mut removed }) += d.abs();
    }
    let (added, removed) = (added / total, removed / total);
    eprintln!("light the maps add where the rays see none: {added:.4}; take away: {removed:.4}");
    assert!(added < 0.02, "the map leaks {added:.3} of the image");
    assert!(removed < 0.04, "the map darkens {removed:.3} of the image");
}

/// The sun through a fine grating (30 slats 15 mm wide, 40 mm apart, half a
/// metre above a 20 m ground), seen from below the slats, at the defaults
/// (256 VPLs, 48×36, 32 accumulated frames): the striped floor against the
/// reference (1024 spp), per pixel. The file's lights and the sun are
/// shadowed by exact rays; an orthographic map over this scene's bounding
/// sphere (radius 14 m) has texels of 27 mm at 1024², coarser than the
/// grating's period, and its stripes alias into a moiré. Measured: relMSE
/// 0.0032 (rays), energy 0.993. Mutation check: the sun shadowed by a map
/// like the sky's directions (`sky_lights = lights.len()` in
/// `Renderer::upload`) at `sky_shadow_res` 1024, as the sun's map was
/// before: relMSE 0.150 and energy 1.055, and this fails.
#[test]
fn the_sun_through_a_fine_grating_is_exact() {
    let _g = device();
    let mut b = bounce::scene::generate::Builder::default();
    let grey = b.material("grey", glam::Vec3::splat(0.3), glam::Vec3::ZERO);
    b.square(10.0, 0.0, glam::Vec3::Y);
    for i in 0..30 {
        let z = -0.6 + 0.04 * i as f32;
        b.quad(
            [
                glam::Vec3::new(-0.6, 0.5, z),
                glam::Vec3::new(0.6, 0.5, z),
                glam::Vec3::new(0.6, 0.5, z + 0.015),
                glam::Vec3::new(-0.6, 0.5, z + 0.015),
            ],
            glam::Vec3::Y,
        );
    }
    let mesh = b.finish_mesh(grey);
    let geo = b.node(serde_json::json!({ "mesh": mesh }));
    let sun = b.light(serde_json::json!({ "type": "directional", "intensity": 2.0 }));
    let down = glam::Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2 + 0.15);
    let sn = b.node(
        serde_json::json!({ "extensions": { "KHR_lights_punctual": { "light": sun } }, "rotation": down.to_array() }),
    );
    let cam = b.camera(
        0.7,
        glam::Vec3::new(0.0, 0.3, 0.9),
        glam::Quat::from_rotation_x(-0.45),
    );
    let scene = scene_from(&b.finish(&[geo, sn, cam]));
    let size = (48, 36);
    let truth = reference_view(&scene, 0, size, 1024);
    let img = accumulated(&scene, 0, defaults(size, 256, Visibility::Auto), 32);
    let e = metrics::relmse(&img, &truth).unwrap();
    let energy = img.mean() / truth.mean();
    eprintln!("sun through a grating: relMSE {e:.4}, energy {energy:.4}");
    assert!((energy - 1.0).abs() < 0.03, "energy {energy:.4}");
    assert!(e < 0.02, "relMSE {e:.4}");
}
