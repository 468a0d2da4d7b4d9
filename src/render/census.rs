//! The pair census: how the last frame's gather decided each (pixel, VPL)
//! pair's visibility (a shadow map, a shadow ray, or undecided and sent to
//! the edges pass), and why a map was undecided. A diagnostic that
//! [`super::Renderer::census`] runs after a frame, for `--stats` and
//! `bounce bench`; the frame itself never pays for it.
//!
//! The census looks every pair of the pixel's interleaving subset up again
//! exactly as the gather does (`vpl_term` in `shaders/hemicube.wgsl`, with
//! its `CENSUS` notes of the cause on), and beside its own count of the
//! pairs the edge slots take it reads the gather's record from the slots:
//! the two agree, or the census does not describe the frame (tested in
//! `the_pair_census_agrees_with_the_gathers_edge_slots` in `tests/visibility.rs`).

use super::pass::Frame;
use super::plan::FramePlan;
use super::{Encode, RenderError, Renderer};
use crate::gpu::{Gpu, GpuError, Kernel, MAIN, Res, Slot, image_pass, slots};

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/bindings.wgsl"),
    include_str!("../../shaders/bvh.wgsl"),
    include_str!("../../shaders/paraboloid.wgsl"),
    include_str!("../../shaders/hemicube.wgsl"),
    include_str!("../../shaders/vpl_slots.wgsl"),
    include_str!("../../shaders/segment.wgsl"),
    include_str!("../../shaders/census.wgsl"),
    include_str!("../../shaders/material.wgsl")
);

/// u32 counters the shader writes: must match `counts` in
/// `shaders/census.wgsl`, in order.
const COUNTS: usize = 18;

/// The pairs of one frame by visibility route and cause. Pairs are those
/// whose geometry term is non-zero (both sides face each other).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairCensus {
    /// Frames counted (1 for one census; more after [`Self::add`]).
    pub frames: u64,
    /// Pixels that see the scene.
    pub pixels: u64,
    pub pairs: u64,
    /// Pairs of VPLs without a map: a shadow ray each.
    pub rays: u64,
    /// Pairs a hemicube decided.
    pub hemicube: u64,
    /// Pairs an imperfect map decided.
    pub imperfect: u64,
    /// Pairs a hemicube left undecided, by cause: another surface coplanar
    /// with the receiver in its depth band (a floor beyond a thin wall, or
    /// a floor split into several surfaces), or another surface (a contact).
    pub coplanar: u64,
    pub contact: u64,
    /// Of the contacts, those with an undecided texel nearer than the
    /// receiver (the rest: every undecided texel at or behind it).
    pub contact_nearer: u64,
    /// Of the hemicube's undecided pairs, those whose every undecided texel
    /// lies in the outer half of the depth band, which a map of twice the
    /// resolution (half the band) would decide, if its texels showed the same
    /// surfaces.
    pub resolution: u64,
    /// Pairs an imperfect map left undecided: lit and shadowed texels side
    /// by side, or its 4×4 block against its 2×2 texels.
    pub ism_edge: u64,
    pub ism_pyramid: u64,
    /// Undecided pairs that fit the pixels' edge slots (an exact ray each
    /// in the edges pass), those past them, and the pixels that ran out
    /// (re-gathered by the edges pass).
    pub slots: u64,
    pub past_slots: u64,
    pub regathered: u64,
    /// The gather's own record in the edge slots: the pairs held and the
    /// pixels that ran out (`None` where the edges pass did not run).
    pub recorded: Option<(u64, u64)>,
}

impl PairCensus {
    /// Undecided pairs: sent to exact rays (with `--exact-edges on`) or
    /// left to the map's depth answer.
    pub fn undecided(&self) -> u64 {
        // The causes are exclusive: coplanar wins over contact, and the
        // pyramid is consulted only where the 2×2 texels agree.
        self.coplanar + self.contact + self.ism_edge + self.ism_pyramid
    }

    /// Share of the pairs, in [0, 1].
    pub fn share(&self, part: u64) -> f64 {
        part as f64 / self.pairs.max(1) as f64
    }

    /// Adds another frame's census (for means over frames).
    pub fn add(&mut self, o: &PairCensus) {
        if self.frames == 0 {
            *self = *o;
            return;
        }
        self.frames += o.frames;
        self.pixels += o.pixels;
        self.pairs += o.pairs;
        self.rays += o.rays;
        self.hemicube += o.hemicube;
        self.imperfect += o.imperfect;
        self.coplanar += o.coplanar;
        self.contact += o.contact;
        self.contact_nearer += o.contact_nearer;
        self.resolution += o.resolution;
        self.ism_edge += o.ism_edge;
        self.ism_pyramid += o.ism_pyramid;
        self.slots += o.slots;
        self.past_slots += o.past_slots;
        self.regathered += o.regathered;
        self.recorded = match (self.recorded, o.recorded) {
            (Some(a), Some(b)) => Some((a.0 + b.0, a.1 + b.1)),
            _ => None,
        };
    }
}

