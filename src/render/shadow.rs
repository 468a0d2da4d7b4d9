//! Shadow pass: a depth map for every VPL and each of the sky's directions,
//! packed into one depth atlas, each drawn from the full geometry and kept from frame
//! to frame while it stays valid (Laine et al., "Incremental Instant
//! Radiosity", EGSR 2007).
//!
//! **Kept maps.** VPL maps live in fixed slots of the atlas (slot s at a
//! fixed place, 5 faces). A VPL keeps its slot while its eye and normal
//! are unchanged bit for bit (its tangent frame follows from the normal)
//! and nothing that moved can lie in its view. Each frame draws maps only
//! for the VPLs without one, at most the frame's budget of them
//! ([`Upload::budget`]); the others have no map this frame and the gathers
//! trace a shadow ray per receiver for them (`VplShadow::Ray`), so every
//! frame is exact. The sky's maps are kept while their views are unchanged
//! and the geometry is still.
//!
//! **What moved geometry invalidates** ([`ShadowPass::geometry_moved`],
//! `kept.rs`): the bounding box of every triangle that changed, before and
//! after the move (`GpuScene::update` finds them). A VPL's hemicube sees
//! only the half-space in front of its plane (and a segment from the VPL
//! to a receiver it lights lies in it), so a map is dropped when any
//! corner of that box lies in front of or on the VPL's plane. The sky's
//! maps are redrawn on any move.
//!
//! A VPL emits into a hemisphere, covered by a hemicube: the full face along
//! its normal plus the upper halves of the four side faces (3 R² texels).
//! Perspective faces project straight edges to straight edges, so no
//! tessellation is needed (paraboloid maps would need it), and contact
//! shadows stay tight. Each of the sky's directions gets one orthographic
//! map over the scene's bounding sphere. The file's punctual lights and the
//! sun have no map: their shadows are exact rays (`shaders/punctual.wgsl`).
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

use super::kept::{Assignment, Kept, box_in_front};
use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::layout::*;
use crate::gpu::projection::{frustum_reversed, look_to, orthographic_reversed};
use crate::gpu::scene::raster_layout;
use crate::gpu::{
    BindGroupCache, Gpu, GpuError, Res, draw_tiles, position_pipeline, raster_pipeline, texture_2d,
};
use crate::scene::WorldLight;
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
        texels: [f32; 4],
        pad: [[f32; 4]; 9],
    }
}

#[derive(Clone, Copy)]
struct Tile {
    w: u32,
    h: u32,
}

/// Where this frame's views landed, for the passes that look them up.
#[derive(Clone, Debug, Default)]
pub struct Layout {
    /// First view of each punctual light.
    pub light_views: Vec<u32>,
    /// Atlas uv origin of each VPL's five faces, or none: the VPL waits
    /// for its map (over the frame's budget) and takes shadow rays.
    pub vpl_tiles: Vec<Option<[[f32; 2]; 5]>>,
    /// uv size of a full face and of a half face.
    pub full_uv: [f32; 2],
    pub half_uv: [f32; 2],
    /// Near plane of the VPL views (their far plane is at infinity).
    pub near: f32,
    /// Hemicube face size actually used (reduced if the atlas would not fit).
    pub vpl_res: u32,
    /// VPL maps drawn this frame, and kept from an earlier frame.
    pub drawn: usize,
    pub kept: usize,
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

/// What one frame's shadow upload is given.
pub struct Upload<'a> {
    /// The VPLs with hemicubes (kept or to draw), and each one's priority
    /// for the budget (its importance to the view).
    pub vpls: &'a [VplFrame],
    pub priority: &'a [f64],
    /// Maps drawn this frame at most (the rest wait, with rays).
    pub budget: usize,
    /// Keep maps between frames; false: draw every map every frame.
    pub keep: bool,
    /// The sky's directions (directional lights), a map each.
    pub sky: &'a [WorldLight],
    /// The scene's bounding sphere.
    pub sphere: (Vec3, f32),
    /// Hemicube face and sky map sizes, texels.
    pub res: (u32, u32),
}

