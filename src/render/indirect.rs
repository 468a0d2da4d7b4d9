//! Indirect pass: the sum over VPLs with a clamped geometry term and
//! hemicube shadows, per pixel over its interleaving subset, before albedo
//! (`Targets::irradiance`; the filter pass reconstructs and shades it).
//! One dispatch per VPL chunk (`chunks.rs`) over its subset's pixels.

use super::pass::{Frame, Pass, PassConfig};
use super::targets::GPIXEL_SIZE;
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/indirect.wgsl")
);
/// How the gather's shadow rays are traced: the software BVH, or a
/// hardware ray query (with the directive the module must begin with).
pub const SEGMENT: &str = include_str!("../../shaders/segment.wgsl");
pub const SEGMENT_RQ: (&str, &str) = (
    "enable wgpu_ray_query;\n",
    include_str!("../../shaders/segment_rq.wgsl"),
);
pub const SPLIT_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/split.wgsl")
);
/// The declaration of the chunk size in `indirect.wgsl`, replaced by
/// [`source`].
const CHUNK_DECL: &str = "const VPL_CHUNK: u32 = 511u;";

/// The indirect shader with `VPL_CHUNK` set to `chunk`, its shadow rays
/// by ray query if `ray_queries`. Fails if the WGSL no longer declares the
/// chunk exactly as [`CHUNK_DECL`], so the substitution can never silently
/// do nothing.
pub fn source(chunk: usize, ray_queries: bool) -> Result<String, GpuError> {
    if SOURCE.matches(CHUNK_DECL).count() != 1 {
        return Err(GpuError::Unsupported(format!(
            "shaders/indirect.wgsl must declare `{CHUNK_DECL}` exactly once"
        )));
    }
    let body = SOURCE.replace(CHUNK_DECL, &format!("const VPL_CHUNK: u32 = {chunk}u;"));
    Ok(if ray_queries {
        format!("{}{body}{}", SEGMENT_RQ.0, SEGMENT_RQ.1)
    } else {
        format!("{body}{SEGMENT}")
    })
}

/// The gather's own group (group 1 of `shaders/indirect.wgsl`): the points
/// it lights, this dispatch's chunk, the sum it writes, the edge slots and
/// the deinterleaved points.
pub struct GatherGroup<'a> {
    pub points: &'a wgpu::Buffer,
    pub out: &'a wgpu::Buffer,
    pub split: &'a wgpu::Buffer,
}

impl GatherGroup<'_> {
    /// The group's resources, with the scene's TLAS last if `accel`.
    fn resources<'a>(&'a self, f: &'a Frame, accel: bool) -> Vec<Res<'a>> {
        let mut res = vec![
            Res::Buf(self.points),
            Res::BufSized(f.vpls.buffer(), f.vpls.stride()),
            Res::Buf(self.out),
            Res::Buf(&f.targets.edges),
            Res::Buf(self.split),
        ];
        if let Some(a) = f.scene.accel.as_ref().filter(|_| accel) {
            res.push(Res::Accel(&a.tlas, &a.blas));
        }
        res
    }
}

/// Whether the gathers trace their shadow rays by ray query: the setting
/// (`auto`: on a GPU, not a CPU adapter), where the scene has the
/// structure (the adapter has ray queries, no material is alpha-tested).
pub fn uses_ray_queries(
    gpu: &Gpu,
    s: &super::Settings,
    scene: &crate::gpu::scene::GpuScene,
) -> bool {
    let cpu = gpu.info.device_type == wgpu::DeviceType::Cpu;
    scene.ray_queries_possible(gpu) && s.ray_queries.wanted(cpu)
}

/// The gather over the G-buffer, and whether its shadow rays are ray
/// queries. (The compensation's gathers at its secondary points are
/// `compensate.rs`'s, one dispatch over the image.)
pub struct Gather(Kernel, bool);

