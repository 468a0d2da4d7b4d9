//! The scene on the GPU: triangle soup (positions for rasterisation, full
//! shading data for the G-buffer resolve), materials and textures.

use crate::gpu::{Gpu, GpuError};
use crate::scene::texture::Wrap;
use crate::scene::{Scene, World};
use glam::{Vec2, Vec4};

/// Layer size of the texture array; larger textures are resampled down.
pub const MAX_TEXTURE_SIZE: u32 = 1024;

/// Must match `Material` in `shaders/resolve.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuMaterial {
    albedo: [f32; 4],
    emission: [f32; 4],
    tex: [i32; 4],
}
pub const MATERIAL_SIZE: usize = 48;
const _: () = assert!(std::mem::size_of::<GpuMaterial>() == MATERIAL_SIZE);

pub struct GpuScene {
    /// Triangle-soup positions (3 vertices per triangle).
    pub vertices: wgpu::Buffer,
    /// 7 vec4 per triangle, see `shaders/resolve.wgsl`.
    pub triangles: wgpu::Buffer,
    pub materials: wgpu::Buffer,
    pub textures: wgpu::Texture,
    pub texture_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    pub triangle_count: u32,
    uploaded: Vec<[glam::Vec3; 3]>,
    /// What the upload had to leave out, for the caller to report.
    pub warnings: Vec<String>,
}

fn wrap_code(w: Wrap) -> i32 {
    match w {
        Wrap::Repeat => 0,
        Wrap::Clamp => 1,
        Wrap::Mirror => 2,
    }
}

impl GpuScene {
    pub fn new(gpu: &Gpu, scene: &Scene, world: &World) -> Result<Self, GpuError> {
        let limits = gpu.limits();
        let n = world.triangles.len();
        let vsize = (n * 36) as u64;
        let tsize = (n * 7 * 16) as u64;
        let largest = vsize.max(tsize);
        if largest > limits.max_buffer_size || tsize > limits.max_storage_buffer_binding_size {
            return Err(GpuError::Unsupported(format!(
                "the scene's {n} triangles need a {tsize}-byte buffer; this adapter allows {} bytes",
                limits
                    .max_storage_buffer_binding_size
                    .min(limits.max_buffer_size)
            )));
        }
        let vertices = gpu.buffer(
            "vertices",
            vsize,
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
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
                    texels.push(255);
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
                albedo: m.albedo.extend(0.0).to_array(),
                emission: m.emission.extend(0.0).to_array(),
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
        let mut s = Self {
            vertices,
            triangles,
            materials,
            textures,
            texture_view,
            sampler,
            triangle_count: n as u32,
            uploaded: Vec::new(),
            warnings,
        };
        s.update(gpu, world);
        Ok(s)
    }

    /// Uploads the world's triangles if they changed since the last upload.
    /// Returns true if they did.
    pub fn update(&mut self, gpu: &Gpu, world: &World) -> bool {
        if self.uploaded == world.triangles {
            return false;
        }
        assert_eq!(
            world.triangles.len(),
            self.triangle_count as usize,
            "the scene's triangle count is fixed"
        );
        gpu.queue
            .write_buffer(&self.vertices, 0, bytemuck::cast_slice(&world.triangles));
        let mut data: Vec<Vec4> = Vec::with_capacity(world.triangles.len() * 7);
        for (t, s) in world.triangles.iter().zip(&world.shading) {
            let m = f32::from_bits(s.material);
            data.push(t[0].extend(m));
            data.push(t[1].extend(s.uvs[0].x));
            data.push(t[2].extend(s.uvs[0].y));
            data.push(s.normals[0].extend(s.uvs[1].x));
            data.push(s.normals[1].extend(s.uvs[1].y));
            data.push(s.normals[2].extend(s.uvs[2].x));
            data.push(Vec4::new(s.uvs[2].y, 0.0, 0.0, 0.0));
        }
        if !data.is_empty() {
            gpu.queue
                .write_buffer(&self.triangles, 0, bytemuck::cast_slice(&data));
        }
        self.uploaded = world.triangles.clone();
        true
    }
}
