//! This frame's VPLs on the GPU, as the passes that read them share them:
//! chunks of one uniform-buffer binding each (the indirect pass and the
//! compensation's gathers bind one chunk per dispatch; the edges pass reads
//! them all as storage), grouped by interleaving subset, with each subset's
//! first chunk and VPL count.
//!
//! VPLs are uploaded in chunks of one uniform-buffer binding each (as many
//! as the adapter's `max_uniform_buffer_binding_size` allows, 511 at 64 KiB)
//! and summed by one dispatch per chunk. On lavapipe this is about 6× faster
//! than reading them from a storage buffer. With K×K interleaving the VPLs
//! are grouped by subset, each subset in chunks of its own, and a chunk's
//! dispatch covers only its subset's pixels (every K-th pixel in x and y).

use crate::gpu::timer::Timer;
use crate::gpu::{Gpu, GpuError, image_pass};
use crate::vpl::VplFrame;
use glam::Vec3;

/// VPLs per chunk with a 64 KiB uniform-buffer binding (the WGSL's value).
pub const DEFAULT_CHUNK: usize = 511;
/// Most subsets: K = 8.
pub const MAX_SUBSETS: usize = 64;

/// Bytes of one chunk of `chunk` VPLs: the header slot and the VPLs.
pub const fn chunk_size(chunk: usize) -> usize {
    HEADER_SIZE + chunk * VPL_SIZE
}

crate::gpu_struct! {
    /// GPU layout of one VPL. Must match `Vpl` in `shaders/indirect.wgsl`.
    #[derive(Default)]
    pub struct GpuVpl [pub VPL_SIZE = 128] {
        pub position: [f32; 4],
        pub normal: [f32; 4],
        pub tangent: [f32; 4],
        pub bitangent: [f32; 4],
        pub power: [f32; 4],
        pub tiles: [[f32; 4]; 3],
    }
}

/// Where a VPL's shadows come from.
#[derive(Clone, Copy, Debug)]
pub enum VplShadow<'a> {
    /// Its hemicube's five tiles in the atlas (`shadow.rs`).
    Hemicube(&'a [[f32; 2]; 5]),
    /// Its imperfect shadow map, by index (`ism.rs`), and whether lookups
    /// the map cannot decide ask for exact rays (`hybrid`).
    Ism(u32, bool),
    /// None: a shadow ray per receiver (`rays`, or a hemicube not drawn
    /// yet).
    Ray,
}

impl GpuVpl {
    pub fn new(f: &VplFrame, power: Vec3, shadow: VplShadow) -> Self {
        let (tiles, ism) = match shadow {
            VplShadow::Hemicube(t) => (*t, [0.0, 0.0]),
            VplShadow::Ism(i, rays) => ([[0.0; 2]; 5], [if rays { 2.0 } else { 1.0 }, i as f32]),
            VplShadow::Ray => ([[0.0; 2]; 5], [3.0, 0.0]),
        };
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
                [tiles[4][0], tiles[4][1], ism[0], ism[1]],
            ],
        }
    }
}

crate::gpu_struct! {
    /// Must match the fields of `Chunk` before `vpls` in `shaders/indirect.wgsl`;
    /// one VPL slot wide, so that the VPLs stay 128-byte aligned.
    struct ChunkHeader [HEADER_SIZE = VPL_SIZE] {
        header: [u32; 4],
        face_uv: [f32; 4],
        view: [f32; 4],
        ism: [f32; 4],
        pad: [[f32; 4]; 4],
    }
}

/// What every chunk's header tells the lookups (`Chunk` in
/// `shaders/indirect.wgsl`; made by `prepare::chunk_lookups`).
#[derive(Clone, Copy, Debug)]
pub struct Lookups {
    /// uv size of a hemicube's full face (xy) and half face (zw).
    pub face_uv: [f32; 4],
    /// The VPL views' near plane, 0, the angle of one texel, and how far
    /// exact shadow rays start off the receiver.
    pub view: [f32; 4],
    /// The imperfect maps' layout (`IsmLayout::header`).
    pub ism: [f32; 4],
}

/// The frame's VPL chunks and their dispatches.
pub struct VplChunks {
    /// VPLs per chunk.
    chunk: usize,
    buffer: wgpu::Buffer,
    capacity: usize,
    /// Per subset: its first chunk and its VPLs (`array<vec2<u32>>`, for
    /// the edges pass's re-gather).
    subsets: wgpu::Buffer,
    /// Each chunk's dynamic offset and this frame's K.
    dispatch: Dispatch,
}

