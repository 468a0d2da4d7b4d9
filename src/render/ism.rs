//! Imperfect shadow maps (Ritschel et al., SIGGRAPH Asia 2008): visibility
//! for many VPLs at a cost that does not grow with the triangle count.
//!
//! - **Points**, once per scene: `P` samples uniform by area over every
//!   triangle, kept as (triangle, barycentrics), so that animated nodes
//!   carry their points along: the `place` dispatch recomputes the world
//!   positions from the triangle buffer whenever the geometry moved.
//! - **Subsets:** the VPL in slot i splats `S` consecutive points starting
//!   at a hash of i (the samples are independent, so any run of them is a
//!   uniform sample). A slot keeps its subset from frame to frame, so an MH
//!   chain that keeps its VPL keeps its map exactly.
//! - **Maps:** a paraboloid map of R² texels per VPL over its hemisphere,
//!   all VPLs in one `splat` dispatch (atomicMax of the inverted distance
//!   bits keeps the nearest point per texel), then pull-push: `pull` builds
//!   the pyramid (each coarser texel the mean of its children that hold a
//!   point), `push` fills every hole from its parent, coarse to fine.
//! - **Lookup** (`ism_shadow` in `shaders/hemicube.wgsl`): 2×2 texels,
//!   bilinear, each lit if the receiver is no farther than its distance
//!   plus a bias of [`BIAS`] point spacings (sqrt(area / S)) over the
//!   receiver's cosine.
//!
//! Known artefacts, as in the paper: light leaks where an occluder is near
//! the VPL or thinner than the point spacing, and contact shadows are lost
//! within the bias. `hybrid` gives the most important VPLs exact hemicubes
//! (`shadow.rs`).

use super::pass::{Frame, Pass, PassConfig};
use crate::gpu::{Gpu, GpuError, Kernel, Res, Slot, slots};
use crate::sampling::{self, Distribution, uniform2};
use crate::scene::World;
use crate::vpl::VplFrame;
use glam::{Vec2, Vec3};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/ism.wgsl")
);

/// The point set holds this many subsets' worth of points (capped at
/// [`MAX_POINTS`]): two VPLs share 1/64 of their points on average.
const SUBSETS: usize = 64;
/// At most 4 M points (128 MB with their positions).
const MAX_POINTS: usize = 1 << 22;
/// Largest map side: 256² texels (a 4096-VPL set of 64² maps is 89 MB).
pub const MAX_RES: u32 = 256;
/// Depth bias, in point spacings sqrt(area / S), divided by the receiver's
/// cosine: the depth a hole-filled texel may err by on the receiver's own
/// surface. Measured on the Cornell box (docs/visibility.md):
/// below 1 acne darkens open floor, above 2 contact shadows fade.
pub const BIAS: f32 = 1.0;

const WORKGROUP: u32 = 64;
const UNIFORM_STRIDE: u64 = 256;
/// Uniform slots: the splat's, then one per pull and one per push level.
const SLOTS: u64 = 1 + 2 * 9;

crate::gpu_struct! {
    /// Must match `Ism` in `shaders/ism.wgsl`.
    #[derive(Default)]
    struct IsmU [pub UNIFORM_SIZE = UNIFORM_STRIDE as usize] {
        counts: [u32; 4],
        level: [u32; 4],
        frame: [u32; 4],
        pad: [[u32; 4]; 13],
    }
}

crate::gpu_struct! {
    /// Must match `IsmVpl` in `shaders/ism.wgsl`.
    #[derive(Default)]
    struct IsmVpl [pub VPL_SIZE = 64] {
        eye: [f32; 4],
        normal: [f32; 4],
        tangent: [f32; 4],
        bitangent: [f32; 4],
    }
}

/// A point sample on triangle `tri`: `(1 − b1 − b2) v0 + b1 v1 + b2 v2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub tri: u32,
    pub b: Vec2,
}

impl Point {
    pub fn position(&self, triangles: &[[Vec3; 3]]) -> Vec3 {
        let [a, b, c] = triangles[self.tri as usize];
        a + self.b.x * (b - a) + self.b.y * (c - a)
    }
}

