//! The scene model: only what diffuse global illumination uses.
//!
//! Units (see docs/scenes.md, "Scene model and units"):
//! - emitted radiance `L_e = emissiveFactor × emissiveTexture × emissiveStrength`,
//!   in W·sr⁻¹·m⁻², linear RGB, front side (counter-clockwise winding) only;
//! - point and spot lights: `color × intensity` is radiant intensity in W/sr
//!   (no 683 lm/W factor); spot cones use glTF's smooth falloff;
//! - directional lights: `color × intensity` is irradiance in W/m² on a
//!   surface facing the light;
//! - lengths are the file's (glTF: metres).
//!
//! A [`Scene`] is the file as loaded; [`Scene::world`] instances it at a time
//! t into world-space triangles, lights and cameras.

pub mod animation;
pub mod emitters;
pub mod generate;
pub mod lighting;
pub mod load;
pub mod texture;
mod world;

use animation::{Animation, Trs};
use glam::{DMat4, DVec3, Mat3, Mat4, Quat, Vec2, Vec3};
pub use lighting::{Sky, Sun};
pub use load::{LoadError, load_bytes, load_file, open};
use std::collections::BTreeMap;
use std::sync::Arc;
use texture::Texture;
pub use world::{RAY_OFFSET, World, surface_alpha};

/// A Lambertian material, possibly emissive.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: Option<String>,
    /// Linear albedo factor (baseColorFactor.rgb).
    pub albedo: Vec3,
    pub albedo_texture: Option<usize>,
    /// Emitted radiance factor (emissiveFactor × emissiveStrength).
    pub emission: Vec3,
    pub emission_texture: Option<usize>,
    /// baseColorFactor.a (times the base colour texture's alpha and
    /// COLOR_0's alpha where those exist).
    pub alpha: f32,
    /// `alphaMode: MASK` (or BLEND, read as MASK at 0.5): surfaces whose
    /// alpha is below the cutoff are holes to every ray and raster.
    pub alpha_cutoff: Option<f32>,
}

impl Material {
    pub const DEFAULT: Material = Material {
        name: None,
        albedo: Vec3::ONE,
        albedo_texture: None,
        emission: Vec3::ZERO,
        emission_texture: None,
        alpha: 1.0,
        alpha_cutoff: None,
    };

    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// One glTF primitive as triangles, in the space of its mesh.
#[derive(Clone, Debug, Default)]
pub struct Primitive {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    /// COLOR_0 as linear RGBA packed in 8 bits a channel ([`pack_color`]);
    /// empty when the primitive has none.
    pub colors: Vec<u32>,
    pub indices: Vec<[u32; 3]>,
    pub material: usize,
}

/// Linear RGBA in [0, 1] packed as 8-bit unorm, red in the low byte (the
/// layout `unpack4x8unorm` reads in WGSL).
pub fn pack_color(c: glam::Vec4) -> u32 {
    let b = |x: f32| ((x.clamp(0.0, 1.0) * 255.0 + 0.5) as u32) & 0xff;
    b(c.x) | (b(c.y) << 8) | (b(c.z) << 16) | (b(c.w) << 24)
}

/// The inverse of [`pack_color`].
pub fn unpack_color(c: u32) -> glam::Vec4 {
    glam::Vec4::new(
        (c & 0xff) as f32,
        ((c >> 8) & 0xff) as f32,
        ((c >> 16) & 0xff) as f32,
        (c >> 24) as f32,
    ) / 255.0
}

/// Opaque white, the colour of a vertex without COLOR_0.
pub const WHITE: u32 = u32::MAX;

#[derive(Clone, Debug)]
pub enum Local {
    Trs(Trs),
    Matrix(Mat4),
}

#[derive(Clone, Debug)]
pub struct Node {
    pub name: Option<String>,
    pub children: Vec<usize>,
    pub local: Local,
    pub mesh: Option<usize>,
    pub camera: Option<usize>,
    pub light: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point,
    /// Cone angles in radians from the spot's axis.
    Spot {
        inner: f32,
        outer: f32,
    },
    Directional,
}

/// A KHR_lights_punctual light; `intensity` is colour × intensity (see units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PunctualLight {
    pub kind: LightKind,
    pub intensity: Vec3,
}