impl VplChunks {
    /// VPLs per chunk on this adapter: one header slot plus the VPLs in
    /// one uniform binding (at most 64 KiB); an even slot count keeps the
    /// chunk stride a multiple of 256 bytes (the dynamic-offset alignment).
    pub fn chunk_for(gpu: &Gpu) -> Result<usize, GpuError> {
        let limit = gpu.limits().max_uniform_buffer_binding_size.min(65536) as usize;
        let slots = (limit / VPL_SIZE) & !1;
        if slots < 2 {
            return Err(GpuError::Unsupported(format!(
                "uniform buffers of {limit} bytes are too small"
            )));
        }
        Ok(slots - 1)
    }

    pub fn new(gpu: &Gpu, chunk: usize) -> Self {
        Self {
            chunk,
            buffer: Self::chunk_buffer(gpu, chunk, 1),
            capacity: 1,
            subsets: gpu.buffer(
                "vpl subsets",
                (MAX_SUBSETS * 8) as u64,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            ),
            dispatch: Dispatch {
                offsets: vec![0],
                interleave: 1,
            },
        }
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

    /// VPLs per chunk.
    pub fn chunk(&self) -> usize {
        self.chunk
    }

    /// Bytes of one chunk (the gather's binding size and offset step).
    pub fn stride(&self) -> u64 {
        chunk_size(self.chunk) as u64
    }

    /// The chunk buffer, whole.
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }

    /// Each subset's first chunk and VPL count (`vec2<u32>` per subset).
    pub fn subsets(&self) -> &wgpu::Buffer {
        &self.subsets
    }

    /// This frame's dispatches.
    pub fn dispatch(&self) -> &Dispatch {
        &self.dispatch
    }

    /// Uploads this frame's VPLs, grouped by interleaving subset (`subset`
    /// gives each VPL's, below K²). Every subset gets at least one chunk, so
    /// that every pixel is written; each chunk's header carries `lookups`.
    pub fn upload(
        &mut self,
        gpu: &Gpu,
        vpls: &[GpuVpl],
        subset: &[u32],
        k: u32,
        lookups: &Lookups,
    ) {
        let k2 = (k * k) as usize;
        debug_assert!(k2 <= MAX_SUBSETS && subset.len() == vpls.len());
        let mut members: Vec<Vec<GpuVpl>> = vec![Vec::new(); k2];
        for (v, &s) in vpls.iter().zip(subset) {
            members[s as usize].push(*v);
        }
        let n_chunks: usize = members
            .iter()
            .map(|m| m.len().div_ceil(self.chunk).max(1))
            .sum();
        if n_chunks > self.capacity {
            self.capacity = n_chunks.next_power_of_two();
            self.buffer = Self::chunk_buffer(gpu, self.chunk, self.capacity);
        }
        let stride = self.stride();
        let mut data: Vec<u8> = Vec::with_capacity(n_chunks * stride as usize);
        let mut ranges = Vec::with_capacity(k2);
        let mut c = 0usize;
        for (s, m) in members.iter().enumerate() {
            ranges.push([c as u32, m.len() as u32]);
            for (i, part) in m
                .chunks(self.chunk)
                .chain(m.is_empty().then_some(&m[..]))
                .enumerate()
            {
                let header = ChunkHeader {
                    header: [part.len() as u32, (i == 0) as u32, s as u32, c as u32],
                    face_uv: lookups.face_uv,
                    view: lookups.view,
                    ism: lookups.ism,
                    pad: [[0.0; 4]; 4],
                };
                data.extend_from_slice(bytemuck::bytes_of(&header));
                data.extend_from_slice(bytemuck::cast_slice(part));
                c += 1;
                data.resize(c * stride as usize, 0);
            }
        }
        debug_assert_eq!(c, n_chunks);
        gpu.queue.write_buffer(&self.buffer, 0, &data);
        gpu.queue
            .write_buffer(&self.subsets, 0, bytemuck::cast_slice(&ranges));
        self.dispatch.offsets.clear();
        self.dispatch
            .offsets
            .extend((0..n_chunks as u64).map(|c| (c * stride) as u32));
        self.dispatch.interleave = k;
    }
}

/// How this frame's chunks are dispatched: one dispatch per chunk (its
/// dynamic offset) over its subset's pixels.
#[derive(Clone, Debug, Default)]
pub struct Dispatch {
    pub offsets: Vec<u32>,
    /// K of this frame's interleaving.
    pub interleave: u32,
}

impl Dispatch {
    pub fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &Timer,
        label: &'static str,
        (pipeline, groups): (&wgpu::ComputePipeline, &[&wgpu::BindGroup]),
        size: (u32, u32),
    ) {
        image_pass(
            encoder,
            timer,
            label,
            (pipeline, groups),
            &self.offsets,
            // A subset's pixels: every K-th in x and y.
            (
                size.0.div_ceil(self.interleave),
                size.1.div_ceil(self.interleave),
            ),
        );
    }
}
