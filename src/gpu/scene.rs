//! The scene on the GPU: triangle soup (positions for rasterisation, full
//! shading data for the G-buffer resolve), materials and textures.

use crate::gpu::{Gpu, GpuError};
use crate::scene::texture::Wrap;
use crate::scene::{Scene, World};
use crate::trace::Bvh;
use glam::{Vec2, Vec4};

/// Layer size of the texture array; larger textures are resampled down.
pub const MAX_TEXTURE_SIZE: u32 = 1024;

crate::gpu_struct! {
    /// Must match `Material` in `shaders/material.wgsl`.
    struct GpuMaterial [pub MATERIAL_SIZE = 48] {
        albedo: [f32; 4],
        emission: [f32; 4],
        tex: [i32; 4],
    }
}

/// vec4s per triangle in [`GpuScene::triangles`]. Must match `TRI_STRIDE`
/// in `shaders/common.wgsl`.
pub const TRI_VEC4: usize = 8;

pub struct GpuScene {
    /// Triangle-soup positions (3 vertices per triangle).
    pub vertices: wgpu::Buffer,
    /// [`TRI_VEC4`] vec4 per triangle, see `shaders/resolve.wgsl`.
    pub triangles: wgpu::Buffer,
    pub materials: wgpu::Buffer,
    pub textures: wgpu::Texture,
    pub texture_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    pub triangle_count: u32,
    /// Surface of each triangle (see [`surfaces`]), fixed at creation.
    surfaces: Vec<u32>,
    /// Each surface's plane (n, n · p), indexed by id (0 unused), updated
    /// with the triangles.
    pub planes: wgpu::Buffer,
    uploaded: Vec<[glam::Vec3; 3]>,
    /// What the upload had to leave out, for the caller to report.
    pub warnings: Vec<String>,
    /// Whether any triangle is alpha-tested: the raster passes then use
    /// their alpha-testing entry points (`fs_masked`).
    pub masked: bool,
    /// The hardware acceleration structure, once [`Self::ensure_accel`]
    /// made it.
    pub accel: Option<super::accel::Accel>,
}

/// Layout entries for the scene's triangles, materials, textures and their
/// sampler at bindings `first..first + 4`: `tris`, `materials`, `textures`
/// and `tex_sampler` of `shaders/material.wgsl`. `tris` is visible to
/// `tris_stages`, the rest to `stages`.
pub fn material_layout(
    first: u32,
    tris_stages: wgpu::ShaderStages,
    stages: wgpu::ShaderStages,
) -> [wgpu::BindGroupLayoutEntry; 4] {
    use crate::gpu::layout::{sampler, storage, texture};
    [
        storage(first, true, tris_stages),
        storage(first + 1, true, stages),
        texture(
            first + 2,
            wgpu::TextureSampleType::Float { filterable: true },
            wgpu::TextureViewDimension::D2Array,
            stages,
        ),
        sampler(first + 3, wgpu::SamplerBindingType::Filtering, stages),
    ]
}

/// The bind group layout of a raster pass over the scene: `first` at
/// binding 0, then `shaders/scene_bindings.wgsl`'s (the triangles, and with
/// `materials` the materials, textures and sampler too).
pub fn raster_layout(
    gpu: &Gpu,
    label: &str,
    first: wgpu::BindGroupLayoutEntry,
    materials: bool,
) -> wgpu::BindGroupLayout {
    let entries = [
        &[first][..],
        &material_layout(
            1,
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            wgpu::ShaderStages::FRAGMENT,
        )[..],
    ]
    .concat();
    gpu.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &entries[..if materials { 5 } else { 2 }],
        })
}

fn wrap_code(w: Wrap) -> i32 {
    match w {
        Wrap::Repeat => 0,
        Wrap::Clamp => 1,
        Wrap::Mirror => 2,
    }
}