/// A perspective camera as the file describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perspective {
    pub yfov: f32,
    pub znear: f32,
    pub zfar: Option<f32>,
}

/// What the loader saw and did not use, and what it had to mend.
#[derive(Clone, Debug, Default)]
pub struct LoadReport {
    /// Feature → how many times it occurs. Printed as one line.
    pub ignored: BTreeMap<String, usize>,
    /// Zero-area triangles, which are skipped.
    pub degenerate_triangles: usize,
    /// Choices the loader made (scene, animation), one sentence each.
    pub notes: Vec<String>,
}

impl LoadReport {
    pub fn ignore(&mut self, feature: impl Into<String>) {
        *self.ignored.entry(feature.into()).or_default() += 1;
    }

    /// The one line that lists everything ignored, if anything was.
    pub fn ignored_line(&self) -> Option<String> {
        if self.ignored.is_empty() {
            return None;
        }
        let items: Vec<String> = self
            .ignored
            .iter()
            .map(|(k, n)| format!("{k} ({n})"))
            .collect();
        Some(format!(
            "ignored (not used by diffuse GI): {}",
            items.join(", ")
        ))
    }
}

/// A loaded scene. Materials and textures are shared with every [`World`].
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub textures: Arc<[Texture]>,
    pub materials: Arc<[Material]>,
    /// Meshes, each a list of primitives.
    pub meshes: Vec<Vec<Primitive>>,
    pub nodes: Vec<Node>,
    pub roots: Vec<usize>,
    pub lights: Vec<PunctualLight>,
    pub cameras: Vec<Perspective>,
    pub animation: Option<Animation>,
    /// Light from outside the file ([`lighting`]): a sky, and a sun
    /// appended to the file's lights. Neither moves with the animation.
    pub sky: Option<Sky>,
    pub sun: Option<Sun>,
    pub report: LoadReport,
    /// Where the world's origin sits in the file's coordinates (f64): the
    /// centre of the geometry's bounds at time 0. [`Scene::world`] gives
    /// positions relative to it, so a scene 20 km from the file's origin
    /// renders exactly as the same scene at the origin.
    pub anchor: DVec3,
}

/// A camera in world space. Looks down `forward`; `yfov` is the full
/// vertical field of view; the aspect ratio is the image's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub yfov: f32,
    pub znear: f32,
    pub zfar: Option<f32>,
}

impl Camera {
    pub fn look_at(position: Vec3, target: Vec3, up: Vec3, yfov: f32) -> Self {
        let forward = (target - position).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Self {
            position,
            forward,
            right,
            up,
            yfov,
            znear: 0.01,
            zfar: None,
        }
    }

