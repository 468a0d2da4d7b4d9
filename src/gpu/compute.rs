//! Compute passes and bind groups: the own-group slots of a compute
//! kernel, its pipelines, image-sized dispatches, and bind groups cached by
//! the identity of what they bind.

use super::{Gpu, GpuError, layout, timer};

/// One buffer binding of a compute pass's own group, by kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// `var<storage, read>`.
    Read,
    /// `var ...: acceleration_structure` (ray queries).
    Accel,
    /// `var<storage, read_write>`.
    Write,
    /// `var<uniform>`.
    Uniform,
    /// `var<uniform>` bound with a dynamic offset.
    Dynamic,
}

/// Compute-visible layout entries for buffer bindings 0, 1, 2, … of these
/// kinds, in order (the pass's WGSL declares the same, in the same order).
pub fn slots(kinds: &[Slot]) -> Vec<wgpu::BindGroupLayoutEntry> {
    use layout::{storage, uniform};
    let c = wgpu::ShaderStages::COMPUTE;
    kinds
        .iter()
        .zip(0u32..)
        .map(|(k, i)| match k {
            Slot::Read => storage(i, true, c),
            Slot::Accel => wgpu::BindGroupLayoutEntry {
                binding: i,
                visibility: c,
                ty: wgpu::BindingType::AccelerationStructure {
                    vertex_return: false,
                },
                count: None,
            },
            Slot::Write => storage(i, false, c),
            Slot::Uniform => uniform(i, false, c),
            Slot::Dynamic => uniform(i, true, c),
        })
        .collect()
}

/// The entry point of a one-kernel module.
pub const MAIN: &[&str] = &["main"];

/// A compute kernel: the pipelines of one module's entry points on the
/// same layouts (the `shared` groups first, then its own), and the caches
/// of the bind groups of its own group.
pub struct Kernel {
    pipelines: Vec<wgpu::ComputePipeline>,
    layout: wgpu::BindGroupLayout,
    groups: Vec<BindGroupCache>,
    label: &'static str,
}

impl Kernel {
    /// The kernel of `source`'s entry points (`MAIN`, or several: see
    /// [`bind_entries`](Self::bind_entries)).
    pub fn new(
        gpu: &Gpu,
        label: &'static str,
        (source, entry_points): (&str, &[&str]),
        groups: (&[&wgpu::BindGroupLayout], &[wgpu::BindGroupLayoutEntry]),
        constants: &[(&str, f64)],
    ) -> Result<Self, GpuError> {
        let (pipelines, layout) =
            compute_pipelines(gpu, label, source, groups, constants, entry_points)?;
        Ok(Self {
            pipelines,
            layout,
            groups: Vec::new(),
            label,
        })
    }

    /// The first entry point's pipeline and its own group of `res`
    /// (cached by identity).
    pub fn bind(
        &mut self,
        gpu: &Gpu,
        res: &[Res<'_>],
    ) -> (&wgpu::ComputePipeline, &wgpu::BindGroup) {
        self.bind_nth(gpu, 0, res)
    }

    /// Like [`bind`](Self::bind) for the kernel's `n`-th bind group (a
    /// kernel run over several sets of buffers keeps each one's cache).
    pub fn bind_nth(
        &mut self,
        gpu: &Gpu,
        n: usize,
        res: &[Res<'_>],
    ) -> (&wgpu::ComputePipeline, &wgpu::BindGroup) {
        let (pipelines, bg) = self.bind_entries(gpu, n, res);
        (&pipelines[0], bg)
    }

    /// Every entry point's pipeline (in the order given to
    /// [`new`](Self::new)) and the `n`-th bind group.
    pub fn bind_entries(
        &mut self,
        gpu: &Gpu,
        n: usize,
        res: &[Res<'_>],
    ) -> (&[wgpu::ComputePipeline], &wgpu::BindGroup) {
        if self.groups.len() <= n {
            self.groups.resize_with(n + 1, Default::default);
        }
        let bg = self.groups[n].get(gpu, self.label, &self.layout, res);
        (&self.pipelines, bg)
    }
}

/// One compute pipeline per entry point of one module, all on the same
/// bind group layouts: the `shared` ones (groups 0, 1, …, made elsewhere)
/// and, last, one made here from `entries`, which is returned.
pub fn compute_pipelines(
    gpu: &Gpu,
    label: &str,
    source: &str,
    (shared, entries): (&[&wgpu::BindGroupLayout], &[wgpu::BindGroupLayoutEntry]),
    constants: &[(&str, f64)],
    entry_points: &[&str],
) -> Result<(Vec<wgpu::ComputePipeline>, wgpu::BindGroupLayout), GpuError> {
    let module = gpu.shader(label, source)?;
    let bgl = gpu
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries,
        });
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> =
        shared.iter().copied().chain([&bgl]).map(Some).collect();
    let layout = gpu
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &layouts,
            immediate_size: 0,
        });
    let pipelines = entry_points
        .iter()
        .map(|entry| {
            gpu.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    cache: None,
                })
        })
        .collect();
    Ok((pipelines, bgl))
}

