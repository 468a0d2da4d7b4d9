//! The GPU device and the resources every pass shares.
//!
//! The adapter comes from the environment: `WGPU_BACKEND` (vulkan, gl, …)
//! narrows the backends and `WGPU_ADAPTER_NAME` picks an adapter by a
//! case-insensitive substring of its name; otherwise wgpu's default choice.
//! bounce runs on lavapipe (Mesa's software Vulkan, "llvmpipe"), on the GL
//! fallback and on real GPUs. Optional features are detected, never assumed.

/// A struct mirrored in WGSL: `#[repr(C)]`, `Pod`, with its size in bytes
/// as a constant that the compiler checks against the struct (and
/// `tests/shaders.rs` against naga's layout of its WGSL twin, through
/// `render::LAYOUTS`):
///
/// ```ignore
/// gpu_struct! {
///     /// Must match `Light` in `shaders/common.wgsl`.
///     pub struct GpuLight [pub LIGHT_SIZE = 64] {
///         position: [f32; 4],
///     }
/// }
/// ```
#[macro_export]
macro_rules! gpu_struct {
    (
        $(#[$m:meta])*
        $vis:vis struct $name:ident [$svis:vis $size:ident = $bytes:expr] {
            $($(#[$fm:meta])* $fvis:vis $field:ident: $ty:ty),* $(,)?
        }
    ) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
        $vis struct $name {
            $($(#[$fm])* $fvis $field: $ty),*
        }
        $svis const $size: usize = $bytes;
        const _: () = assert!(::std::mem::size_of::<$name>() == $size);
    };
}

pub mod accel;
pub mod camera;
pub mod projection;
pub mod scene;
pub mod timer;

use wgpu::util::DeviceExt;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found{0}. Install a Vulkan driver — on Debian/Ubuntu without a GPU, \
         `apt-get install mesa-vulkan-drivers` gives the software device lavapipe — or set \
         WGPU_BACKEND=gl to try OpenGL"
    )]
    NoAdapter(String),
    #[error("WGPU_BACKEND='{0}' names no backend; use one or more of vulkan, gl, metal, dx12")]
    BadBackend(String),
    #[error("WGPU_ADAPTER_NAME='{0}' matches no adapter; found: {1}")]
    NoMatchingAdapter(String, String),
    #[error("the adapter '{0}' could not create a device: {1}")]
    Device(String, String),
    #[error("the GPU reported an error: {0}")]
    Runtime(String),
    #[error("the GPU device was lost: {0}")]
    Lost(String),
    #[error("{0}")]
    Unsupported(String),
}

/// Optional capabilities, detected at start-up.
#[derive(Clone, Copy, Debug, Default)]
pub struct Capabilities {
    pub timestamps: bool,
    /// Hardware ray queries (`Features::EXPERIMENTAL_RAY_QUERY`; Mesa 25's
    /// lavapipe has them, Debian 12's own Mesa does not). The device is
    /// made with them where the adapter offers them; `--ray-queries` says
    /// whether the shadow rays use them.
    pub ray_queries: bool,
}

pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub caps: Capabilities,
}

impl Gpu {
    /// A headless device.
    pub fn new() -> Result<Self, GpuError> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle();
        Self::with_instance(wgpu::Instance::new(desc), None)
    }

    /// A device on `instance`, able to present to `surface` if given.
    pub fn with_instance(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, GpuError> {
        let backends = match std::env::var("WGPU_BACKEND") {
            Ok(s) => {
                let b = wgpu::Backends::from_comma_list(&s);
                if b.is_empty() {
                    return Err(GpuError::BadBackend(s));
                }
                b
            }
            Err(_) => wgpu::Backends::all(),
        };
        let adapter = pick_adapter(&instance, backends, surface)?;
        let info = adapter.get_info();
        let features = adapter.features();
        let caps = Capabilities {
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
            ray_queries: features.contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY),
        };
        let mut required_features = wgpu::Features::empty();
        if caps.timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let mut experimental_features = wgpu::ExperimentalFeatures::disabled();
        if caps.ray_queries {
            required_features |= wgpu::Features::EXPERIMENTAL_RAY_QUERY;
            // SAFETY: wgpu asks callers of its experimental ray queries to
            // accept that they may have bugs; bounce uses them only for
            // any-hit shadow rays against one opaque triangle BLAS, and
            // tests them against the software BVH (tests/visibility.rs).
            experimental_features = unsafe { wgpu::ExperimentalFeatures::enabled() };
        }
        // Ask for what the adapter really has: the shadow atlas is sized from
        // these limits, not from WebGPU's defaults.
        let required_limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("bounce"),
            required_features,
            required_limits,
            experimental_features,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(info.name.clone(), e.to_string()))?;
        Ok(Self {
            adapter,
            device,
            queue,
            info,
            caps,
        })
    }

    pub fn limits(&self) -> wgpu::Limits {
        self.device.limits()
    }

    /// "name (backend, device type)".
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    pub fn buffer_init(
        &self,
        label: &str,
        contents: &[u8],
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        // wgpu rejects zero-sized bindings; keep every buffer at least 16 bytes.
        let mut data = contents.to_vec();
        if data.len() < 16 {
            data.resize(16, 0);
        }
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &data,
                usage,
            })
    }

    pub fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16).next_multiple_of(4),
            usage,
            mapped_at_creation: false,
        })
    }

    /// Creates a shader module, turning validation errors into `GpuError`.
    pub fn shader(&self, label: &str, source: &str) -> Result<wgpu::ShaderModule, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let m = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(GpuError::Runtime(format!("shader '{label}': {e}"))),
            None => Ok(m),
        }
    }

    /// Blocks until the GPU is idle.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Runtime(e.to_string()))
    }

    /// Copies a mapped-readable buffer to the CPU (blocking).
    pub fn read_buffer(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Runtime(e.to_string()))?
            .map_err(|e| GpuError::Runtime(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Runtime(e.to_string()))?
            .to_vec();
        buffer.unmap();
        Ok(data)
    }
}