    /// The direction through film position `(x, y)` in pixels (continuous,
    /// (0, 0) the top-left corner) of a `w`×`h` image. Not normalised.
    pub fn direction(&self, x: f32, y: f32, w: u32, h: u32) -> Vec3 {
        let tan = (0.5 * self.yfov).tan();
        let aspect = w as f32 / h as f32;
        let sx = (2.0 * x / w as f32 - 1.0) * tan * aspect;
        let sy = (1.0 - 2.0 * y / h as f32) * tan;
        self.forward + self.right * sx + self.up * sy
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WorldLightKind {
    Point,
    Spot { cos_inner: f32, cos_outer: f32 },
    Directional,
}

/// A punctual light in world space. `direction` is where it points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldLight {
    pub kind: WorldLightKind,
    pub position: Vec3,
    pub direction: Vec3,
    pub intensity: Vec3,
}

impl WorldLight {
    /// Incident light at `p`: the unit direction towards the light, the
    /// distance (∞ for directional) and the irradiance on a surface facing it.
    pub fn incident(&self, p: Vec3) -> (Vec3, f32, Vec3) {
        match self.kind {
            WorldLightKind::Directional => (-self.direction, f32::INFINITY, self.intensity),
            WorldLightKind::Point | WorldLightKind::Spot { .. } => {
                let d = self.position - p;
                let dist2 = d.length_squared();
                let dist = dist2.sqrt();
                let wi = d / dist;
                let mut e = self.intensity / dist2;
                if let WorldLightKind::Spot {
                    cos_inner,
                    cos_outer,
                } = self.kind
                {
                    e *= spot_falloff(self.direction.dot(-wi), cos_inner, cos_outer);
                }
                (wi, dist, e)
            }
        }
    }
}

/// glTF's recommended spot falloff: a squared linear ramp in cos θ.
pub fn spot_falloff(cos: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let t = ((cos - cos_outer) / (cos_inner - cos_outer).max(1e-4)).clamp(0.0, 1.0);
    t * t
}

/// Per-triangle shading data.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct TriShading {
    pub normals: [Vec3; 3],
    pub uvs: [Vec2; 3],
    pub material: u32,
    /// COLOR_0 of each vertex ([`pack_color`]; [`WHITE`] without).
    pub colors: [u32; 3],
}

impl Scene {
    pub fn duration(&self) -> f32 {
        self.animation.as_ref().map_or(0.0, |a| a.duration())
    }

    pub fn is_animated(&self) -> bool {
        self.animation
            .as_ref()
            .is_some_and(|a| !a.channels.is_empty())
    }

    /// Local transforms of every node at time `t`.
    fn locals_at(&self, t: f32) -> Vec<Mat4> {
        let mut trs: Vec<Option<Trs>> = self
            .nodes
            .iter()
            .map(|n| match &n.local {
                Local::Trs(x) => Some(*x),
                Local::Matrix(_) => None,
            })
            .collect();
        if let Some(anim) = &self.animation {
            for ch in &anim.channels {
                let slot = &mut trs[ch.node];
                if slot.is_none() {
                    // glTF forbids animating a matrix node; decompose it anyway.
                    if let Local::Matrix(m) = &self.nodes[ch.node].local {
                        let (s, r, tr) = m.to_scale_rotation_translation();
                        *slot = Some(Trs {
                            translation: tr,
                            rotation: r,
                            scale: s,
                        });
                    }
                }
                if let Some(x) = slot.as_mut() {
                    x.apply(ch, t);
                }
            }
        }
        self.nodes
            .iter()
            .zip(trs)
            .map(|(n, x)| match (x, &n.local) {
                (Some(x), _) => x.matrix(),
                (None, Local::Matrix(m)) => *m,
                (None, Local::Trs(x)) => x.matrix(),
            })
            .collect()
    }

    /// World transform of every node reachable from the roots, at time `t`,
    /// composed in f64 (a translation of 10⁶ m keeps its millimetres).
    pub fn world_transforms(&self, t: f32) -> Vec<Option<DMat4>> {
        let locals = self.locals_at(t);
        let mut world = vec![None; self.nodes.len()];
        let mut stack: Vec<(usize, DMat4)> = self
            .roots
            .iter()
            .rev()
            .map(|&r| (r, DMat4::IDENTITY))
            .collect();
        while let Some((n, parent)) = stack.pop() {
            if world[n].is_some() {
                continue; // The loader rejects cycles; this guards shared children.
            }
            let m = parent * locals[n].as_dmat4();
            world[n] = Some(m);
            for &c in self.nodes[n].children.iter().rev() {
                stack.push((c, m));
            }
        }
        world
    }