/// Binds buffers, views and samplers in order, as bindings 0, 1, 2, …
pub enum Res<'a> {
    Buf(&'a wgpu::Buffer),
    BufSized(&'a wgpu::Buffer, u64),
    View(&'a wgpu::TextureView),
    Sampler(&'a wgpu::Sampler),
    /// A TLAS, known by the BLAS it was made for (a TLAS has no clonable
    /// handle to key a cached bind group by).
    Accel(&'a wgpu::Tlas, &'a wgpu::Blas),
}

/// Workgroup size (per side) of the compute passes that run over the image.
pub const IMAGE_WORKGROUP: u32 = 8;

/// Records one compute pass over an image of `size`, timed as `label`:
/// `pipeline` with its bind `groups` (0, 1, …), dispatched once with no
/// dynamic offset if `offsets` is empty, else once at each dynamic offset
/// of the last group.
pub fn image_pass(
    encoder: &mut wgpu::CommandEncoder,
    timer: &timer::Timer,
    label: &'static str,
    (pipeline, groups): (&wgpu::ComputePipeline, &[&wgpu::BindGroup]),
    offsets: &[u32],
    size: (u32, u32),
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: timer.compute(label),
    });
    pass.set_pipeline(pipeline);
    let (x, y) = (
        size.0.div_ceil(IMAGE_WORKGROUP),
        size.1.div_ceil(IMAGE_WORKGROUP),
    );
    let Some((last, shared)) = groups.split_last() else {
        return;
    };
    for (i, g) in shared.iter().enumerate() {
        pass.set_bind_group(i as u32, *g, &[]);
    }
    let last_index = shared.len() as u32;
    if offsets.is_empty() {
        pass.set_bind_group(last_index, *last, &[]);
        pass.dispatch_workgroups(x, y, 1);
    }
    for &offset in offsets {
        pass.set_bind_group(last_index, *last, &[offset]);
        pass.dispatch_workgroups(x, y, 1);
    }
}

pub fn bind_group(
    gpu: &Gpu,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    res: &[Res<'_>],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = res
        .iter()
        .enumerate()
        .map(|(i, r)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: match r {
                Res::Buf(b) => b.as_entire_binding(),
                Res::BufSized(b, size) => wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: b,
                    offset: 0,
                    size: wgpu::BufferSize::new(*size),
                }),
                Res::View(v) => wgpu::BindingResource::TextureView(v),
                Res::Sampler(s) => wgpu::BindingResource::Sampler(s),
                Res::Accel(t, _) => wgpu::BindingResource::AccelerationStructure(t),
            },
        })
        .collect();
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// What a bind group binds, by identity: wgpu's handles compare equal only
/// to themselves (and their clones), so a replaced buffer, view or sampler
/// never matches the one it replaced. Holding the clones also keeps the old
/// resources alive while the group that binds them is cached, so an
/// identity is never reused.
#[derive(Clone, PartialEq, Debug)]
enum Bound {
    Layout(wgpu::BindGroupLayout),
    Buf(wgpu::Buffer, Option<u64>),
    View(wgpu::TextureView),
    Sampler(wgpu::Sampler),
    Accel(wgpu::Blas),
}

impl Bound {
    fn of(r: &Res<'_>) -> Self {
        match r {
            Res::Buf(b) => Self::Buf((*b).clone(), None),
            Res::BufSized(b, size) => Self::Buf((*b).clone(), Some(*size)),
            Res::View(v) => Self::View((*v).clone()),
            Res::Sampler(s) => Self::Sampler((*s).clone()),
            Res::Accel(_, b) => Self::Accel((*b).clone()),
        }
    }
}

/// A bind group rebuilt whenever any resource it binds (or its layout) is
/// not the one it was made with. The key is the resources themselves, so no
/// caller can forget to say that one was replaced.
#[derive(Default)]
pub struct BindGroupCache(Option<(Vec<Bound>, wgpu::BindGroup)>);

impl BindGroupCache {
    /// The bind group of `res` (bindings 0, 1, … of `layout`), made anew
    /// only if a resource differs from last time's.
    pub fn get(
        &mut self,
        gpu: &Gpu,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        res: &[Res<'_>],
    ) -> &wgpu::BindGroup {
        let key: Vec<Bound> = std::iter::once(Bound::Layout(layout.clone()))
            .chain(res.iter().map(Bound::of))
            .collect();
        if self.0.as_ref().is_none_or(|(k, _)| *k != key) {
            self.0 = Some((key, bind_group(gpu, label, layout, res)));
        }
        &self.0.as_ref().expect("just set").1
    }
}