impl GpuScene {
    /// Bytes of its buffers and textures (textures as RGBA8 layers).
    pub fn memory(&self) -> u64 {
        let t = &self.textures;
        self.vertices.size()
            + self.triangles.size()
            + self.materials.size()
            + self.planes.size()
            + t.width() as u64 * t.height() as u64 * t.depth_or_array_layers() as u64 * 4
    }

    /// The resources of [`material_layout`], in its order.
    pub fn material_resources(&self) -> [crate::gpu::Res<'_>; 4] {
        use crate::gpu::Res;
        [
            Res::Buf(&self.triangles),
            Res::Buf(&self.materials),
            Res::View(&self.texture_view),
            Res::Sampler(&self.sampler),
        ]
    }

    pub fn new(gpu: &Gpu, scene: &Scene, world: &World) -> Result<Self, GpuError> {
        let limits = gpu.limits();
        let n = world.triangles.len();
        let vsize = (n * 36) as u64;
        let tsize = (n * TRI_VEC4 * 16) as u64;
        let largest = vsize.max(tsize);
        if largest > limits.max_buffer_size || tsize > limits.max_storage_buffer_binding_size {
            return Err(GpuError::Unsupported(format!(
                "the scene's {n} triangles need a {tsize}-byte buffer; this adapter allows {} bytes",
                limits
                    .max_storage_buffer_binding_size
                    .min(limits.max_buffer_size)
            )));
        }
        // Storage too: the imperfect shadow maps place their points from it.
        // Ray queries build their BLAS from it.
        let rq = gpu.caps.ray_queries && n > 0;
        let blas_input = if rq {
            wgpu::BufferUsages::BLAS_INPUT
        } else {
            wgpu::BufferUsages::empty()
        };
        let vertices = gpu.buffer(
            "vertices",
            vsize,
            wgpu::BufferUsages::VERTEX
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | blas_input,
        );
        let triangles = gpu.buffer(
            "triangles",
            tsize,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );

        // Textures: one array layer each, resampled to a common square size.
        let max_layers = limits.max_texture_array_layers as usize;
        let count = scene.textures.len().min(max_layers);
        let mut warnings = Vec::new();
        if scene.textures.len() > max_layers {
            warnings.push(format!(
                "{} textures, but the adapter allows {max_layers} array layers; the rest are ignored",
                scene.textures.len()
            ));
        }
        let size = scene
            .textures
            .iter()
            .map(|t| t.width.max(t.height))
            .max()
            .unwrap_or(1)
            .clamp(1, MAX_TEXTURE_SIZE.min(limits.max_texture_dimension_2d));
        let layers = count.max(1) as u32;
        let textures = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("material textures"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (layer, t) in scene.textures.iter().take(count).enumerate() {
            let mut texels = Vec::with_capacity((size * size * 4) as usize);
            for y in 0..size {
                for x in 0..size {
                    // Texel centres of the layer, in the source's uv space; clamp
                    // here, the shader applies the material's wrap mode.
                    let uv = Vec2::new(
                        (x as f32 + 0.5) / size as f32,
                        (y as f32 + 0.5) / size as f32,
                    );
                    let c = t.sample_wrapped(uv, Wrap::Clamp, Wrap::Clamp);
                    for v in c.to_array() {
                        texels.push(
                            (crate::frame::linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8,
                        );
                    }
                    let a = t.sample_alpha_wrapped(uv, Wrap::Clamp, Wrap::Clamp);
                    texels.push((a.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
                }
            }
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &textures,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: layer as u32,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                &texels,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(size * 4),
                    rows_per_image: Some(size),
                },
                wgpu::Extent3d {
                    width: size,
                    height: size,
                    depth_or_array_layers: 1,
                },
            );
        }
        let texture_view = textures.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("material sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let layer = |t: Option<usize>| t.filter(|&i| i < count).map_or(-1, |i| i as i32);
        let wrap = |t: Option<usize>| {
            t.and_then(|i| scene.textures.get(i))
                .map_or(0, |t| wrap_code(t.wrap_s) | (wrap_code(t.wrap_t) << 2))
        };
        let mats: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial {
                // w: alpha, and the alpha cutoff (0 never cuts).
                albedo: m.albedo.extend(m.alpha).to_array(),
                emission: m.emission.extend(m.alpha_cutoff.unwrap_or(0.0)).to_array(),
                tex: [
                    layer(m.albedo_texture),
                    layer(m.emission_texture),
                    wrap(m.albedo_texture),
                    wrap(m.emission_texture),
                ],
            })
            .collect();
        let materials = gpu.buffer_init(
            "materials",
            bytemuck::cast_slice(&mats),
            wgpu::BufferUsages::STORAGE,
        );
        let ids = surfaces(&world.triangles);
        let mut s = Self {
            vertices,
            triangles,
            materials,
            textures,
            texture_view,
            sampler,
            triangle_count: n as u32,
            planes: gpu.buffer(
                "surface planes",
                16 * (ids.iter().copied().max().unwrap_or(0) as u64 + 1),
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            ),
            surfaces: ids,
            uploaded: Vec::new(),
            warnings,
            masked: (0..n).any(|t| world.is_masked(t)),
            accel: None,
        };
        s.update(gpu, world);
        Ok(s)
    }

    /// Whether ray queries can trace this scene: the adapter has them and
    /// no triangle is alpha-tested.
    pub fn ray_queries_possible(&self, gpu: &Gpu) -> bool {
        gpu.caps.ray_queries && !self.masked && self.triangle_count > 0
    }

    /// Makes the acceleration structure, if ray queries can trace the
    /// scene and it is not made yet (only the renderers that use them pay
    /// for its build and memory).
    pub fn ensure_accel(&mut self, gpu: &Gpu) {
        if self.accel.is_none() && self.ray_queries_possible(gpu) {
            let a = super::accel::Accel::new(gpu, &self.vertices, self.triangle_count);
            self.accel = Some(a);
        }
    }

    /// Uploads the world's triangles that changed since the last upload
    /// (runs of consecutive changed triangles, so an animated node's
    /// triangles and not the whole scene's). Returns, if any did, the
    /// bounding box of the changed triangles before and after (NaN on the
    /// first upload: everything changed).
    pub fn update(&mut self, gpu: &Gpu, world: &World) -> Option<(glam::Vec3, glam::Vec3)> {
        assert_eq!(
            world.triangles.len(),
            self.triangle_count as usize,
            "the scene's triangle count is fixed"
        );
        let fresh = self.uploaded.len() != world.triangles.len();
        if fresh {
            self.uploaded = vec![[glam::Vec3::NAN; 3]; world.triangles.len()];
        }
        let runs = changed_runs(&self.uploaded, &world.triangles);
        if runs.is_empty() {
            return None;
        }
        let moved = changed_box(&self.uploaded, &world.triangles, &runs);
        let mut planes: Vec<(u32, Vec4)> = Vec::new();
        for &(a, b) in &runs {
            let tris = &world.triangles[a..b];
            gpu.queue
                .write_buffer(&self.vertices, (a * 36) as u64, bytemuck::cast_slice(tris));
            let mut data: Vec<Vec4> = Vec::with_capacity(tris.len() * TRI_VEC4);
            for ((t, s), &id) in tris
                .iter()
                .zip(&world.shading[a..b])
                .zip(&self.surfaces[a..b])
            {
                let m = f32::from_bits(s.material);
                data.push(t[0].extend(m));
                data.push(t[1].extend(s.uvs[0].x));
                data.push(t[2].extend(s.uvs[0].y));
                data.push(s.normals[0].extend(s.uvs[1].x));
                data.push(s.normals[1].extend(s.uvs[1].y));
                data.push(s.normals[2].extend(s.uvs[2].x));
                data.push(Vec4::new(s.uvs[2].y, f32::from_bits(id), 0.0, 0.0));
                let masked = u32::from(world.is_masked_material(s.material));
                data.push(Vec4::from_array(
                    [s.colors[0], s.colors[1], s.colors[2], masked].map(f32::from_bits),
                ));
                if planes.last().is_none_or(|&(last, _)| last != id) {
                    let n = crate::trace::geometric_normal(t);
                    planes.push((id, n.extend(n.dot(t[0]))));
                }
            }
            gpu.queue.write_buffer(
                &self.triangles,
                (a * TRI_VEC4 * 16) as u64,
                bytemuck::cast_slice(&data),
            );
            self.uploaded[a..b].copy_from_slice(tris);
        }
        // A surface's plane from its first changed triangle (a surface's
        // triangles are consecutive and move together).
        planes.dedup_by_key(|p| p.0);
        for (id, p) in planes {
            gpu.queue
                .write_buffer(&self.planes, id as u64 * 16, bytemuck::bytes_of(&p));
        }
        if let Some(a) = &self.accel {
            a.build(gpu, &self.vertices);
        }
        Some(moved)
    }
}

/// The bounding box of the triangles in `runs`, as they were in `old` and
/// are in `new` (NaN corners where `old` held NaN: not uploaded yet).
fn changed_box(
    old: &[[glam::Vec3; 3]],
    new: &[[glam::Vec3; 3]],
    runs: &[(usize, usize)],
) -> (glam::Vec3, glam::Vec3) {
    let mut lo = glam::Vec3::splat(f32::INFINITY);
    let mut hi = glam::Vec3::splat(f32::NEG_INFINITY);
    let mut nan = false;
    for &(a, b) in runs {
        for p in old[a..b].iter().chain(&new[a..b]).flatten() {
            nan |= p.is_nan();
            (lo, hi) = (lo.min(*p), hi.max(*p));
        }
    }
    if nan {
        (glam::Vec3::NAN, glam::Vec3::NAN)
    } else {
        (lo, hi)
    }
}

/// The runs `[a, b)` where `new` differs from `old` (bit for bit).
fn changed_runs(old: &[[glam::Vec3; 3]], new: &[[glam::Vec3; 3]]) -> Vec<(usize, usize)> {
    let same = |i: usize| bytemuck::bytes_of(&old[i]) == bytemuck::bytes_of(&new[i]);
    let mut runs = Vec::new();
    let mut i = 0;
    while i < new.len() {
        if same(i) {
            i += 1;
            continue;
        }
        let a = i;
        while i < new.len() && !same(i) {
            i += 1;
        }
        runs.push((a, i));
    }
    runs
}

/// Groups triangles into planar surfaces: two triangles share a surface if
/// they share an edge (both vertices bit-equal) and lie in one plane (normals
/// within 10⁻⁴ and each one's vertices within 10⁻⁵ of its size off the
/// other's plane). Ids start at 1 (0 marks "nothing" in the shadow atlas).
/// A shadow-map texel that shows the receiver's own surface can never
/// shadow it; one that shows another surface at the receiver's depth is
/// undecided (a coplanar floor beyond a thin wall, or a block's foot).
pub fn surfaces(triangles: &[[glam::Vec3; 3]]) -> Vec<u32> {
    use std::collections::HashMap;
    let n = triangles.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let key = |v: glam::Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let normal = |t: &[glam::Vec3; 3]| crate::trace::geometric_normal(t);
    let coplanar = |a: &[glam::Vec3; 3], b: &[glam::Vec3; 3]| {
        let (na, nb) = (normal(a), normal(b));
        let size = (a[1] - a[0]).length().max((b[1] - b[0]).length());
        na.dot(nb).abs() > 1.0 - 1e-4 && b.iter().all(|&v| na.dot(v - a[0]).abs() <= 1e-5 * size)
    };
    let mut edges: HashMap<([u32; 3], [u32; 3]), usize> = HashMap::with_capacity(3 * n);
    for (i, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            let e = if a < b { (a, b) } else { (b, a) };
            match edges.get(&e) {
                Some(&j) if coplanar(&triangles[j], t) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri] = rj;
                }
                Some(_) => {}
                None => {
                    edges.insert(e, i);
                }
            }
        }
    }
    let mut ids = HashMap::new();
    (0..n)
        .map(|i| {
            let r = find(&mut parent, i);
            let next = ids.len() as u32 + 1;
            *ids.entry(r).or_insert(next)
        })
        .collect()
}