fn pick_adapter(
    instance: &wgpu::Instance,
    backends: wgpu::Backends,
    surface: Option<&wgpu::Surface<'_>>,
) -> Result<wgpu::Adapter, GpuError> {
    let adapters: Vec<wgpu::Adapter> = pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .filter(|a| surface.is_none_or(|s| a.is_surface_supported(s)))
        .collect();
    if let Ok(want) = std::env::var("WGPU_ADAPTER_NAME") {
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters
            .into_iter()
            .find(|a| {
                a.get_info()
                    .name
                    .to_lowercase()
                    .contains(&want.to_lowercase())
            })
            .ok_or_else(|| {
                GpuError::NoMatchingAdapter(
                    want,
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    },
                )
            });
    }
    let suffix = match std::env::var("WGPU_BACKEND") {
        Ok(b) => format!(" for WGPU_BACKEND={b}"),
        Err(_) => String::new(),
    };
    let opts = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::from_env()
            .unwrap_or(wgpu::PowerPreference::HighPerformance),
        compatible_surface: surface,
        force_fallback_adapter: false,
        apply_limit_buckets: false,
    };
    // Prefer wgpu's choice; it only considers the instance's backends, so
    // fall back to the first enumerated adapter of the wanted backends.
    match pollster::block_on(instance.request_adapter(&opts)) {
        Ok(a) if backends.contains(a.get_info().backend.into()) => Ok(a),
        _ => adapters
            .into_iter()
            .next()
            .ok_or(GpuError::NoAdapter(suffix)),
    }
}

/// Bind-group-layout entry shorthands for compute and render passes.
pub mod layout {
    use wgpu::{BindGroupLayoutEntry as E, BindingType as B, ShaderStages as S};

    pub fn storage(binding: u32, read_only: bool, vis: S) -> E {
        E {
            binding,
            visibility: vis,
            ty: B::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }
    }

    pub fn uniform(binding: u32, dynamic: bool, vis: S) -> E {
        E {
            binding,
            visibility: vis,
            ty: B::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: None,
            },
            count: None,
        }
    }

    pub fn texture(
        binding: u32,
        sample_type: wgpu::TextureSampleType,
        dim: wgpu::TextureViewDimension,
        vis: S,
    ) -> E {
        E {
            binding,
            visibility: vis,
            ty: B::Texture {
                sample_type,
                view_dimension: dim,
                multisampled: false,
            },
            count: None,
        }
    }

    pub fn sampler(binding: u32, ty: wgpu::SamplerBindingType, vis: S) -> E {
        E {
            binding,
            visibility: vis,
            ty: B::Sampler(ty),
            count: None,
        }
    }
}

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

