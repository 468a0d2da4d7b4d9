//! The scene instanced at one time ([`World`]) and what is read off its
//! triangles: albedo, alpha, vertex colour, normals, emission.

use super::texture::Texture;
use super::{Camera, Material, Sky, TriShading, WHITE, WorldLight, unpack_color};
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// Alpha of the point at barycentrics `b` of a triangle with shading `s`:
/// baseColorFactor.a × base colour texture alpha × COLOR_0 alpha.
pub fn surface_alpha(materials: &[Material], textures: &[Texture], s: &TriShading, b: Vec2) -> f32 {
    let m = &materials[s.material as usize];
    let w = [1.0 - b.x - b.y, b.x, b.y];
    let a = match m.albedo_texture {
        Some(t) => {
            let uv = s.uvs[0] * w[0] + s.uvs[1] * w[1] + s.uvs[2] * w[2];
            m.alpha * textures[t].sample_alpha(uv)
        }
        None => m.alpha,
    };
    if s.colors == [WHITE; 3] {
        return a;
    }
    a * (0..3)
        .map(|i| unpack_color(s.colors[i]).w * w[i])
        .sum::<f32>()
}

/// Offset of secondary rays and VPLs off their surface, as a share of the
/// scene's diagonal.
pub const RAY_OFFSET: f32 = 1e-4;

/// The scene instanced at one time: world-space triangles (counter-clockwise
/// is the front), lights and cameras. Triangle order is the same at every
/// time, so acceleration structures can be refitted.
#[derive(Clone, Debug)]
pub struct World {
    pub triangles: Vec<[Vec3; 3]>,
    pub shading: Vec<TriShading>,
    pub materials: Arc<[Material]>,
    pub textures: Arc<[Texture]>,
    /// The file's punctual lights, then the sun if there is one.
    pub lights: Vec<WorldLight>,
    pub cameras: Vec<Camera>,
    pub bounds: (Vec3, Vec3),
    pub sky: Option<Sky>,
}

impl World {
    /// The BVH of this world's triangles that sees through its
    /// alpha-masked surfaces' holes (`alphaMode: MASK`).
    pub fn bvh(&self) -> crate::trace::Bvh {
        let mask =
            AlphaMask::new(self).map(|m| std::sync::Arc::new(m) as Arc<dyn crate::trace::Mask>);
        crate::trace::Bvh::with_mask(&self.triangles, mask)
    }

    pub fn material(&self, tri: usize) -> &Material {
        &self.materials[self.shading[tri].material as usize]
    }

    pub fn uv(&self, tri: usize, b: Vec2) -> Vec2 {
        let s = &self.shading[tri];
        s.uvs[0] * (1.0 - b.x - b.y) + s.uvs[1] * b.x + s.uvs[2] * b.y
    }

    /// Interpolated shading normal (falls back to `ng` if degenerate).
    pub fn shading_normal(&self, tri: usize, b: Vec2, ng: Vec3) -> Vec3 {
        let s = &self.shading[tri];
        let n = s.normals[0] * (1.0 - b.x - b.y) + s.normals[1] * b.x + s.normals[2] * b.y;
        n.try_normalize().unwrap_or(ng)
    }

    /// COLOR_0 at barycentrics `b` (opaque white without).
    pub fn vertex_color(&self, tri: usize, b: Vec2) -> glam::Vec4 {
        let c = self.shading[tri].colors;
        if c == [WHITE; 3] {
            return glam::Vec4::ONE;
        }
        unpack_color(c[0]) * (1.0 - b.x - b.y) + unpack_color(c[1]) * b.x + unpack_color(c[2]) * b.y
    }

    /// Albedo at barycentrics `b`: base colour × texture × COLOR_0.
    pub fn albedo(&self, tri: usize, b: Vec2) -> Vec3 {
        let m = self.material(tri);
        let a = match m.albedo_texture {
            Some(t) => m.albedo * self.textures[t].sample(self.uv(tri, b)),
            None => m.albedo,
        };
        a * self.vertex_color(tri, b).truncate()
    }

    /// Alpha at barycentrics `b`: baseColorFactor.a × texture alpha ×
    /// COLOR_0 alpha.
    pub fn alpha(&self, tri: usize, b: Vec2) -> f32 {
        surface_alpha(&self.materials, &self.textures, &self.shading[tri], b)
    }

    /// Whether triangle `tri` is alpha-tested (its material is MASK).
    pub fn is_masked(&self, tri: usize) -> bool {
        self.material(tri).alpha_cutoff.is_some()
    }

