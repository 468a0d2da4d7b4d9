//! Bias compensation: the light the geometry-term clamp removes, put back
//! by tracing from the receiver (Kollig & Keller 2004), so that a clamped
//! image keeps its mean.
//!
//! The VPL sum clamps G(x, y) = cos θ_x cos θ_y / d² to g_max. The part it
//! drops is short-range (G > g_max needs d < 1/√g_max) and is estimated per
//! pixel, every frame, without bias (`shaders/compensate.wgsl` derives it):
//!
//! - **emitted**: next-event estimation to one emitter point chosen by
//!   power, weighted (G − g_max)⁺ and traced for visibility. The emitter's
//!   own light never rides on the ray, so a 2 cm emitter is one shadow ray
//!   and not a rare hit.
//! - **reflected**: one cosine-distributed ray from x, at most 1/√g_max
//!   long. Its hit y adds π w L_r(y), w = (1 − g_max/G)⁺, where L_r(y) is
//!   what bounce itself computes at y: the VPL sum there (the primary
//!   gather's terms over these points, the pixel's own subset under
//!   interleaving, in one dispatch: `shaders/secondary.wgsl`), punctual
//!   light, and y's own residual, one more step.
//!
//! Steps: step 0 adds x's emitted residual and traces y₁; the indirect
//! gather runs at y₁; step 1 adds what y₁ reflects and traces y₂; … ; step
//! [`COMPENSATION_STEPS`](super::plan::COMPENSATION_STEPS) only adds. The
//! recursion stops after that many reflected bounces, which is the only
//! thing left out: the residual of the residual of the residual, measured
//! in docs/renderer.md (Bias compensation). At the secondary points the
//! visibility is the primary gather's: where a map is undecided the gather
//! traces the ray itself (the edges pass covers only the G-buffer), so no
//! map-only answer reaches the image (a 1 mm wall leaked through them).
//!
//! The random numbers are keyed by (pixel, step, seed) and, when
//! accumulating, by the frame, so a still real-time view keeps the same
//! per-pixel pattern from frame to frame (no flicker from compensation)
//! and an accumulated one averages it out. The result is added to the VPL
//! sum before the filter, which smooths it with the VPLs over the
//! interleaving tile.

use super::indirect::{SEGMENT, SEGMENT_RQ, uses_ray_queries};
use super::pass::{Frame, Pass, PassConfig};
use super::plan::COMPENSATION_STEPS_ACCUMULATING;
use super::targets::GPIXEL_SIZE;
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};
use crate::scene::World;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/punctual.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/emitters.wgsl"),
    include_str!("../../shaders/compensate.wgsl")
);

/// The gather at the secondary points (`shaders/secondary.wgsl`), one
/// dispatch per step over the image, before its shadow-ray twin.
const SECONDARY_SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/lookup.wgsl"),
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/vpl_slots.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/secondary.wgsl")
);
/// The ray-query twin's TLAS binding as `shaders/segment_rq.wgsl` declares
/// it, and where the secondary gather's group has it.
const ACCEL_DECL: (&str, &str) = (
    "@group(1) @binding(5) var scene_accel",
    "@group(1) @binding(4) var scene_accel",
);

/// The secondary gather's WGSL, its shadow rays by ray query if
/// `ray_queries`. Fails if `shaders/segment_rq.wgsl` no longer declares
/// its TLAS as [`ACCEL_DECL`] says, so the rebinding cannot silently miss.
pub fn secondary_source(ray_queries: bool) -> Result<String, GpuError> {
    if !ray_queries {
        return Ok(format!("{SECONDARY_SOURCE}{SEGMENT}"));
    }
    if SEGMENT_RQ.1.matches(ACCEL_DECL.0).count() != 1 {
        return Err(GpuError::Unsupported(format!(
            "shaders/segment_rq.wgsl must declare `{}` exactly once",
            ACCEL_DECL.0
        )));
    }
    let rq = SEGMENT_RQ.1.replace(ACCEL_DECL.0, ACCEL_DECL.1);
    Ok(format!("{}{SECONDARY_SOURCE}{rq}", SEGMENT_RQ.0))
}

/// Add the residual to the unfiltered direct light (after the
/// interleaving filter) rather than to the VPL sum before it. Measured at
/// 320×240, K = 4, two seeds (docs/renderer.md, Bias compensation): the
/// energy is the same to 0.03 % either way, and relMSE is 30 % (Cornell
/// box), 10 % (corridor) and 5 % (tiny_lamp) lower before the filter,
/// which spreads a pixel's one ray over its tile. Below 100 pixels across,
/// the filter's weights at creases (where the residual peaks) cost the
/// image up to 3.5 % before it; after it, nothing. Before, then.
const RADIANCE: bool = false;
/// The secondary gathers sum one VPL in this many of each chunk (a random
/// offset a frame, the key of the steps' streams), weighted by it: an
/// unbiased estimate of the VPL sum at the secondary points for a quarter
/// of the work (`SUBSAMPLE` in `shaders/secondary.wgsl`). The residual is
/// one cosine ray per pixel and step; measured in docs/renderer.md (Bias
/// compensation). Mutation check: without the weight `tests/compensate.rs`
/// fails (`tiny_lamp`'s energy 0.932, a bias floor in accumulation).
pub const SUBSAMPLE: u32 = 4;
/// Steps' uniform slots: at most this many reflected bounces.
const STEPS_MAX: u32 = COMPENSATION_STEPS_ACCUMULATING;

