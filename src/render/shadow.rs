//! Shadow pass: a depth map for every VPL and punctual light, packed into
//! one depth atlas and re-rendered every frame from the full geometry.
//!
//! A VPL emits into a hemisphere, covered by a hemicube: the full face along
//! its normal plus the upper halves of the four side faces (3 R² texels).
//! Perspective faces project straight edges to straight edges, so no
//! tessellation is needed (paraboloid maps would need it), and contact
//! shadows stay tight. Point and spot lights get a full cube, directional
//! lights one orthographic map over the scene's bounding sphere.
//!
//! Each view is one draw with its own viewport and scissor (its tile) and its
//! matrices bound by a dynamic uniform offset, so it runs on every backend.
//! Depth is reversed (near 1, infinitely far 0) with an infinite far plane,
//! so float depth keeps about 2⁻²⁴ relative precision at every distance.
//! There is no depth bias: acne is fought by the receiver offset along its
//! normal of one texel footprint, which clears the depth error of a planar
//! receiver at any angle (the offset point stands off the plane by
//! offset / cos θ along the ray, the texel error is texel · tan θ), and
//! is bounded by the geometry, not by depth units: light cannot pass a
//! closed wall of any thickness the depth precision resolves.

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::layout::*;
use crate::gpu::projection::{frustum_reversed, look_to, orthographic_reversed};
use crate::gpu::scene::raster_layout;
use crate::gpu::{BindGroupCache, Gpu, GpuError, Res, draw_tiles, position_pipeline, texture_2d};
use crate::scene::{WorldLight, WorldLightKind};
use crate::vpl::VplFrame;
use glam::{Mat4, Vec3};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/shadow.wgsl"),
    include_str!("../../shaders/scene_bindings.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The surface-id atlas beside the depth atlas (0: nothing seen).
pub const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
/// Bytes per view in the view buffer (one dynamic-offset step).
pub const VIEW_STRIDE: u64 = 256;
/// Near plane of the perspective views, as a fraction of the scene's
/// bounding radius: 10⁻⁶ (5 µm in a 10 m scene), far below a VPL's offset
/// off its surface (2·10⁻⁴), so an occluder touching the VPL is not
/// clipped away. Reversed Z keeps the depth precision at any near plane.
pub const NEAR: f32 = 1e-6;
/// Views per VPL: the hemicube's full face and four half faces.
pub const VPL_VIEWS: usize = 5;

crate::gpu_struct! {
    /// Must match `View` in `shaders/common.wgsl`.
    struct GpuView [pub VIEW_SIZE = VIEW_STRIDE as usize] {
        view_proj: [f32; 16],
        tile: [f32; 4],
        texel: [f32; 4],
        pad: [[f32; 4]; 10],
    }
}

struct Tile {
    w: u32,
    h: u32,
}

/// Where this frame's views landed, for the passes that look them up.
#[derive(Clone, Debug, Default)]
pub struct Layout {
    /// First view of each punctual light.
    pub light_views: Vec<u32>,
    /// Atlas uv origin of each VPL's five faces.
    pub vpl_tiles: Vec<[[f32; 2]; 5]>,
    /// uv size of a full face and of a half face.
    pub full_uv: [f32; 2],
    pub half_uv: [f32; 2],
    /// Near plane of the VPL views (their far plane is at infinity).
    pub near: f32,
    /// Hemicube face size actually used (reduced if the atlas would not fit).
    pub vpl_res: u32,
}

/// Shelf packing: tiles in order, left to right, a new shelf when a row is
/// full. Returns positions and the atlas height.
fn pack(tiles: &[Tile], width: u32) -> (Vec<(u32, u32)>, u32) {
    let mut order: Vec<usize> = (0..tiles.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(tiles[i].h));
    let mut pos = vec![(0, 0); tiles.len()];
    let (mut x, mut y, mut shelf) = (0u32, 0u32, 0u32);
    for i in order {
        let t = &tiles[i];
        if x + t.w > width {
            x = 0;
            y += shelf;
            shelf = 0;
        }
        pos[i] = (x, y);
        x += t.w;
        shelf = shelf.max(t.h);
    }
    (pos, y + shelf)
}

pub struct ShadowPass {
    pipeline: wgpu::RenderPipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: BindGroupCache,
    pub views: wgpu::Buffer,
    view_capacity: usize,
    pub atlas: wgpu::Texture,
    pub atlas_view: wgpu::TextureView,
    /// Surface ids, texel for texel with `atlas`.
    pub ids: wgpu::Texture,
    pub ids_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    /// Nearest, for gathering depths and ids.
    pub gather: wgpu::Sampler,
    /// Pixel rectangles of this frame's views.
    rects: Vec<[u32; 4]>,
    max_dim: u32,
    warned: bool,
    /// Warnings not yet handed to the caller (see `Renderer::render`).
    pub warnings: Vec<String>,
}

impl Pass for ShadowPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        let scene = c.scene;
        let module = gpu.shader("shadow", SOURCE)?;
        // The materials only where the scene is alpha-tested: the opaque
        // pipeline binds what it did before masks existed.
        let bgl = raster_layout(gpu, "shadow", uniform(0, true, S::VERTEX), scene.masked);
        // Reversed Z: nearer is larger.
        let pipeline = position_pipeline(
            gpu,
            "shadow",
            (&module, scene.masked),
            &bgl,
            FORMAT,
            wgpu::CompareFunction::Greater,
            Some(ID_FORMAT),
        );
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            // Lit where the receiver is at least as near as the caster.
            compare: Some(wgpu::CompareFunction::GreaterEqual),
            ..Default::default()
        });
        let gather = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow gather"),
            ..Default::default()
        });
        let views = Self::view_buffer(gpu, 64);
        let (atlas, ids) = Self::atlas_textures(gpu, 64, 64);
        let atlas_view = atlas.create_view(&Default::default());
        let ids_view = ids.create_view(&Default::default());
        Ok(Self {
            pipeline,
            bgl,
            bind_group: BindGroupCache::default(),
            views,
            view_capacity: 64,
            atlas,
            atlas_view,
            ids,
            ids_view,
            sampler,
            gather,
            rects: Vec::new(),
            max_dim: gpu.limits().max_texture_dimension_2d,
            warned: false,
            warnings: Vec::new(),
        })
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        let scene = f.scene;
        // Reversed Z: the depth clears to 0, infinitely far.
        let mut pass = crate::gpu::color_depth_pass(
            encoder,
            "shadow",
            (&self.ids_view, wgpu::Color::TRANSPARENT),
            (&self.atlas_view, 0.0, wgpu::StoreOp::Store),
            f.timer.render("shadow"),
        );
        if scene.triangle_count == 0 {
            return;
        }
        // The materials only where the scene is alpha-tested: the opaque
        // pipeline binds what it did before masks existed.
        let mut res = vec![Res::BufSized(&self.views, VIEW_STRIDE)];
        res.extend(scene.material_resources());
        let n = if scene.masked { 5 } else { 2 };
        let bind_group = self.bind_group.get(f.gpu, "shadow", &self.bgl, &res[..n]);
        pass.set_pipeline(&self.pipeline);
        let vertices = (&scene.vertices, scene.triangle_count * 3);
        draw_tiles(&mut pass, bind_group, vertices, &self.rects, VIEW_STRIDE);
    }
}

