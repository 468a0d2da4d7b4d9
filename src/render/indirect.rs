//! Indirect pass: the sum over VPLs with a clamped geometry term and
//! hemicube shadows, added to the direct pass, then blended into the
//! running mean (Keller's accumulation buffer).
//!
//! VPLs are uploaded in chunks of one uniform-buffer binding each (as many
//! as the adapter's `max_uniform_buffer_binding_size` allows, 511 at 64 KiB)
//! and summed by one dispatch per chunk. On lavapipe this is about 6× faster
//! than reading them from a storage buffer.

use super::shadow::{
    Layout, Lookup, VplFrame, hemicube_layout, hemicube_resources, lookup_layout, lookup_resources,
};
use crate::gpu::layout::*;
use crate::gpu::timer::Timer;
use crate::gpu::{
    CachedBindGroup, Gpu, GpuError, Res, bind_group, compute_pipeline_with, image_pass,
};
use glam::Vec3;
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/indirect.wgsl")
);
/// The declaration of the chunk size in `indirect.wgsl`, replaced by
/// [`source`].
const CHUNK_DECL: &str = "const VPL_CHUNK: u32 = 511u;";
/// VPLs per chunk with a 64 KiB uniform-buffer binding (the WGSL's value).
pub const DEFAULT_CHUNK: usize = 511;

/// The indirect shader with `VPL_CHUNK` set to `chunk`. Fails if the WGSL
/// no longer declares it exactly as [`CHUNK_DECL`], so the substitution can
/// never silently do nothing.
pub fn source(chunk: usize) -> Result<String, GpuError> {
    if SOURCE.matches(CHUNK_DECL).count() != 1 {
        return Err(GpuError::Unsupported(format!(
            "shaders/indirect.wgsl must declare `{CHUNK_DECL}` exactly once"
        )));
    }
    Ok(SOURCE.replace(CHUNK_DECL, &format!("const VPL_CHUNK: u32 = {chunk}u;")))
}

/// Bytes of one chunk of `chunk` VPLs: the header slot and the VPLs.
pub const fn chunk_size(chunk: usize) -> usize {
    HEADER_SIZE + chunk * VPL_SIZE
}

/// GPU layout of one VPL. Must match `Vpl` in `shaders/indirect.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVpl {
    pub position: [f32; 4],
    pub normal: [f32; 4],
    pub tangent: [f32; 4],
    pub bitangent: [f32; 4],
    pub power: [f32; 4],
    pub tiles: [[f32; 4]; 3],
}

impl GpuVpl {
    pub fn new(f: &VplFrame, power: Vec3, tiles: &[[f32; 2]; 5]) -> Self {
        let p = if power.is_finite() { power } else { Vec3::ZERO };
        Self {
            position: f.eye.extend(0.0).to_array(),
            normal: f.n.extend(0.0).to_array(),
            tangent: f.t.extend(0.0).to_array(),
            bitangent: f.b.extend(0.0).to_array(),
            power: p.extend(0.0).to_array(),
            tiles: [
                [tiles[0][0], tiles[0][1], tiles[1][0], tiles[1][1]],
                [tiles[2][0], tiles[2][1], tiles[3][0], tiles[3][1]],
                [tiles[4][0], tiles[4][1], 0.0, 0.0],
            ],
        }
    }
}

pub const VPL_SIZE: usize = 128;
const _: () = assert!(std::mem::size_of::<GpuVpl>() == VPL_SIZE);

/// Must match the fields of `Chunk` before `vpls` in `shaders/indirect.wgsl`;
/// one VPL slot wide, so that the VPLs stay 128-byte aligned.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ChunkHeader {
    header: [u32; 4],
    face_uv: [f32; 4],
    view: [f32; 4],
    pad: [[f32; 4]; 5],
}
const HEADER_SIZE: usize = VPL_SIZE;
const _: () = assert!(std::mem::size_of::<ChunkHeader>() == HEADER_SIZE);

pub struct IndirectPass {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: CachedBindGroup,
    /// VPLs per chunk.
    chunk: usize,
    chunks: wgpu::Buffer,
    chunk_capacity: usize,
    /// Dynamic offset of each chunk uploaded this frame.
    offsets: Vec<u32>,
    generation: u64,
}

