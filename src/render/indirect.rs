//! Indirect pass: the sum over VPLs with a clamped geometry term and
//! hemicube shadows, per pixel over its interleaving subset, before albedo
//! (`Targets::irradiance`; the filter pass reconstructs and shades it).
//!
//! VPLs are uploaded in chunks of one uniform-buffer binding each (as many
//! as the adapter's `max_uniform_buffer_binding_size` allows, 511 at 64 KiB)
//! and summed by one dispatch per chunk. On lavapipe this is about 6× faster
//! than reading them from a storage buffer. With K×K interleaving the VPLs
//! are grouped by subset, each subset in chunks of its own, and a chunk's
//! dispatch covers only its subset's pixels (every K-th pixel in x and y).

use super::ism::IsmLayout;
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
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/indirect.wgsl")
);
pub const SPLIT_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/split.wgsl")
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

/// Where a VPL's shadows come from.
#[derive(Clone, Copy, Debug)]
pub enum VplShadow<'a> {
    /// Its hemicube's five tiles in the atlas (`shadow.rs`).
    Hemicube(&'a [[f32; 2]; 5]),
    /// Its imperfect shadow map, by index (`ism.rs`), and whether lookups
    /// the map cannot decide ask for exact rays (`hybrid`).
    Ism(u32, bool),
}

impl GpuVpl {
    pub fn new(f: &VplFrame, power: Vec3, shadow: VplShadow) -> Self {
        let (tiles, ism) = match shadow {
            VplShadow::Hemicube(t) => (*t, [0.0, 0.0]),
            VplShadow::Ism(i, rays) => ([[0.0; 2]; 5], [if rays { 2.0 } else { 1.0 }, i as f32]),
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
    ism: [f32; 4],
    pad: [[f32; 4]; 4],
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
    /// Each chunk's dynamic offset and this frame's K.
    gather: Dispatch,
    /// Per subset: its first chunk and its VPLs (`array<vec2<u32>>`, for
    /// the edges pass's re-gather).
    subsets: wgpu::Buffer,
    /// The deinterleaved layout: the pass that splits the G-buffer into
    /// one sub-image per subset, and that copy (made for each new size).
    split: Option<Split>,
    generation: u64,
}

struct Split {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    bind_group: CachedBindGroup,
    /// The copy, and the key (targets' generation, K) it was made for.
    gbuf: Option<(u64, wgpu::Buffer)>,
}

/// Most subsets: K = 8.
pub const MAX_SUBSETS: usize = 64;

impl IndirectPass {
    /// `shadows = false` skips every shadow lookup (benchmarks of the roof
    /// only); `exact_edges` traces a ray where the shadow map is undecided;
    /// `deinterleaved` reads the pixels from a deinterleaved copy of the
    /// G-buffer (`Settings::deinterleave`).
    pub fn new(
        gpu: &Gpu,
        shadows: bool,
        exact_edges: bool,
        deinterleaved: bool,
    ) -> Result<Self, GpuError> {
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
        let (pipeline, bgl) = Self::pipeline(gpu, chunk, shadows, exact_edges, deinterleaved)?;
        let split = if deinterleaved {
            let (pipeline, bgl) = compute_pipeline_with(
                gpu,
                "split",
                SPLIT_SOURCE,
                &[
                    uniform(0, false, S::COMPUTE),
                    storage(1, true, S::COMPUTE),
                    storage(2, false, S::COMPUTE),
                ],
                &[],
            )?;
            Some(Split {
                pipeline,
                bgl,
                bind_group: CachedBindGroup::default(),
                gbuf: None,
            })
        } else {
            None
        };
        let chunks = Self::chunk_buffer(gpu, chunk, 1);
        Ok(Self {
            pipeline,
            bgl,
            bind_group: CachedBindGroup::default(),
            chunk,
            chunks,
            chunk_capacity: 1,
            gather: Dispatch {
                offsets: vec![0],
                interleave: 1,
            },
            subsets: gpu.buffer(
                "vpl subsets",
                (MAX_SUBSETS * 8) as u64,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            ),
            split,
            generation: 0,
        })
    }

    /// The gather pipeline for chunks of `chunk` VPLs (see [`new`](Self::new)
    /// for the switches). The bias compensation (`compensate.rs`) runs one
    /// without exact edges over its own points.
    pub fn pipeline(
        gpu: &Gpu,
        chunk: usize,
        shadows: bool,
        exact_edges: bool,
        deinterleaved: bool,
    ) -> Result<(wgpu::ComputePipeline, wgpu::BindGroupLayout), GpuError> {
        let source = source(chunk)?;
        compute_pipeline_with(
            gpu,
            "indirect",
            &source,
            &[
                lookup_layout(),
                vec![
                    uniform(5, true, S::COMPUTE),
                    storage(6, false, S::COMPUTE),
                    storage(7, false, S::COMPUTE),
                ],
                hemicube_layout(8),
                vec![storage(11, true, S::COMPUTE), storage(12, true, S::COMPUTE)],
            ]
            .concat(),
            &[
                ("SHADOWS", if shadows { 1.0 } else { 0.0 }),
                ("EXACT_EDGES", if exact_edges { 1.0 } else { 0.0 }),
                ("DEINTERLEAVED", if deinterleaved { 1.0 } else { 0.0 }),
            ],
        )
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

    /// Each subset's first chunk and VPL count (`vec2<u32>` per subset).
    pub fn subsets(&self) -> &wgpu::Buffer {
        &self.subsets
    }

    /// The chunk buffer as the gather binds it: (buffer, binding size).
    pub fn chunk_binding(&self) -> (&wgpu::Buffer, u64) {
        (&self.chunks, self.stride())
    }

    /// This frame's dispatches.
    pub fn gather(&self) -> &Dispatch {
        &self.gather
    }

    /// Bumped whenever the chunk buffer is replaced.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Uploads this frame's VPLs, grouped by interleaving subset (`subset`
    /// gives each VPL's, below K²). Every subset gets at least one chunk, so
    /// that every pixel is written. `ray_offset`: how far exact shadow rays
    /// start off the receiver's surface (`World::ray_offset`).
    pub fn prepare(
        &mut self,
        gpu: &Gpu,
        vpls: &[GpuVpl],
        subset: &[u32],
        k: u32,
        (layout, ism): (&Layout, &IsmLayout),
        ray_offset: f32,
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
        if n_chunks > self.chunk_capacity {
            self.chunk_capacity = n_chunks.next_power_of_two();
            self.chunks = Self::chunk_buffer(gpu, self.chunk, self.chunk_capacity);
            self.generation += 1;
        }
        let mut data: Vec<u8> = Vec::with_capacity(n_chunks * self.stride() as usize);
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
                    pad: [[0.0; 4]; 4],
                };
                data.extend_from_slice(bytemuck::bytes_of(&header));
                data.extend_from_slice(bytemuck::cast_slice(part));
                c += 1;
                data.resize(c * self.stride() as usize, 0);
            }
        }
        debug_assert_eq!(c, n_chunks);
        gpu.queue.write_buffer(&self.chunks, 0, &data);
        gpu.queue
            .write_buffer(&self.subsets, 0, bytemuck::cast_slice(&ranges));
        let stride = self.stride();
        self.gather.offsets.clear();
        self.gather
            .offsets
            .extend((0..n_chunks as u64).map(|c| (c * stride) as u32));
        self.gather.interleave = k;
    }