    /// Centre of the instanced geometry's bounds at time 0, in f64 (the
    /// origin for a scene without triangles): the [`Scene::anchor`] to use.
    pub fn bounds_centre(&self) -> DVec3 {
        let xforms = self.world_transforms(0.0);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for (node, m) in self.nodes.iter().zip(&xforms) {
            let (Some(mesh), Some(m)) = (node.mesh, m) else {
                continue;
            };
            for prim in &self.meshes[mesh] {
                for t in &prim.indices {
                    for &i in t {
                        let p = m.transform_point3(prim.positions[i as usize].as_dvec3());
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
            }
        }
        if lo.cmple(hi).all() && lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            DVec3::ZERO
        }
    }

    /// The scene at time `t` (seconds), relative to [`Scene::anchor`]:
    /// every position is transformed in f64 and has the anchor subtracted
    /// before it becomes f32, so precision does not depend on where the
    /// scene sits in the file's coordinates.
    pub fn world(&self, t: f32) -> World {
        let xforms = self.world_transforms(t);
        let anchor = self.anchor;
        let rebase = |m: &DMat4, p: Vec3| (m.transform_point3(p.as_dvec3()) - anchor).as_vec3();
        let mut triangles = Vec::new();
        let mut shading = Vec::new();
        let mut lights = Vec::new();
        let mut cameras = Vec::new();
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for (ni, node) in self.nodes.iter().enumerate() {
            let Some(md) = xforms[ni] else { continue };
            // The linear part in f32 (orientation and scale do not lose
            // precision far from the origin); positions in f64 (`rebase`).
            let m = md.as_mat4();
            if let Some(mesh) = node.mesh {
                let nm = Mat3::from_mat4(m).inverse().transpose();
                let flip = m.determinant() < 0.0;
                for prim in &self.meshes[mesh] {
                    let wp: Vec<Vec3> = prim.positions.iter().map(|&p| rebase(&md, p)).collect();
                    let wn: Vec<Vec3> = prim
                        .normals
                        .iter()
                        .map(|&n| (nm * n).try_normalize().unwrap_or(Vec3::ZERO))
                        .collect();
                    for &[a, b, c] in &prim.indices {
                        let [a, b, c] =
                            if flip { [a, c, b] } else { [a, b, c] }.map(|i| i as usize);
                        let tri = [wp[a], wp[b], wp[c]];
                        for v in tri {
                            lo = lo.min(v);
                            hi = hi.max(v);
                        }
                        triangles.push(tri);
                        let uv = |i: usize| prim.uvs.get(i).copied().unwrap_or(Vec2::ZERO);
                        let col = |i: usize| prim.colors.get(i).copied().unwrap_or(WHITE);
                        shading.push(TriShading {
                            normals: [wn[a], wn[b], wn[c]],
                            uvs: [uv(a), uv(b), uv(c)],
                            material: prim.material as u32,
                            colors: [col(a), col(b), col(c)],
                        });
                    }
                }
            }
            let (_, rot, _) = m.to_scale_rotation_translation();
            let pos = rebase(&md, Vec3::ZERO);
            let rot = if rot.is_finite() {
                rot.normalize()
            } else {
                Quat::IDENTITY
            };
            let forward = rot * Vec3::NEG_Z;
            if let Some(li) = node.light {
                let l = self.lights[li];
                let kind = match l.kind {
                    LightKind::Point => WorldLightKind::Point,
                    LightKind::Directional => WorldLightKind::Directional,
                    LightKind::Spot { inner, outer } => WorldLightKind::Spot {
                        cos_inner: inner.cos(),
                        cos_outer: outer.cos(),
                    },
                };
                lights.push(WorldLight {
                    kind,
                    position: pos,
                    direction: forward,
                    intensity: l.intensity,
                });
            }
            if let Some(ci) = node.camera {
                let p = self.cameras[ci];
                cameras.push(Camera {
                    position: pos,
                    forward,
                    right: rot * Vec3::X,
                    up: rot * Vec3::Y,
                    yfov: p.yfov,
                    znear: p.znear,
                    zfar: p.zfar,
                });
            }
        }
        if let Some(sun) = &self.sun {
            lights.push(sun.light());
        }
        World {
            triangles,
            shading,
            materials: self.materials.clone(),
            textures: self.textures.clone(),
            lights,
            cameras,
            bounds: (lo, hi),
            sky: self.sky,
        }
    }
}
