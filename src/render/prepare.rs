//! The upload phase of a frame: the selection from `vpl::stage` becomes VPL
//! frames, shadow views, light records and the camera and shading uniforms
//! in the GPU buffers every pass shares ([`Targets`]).

use super::chunks::{GpuVpl, Lookups, VplShadow};
use super::ism::IsmLayout;
use super::settings::{HYBRID_EXACT_SHARE, Visibility};
use super::shadow::Layout;
use super::targets::{GpuLight, ShadingU, Targets};
use crate::gpu::Gpu;
use crate::gpu::camera::camera_uniform;
use crate::sampling;
use crate::scene::{Camera, Sky, World, WorldLight, WorldLightKind};
use crate::vpl::VplFrame;
use crate::vpl::stage::Selection;
use glam::{Vec2, Vec3};

/// Each chosen VPL's eye (`offset` off its surface, along the normal) and
/// hemicube basis.
pub fn vpl_frames(sel: &Selection, offset: f32) -> Vec<VplFrame> {
    sel.chosen
        .iter()
        .map(|c| {
            let cand = &sel.pool.candidates[c.candidate];
            let (t, b) = sampling::basis(cand.normal);
            VplFrame {
                eye: cand.pos + cand.normal * offset,
                n: cand.normal,
                t,
                b,
            }
        })
        .collect()
}

/// Where one VPL's shadows come from this frame (before the shadow pass
/// says which hemicubes exist yet).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A hemicube: kept, drawn now, or waiting (then rays this frame).
    Map,
    /// An imperfect shadow map.
    Ism,
    /// Shadow rays.
    Ray,
}

/// Each VPL's shadow source, from its importance to the view: hemicubes
/// for `exact`, rays for `rays`, imperfect maps for `ism`, and for
/// `hybrid` hemicubes for the [`HYBRID_EXACT_SHARE`] with the most
/// importance (ties by order). `auto` must be resolved first.
pub fn shadow_sources(visibility: Visibility, importance: &[f64]) -> Vec<Source> {
    let n = importance.len();
    match visibility {
        Visibility::Exact | Visibility::Auto => vec![Source::Map; n],
        Visibility::Rays => vec![Source::Ray; n],
        Visibility::Ism => vec![Source::Ism; n],
        Visibility::Hybrid => {
            let m = ((n as f64 * HYBRID_EXACT_SHARE).ceil() as usize).min(n);
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| importance[b].total_cmp(&importance[a]).then(a.cmp(&b)));
            let mut sources = vec![Source::Ism; n];
            for &i in &order[..m] {
                sources[i] = Source::Map;
            }
            sources
        }
    }
}

/// The VPLs with hemicubes (frames and importance, in order) and those
/// with imperfect maps (frames with their slots, for the maps' point
/// subsets), as [`split_frames`] sorts them.
pub struct Split {
    pub maps: Vec<VplFrame>,
    pub priority: Vec<f64>,
    pub ism: Vec<(VplFrame, usize)>,
}

/// Sorts the frames by shadow source: see [`Split`].
pub fn split_frames(
    sel: &Selection,
    frames: &[VplFrame],
    (sources, importance): (&[Source], &[f64]),
) -> Split {
    let (mut hemicubes, mut priority) = (Vec::new(), Vec::new());
    let mut maps = Vec::new();
    for (((f, c), &s), &w) in frames.iter().zip(&sel.chosen).zip(sources).zip(importance) {
        match s {
            Source::Map => {
                hemicubes.push(*f);
                priority.push(w);
            }
            Source::Ism => maps.push((*f, c.slot)),
            Source::Ray => {}
        }
    }
    Split {
        maps: hemicubes,
        priority,
        ism: maps,
    }
}

/// Each VPL's shadow source for the gathers: its hemicube's tiles in
/// `layout` (rays if it has none yet), its imperfect map, numbered in
/// order, or rays; `edge_rays`: the imperfect maps' undecided lookups ask
/// for exact rays (`hybrid`).
pub fn vpl_shadows<'a>(
    sources: &[Source],
    layout: &'a Layout,
    edge_rays: bool,
) -> Vec<VplShadow<'a>> {
    let (mut h, mut m) = (0, 0);
    sources
        .iter()
        .map(|&s| match s {
            Source::Map => {
                h += 1;
                match &layout.vpl_tiles[h - 1] {
                    Some(t) => VplShadow::Hemicube(t),
                    None => VplShadow::Ray,
                }
            }
            Source::Ism => {
                m += 1;
                VplShadow::Ism(m - 1, edge_rays)
            }
            Source::Ray => VplShadow::Ray,
        })
        .collect()
}