    pub fn encode(&mut self, l: &Lookup, encoder: &mut wgpu::CommandEncoder, timer: &mut Timer) {
        let (gpu, t) = (l.gpu, l.targets);
        // The deinterleaved copy: K² sub-images of ceil(W/K) × ceil(H/K)
        // pixels (more than W × H where K does not divide the size),
        // remade for new targets or a new K.
        let k = self.gather.interleave;
        let key = t.generation ^ ((k as u64) << 56);
        if let Some(sp) = &mut self.split {
            if sp.gbuf.as_ref().is_none_or(|(g, _)| *g != key) {
                let (w, h) = t.size;
                let pixels = (k * k) as u64 * w.div_ceil(k) as u64 * h.div_ceil(k) as u64;
                sp.gbuf = Some((
                    key,
                    gpu.buffer(
                        "deinterleaved gbuffer",
                        pixels * super::prepare::GPIXEL_SIZE,
                        wgpu::BufferUsages::STORAGE,
                    ),
                ));
                self.generation += 1;
            }
            let copy = &sp.gbuf.as_ref().expect("just made").1;
            let bgl = &sp.bgl;
            let bg = sp.bind_group.get(key, || {
                bind_group(
                    gpu,
                    "split",
                    bgl,
                    &[Res::Buf(&t.shading), Res::Buf(&t.gbuf), Res::Buf(copy)],
                )
            });
            image_pass(encoder, timer, "split", (&sp.pipeline, bg), &[], t.size);
        }
        let key = l.generation() ^ (t.generation << 20) ^ (self.generation << 40);
        let split = match &self.split {
            Some(Split {
                gbuf: Some((_, b)), ..
            }) => b,
            _ => &t.gbuf,
        };
        let res = resources(
            l,
            (&self.chunks, self.stride()),
            &t.gbuf,
            &t.irradiance,
            split,
        );
        let bg = self
            .bind_group
            .get(key, || bind_group(gpu, "indirect", &self.bgl, &res));
        self.gather
            .dispatch(encoder, timer, "indirect", (&self.pipeline, bg), t.size);
    }
}

/// The resources of the gather's bindings: `points` in place of the
/// G-buffer, the sum written to `out`, `split` for the deinterleaved copy
/// (any buffer otherwise), and the chunks with their binding size.
pub fn resources<'a>(
    l: &Lookup<'a>,
    chunks: (&'a wgpu::Buffer, u64),
    points: &'a wgpu::Buffer,
    out: &'a wgpu::Buffer,
    split: &'a wgpu::Buffer,
) -> Vec<Res<'a>> {
    let mut res = lookup_resources(l.targets, l.shadow);
    res[1] = Res::Buf(points);
    res.extend([
        Res::BufSized(chunks.0, chunks.1),
        Res::Buf(out),
        Res::Buf(&l.targets.edges),
    ]);
    res.extend(hemicube_resources(l));
    res.push(Res::Buf(split));
    res.push(Res::Buf(&l.ism.maps));
    res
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
        timer: &mut Timer,
        label: &'static str,
        (pipeline, bind_group): (&wgpu::ComputePipeline, &wgpu::BindGroup),
        size: (u32, u32),
    ) {
        image_pass(
            encoder,
            timer,
            label,
            (pipeline, bind_group),
            &self.offsets,
            // A subset's pixels: every K-th in x and y.
            (
                size.0.div_ceil(self.interleave),
                size.1.div_ceil(self.interleave),
            ),
        );
    }
}