/// The CPU BVH on the GPU, for exact shadow rays (`shaders/bvh.wgsl`):
/// nodes as two vec4 each, triangles in leaf order as three vec4 each.
pub struct GpuBvh {
    pub nodes: wgpu::Buffer,
    pub tris: wgpu::Buffer,
}

/// Bytes of one node (`Bvh::threaded`). Must match `BvhNode` in
/// `shaders/common.wgsl`.
pub const BVH_NODE_SIZE: usize = 32;
const _: () = assert!(std::mem::size_of::<[f32; 8]>() == BVH_NODE_SIZE);

impl GpuBvh {
    /// Bytes of its buffers.
    pub fn memory(&self) -> u64 {
        self.nodes.size() + self.tris.size()
    }

    pub fn new(gpu: &Gpu, bvh: &Bvh) -> Self {
        let (nodes, tris) = Self::data(bvh);
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        Self {
            nodes: gpu.buffer_init("bvh nodes", bytemuck::cast_slice(&nodes), usage),
            tris: gpu.buffer_init("bvh triangles", bytemuck::cast_slice(&tris), usage),
        }
    }

    /// Re-uploads a refitted BVH (same shape, so the same sizes).
    pub fn update(&self, gpu: &Gpu, bvh: &Bvh) {
        let (nodes, tris) = Self::data(bvh);
        gpu.queue
            .write_buffer(&self.nodes, 0, bytemuck::cast_slice(&nodes));
        gpu.queue
            .write_buffer(&self.tris, 0, bytemuck::cast_slice(&tris));
    }