/// The chunks' header for this frame's shadow `layout` and imperfect maps
/// `ism`; `ray_offset`: how far exact shadow rays start off the receiver's
/// surface (`World::ray_offset`).
pub fn chunk_lookups(layout: &Layout, ism: &IsmLayout, ray_offset: f32) -> Lookups {
    Lookups {
        face_uv: [
            layout.full_uv[0],
            layout.full_uv[1],
            layout.half_uv[0],
            layout.half_uv[1],
        ],
        view: [
            layout.near,
            0.0,
            2.0 / layout.vpl_res.max(1) as f32,
            ray_offset,
        ],
        ism: ism.header(),
    }
}

/// The interleaving subset of the VPL in `slot`: slots go round the K²
/// subsets, turned by `rotation`. Slot i of the stratified and MH samplers
/// starts in stratum i of the selection distribution, so each subset takes
/// every K²-th stratum (a spread-out sample of the whole); and an MH chain
/// that keeps its state keeps its subset.
pub fn subset(slot: usize, k: u32, rotation: u32) -> u32 {
    let k2 = (k * k) as usize;
    ((slot % k2 + rotation as usize % k2) % k2) as u32
}

/// The VPL records of the indirect pass (frame, weighted power and tiles)
/// and each one's interleaving subset. With K×K interleaving a pixel
/// gathers one subset, so a subset of n_s of the N VPLs is weighted N/n_s
/// (K² when K² divides N): each subset alone is an unbiased estimate of the
/// full sum, and with equal subsets the mean over a tile, one pixel of
/// each, is the full sum exactly. N and n_s count slots: an MH chain that
/// also gathers its past frames' states (`--mh-history`) gives its slot's
/// subset a VPL for each distinct state.
pub fn gpu_vpls(
    sel: &Selection,
    frames: &[VplFrame],
    shadows: &[VplShadow],
    (k, rotation): (u32, u32),
) -> (Vec<GpuVpl>, Vec<u32>) {
    let subsets: Vec<u32> = sel
        .chosen
        .iter()
        .map(|c| subset(c.slot, k, rotation))
        .collect();
    // Sizes in slots, not VPLs: an MH chain's entries (its state and its
    // past frames' states, whose weights already share the slot's part of
    // the sum) are one slot's share.
    let mut sizes = vec![0usize; (k * k) as usize];
    for (j, &s) in subsets.iter().enumerate() {
        if crate::vpl::first_of_slot(&sel.chosen, j) {
            sizes[s as usize] += 1;
        }
    }
    let n = sel.slots() as f32;
    let vpls = sel
        .chosen
        .iter()
        .zip(frames)
        .zip(shadows)
        .zip(&subsets)
        .map(|(((c, f), &shadow), &s)| {
            let weight = n / sizes[s as usize] as f32;
            let power = sel.pool.candidates[c.candidate].power * (c.weight as f32 * weight);
            GpuVpl::new(f, power, shadow)
        })
        .collect();
    (vpls, subsets)
}

/// Directions the sky's direct light on the GPU is gathered from: each a
/// directional light with its own shadow map (docs/scenes.md, Sky, sun and the
/// default light). The photons sample the sky itself, not these.
pub const SKY_DIRECTIONS: usize = 32;

/// The lights the GPU shades with: the world's (the sun among them), then
/// the sky as [`SKY_DIRECTIONS`] directional lights, drawn by the sky's own
/// sampling density from K strata of its first coordinate (times a golden-
/// ratio lattice in the second). Each carries `L(ω) / (K p(ω))`, so their
/// sum estimates ∫ L(ω) cos dω. Without `frame` (a coherent sequence) and
/// in accumulated frame 0 the strata's midpoints are used, which is exact
/// for a lone horizontal surface under a uniform sky; in later accumulated
/// frames each stratum is jittered and the lattice turned (seeded), so that
/// the running mean converges to the sky's integral.
pub fn frame_lights(world: &World, frame: Option<u64>) -> Vec<WorldLight> {
    let mut lights = world.lights.clone();
    let Some(sky) = &world.sky else {
        return lights;
    };
    let k = SKY_DIRECTIONS;
    let golden = 0.618_034_f32;
    let mut rng = match frame {
        Some(f) if f > 0 => Some(sampling::stream(sampling::salt::SKY, f)),
        _ => None,
    };
    let turn = rng.as_mut().map_or(0.0, sampling::uniform);
    for i in 0..k {
        let jitter = rng.as_mut().map_or(0.5, sampling::uniform);
        let u = Vec2::new(
            (i as f32 + jitter) / k as f32,
            (i as f32 * golden + turn).fract(),
        );
        let (w, pdf) = sky.sample(u);
        let e = sky.radiance(w) / (k as f32 * pdf.max(1e-12));
        if e.max_element() > 0.0 && e.is_finite() {
            lights.push(WorldLight {
                kind: WorldLightKind::Directional,
                position: Vec3::ZERO,
                direction: -w,
                intensity: e,
            });
        }
    }
    lights
}