impl Gather {
    /// The gather for chunks of `c.chunk` VPLs: `shadows = false` skips
    /// every shadow lookup (benchmarks of the roof only). Where a shadow
    /// map is undecided, `exact_edges` leaves the pair to the edges pass's
    /// ray, otherwise the map's depth answer stands. `deinterleaved` reads
    /// the pixels from a deinterleaved copy of the G-buffer
    /// (`Settings::deinterleave`). VPLs without a map take a ray here.
    pub fn new(
        gpu: &Gpu,
        c: &PassConfig,
        exact_edges: bool,
        deinterleaved: bool,
    ) -> Result<Self, GpuError> {
        use Slot::*;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        // Ray queries where the settings ask for them and the scene has
        // the structure (the adapter has them, no alpha-tested material).
        let rq = uses_ray_queries(gpu, c.settings, c.scene) && c.scene.accel.is_some();
        let mut kinds = vec![Read, Dynamic, Write, Write, Read];
        if rq {
            kinds.push(Accel);
        }
        let own = slots(&kinds);
        let constants = [
            ("SHADOWS", flag(c.settings.shadows)),
            ("EXACT_EDGES", flag(exact_edges)),
            ("DEINTERLEAVED", flag(deinterleaved)),
        ];
        let source = source(c.chunk, rq)?;
        let kernel = Kernel::new(
            gpu,
            "indirect",
            (&source, MAIN),
            (&[c.lookup], &own),
            &constants,
        )?;
        Ok(Self(kernel, rq))
    }

    /// One dispatch per chunk over its subset's pixels.
    pub fn encode(
        &mut self,
        f: &Frame,
        group: &GatherGroup,
        label: &'static str,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        let (pipeline, own) = self.0.bind(f.gpu, &group.resources(f, self.1));
        let groups = [f.lookup, own];
        let size = f.targets.size;
        (f.vpls.dispatch()).dispatch(encoder, f.timer, label, (pipeline, &groups), size);
    }
}

pub struct IndirectPass {
    gather: Gather,
    /// The deinterleaved layout: the pass that splits the G-buffer into
    /// one sub-image per subset, and that copy (made for each new size and
    /// K, with the size and K it was made for).
    split: Option<(Kernel, Option<SplitCopy>)>,
}

/// The deinterleaved G-buffer, with the image size and K it was made for.
type SplitCopy = ((u32, u32), u32, wgpu::Buffer);

impl Pass for IndirectPass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        let s = c.settings;
        let gather = Gather::new(gpu, c, s.exact_edges, s.deinterleave)?;
        let split = if s.deinterleave {
            let own = slots(&[Slot::Uniform, Slot::Read, Slot::Write]);
            Some((
                Kernel::new(gpu, "split", (SPLIT_SOURCE, MAIN), (&[], &own), &[])?,
                None,
            ))
        } else {
            None
        };
        Ok(Self { gather, split })
    }

    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        let t = f.targets;
        // The deinterleaved copy: K² sub-images of ceil(W/K) × ceil(H/K)
        // pixels (more than W × H where K does not divide the size).
        let k = f.plan.interleave;
        if let Some((kernel, copy)) = &mut self.split {
            if copy
                .as_ref()
                .is_none_or(|(size, kk, _)| (*size, *kk) != (t.size, k))
            {
                let (w, h) = t.size;
                let pixels = (k * k) as u64 * w.div_ceil(k) as u64 * h.div_ceil(k) as u64;
                let usage = wgpu::BufferUsages::STORAGE;
                let buffer = f
                    .gpu
                    .buffer("deinterleaved gbuffer", pixels * GPIXEL_SIZE, usage);
                *copy = Some((t.size, k, buffer));
            }
            let copy = &copy.as_ref().expect("just made").2;
            let res = [Res::Buf(&t.shading), Res::Buf(&t.gbuf), Res::Buf(copy)];
            let (pipeline, bg) = kernel.bind(f.gpu, &res);
            image_pass(encoder, f.timer, "split", (pipeline, &[bg]), &[], t.size);
        }
        let split = match &self.split {
            Some((_, Some((_, _, b)))) => b,
            _ => &t.gbuf,
        };
        let group = GatherGroup {
            points: &t.gbuf,
            out: &t.irradiance,
            split,
        };
        self.gather.encode(f, &group, "indirect", encoder);
    }
}