crate::gpu_struct! {
    /// Must match `Compensation` in `shaders/compensate.wgsl`.
    #[derive(Default)]
    struct CompensationU [pub UNIFORM_SIZE = 32] {
        /// step, 1 if it traces, seed, unused
        step: [u32; 4],
        /// the rays' reach 1/√g_max, how far rays start off surfaces
        reach: [f32; 4],
    }
}
/// One step's uniform slot (the dynamic-offset alignment).
const SLOT: u64 = 256;

/// The buffers sized by the image.
struct Points {
    /// The image size they were made for.
    size: (u32, u32),
    /// P_l, read by the gather and the next step.
    points: wgpu::Buffer,
    /// P_{l+1}, written by a step, then copied to `points`.
    next: wgpu::Buffer,
    /// The VPL sum at P_l.
    received: wgpu::Buffer,
}

impl Points {
    fn new(gpu: &Gpu, size: (u32, u32)) -> Self {
        let pixels = size.0 as u64 * size.1 as u64;
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        Self {
            size,
            points: gpu.buffer("compensation points", pixels * GPIXEL_SIZE, usage),
            next: gpu.buffer("compensation next points", pixels * GPIXEL_SIZE, usage),
            received: gpu.buffer("compensation received", pixels * 16, usage),
        }
    }
}

pub struct CompensatePass {
    /// One step; its bind groups: 0 for step 0 (from the G-buffer), 1 for
    /// the later steps.
    step: Kernel,
    /// The gather over `points` (`shaders/secondary.wgsl`), with the
    /// primary gather's visibility: rays for VPLs without maps, and (with
    /// exact edges) a ray in the gather itself where a map is undecided;
    /// and whether its rays are ray queries.
    gather: (Kernel, bool),
    uniforms: wgpu::Buffer,
    /// Per emissive triangle: index (bits), CDF, probability per area.
    emitters: wgpu::Buffer,
    emitter_count: u32,
    points: Option<Points>,
    /// Reflected bounces traced this frame.
    steps: u32,
}

impl Pass for CompensatePass {
    fn new(gpu: &Gpu, c: &PassConfig) -> Result<Self, GpuError> {
        use Slot::*;
        let own = slots(&[Read, Dynamic, Read, Write, Write]);
        let radiance = [("RADIANCE", if RADIANCE { 1.0 } else { 0.0 })];
        Ok(Self {
            step: Kernel::new(
                gpu,
                "compensate",
                (SOURCE, MAIN),
                (&[c.lookup], &own),
                &radiance,
            )?,
            gather: secondary_gather(gpu, c)?,
            uniforms: gpu.buffer(
                "compensation steps",
                SLOT * (STEPS_MAX as u64 + 1),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            emitters: gpu.buffer(
                "emitter table",
                16,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            ),
            emitter_count: 0,
            points: None,
            steps: 0,
        })
    }

    /// Encodes every step and gather, adding the residual to the VPL sum
    /// (`Targets::irradiance`) before the filter.
    fn encode(&mut self, f: &Frame, encoder: &mut wgpu::CommandEncoder) {
        if f.plan.compensation.is_none() {
            return;
        }
        let t = f.targets;
        if self.points.as_ref().is_none_or(|p| p.size != t.size) {
            self.points = Some(Points::new(f.gpu, t.size));
        }
        let p = self.points.as_ref().expect("made above");
        let uniforms = &self.uniforms;
        let own = |src| {
            [
                Res::Buf(src),
                Res::BufSized(uniforms, UNIFORM_SIZE as u64),
                Res::Buf(&p.received),
                Res::Buf(&p.next),
                Res::Buf(if RADIANCE { &t.direct } else { &t.irradiance }),
            ]
        };
        let mut gathered = vec![
            Res::Buf(&p.points),
            Res::Buf(f.vpls.buffer()),
            Res::Buf(&p.received),
            Res::Buf(f.vpls.subsets()),
        ];
        if let Some(a) = f.scene.accel.as_ref().filter(|_| self.gather.1) {
            gathered.push(Res::Accel(&a.tlas, &a.blas));
        }
        let bytes = t.size.0 as u64 * t.size.1 as u64 * GPIXEL_SIZE;
        for s in 0..=self.steps {
            let src = if s == 0 { &t.gbuf } else { &p.points };
            let (pipeline, bg) = self.step.bind_nth(f.gpu, (s > 0) as usize, &own(src));
            let offset = [(SLOT * s as u64) as u32];
            let groups = [f.lookup, bg];
            image_pass(
                encoder,
                f.timer,
                "compensate",
                (pipeline, &groups),
                &offset,
                t.size,
            );
            if s < self.steps {
                encoder.copy_buffer_to_buffer(&p.next, 0, &p.points, 0, bytes);
                let (pipeline, bg) = self.gather.0.bind(f.gpu, &gathered);
                let groups = [f.lookup, bg];
                image_pass(
                    encoder,
                    f.timer,
                    "compensate gather",
                    (pipeline, &groups),
                    &[],
                    t.size,
                );
            }
        }
    }
}

/// The secondary gather's kernel, and whether its shadow rays are ray
/// queries (as the primary gather's are: `indirect::uses_ray_queries`).
fn secondary_gather(gpu: &Gpu, c: &PassConfig) -> Result<(Kernel, bool), GpuError> {
    use Slot::*;
    let rq = uses_ray_queries(gpu, c.settings, c.scene) && c.scene.accel.is_some();
    let mut kinds = vec![Read, Read, Write, Read];
    if rq {
        kinds.push(Accel);
    }
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let constants = [
        ("CHUNK", c.chunk as f64),
        ("SHADOWS", flag(c.settings.shadows)),
        ("INLINE_RAYS", flag(c.settings.exact_edges)),
        ("SUBSAMPLE", SUBSAMPLE as f64),
    ];
    let source = secondary_source(rq)?;
    let kernel = Kernel::new(
        gpu,
        "compensate gather",
        (&source, MAIN),
        (&[c.lookup], &slots(&kinds)),
        &constants,
    )?;
    Ok((kernel, rq))
}

impl CompensatePass {
    /// The emitter table (group 0's, `shaders/bindings.wgsl`) and its rows.
    pub fn emitters(&self) -> &wgpu::Buffer {
        &self.emitters
    }