    /// Whether material `m` is alpha-tested.
    pub fn is_masked_material(&self, m: u32) -> bool {
        self.materials
            .get(m as usize)
            .is_some_and(|m| m.alpha_cutoff.is_some())
    }

    /// Whether the point at barycentrics `b` is a hole: its material is
    /// MASK and its alpha is below the cutoff.
    pub fn is_hole(&self, tri: usize, b: Vec2) -> bool {
        match self.material(tri).alpha_cutoff {
            Some(c) => self.alpha(tri, b) < c,
            None => false,
        }
    }

    pub fn emission(&self, tri: usize, uv: Vec2) -> Vec3 {
        let m = self.material(tri);
        match m.emission_texture {
            Some(t) => m.emission * self.textures[t].sample(uv),
            None => m.emission,
        }
    }

    /// Mean emitted radiance of a triangle's material, for light selection.
    pub fn mean_emission(&self, tri: usize) -> Vec3 {
        let m = self.material(tri);
        match m.emission_texture {
            Some(t) => m.emission * self.textures[t].mean(),
            None => m.emission,
        }
    }

    pub fn has_light(&self) -> bool {
        !self.lights.is_empty()
            || self.sky.is_some_and(|s| s.integral().max_element() > 0.0)
            || (0..self.triangles.len()).any(|t| self.mean_emission(t).max_element() > 0.0)
    }

    /// Camera `index`, or one that frames the scene if the file has none.
    pub fn camera(&self, index: Option<usize>) -> Camera {
        match index {
            Some(i) if i < self.cameras.len() => self.cameras[i],
            _ => self
                .cameras
                .first()
                .copied()
                .unwrap_or_else(|| self.framing_camera()),
        }
    }

    /// Length of the bounds' diagonal (1 for empty bounds, never 0).
    pub fn diagonal(&self) -> f32 {
        2.0 * self.bounding_sphere().1
    }

    /// Centre and radius of the sphere around the bounds; the unit sphere
    /// for empty (inverted) bounds, and a radius of at least 1e-6.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let (lo, hi) = self.bounds;
        if lo.cmple(hi).all() {
            (0.5 * (lo + hi), (0.5 * (hi - lo).length()).max(1e-6))
        } else {
            (Vec3::ZERO, 1.0)
        }
    }

    /// How far a ray starts off the surface it leaves, and how far VPLs sit
    /// off theirs: [`RAY_OFFSET`] of the diagonal.
    pub fn ray_offset(&self) -> f32 {
        RAY_OFFSET * self.diagonal()
    }

    /// Looks down −Z at the centre of the bounds, from far enough that the
    /// bounding sphere fits a 45° vertical field of view.
    pub fn framing_camera(&self) -> Camera {
        let (c, r) = self.bounding_sphere();
        let r = r.max(1e-3);
        let yfov = 45f32.to_radians();
        let d = r / (0.5 * yfov).sin();
        let mut cam = Camera::look_at(c + Vec3::Z * d, c, Vec3::Y, yfov);
        cam.znear = (d - r).max(d * 1e-3) * 0.5;
        cam
    }
}

/// The alpha-tested triangles of a world (materials with `alphaMode:
/// MASK`), for the BVH's queries to see through their holes.
#[derive(Debug)]
pub struct AlphaMask {
    tris: std::collections::HashMap<u32, super::TriShading>,
    materials: std::sync::Arc<[super::Material]>,
    textures: std::sync::Arc<[super::texture::Texture]>,
}

impl AlphaMask {
    /// None when no triangle of `world` is alpha-tested.
    pub fn new(world: &super::World) -> Option<Self> {
        let tris: std::collections::HashMap<_, _> = (0..world.triangles.len())
            .filter(|&t| world.is_masked(t))
            .map(|t| (t as u32, world.shading[t]))
            .collect();
        (!tris.is_empty()).then(|| Self {
            tris,
            materials: world.materials.clone(),
            textures: world.textures.clone(),
        })
    }
}

impl crate::trace::Mask for AlphaMask {
    fn is_hole(&self, tri: u32, b: glam::Vec2) -> bool {
        let Some(s) = self.tris.get(&tri) else {
            return false;
        };
        let cutoff = self.materials[s.material as usize]
            .alpha_cutoff
            .unwrap_or(0.0);
        super::surface_alpha(&self.materials, &self.textures, s, b) < cutoff
    }
}