/// A raster pipeline over the scene's position-only vertex buffer with a
/// depth test (`compare`, no depth bias), one bind group layout, and an
/// optional colour target (entry points `vs` and, with a target, `fs`;
/// with `masked`, `vs_masked` and `fs_masked`, the alpha-testing pair).
pub fn position_pipeline(
    gpu: &Gpu,
    label: &str,
    (module, masked): (&wgpu::ShaderModule, bool),
    bgl: &wgpu::BindGroupLayout,
    depth: wgpu::TextureFormat,
    compare: wgpu::CompareFunction,
    color: Option<wgpu::TextureFormat>,
) -> wgpu::RenderPipeline {
    let entries = if masked {
        ("vs_masked", "fs_masked")
    } else {
        ("vs", "fs")
    };
    let vertices = wgpu::VertexBufferLayout {
        array_stride: 12,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3],
    };
    raster_pipeline(
        gpu,
        label,
        (module, entries),
        bgl,
        vertices,
        (depth, compare),
        color,
    )
}

/// A raster pipeline without culling: `vertices` into entry point
/// `entries.0`, a depth test (`compare`, no depth bias, depth written), one
/// bind group layout, and with a colour target the fragment entry
/// `entries.1` writing it unblended.
pub fn raster_pipeline(
    gpu: &Gpu,
    label: &str,
    (module, (vs, fs)): (&wgpu::ShaderModule, (&str, &str)),
    bgl: &wgpu::BindGroupLayout,
    vertices: wgpu::VertexBufferLayout<'_>,
    (depth, compare): (wgpu::TextureFormat, wgpu::CompareFunction),
    color: Option<wgpu::TextureFormat>,
) -> wgpu::RenderPipeline {
    let layout = gpu
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(bgl)],
            immediate_size: 0,
        });
    let targets = [color.map(|format| wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[Some(vertices)],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth,
                depth_write_enabled: Some(true),
                depth_compare: Some(compare),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: color.map(|_| wgpu::FragmentState {
                module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &targets,
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// A render pass over one colour target loaded by `load` and a depth
/// target loaded by `depth_load` (kept after the pass only with
/// `depth_store` Store).
pub fn color_depth_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    (color, load): (&wgpu::TextureView, wgpu::LoadOp<wgpu::Color>),
    (depth, depth_load, depth_store): (&wgpu::TextureView, wgpu::LoadOp<f32>, wgpu::StoreOp),
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: depth_load,
                store: depth_store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Draws `count` vertices of `vertices` once per tile of `rects` (view i;
/// x, y, width, height in pixels), each with `bind_group` at dynamic
/// offset i × `stride`: one shadow view or hemicube face per draw, on any
/// backend.
pub fn draw_tiles(
    pass: &mut wgpu::RenderPass<'_>,
    bind_group: &wgpu::BindGroup,
    (vertices, count): (&wgpu::Buffer, u32),
    rects: &[(u32, [u32; 4])],
    stride: u64,
) {
    pass.set_vertex_buffer(0, vertices.slice(..));
    for &(i, r) in rects {
        pass.set_bind_group(0, bind_group, &[(i as u64 * stride) as u32]);
        pass.set_viewport(r[0] as f32, r[1] as f32, r[2] as f32, r[3] as f32, 0.0, 1.0);
        pass.set_scissor_rect(r[0], r[1], r[2], r[3]);
        pass.draw(0..count, 0..1);
    }
}

/// Renders off screen and reads the result back: `draw` records into a
/// render pass over the colour target `color` (cleared to `clear`) and the
/// depth target `depth` (cleared to `depth_clear`, discarded after), then
/// the colour texture is copied to `readback` (rows `row` bytes apart), the
/// work submitted, and the bytes returned.
pub fn draw_and_read(
    gpu: &Gpu,
    label: &str,
    (color, clear): (&wgpu::TextureView, wgpu::Color),
    (depth, depth_clear): (&wgpu::TextureView, f32),
    (texture, readback, row): (&wgpu::Texture, &wgpu::Buffer, u32),
    draw: impl FnOnce(&mut wgpu::RenderPass<'_>),
) -> Result<Vec<u8>, GpuError> {
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    {
        let mut pass = color_depth_pass(
            &mut enc,
            label,
            (color, wgpu::LoadOp::Clear(clear)),
            (
                depth,
                wgpu::LoadOp::Clear(depth_clear),
                wgpu::StoreOp::Discard,
            ),
            None,
        );
        draw(&mut pass);
    }
    copy_texture(&mut enc, texture, readback, row);
    gpu.queue.submit([enc.finish()]);
    gpu.read_buffer(readback)
}

/// Copies the whole of a single-level 2D texture into `buffer`, rows
/// `bytes_per_row` apart (a multiple of `COPY_BYTES_PER_ROW_ALIGNMENT`).
pub fn copy_texture(
    enc: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    bytes_per_row: u32,
) {
    let size = texture.size();
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bytes_per_row),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
}

/// A single-level, single-sample 2D texture.
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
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