    pub fn emitter_count(&self) -> u32 {
        self.emitter_count
    }

    /// Takes `old`'s emitter table (the scene's, which no setting changes).
    pub fn take_emitters(&mut self, old: Self) {
        (self.emitters, self.emitter_count) = (old.emitters, old.emitter_count);
    }

    /// Rebuilds the emitter table from `world`'s triangles (when the
    /// geometry moved: areas may change).
    pub fn upload_emitters(&mut self, gpu: &Gpu, world: &World) {
        let table = emitter_table(world);
        let data: Vec<[f32; 4]> = if table.is_empty() {
            vec![[0.0; 4]]
        } else {
            table.clone()
        };
        let bytes: &[u8] = bytemuck::cast_slice(&data);
        // Moving geometry keeps its emitters: rewrite the table in place,
        // and make a new buffer (and bind groups) only for a new size.
        if self.emitter_count == table.len() as u32 && self.emitters.size() == bytes.len() as u64 {
            gpu.queue.write_buffer(&self.emitters, 0, bytes);
            return;
        }
        self.emitter_count = table.len() as u32;
        self.emitters = gpu.buffer_init(
            "emitter table",
            bytes,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
    }

    /// This frame's uniforms: `g_max` the clamp, `ray_offset` how far
    /// rays start off surfaces, and the plan's seed and steps.
    pub fn upload(
        &mut self,
        gpu: &Gpu,
        g_max: f32,
        ray_offset: f32,
        plan: &super::plan::Compensation,
    ) {
        self.steps = plan.steps.min(STEPS_MAX);
        let reach = if g_max > 0.0 { 1.0 / g_max.sqrt() } else { 0.0 };
        let mut data = vec![0u8; (SLOT * (STEPS_MAX as u64 + 1)) as usize];
        for s in 0..=self.steps {
            let u = CompensationU {
                step: [s, (s < self.steps) as u32, plan.seed, 0],
                reach: [reach, ray_offset, 0.0, 0.0],
            };
            let at = (SLOT * s as u64) as usize;
            data[at..at + UNIFORM_SIZE].copy_from_slice(bytemuck::bytes_of(&u));
        }
        gpu.queue.write_buffer(&self.uniforms, 0, &data);
    }
}

/// Every emissive triangle with positive area, chosen in proportion to its
/// power (area × mean emitted radiance): (index as bits, CDF, selection
/// probability per unit area).
pub fn emitter_table(world: &World) -> Vec<[f32; 4]> {
    let mut rows = Vec::new();
    let mut total = 0.0f64;
    for (i, t) in world.triangles.iter().enumerate() {
        let l = world.mean_emission(i);
        if l.max_element() > 0.0 && l.is_finite() {
            let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() as f64;
            if area > 0.0 && area.is_finite() {
                let w = area * (l.x + l.y + l.z) as f64 / 3.0;
                total += w;
                rows.push((i as u32, total, w / area));
            }
        }
    }
    if !(total > 0.0 && total.is_finite()) {
        return Vec::new();
    }
    rows.iter()
        .map(|&(i, cdf, w_per_area)| {
            [
                f32::from_bits(i),
                (cdf / total) as f32,
                (w_per_area / total) as f32,
                0.0,
            ]
        })
        .collect()
}