impl std::fmt::Display for PairCensus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pc = |n: u64| 100.0 * self.share(n);
        write!(
            f,
            "{} pairs over {} pixels{}: map {:.1} % (hemicube {:.1}, imperfect {:.1}), ray {:.1} %, undecided {:.2} % (coplanar {:.2}, contact {:.2} of which {:.2} nearer than the receiver; {:.2} resolution-limited; imperfect edge {:.2}, pyramid {:.2})",
            self.pairs,
            self.pixels,
            if self.frames > 1 {
                format!(" of {} frames", self.frames)
            } else {
                String::new()
            },
            pc(self.hemicube + self.imperfect),
            pc(self.hemicube),
            pc(self.imperfect),
            pc(self.rays),
            pc(self.undecided()),
            pc(self.coplanar),
            pc(self.contact),
            pc(self.contact_nearer),
            pc(self.resolution),
            pc(self.ism_edge),
            pc(self.ism_pyramid),
        )?;
        match self.recorded {
            Some(_) => write!(
                f,
                " -> edge rays {:.2} %, past the slots {:.2} % ({} pixels re-gathered)",
                pc(self.slots),
                pc(self.past_slots),
                self.regathered
            ),
            None => write!(f, " -> the map's depth answer (no edges pass)"),
        }
    }
}

/// The census kernel and its counters, made on the first census.
pub struct CensusPass {
    kernel: Kernel,
    counts: wgpu::Buffer,
    staging: wgpu::Buffer,
}

impl CensusPass {
    pub fn new(gpu: &Gpu, lookup: &wgpu::BindGroupLayout, chunk: usize) -> Result<Self, GpuError> {
        use Slot::*;
        let own = slots(&[Read, Read, Read, Read, Write]);
        let kernel = Kernel::new(
            gpu,
            "census",
            (SOURCE, MAIN),
            (&[lookup], &own),
            &[("CHUNK", chunk as f64), ("CENSUS", 1.0)],
        )?;
        let bytes = (COUNTS * 4) as u64;
        let counts = gpu.buffer(
            "census counts",
            bytes,
            wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
        );
        let staging = gpu.buffer(
            "census readback",
            bytes,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        Ok(Self {
            kernel,
            counts,
            staging,
        })
    }

    /// Records the count of the pairs of the frame `f` describes (its
    /// buffers as the frame left them); [`Self::read`] waits for it.
    pub fn encode(&mut self, f: &Frame, enc: &mut wgpu::CommandEncoder) {
        let t = f.targets;
        enc.clear_buffer(&self.counts, 0, None);
        let (pipeline, own) = self.kernel.bind(
            f.gpu,
            &[
                Res::Buf(&t.gbuf),
                Res::Buf(f.vpls.buffer()),
                Res::Buf(&t.edges),
                Res::Buf(f.vpls.subsets()),
                Res::Buf(&self.counts),
            ],
        );
        let groups = [f.lookup, own];
        image_pass(enc, f.timer, "census", (pipeline, &groups), &[], t.size);
        enc.copy_buffer_to_buffer(&self.counts, 0, &self.staging, 0, (COUNTS * 4) as u64);
    }

    /// The census the submitted [`Self::encode`] counted, under `settings`
    /// (the frame's).
    pub fn read(&self, gpu: &Gpu, settings: &super::Settings) -> Result<PairCensus, GpuError> {
        let data = gpu.read_buffer(&self.staging)?;
        let c: Vec<u64> = bytemuck::cast_slice::<u8, u32>(&data[..COUNTS * 4])
            .iter()
            .map(|&v| v as u64)
            .collect();
        let edges = settings.exact_edges && settings.shadows;
        Ok(PairCensus {
            frames: 1,
            pixels: c[0],
            pairs: c[1],
            rays: c[2],
            hemicube: c[3],
            imperfect: c[4],
            // c[5], c[6]: the hemicube's and the imperfect maps' undecided
            // pairs, the sums of their causes.
            coplanar: c[7],
            contact: c[8],
            contact_nearer: c[17],
            resolution: c[9],
            ism_edge: c[10],
            ism_pyramid: c[11],
            slots: c[12],
            past_slots: c[13],
            regathered: c[14],
            recorded: edges.then_some((c[15], c[16])),
        })
    }
}

impl Renderer {
    /// The last frame's (pixel, VPL) pairs by visibility route and cause
    /// (`census.rs`): a diagnostic that looks every pair up again, run
    /// after [`Self::render`] and outside its timings.
    pub fn census(&mut self) -> Result<PairCensus, RenderError> {
        if self.census.is_none() {
            self.census = Some(CensusPass::new(
                &self.gpu,
                self.lookup.layout(),
                self.chunks.chunk(),
            )?);
        }
        self.timer.begin_frame();
        let plan = FramePlan::new(&self.settings, self.frames, self.settings.vpls);
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        self.encode(&plan, &mut enc, Encode::Census);
        self.gpu.queue.submit([enc.finish()]);
        let census = self.census.as_ref().expect("made above");
        Ok(census.read(&self.gpu, &self.settings)?)
    }
}