impl ShadowPass {
    fn view_buffer(gpu: &Gpu, n: usize) -> wgpu::Buffer {
        gpu.buffer(
            "shadow views",
            n as u64 * VIEW_STRIDE,
            wgpu::BufferUsages::UNIFORM
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST,
        )
    }

    fn atlas_textures(gpu: &Gpu, w: u32, h: u32) -> (wgpu::Texture, wgpu::Texture) {
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        (
            texture_2d(&gpu.device, "shadow atlas", (w, h), FORMAT, usage),
            texture_2d(&gpu.device, "shadow ids", (w, h), ID_FORMAT, usage),
        )
    }

    pub fn atlas_size(&self) -> (u32, u32) {
        (self.atlas.width(), self.atlas.height())
    }

    /// Lays out and uploads this frame's views: 5 per VPL (in VPL order,
    /// starting at view 0), then each light's; the last `sky` lights are the
    /// sky's directions, with maps half the size of a light's cube face. `(centre, radius)` is the
    /// scene's bounding sphere. `vpl_res` is the hemicube
    /// face size in texels, `light_res` a light's cube face size.
    pub fn upload(
        &mut self,
        gpu: &Gpu,
        vpls: &[VplFrame],
        (lights, sky): (&[WorldLight], usize),
        (centre, radius): (Vec3, f32),
        (mut vpl_res, light_res): (u32, u32),
    ) -> Result<Layout, GpuError> {
        let near = NEAR * radius;
        let width = self.max_dim.min(4096);
        let light_res = light_res.min(width / 2).max(4);
        // The sky's many directions share the light: smaller maps each.
        let sky_res = (light_res / 2).max(4);
        // Shrink the VPL faces until the atlas fits the adapter.
        let (tiles, pos, height) = loop {
            let mut tiles = Vec::new();
            for _ in vpls {
                tiles.push(Tile {
                    w: vpl_res,
                    h: vpl_res,
                });
                for _ in 0..4 {
                    tiles.push(Tile {
                        w: vpl_res,
                        h: vpl_res.div_ceil(2),
                    });
                }
            }
            for (i, l) in lights.iter().enumerate() {
                let (n, r) = if i + sky >= lights.len() {
                    (1, sky_res)
                } else if l.kind == WorldLightKind::Directional {
                    (1, 2 * light_res)
                } else {
                    (6, light_res)
                };
                for _ in 0..n {
                    tiles.push(Tile {
                        w: r.min(width),
                        h: r.min(width),
                    });
                }
            }
            let (pos, height) = pack(&tiles, width);
            if height <= self.max_dim || vpl_res <= 4 {
                if height > self.max_dim {
                    return Err(GpuError::Unsupported(format!(
                        "{} VPLs do not fit a {}-texel shadow atlas even at 4×4 texels a face",
                        vpls.len(),
                        self.max_dim
                    )));
                }
                break (tiles, pos, height.max(1));
            }
            vpl_res /= 2;
            if !self.warned {
                self.warnings.push(format!(
                    "the shadow atlas is too large for the adapter; VPL shadow maps reduced to {vpl_res} texels"
                ));
                self.warned = true;
            }
        };
        if self.atlas.width() < width || self.atlas.height() < height {
            let h = height.next_power_of_two().min(self.max_dim).max(height);
            (self.atlas, self.ids) = Self::atlas_textures(gpu, width, h);
            self.atlas_view = self.atlas.create_view(&Default::default());
            self.ids_view = self.ids.create_view(&Default::default());
        }
        if tiles.len() > self.view_capacity {
            self.view_capacity = tiles.len().next_power_of_two();
            self.views = Self::view_buffer(gpu, self.view_capacity);
        }
        let (aw, ah) = (self.atlas.width() as f32, self.atlas.height() as f32);
        let mut out = Vec::with_capacity(tiles.len());
        let push = |vp: Mat4, texel: [f32; 4], out: &mut Vec<GpuView>| {
            let k = out.len();
            let (x, y) = pos[k];
            let t = &tiles[k];
            out.push(GpuView {
                view_proj: vp.to_cols_array(),
                tile: [
                    x as f32 / aw,
                    y as f32 / ah,
                    t.w as f32 / aw,
                    t.h as f32 / ah,
                ],
                texel,
                pad: [[0.0; 4]; 10],
            });
        };
        let full = frustum_reversed(-near, near, -near, near, near);
        let half = frustum_reversed(-near, near, 0.0, near, near);
        let vpl_texel = [2.0 / vpl_res as f32, 0.0, 0.0, 0.0];
        for v in vpls {
            push(full * look_to(v.eye, v.n, v.b), vpl_texel, &mut out);
            for dir in [v.t, -v.t, v.b, -v.b] {
                push(half * look_to(v.eye, dir, v.n), vpl_texel, &mut out);
            }
        }
        let mut firsts = Vec::with_capacity(lights.len());
        for (i, l) in lights.iter().enumerate() {
            firsts.push(out.len() as u32);
            if l.kind == WorldLightKind::Directional {
                let res = if i + sky >= lights.len() {
                    sky_res
                } else {
                    2 * light_res
                };
                let d = l.direction.normalize();
                let up = if d.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
                let view = look_to(centre - d * (2.0 * radius), d, up);
                let proj =
                    orthographic_reversed(-radius, radius, -radius, radius, 0.0, 4.0 * radius);
                push(
                    proj * view,
                    [0.0, 2.0 * radius / res as f32, 0.0, 0.0],
                    &mut out,
                );
            } else {
                let texel = [2.0 / light_res as f32, 0.0, 0.0, 0.0];
                for (dir, up) in [
                    (Vec3::X, Vec3::Y),
                    (Vec3::NEG_X, Vec3::Y),
                    (Vec3::Y, Vec3::Z),
                    (Vec3::NEG_Y, Vec3::Z),
                    (Vec3::Z, Vec3::Y),
                    (Vec3::NEG_Z, Vec3::Y),
                ] {
                    push(full * look_to(l.position, dir, up), texel, &mut out);
                }
            }
        }
        if !out.is_empty() {
            gpu.queue
                .write_buffer(&self.views, 0, bytemuck::cast_slice(&out));
        }
        self.rects = pos
            .iter()
            .zip(&tiles)
            .map(|(&(x, y), t)| [x, y, t.w, t.h])
            .collect();
        let uv = |k: usize| [pos[k].0 as f32 / aw, pos[k].1 as f32 / ah];
        let vpl_tiles = (0..vpls.len())
            .map(|i| {
                [
                    uv(5 * i),
                    uv(5 * i + 1),
                    uv(5 * i + 2),
                    uv(5 * i + 3),
                    uv(5 * i + 4),
                ]
            })
            .collect();
        Ok(Layout {
            light_views: firsts,
            vpl_tiles,
            full_uv: [vpl_res as f32 / aw, vpl_res as f32 / ah],
            half_uv: [vpl_res as f32 / aw, vpl_res.div_ceil(2) as f32 / ah],
            near,
            vpl_res,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shelf_packing_has_no_overlaps() {
        let tiles: Vec<Tile> = (0..50)
            .map(|i| Tile {
                w: 16 + (i % 3) * 8,
                h: 8 + (i % 5) * 8,
            })
            .collect();
        let (pos, h) = pack(&tiles, 100);
        for i in 0..tiles.len() {
            let (x, y) = pos[i];
            assert!(x + tiles[i].w <= 100 && y + tiles[i].h <= h);
            for j in 0..i {
                let (x2, y2) = pos[j];
                let apart = x + tiles[i].w <= x2
                    || x2 + tiles[j].w <= x
                    || y + tiles[i].h <= y2
                    || y2 + tiles[j].h <= y;
                assert!(apart, "tiles {i} and {j} overlap");
            }
        }
    }
}
