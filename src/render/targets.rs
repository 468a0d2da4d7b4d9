//! The GPU buffers every pass of a frame shares, sized by the image: the
//! camera and shading uniforms, the G-buffer, the per-pixel sums and the
//! running mean, the lights and the edge slots.

use crate::gpu::camera::CAMERA_SIZE;
use crate::gpu::{Gpu, GpuError};

/// GPU buffers shared by the passes.
pub struct Targets {
    pub size: (u32, u32),
    pub camera: wgpu::Buffer,
    pub shading: wgpu::Buffer,
    pub gbuf: wgpu::Buffer,
    pub direct: wgpu::Buffer,
    /// Per pixel: the VPL sum before albedo (irradiance × π), written by
    /// the indirect and edges passes, read by the filter.
    pub irradiance: wgpu::Buffer,
    /// The filter's horizontal pass (interleaving only).
    pub filtered: wgpu::Buffer,
    pub frame: wgpu::Buffer,
    pub accum: wgpu::Buffer,
    pub readback: wgpu::Buffer,
    pub lights: wgpu::Buffer,
    /// Per pixel: the count and up to `edge_slots − 1` undecided VPLs
    /// (`edges.rs`).
    pub edges: wgpu::Buffer,
    pub edge_slots: u32,
}

/// Bytes the edge buffer may take: 64 MiB.
pub const EDGE_BUDGET: u64 = 64 << 20;

/// u32 per pixel in the edge buffer (the count, then the VPLs) for an image
/// of `pixels`: as many as [`EDGE_BUDGET`] allows, 8 to 64 (64 at 640×360,
/// 8 at 1920×1080). Undecided VPLs past a pixel's slots keep the map's
/// answer (`Shading.edge_slots` in `shaders/common.wgsl`).
pub fn slots(pixels: u64) -> u32 {
    (EDGE_BUDGET / (4 * pixels.max(1))).clamp(8, 64) as u32
}

crate::gpu_struct! {
    /// Must match `Shading` in `shaders/common.wgsl`.
    pub struct ShadingU [pub SHADING_SIZE = 64] {
        pub width: u32,
        pub height: u32,
        pub light_count: u32,
        /// u32 per pixel in the edge buffer (`Targets::edge_slots`).
        pub edge_slots: u32,
        pub g_max: f32,
        pub blend: f32,
        pub normal_offset: f32,
        /// K of the K×K interleaving pattern.
        pub interleave: u32,
        pub texel: [f32; 2],
        /// Weight of the filter's neighbours relative to the pixel itself.
        pub neighbours: f32,
        /// How far the punctual lights' shadow rays start off the receiver.
        pub ray_offset: f32,
        /// Rows of the emitter table (`compensate::emitter_table`).
        pub emitters: u32,
        /// Shadow rays to the emitters per pixel (`emitter_rays.rs`; 0: the
        /// VPLs carry their light) and their random key.
        pub emitter_rays: u32,
        pub emitter_seed: u32,
        pub pad: u32,
    }
}
const _: () = {
    assert!(std::mem::offset_of!(ShadingU, g_max) == 16);
    assert!(std::mem::offset_of!(ShadingU, texel) == 32);
};

crate::gpu_struct! {
    /// Must match `Light` in `shaders/direct.wgsl`.
    pub struct GpuLight [pub LIGHT_SIZE = 64] {
        pub position: [f32; 4],
        pub direction: [f32; 4],
        pub intensity: [f32; 4],
        pub view: [u32; 4],
    }
}

/// Bytes per pixel of the G-buffer (one `GPixel` of `common.wgsl`).
pub const GPIXEL_SIZE: u64 = 64;
/// Bytes per pixel of an RGBA32F image buffer.
const PIXEL_SIZE: u64 = 16;

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST);

impl Targets {
    pub fn new(gpu: &Gpu, w: u32, h: u32, lights: usize) -> Result<Self, GpuError> {
        let px = w as u64 * h as u64;
        let limit = gpu.limits().max_storage_buffer_binding_size;
        if px * GPIXEL_SIZE > limit {
            return Err(GpuError::Unsupported(format!(
                "{w}x{h} needs {} bytes of G-buffer; this adapter binds at most {limit}",
                px * GPIXEL_SIZE
            )));
        }
        let uni = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        let image = px * PIXEL_SIZE;
        Ok(Self {
            size: (w, h),
            camera: gpu.buffer("camera", CAMERA_SIZE as u64, uni),
            shading: gpu.buffer("shading", SHADING_SIZE as u64, uni),
            gbuf: gpu.buffer("gbuffer", px * GPIXEL_SIZE, wgpu::BufferUsages::STORAGE),
            direct: gpu.buffer("direct", image, wgpu::BufferUsages::STORAGE),
            irradiance: gpu.buffer("irradiance", image, wgpu::BufferUsages::STORAGE),
            filtered: gpu.buffer("filtered", image, wgpu::BufferUsages::STORAGE),
            frame: gpu.buffer(
                "frame",
                image,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            accum: gpu.buffer(
                "accumulation",
                image,
                STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: gpu.buffer(
                "readback",
                image,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            lights: gpu.buffer("lights", (lights.max(1) * LIGHT_SIZE) as u64, STORAGE),
            edges: gpu.buffer("edges", px * slots(px) as u64 * 4, STORAGE),
            edge_slots: slots(px),
        })
    }

    /// Punctual lights the light buffer holds.
    pub fn light_capacity(&self) -> usize {
        self.lights.size() as usize / LIGHT_SIZE
    }

    /// Bytes of one RGBA32F image of this size.
    pub fn image_bytes(&self) -> u64 {
        self.size.0 as u64 * self.size.1 as u64 * PIXEL_SIZE
    }
}