/// `count` independent points uniform by area over `triangles`, seeded.
///
/// Points that fall in the holes of alpha-tested surfaces (`hole(tri, b)`)
/// are dropped: the holes cast no shadow.
pub fn sample_points(
    triangles: &[[Vec3; 3]],
    count: usize,
    seed: u64,
    hole: &dyn Fn(u32, Vec2) -> bool,
) -> Vec<Point> {
    let areas = Distribution::new(
        triangles
            .iter()
            .map(|t| crate::trace::triangle_area(t) as f64),
    );
    let mut rng = sampling::stream(seed ^ SALT, 0);
    (0..count)
        .filter_map(|_| {
            let u = sampling::uniform(&mut rng);
            let b = sampling::uniform_triangle(uniform2(&mut rng));
            let (tri, _) = areas.sample(u)?;
            (!hole(tri as u32, b)).then_some(Point { tri: tri as u32, b })
        })
        .collect()
}

/// Points in the set for subsets of `per_vpl`.
pub fn point_set_size(per_vpl: usize) -> usize {
    (per_vpl * SUBSETS).clamp(per_vpl, MAX_POINTS.max(per_vpl))
}

/// "ism_pnts": the point set's stream.
const SALT: u64 = 0x6973_6d5f_706e_7473;

/// The first point of slot `slot`'s subset in a set of `total`.
pub fn subset_start(slot: usize, total: usize) -> u32 {
    (sampling::mix64(slot as u64 ^ SALT) % total.max(1) as u64) as u32
}

/// What the lookups need: the map side, texels per VPL and the depth bias
/// length (`Chunk.ism` in `shaders/indirect.wgsl`).
#[derive(Clone, Copy, Debug, Default)]
pub struct IsmLayout {
    pub res: u32,
    pub stride: u32,
    pub bias: f32,
    /// This frame's tag (`shaders/ism.wgsl`), 1 to 255.
    pub tag: u32,
}

impl IsmLayout {
    pub fn header(&self) -> [f32; 4] {
        [
            self.res as f32,
            self.stride as f32,
            self.bias,
            self.tag as f32,
        ]
    }
}

/// Each level's (side, first texel) for a map of side `res` (a power of two).
fn levels(res: u32) -> (Vec<(u32, u32)>, u32) {
    let mut out = Vec::new();
    let (mut r, mut first) = (res, 0u32);
    loop {
        out.push((r, first));
        first += r * r;
        if r == 1 {
            break;
        }
        r /= 2;
    }
    (out, first)
}

/// The kernel's entry points, in this order.
const ENTRIES: [&str; 5] = ["place", "clear", "splat", "pull", "push"];
const PLACE: usize = 0;
const CLEAR: usize = 1;
const SPLAT: usize = 2;
const PULL: usize = 3;
const PUSH: usize = 4;

pub struct IsmPass {
    kernel: Kernel,
    uniforms: wgpu::Buffer,
    /// Every map's pyramid, `stride` u32 per VPL.
    pub maps: wgpu::Buffer,
    vpls: wgpu::Buffer,
    samples: wgpu::Buffer,
    points: wgpu::Buffer,
    /// Points in the set, and the (subset size, seed) they were sampled
    /// for (None: not yet sampled).
    point_count: usize,
    sampled: Option<(usize, u64)>,
    /// Mean spacing of one subset's points, sqrt(area / S).
    spacing: f32,
    /// Positions must be recomputed (new points or moved geometry).
    stale: bool,
    /// This frame: VPLs with a map, the map side, its levels.
    count: u32,
    /// Frames since the maps were last cleared (the tag is 1 + this).
    since_clear: u32,
    layout: IsmLayout,
    levels: Vec<(u32, u32)>,
    max_binding: u64,
    warned: bool,
    /// Warnings not yet handed to the caller.
    pub warnings: Vec<String>,
}

impl Pass for IsmPass {
    fn new(gpu: &Gpu, _: &PassConfig) -> Result<Self, GpuError> {
        use Slot::*;
        let own = slots(&[Dynamic, Write, Read, Write, Read, Read]);
        let kernel = Kernel::new(gpu, "ism", (SOURCE, &ENTRIES), (&[], &own), &[])?;
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let limits = gpu.limits();
        Ok(Self {
            kernel,
            uniforms: gpu.buffer(
                "ism uniforms",
                SLOTS * UNIFORM_STRIDE,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            maps: gpu.buffer("ism maps", 16, storage),
            vpls: gpu.buffer("ism vpls", VPL_SIZE as u64, storage),
            samples: gpu.buffer("ism samples", 16, storage),
            points: gpu.buffer("ism points", 16, storage | wgpu::BufferUsages::COPY_SRC),
            point_count: 0,
            sampled: None,
            spacing: 0.0,
            stale: true,
            count: 0,
            since_clear: 0,
            layout: IsmLayout::default(),
            levels: Vec::new(),
            max_binding: limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size),
            warned: false,
            warnings: Vec::new(),
        })
    }