/// The most lights [`frame_lights`] gives for `world`.
pub fn light_count(world: &World) -> usize {
    world.lights.len()
        + if world.sky.is_some() {
            SKY_DIRECTIONS
        } else {
            0
        }
}

/// Uploads the lights: the last `sky_views.len()` (the sky's directions)
/// with their shadow views, the rest (the file's lights and the sun) with
/// the flag that traces an exact shadow ray to them instead.
pub fn upload_lights(gpu: &Gpu, t: &Targets, lights: &[WorldLight], sky_views: &[u32]) {
    let rays = lights.len() - sky_views.len();
    let views =
        std::iter::repeat_n([0, 1, 0, 0], rays).chain(sky_views.iter().map(|&v| [v, 0, 0, 0]));
    let lights: Vec<GpuLight> = lights
        .iter()
        .zip(views)
        .map(|(l, view)| {
            let (kind, ci, co) = match l.kind {
                WorldLightKind::Point => (0.0, 1.0, 1.0),
                WorldLightKind::Spot {
                    cos_inner,
                    cos_outer,
                } => (1.0, cos_inner, cos_outer),
                WorldLightKind::Directional => (2.0, 1.0, 1.0),
            };
            GpuLight {
                position: l.position.extend(kind).to_array(),
                direction: l.direction.normalize_or_zero().extend(ci).to_array(),
                intensity: l.intensity.extend(co).to_array(),
                view,
            }
        })
        .collect();
    if !lights.is_empty() {
        gpu.queue
            .write_buffer(&t.lights, 0, bytemuck::cast_slice(&lights));
    }
}

/// Uploads the camera, its projection shifted by `jitter` pixels, and the
/// sky that pixels which miss the scene see.
/// Uploads the camera; returns its bytes (the G-buffer's key).
pub fn upload_camera(
    gpu: &Gpu,
    t: &Targets,
    camera: &Camera,
    jitter: Vec2,
    sky: Option<Sky>,
) -> crate::gpu::camera::CameraU {
    let cam = camera_uniform(camera, t.size, jitter, sky);
    gpu.queue
        .write_buffer(&t.camera, 0, bytemuck::bytes_of(&cam));
    cam
}

/// What the shading passes need besides the buffers.
pub struct Shading {
    pub lights: usize,
    /// Maximum geometry term; 0 = no clamp.
    pub g_max: f32,
    /// Weight of this frame in the running mean.
    pub blend: f32,
    pub normal_offset: f32,
    pub atlas: (u32, u32),
    /// K of the interleaving pattern.
    pub interleave: u32,
    /// The filter's weight of neighbours relative to the pixel itself.
    pub neighbours: f32,
    /// How far the punctual lights' shadow rays start off the receiver
    /// (`World::ray_offset`).
    pub ray_offset: f32,
    /// Rows of the emitter table.
    pub emitters: u32,
    /// The plan's rays to the emitters: (key, rays per pixel).
    pub emitter_rays: Option<(u32, u32)>,
}

pub fn upload_shading(gpu: &Gpu, t: &Targets, s: &Shading) {
    let (w, h) = t.size;
    let u = ShadingU {
        width: w,
        height: h,
        light_count: s.lights as u32,
        edge_slots: t.edge_slots,
        g_max: s.g_max,
        blend: s.blend,
        normal_offset: s.normal_offset,
        interleave: s.interleave,
        texel: [1.0 / s.atlas.0 as f32, 1.0 / s.atlas.1 as f32],
        neighbours: s.neighbours,
        ray_offset: s.ray_offset,
        emitters: s.emitters,
        emitter_rays: s.emitter_rays.map_or(0, |r| r.1),
        emitter_seed: s.emitter_rays.map_or(0, |r| r.0),
        pad: 0,
    };
    gpu.queue
        .write_buffer(&t.shading, 0, bytemuck::bytes_of(&u));
}