    fn data(bvh: &Bvh) -> (Vec<[f32; 8]>, Vec<Vec4>) {
        // Threaded for the stackless traversal (`Bvh::threaded`).
        let mut nodes = bvh.threaded();
        let (_, tris) = bvh.flat();
        if nodes.is_empty() {
            // An empty box whose escape ends the walk: nothing is ever hit.
            let inf = f32::INFINITY;
            nodes.push([inf, inf, inf, f32::from_bits(1), -inf, -inf, -inf, 0.0]);
        }
        // The first vertex's w: the triangle's index in the scene, as bits
        // (`bvh_closest` in shaders/bvh.wgsl).
        let mut data: Vec<Vec4> = tris
            .iter()
            .zip(bvh.prims())
            .flat_map(|(t, &p)| {
                [
                    t[0].extend(f32::from_bits(p)),
                    t[1].extend(0.0),
                    t[2].extend(0.0),
                ]
            })
            .collect();
        if data.is_empty() {
            data.resize(3, Vec4::ZERO);
        }
        (nodes, data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn the_changed_box_holds_what_moved_before_and_after() {
        let tri = |z: f32| {
            [
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(0.0, 1.0, z),
            ]
        };
        let old = vec![tri(0.0), tri(5.0), tri(9.0)];
        let new = vec![tri(0.0), tri(6.0), tri(9.0)];
        let runs = changed_runs(&old, &new);
        assert_eq!(runs, vec![(1, 2)]);
        let (lo, hi) = changed_box(&old, &new, &runs);
        assert_eq!(
            (lo, hi),
            (Vec3::new(0.0, 0.0, 5.0), Vec3::new(1.0, 1.0, 6.0))
        );
        // Not uploaded yet: anywhere.
        let fresh = vec![[Vec3::NAN; 3]; 3];
        let (lo, _) = changed_box(&fresh, &new, &changed_runs(&fresh, &new));
        assert!(lo.is_nan());
    }
}