impl IndirectPass {
    /// `shadows = false` skips every shadow lookup (benchmarks of the roof
    /// only); `exact_edges` traces a ray where the shadow map is undecided.
    pub fn new(gpu: &Gpu, shadows: bool, exact_edges: bool) -> Result<Self, GpuError> {
        let limit = gpu.limits().max_uniform_buffer_binding_size.min(65536) as usize;
        // One header slot plus the VPLs; an even slot count keeps the chunk
        // stride a multiple of 256 bytes (the dynamic-offset alignment).
        let slots = (limit / VPL_SIZE) & !1;
        if slots < 2 {
            return Err(GpuError::Unsupported(format!(
                "uniform buffers of {limit} bytes are too small"
            )));
        }
        let chunk = slots - 1;
        let source = source(chunk)?;
        let (pipeline, bgl) = compute_pipeline_with(
            gpu,
            "indirect",
            &source,
            &[
                lookup_layout(),
                vec![
                    uniform(5, true, S::COMPUTE),
                    storage(6, true, S::COMPUTE),
                    storage(7, false, S::COMPUTE),
                    storage(8, false, S::COMPUTE),
                ],
                hemicube_layout(9),
            ]
            .concat(),
            &[
                ("SHADOWS", if shadows { 1.0 } else { 0.0 }),
                ("EXACT_EDGES", if exact_edges { 1.0 } else { 0.0 }),
            ],
        )?;
        let chunks = Self::chunk_buffer(gpu, chunk, 1);
        Ok(Self {
            pipeline,
            bgl,
            bind_group: CachedBindGroup::default(),
            chunk,
            chunks,
            chunk_capacity: 1,
            offsets: vec![0],
            generation: 0,
        })
    }

    fn stride(&self) -> u64 {
        chunk_size(self.chunk) as u64
    }

    fn chunk_buffer(gpu: &Gpu, chunk: usize, n: usize) -> wgpu::Buffer {
        gpu.buffer(
            "vpl chunks",
            (n * chunk_size(chunk)) as u64,
            // Storage too: the edges pass reads VPLs from it.
            wgpu::BufferUsages::UNIFORM
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST,
        )
    }

    /// The chunk buffer (the edges pass reads VPLs from it).
    pub fn chunks(&self) -> &wgpu::Buffer {
        &self.chunks
    }

    /// VPLs per chunk.
    pub fn chunk(&self) -> usize {
        self.chunk
    }

    /// Bumped whenever the chunk buffer is replaced.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Uploads this frame's VPLs. `ray_offset`: how far exact shadow rays
    /// start off the receiver's surface (`World::ray_offset`).
    pub fn prepare(&mut self, gpu: &Gpu, vpls: &[GpuVpl], layout: &Layout, ray_offset: f32) {
        let n_chunks = vpls.len().div_ceil(self.chunk).max(1);
        if n_chunks > self.chunk_capacity {
            self.chunk_capacity = n_chunks.next_power_of_two();
            self.chunks = Self::chunk_buffer(gpu, self.chunk, self.chunk_capacity);
            self.generation += 1;
        }
        let mut data: Vec<u8> = Vec::with_capacity(n_chunks * self.stride() as usize);
        for c in 0..n_chunks {
            let part =
                &vpls[(c * self.chunk).min(vpls.len())..((c + 1) * self.chunk).min(vpls.len())];
            let header = ChunkHeader {
                header: [part.len() as u32, (c == 0) as u32, 0, c as u32],
                face_uv: [
                    layout.full_uv[0],
                    layout.full_uv[1],
                    layout.half_uv[0],
                    layout.half_uv[1],
                ],
                view: [
                    layout.near,
                    vpls.len() as f32,
                    2.0 / layout.vpl_res.max(1) as f32,
                    ray_offset,
                ],
                pad: [[0.0; 4]; 5],
            };
            data.extend_from_slice(bytemuck::bytes_of(&header));
            data.extend_from_slice(bytemuck::cast_slice(part));
            data.resize((c + 1) * self.stride() as usize, 0);
        }
        gpu.queue.write_buffer(&self.chunks, 0, &data);
        let stride = self.stride();
        self.offsets.clear();
        self.offsets
            .extend((0..n_chunks as u64).map(|c| (c * stride) as u32));
    }

    pub fn encode(&mut self, l: &Lookup, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        let (gpu, t, shadow) = (l.gpu, l.targets, l.shadow);
        let key = shadow.generation ^ (t.generation << 20) ^ (self.generation << 40);
        let stride = self.stride();
        let (bgl, chunks) = (&self.bgl, &self.chunks);
        let bg = self.bind_group.get(key, || {
            let mut res = lookup_resources(t, shadow);
            res.extend([
                Res::BufSized(chunks, stride),
                Res::Buf(&t.direct),
                Res::Buf(&t.frame),
                Res::Buf(&t.edges),
            ]);
            res.extend(hemicube_resources(l));
            bind_group(gpu, "indirect", bgl, &res)
        });
        image_pass(
            encoder,
            timer,
            "indirect",
            (&self.pipeline, bg),
            &self.offsets,
            t.size,
        );
    }
}