    /// This frame's maps: place the points if stale, clear if the tag
    /// wrapped, splat, pull, push.
    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if self.count == 0 {
            return;
        }
        let n = self.count;
        let res = [
            Res::BufSized(&self.uniforms, UNIFORM_STRIDE),
            Res::Buf(&self.maps),
            Res::Buf(&self.vpls),
            Res::Buf(&self.points),
            Res::Buf(&self.samples),
            Res::Buf(&f.scene.vertices),
        ];
        let subset = self.subset() as u32;
        let (pipelines, bg) = self.kernel.bind_entries(f.gpu, 0, &res);
        let k = |i: usize| &pipelines[i];
        // Two passes, each timed: lavapipe's timestamps miss most of a
        // splat that shares its pass with the pull-push dispatches.
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("ism splat"),
            timestamp_writes: f.timer.compute("ism splat"),
        });
        let groups = |items: u32| items.div_ceil(WORKGROUP);
        if self.stale && self.point_count > 0 {
            let g = groups(self.point_count as u32);
            pass.set_pipeline(k(PLACE));
            pass.set_bind_group(0, bg, &[0]);
            pass.dispatch_workgroups(g.min(65535), g.div_ceil(65535), 1);
            self.stale = false;
        }
        if self.layout.tag == 1 {
            // The tag wrapped: values 255 frames old would match again.
            let g = groups(n * self.layout.stride);
            pass.set_pipeline(k(CLEAR));
            pass.set_bind_group(0, bg, &[0]);
            pass.dispatch_workgroups(g.min(65535), g.div_ceil(65535), 1);
        }
        pass.set_pipeline(k(SPLAT));
        pass.set_bind_group(0, bg, &[0]);
        pass.dispatch_workgroups(groups(subset), n, 1);
        drop(pass);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("ism pull-push"),
            timestamp_writes: f.timer.compute("ism pull-push"),
        });
        let steps = self.levels.len() - 1;
        pass.set_pipeline(k(PULL));
        for (k, &(size, _)) in self.levels[1..].iter().enumerate() {
            pass.set_bind_group(0, bg, &[((1 + k) as u64 * UNIFORM_STRIDE) as u32]);
            pass.dispatch_workgroups(groups(size * size), n, 1);
        }
        pass.set_pipeline(k(PUSH));
        for (k, &(size, _)) in self.levels[..steps].iter().rev().enumerate() {
            pass.set_bind_group(0, bg, &[((1 + steps + k) as u64 * UNIFORM_STRIDE) as u32]);
            pass.dispatch_workgroups(groups(size * size), n, 1);
        }
    }
}

impl IsmPass {
    /// Points each map splats: the subset size, at most the whole set.
    fn subset(&self) -> usize {
        self.sampled.map_or(0, |(s, _)| s).min(self.point_count)
    }

    /// The geometry moved: the points follow on the next frame.
    pub fn geometry_moved(&mut self) {
        self.stale = true;
    }

    /// Samples the point set for subsets of `per_vpl` points, if it has not
    /// been sampled for that size.
    fn ensure_points(&mut self, gpu: &Gpu, world: &World, per_vpl: usize, seed: u64) {
        // A scene without triangles has no points, and is not resampled
        // every frame for it.
        if self.sampled == Some((per_vpl, seed)) {
            return;
        }
        self.sampled = Some((per_vpl, seed));
        let hole = |t: u32, b: Vec2| world.is_hole(t as usize, b);
        let pts = sample_points(&world.triangles, point_set_size(per_vpl), seed, &hole);
        let data: Vec<[u32; 4]> = pts
            .iter()
            .map(|p| [p.tri, p.b.x.to_bits(), p.b.y.to_bits(), 0])
            .collect();
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let n = data.len().max(1) as u64;
        self.samples = gpu.buffer("ism samples", n * 16, storage);
        self.points = gpu.buffer("ism points", n * 16, storage | wgpu::BufferUsages::COPY_SRC);
        if !data.is_empty() {
            gpu.queue
                .write_buffer(&self.samples, 0, bytemuck::cast_slice(&data));
        }
        self.point_count = data.len();
        let a: f64 = world
            .triangles
            .iter()
            .map(|t| crate::trace::triangle_area(t) as f64)
            .sum();
        self.spacing = (a / per_vpl.max(1) as f64).sqrt() as f32;
        self.stale = true;
    }