pub struct ShadowPass {
    pipeline: wgpu::RenderPipeline,
    /// A band around each triangle thinner than two texels, after the
    /// triangles, into the VPLs' maps (`vs_thin` in shaders/shadow.wgsl).
    thin: wgpu::RenderPipeline,
    /// Clears one tile (depth 0, id 0) before it is drawn again.
    clear: wgpu::RenderPipeline,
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
    /// This frame's draws: (view index, pixel rectangle), the lights'
    /// first; the VPLs' from `vpl_rects`.
    rects: Vec<(u32, [u32; 4])>,
    vpl_rects: usize,
    /// Tiles cleared before this frame's draws (unless `clear_all`), as
    /// `draw_tiles` takes them (the clear reads no view: view 0).
    clears: Vec<(u32, [u32; 4])>,
    /// Clear the whole atlas: nothing in it is kept.
    clear_all: bool,
    kept: Kept,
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
        let vertices = wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &[],
        };
        let clear = raster_pipeline(
            gpu,
            "shadow clear",
            (&module, ("vs_clear", "fs_clear")),
            &bgl,
            vertices.clone(),
            (FORMAT, wgpu::CompareFunction::Always),
            Some(ID_FORMAT),
        );
        // Stride 0: `vs_thin` reads `tris`, 6 vertices a triangle.
        let thin = raster_pipeline(
            gpu,
            "shadow thin",
            (&module, ("vs_thin", "fs")),
            &bgl,
            wgpu::VertexBufferLayout {
                array_stride: 0,
                ..vertices
            },
            (FORMAT, wgpu::CompareFunction::Greater),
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
            thin,
            clear,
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
            vpl_rects: 0,
            clears: Vec::new(),
            clear_all: true,
            kept: Kept::default(),
            max_dim: gpu.limits().max_texture_dimension_2d,
            warned: false,
            warnings: Vec::new(),
        })
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        let scene = f.scene;
        // Reversed Z: the depth clears to 0, infinitely far. Kept maps load
        // what the atlas holds and clear only the tiles drawn again.
        let (ids, depth) = if self.clear_all {
            (
                wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                wgpu::LoadOp::Clear(0.0),
            )
        } else {
            (wgpu::LoadOp::Load, wgpu::LoadOp::Load)
        };
        let mut pass = crate::gpu::color_depth_pass(
            encoder,
            "shadow",
            (&self.ids_view, ids),
            (&self.atlas_view, depth, wgpu::StoreOp::Store),
            f.timer.render("shadow"),
        );
        // The materials only where the scene is alpha-tested: the opaque
        // pipeline binds what it did before masks existed.
        let mut res = vec![Res::BufSized(&self.views, VIEW_STRIDE)];
        res.extend(scene.material_resources());
        let n = if scene.masked { 5 } else { 2 };
        let bind_group = self.bind_group.get(f.gpu, "shadow", &self.bgl, &res[..n]);
        if !self.clear_all && !self.clears.is_empty() {
            pass.set_pipeline(&self.clear);
            draw_tiles(
                &mut pass,
                bind_group,
                (&scene.vertices, 3),
                &self.clears,
                VIEW_STRIDE,
            );
        }
        if scene.triangle_count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        let vertices = (&scene.vertices, scene.triangle_count * 3);
        draw_tiles(&mut pass, bind_group, vertices, &self.rects, VIEW_STRIDE);
        let vpls = &self.rects[self.vpl_rects..];
        if !vpls.is_empty() {
            pass.set_pipeline(&self.thin);
            let bands = (&scene.vertices, scene.triangle_count * 6);
            draw_tiles(&mut pass, bind_group, bands, vpls, VIEW_STRIDE);
        }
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

    /// The geometry moved within the box `lo`..`hi` (before and after;
    /// NaN: anywhere): drops the kept maps that what moved may affect (see
    /// the module doc) and the lights' maps.
    pub fn geometry_moved(&mut self, (lo, hi): (Vec3, Vec3)) {
        self.kept.lights = None;
        for s in 0..self.kept.slots.len() {
            if let Some((_, v)) = self.kept.slots[s]
                && box_in_front(lo, hi, v.eye, v.n)
            {
                self.kept.drop_slot(s);
            }
        }
    }

    /// Lays out and uploads this frame's views: the sky's directions'
    /// first, then 5 per VPL map drawn this frame. VPL maps are kept where
    /// they can be (see the module doc).
    pub fn upload(&mut self, gpu: &Gpu, u: &Upload) -> Result<Layout, GpuError> {
        let (lights, (centre, radius)) = (u.sky, u.sphere);
        let (mut vpl_res, sky_res) = u.res;
        let near = NEAR * radius;
        let width = self.max_dim.min(4096);
        let sky_res = sky_res.min(width).max(4);
        let light_tiles = vec![
            Tile {
                w: sky_res,
                h: sky_res,
            };
            lights.len()
        ];
        let (light_pos, light_h) = pack(&light_tiles, width);
        // VPL slots: a full face over four half faces, in rows across the
        // atlas, above the lights. Shrink the faces until the atlas fits
        // the adapter.
        let wanted = u
            .vpls
            .len()
            .max(if u.keep { self.kept.slots.len() } else { 0 });
        let (slot, per_row, region) = loop {
            let slot = (vpl_res, vpl_res + 4 * vpl_res.div_ceil(2));
            let per_row = (width / vpl_res).max(1) as usize;
            let region = wanted.div_ceil(per_row) as u32 * slot.1;
            let height = region + light_h;
            if height <= self.max_dim || vpl_res <= 4 {
                if height > self.max_dim {
                    return Err(GpuError::Unsupported(format!(
                        "{} VPLs do not fit a {}-texel shadow atlas even at 4×4 texels a face",
                        u.vpls.len(),
                        self.max_dim
                    )));
                }
                break (slot, per_row, region);
            }
            vpl_res /= 2;
            if !self.warned {
                self.warnings.push(format!(
                    "the shadow atlas is too large for the adapter; VPL shadow maps reduced to {vpl_res} texels"
                ));
                self.warned = true;
            }
        };
        let height = (region + light_h).max(1);
        let mut fresh = !u.keep || self.kept.res != vpl_res;
        if self.atlas.width() < width || self.atlas.height() < height {
            // Growing clears every kept map, so leave room for half as many
            // VPLs again: the VPL count varies from frame to frame (MH's
            // past states add up to about a third, `--mh-history`).
            let roomy = (wanted + wanted / 2).div_ceil(per_row) as u32 * slot.1 + light_h;
            let h = roomy.next_power_of_two().min(self.max_dim).max(height);
            (self.atlas, self.ids) = Self::atlas_textures(gpu, width, h);
            self.atlas_view = self.atlas.create_view(&Default::default());
            self.ids_view = self.ids.create_view(&Default::default());
            fresh = true;
        }
        if fresh {
            self.kept.clear();
        }
        self.kept.res = vpl_res;
        self.kept
            .slots
            .resize(wanted.div_ceil(per_row) * per_row, None);
        self.clear_all = fresh;
        let (aw, ah) = (self.atlas.width() as f32, self.atlas.height() as f32);
        let slot_at = |s: usize| ((s % per_row) as u32 * slot.0, (s / per_row) as u32 * slot.1);
        let face_at = |s: usize, face: u32| {
            let (x, y) = slot_at(s);
            let half = vpl_res.div_ceil(2);
            match face {
                0 => [x, y, vpl_res, vpl_res],
                f => [x, y + vpl_res + (f - 1) * half, vpl_res, half],
            }
        };

        let k = &mut self.kept;
        let Assignment {
            slot_of,
            drawn,
            kept,
        } = k.assign(u.vpls, u.priority, u.budget);

        // Views: the lights' (every frame, so that their indices hold),
        // then the drawn VPLs' faces.
        let mut out = Vec::with_capacity(light_tiles.len() + 5 * drawn.len());
        let view = |vp: Mat4, rect: [u32; 4], texel: [f32; 4]| GpuView {
            view_proj: vp.to_cols_array(),
            tile: [
                rect[0] as f32 / aw,
                rect[1] as f32 / ah,
                rect[2] as f32 / aw,
                rect[3] as f32 / ah,
            ],
            texel,
            texels: [rect[2] as f32, rect[3] as f32, 0.0, 0.0],
            pad: [[0.0; 4]; 9],
        };
        let light_rect = |k: usize| {
            let ((x, y), t) = (light_pos[k], &light_tiles[k]);
            [x, region + y, t.w, t.h]
        };
        let full = frustum_reversed(-near, near, -near, near, near);
        let half = frustum_reversed(-near, near, 0.0, near, near);
        let mut firsts = Vec::with_capacity(lights.len());
        for l in lights {
            firsts.push(out.len() as u32);
            let d = l.direction.normalize();
            let up = if d.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
            let look = look_to(centre - d * (2.0 * radius), d, up);
            let proj = orthographic_reversed(-radius, radius, -radius, radius, 0.0, 4.0 * radius);
            let texel = [0.0, 2.0 * radius / sky_res as f32, 0.0, 0.0];
            out.push(view(proj * look, light_rect(out.len()), texel));
        }
        // The lights' views as uploaded (matrix, tile and texel), bit for bit.
        let light_views: Vec<u8> = bytemuck::cast_slice(&out).to_vec();
        let lights_drawn = self.clear_all || k.lights.as_ref() != Some(&light_views);
        k.lights = Some(light_views);
        self.rects.clear();
        self.clears.clear();
        if lights_drawn {
            self.rects
                .extend((0..out.len()).map(|i| (i as u32, light_rect(i))));
            if light_h > 0 {
                self.clears.push((0, [0, region, width, light_h]));
            }
        }
        self.vpl_rects = self.rects.len();
        let vpl_texel = [2.0 / vpl_res as f32, 0.0, 0.0, 0.0];
        for &(i, s) in &drawn {
            let v = &u.vpls[i];
            let vp = full * look_to(v.eye, v.n, v.b);
            self.rects.push((out.len() as u32, face_at(s, 0)));
            out.push(view(vp, face_at(s, 0), vpl_texel));
            for (f, dir) in (1..).zip([v.t, -v.t, v.b, -v.b]) {
                let vp = half * look_to(v.eye, dir, v.n);
                self.rects.push((out.len() as u32, face_at(s, f)));
                out.push(view(vp, face_at(s, f), vpl_texel));
            }
            let (x, y) = slot_at(s);
            self.clears.push((0, [x, y, slot.0, slot.1]));
        }
        if out.len() > self.view_capacity {
            self.view_capacity = out.len().next_power_of_two();
            self.views = Self::view_buffer(gpu, self.view_capacity);
        }
        if !out.is_empty() {
            gpu.queue
                .write_buffer(&self.views, 0, bytemuck::cast_slice(&out));
        }
        let uv = |r: [u32; 4]| [r[0] as f32 / aw, r[1] as f32 / ah];
        let vpl_tiles = slot_of
            .iter()
            .map(|s| s.map(|s| [0, 1, 2, 3, 4].map(|f| uv(face_at(s, f)))))
            .collect();
        Ok(Layout {
            light_views: firsts,
            vpl_tiles,
            full_uv: [vpl_res as f32 / aw, vpl_res as f32 / ah],
            half_uv: [vpl_res as f32 / aw, vpl_res.div_ceil(2) as f32 / ah],
            near,
            vpl_res,
            drawn: drawn.len(),
            kept,
        })
    }
}

impl super::Renderer {
    /// Wall-clock ms of the last frame's shadow stage (hemicubes and
    /// imperfect maps) run again on its own and waited for: the benchmarks'
    /// measure, since lavapipe's timestamps miss most of the ISM splat.
    pub fn time_shadow_stage(&mut self) -> Result<f64, super::RenderError> {
        self.gpu.wait()?;
        let start = std::time::Instant::now();
        self.timer.begin_frame();
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        let plan = super::plan::FramePlan::new(&self.settings, self.frames, self.settings.vpls);
        self.encode(&plan, &mut enc, super::Encode::Shadows);
        self.gpu.queue.submit([enc.finish()]);
        self.gpu.wait()?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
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
