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
mod compute;
pub mod projection;
mod raster;
pub mod scene;
pub mod timer;

pub use compute::*;
pub use raster::*;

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

/// The device handles (each a cheap clone of a shared handle).
#[derive(Clone)]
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