    /// Lays out this frame's maps: one per `(frame, slot)`, side `res`
    /// (rounded up to a power of two, at most [`MAX_RES`], smaller if the
    /// adapter cannot hold them), `per_vpl` points each.
    pub fn upload(
        &mut self,
        gpu: &Gpu,
        world: &World,
        vpls: &[(VplFrame, usize)],
        res: u32,
        per_vpl: usize,
        seed: u64,
    ) -> IsmLayout {
        self.count = vpls.len() as u32;
        if vpls.is_empty() {
            return self.layout;
        }
        self.ensure_points(gpu, world, per_vpl, seed);
        let mut res = res.next_power_of_two().clamp(4, MAX_RES);
        let (mut levels, mut stride) = self::levels(res);
        while res > 4 && vpls.len() as u64 * stride as u64 * 4 > self.max_binding {
            res /= 2;
            (levels, stride) = self::levels(res);
            if !self.warned {
                self.warnings.push(format!(
                    "{} imperfect shadow maps do not fit the adapter; reduced to {res}² texels",
                    vpls.len()
                ));
                self.warned = true;
            }
        }
        let bytes = vpls.len() as u64 * stride as u64 * 4;
        // New maps hold zeros, which no frame's tag matches.
        self.since_clear = (self.since_clear + 1) % 255;
        if self.maps.size() < bytes {
            self.maps = gpu.buffer(
                "ism maps",
                bytes.next_power_of_two().min(self.max_binding).max(bytes),
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            );
            self.since_clear = 0;
        }
        if self.vpls.size() < (vpls.len() * VPL_SIZE) as u64 {
            self.vpls = gpu.buffer(
                "ism vpls",
                (vpls.len().next_power_of_two() * VPL_SIZE) as u64,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            );
        }
        let records: Vec<IsmVpl> = vpls
            .iter()
            .map(|(f, slot)| {
                let first = subset_start(*slot, self.point_count);
                IsmVpl {
                    eye: [f.eye.x, f.eye.y, f.eye.z, f32::from_bits(first)],
                    normal: f.n.extend(0.0).to_array(),
                    tangent: f.t.extend(0.0).to_array(),
                    bitangent: f.b.extend(0.0).to_array(),
                }
            })
            .collect();
        gpu.queue
            .write_buffer(&self.vpls, 0, bytemuck::cast_slice(&records));
        let counts = [
            self.count,
            self.subset() as u32,
            self.point_count as u32,
            res,
        ];
        let tag = 1 + self.since_clear;
        let slot = |level| IsmU {
            counts,
            level,
            frame: [tag, 0, 0, 0],
            ..Default::default()
        };
        let mut slots = vec![slot([0, 0, 0, stride])];
        for w in levels.windows(2) {
            let ((_, fine), (size, coarse)) = (w[0], w[1]);
            slots.push(slot([size, coarse, fine, stride]));
        }
        for w in levels.windows(2).rev() {
            let ((size, fine), (_, coarse)) = (w[0], w[1]);
            slots.push(slot([size, fine, coarse, stride]));
        }
        gpu.queue
            .write_buffer(&self.uniforms, 0, bytemuck::cast_slice(&slots));
        self.levels = levels;
        self.layout = IsmLayout {
            res,
            stride,
            bias: BIAS * self.spacing,
            tag,
        };
        self.layout
    }

    /// Bytes of GPU memory the maps, points and records take.
    pub fn memory(&self) -> u64 {
        self.maps.size() + self.vpls.size() + self.samples.size() + self.points.size()
    }

    /// The points' world positions as the GPU placed them (for tests).
    pub fn read_points(&self, gpu: &Gpu) -> Result<Vec<Vec3>, GpuError> {
        let staging = gpu.buffer(
            "ism points readback",
            self.points.size(),
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.points, 0, &staging, 0, self.points.size());
        gpu.queue.submit([enc.finish()]);
        let data = gpu.read_buffer(&staging)?;
        let p: &[[f32; 4]] = bytemuck::cast_slice(&data);
        Ok(p.iter()
            .take(self.point_count)
            .map(|q| Vec3::new(q[0], q[1], q[2]))
            .collect())
    }
}
