//! The window's surface and its lifecycle in one place (after the
//! `SurfaceWrapper` of wgpu's examples framework): configuration, resize,
//! and acquiring a frame with recovery from an outdated or lost surface.

use super::AppError;
use crate::gpu::Gpu;
use std::sync::Arc;
use winit::window::Window;

pub struct SurfaceWrapper {
    window: Arc<Window>,
    instance: wgpu::Instance,
    adapter: wgpu::Adapter,
    device: wgpu::Device,
    surface: wgpu::Surface<'static>,
    pub config: wgpu::SurfaceConfiguration,
}

impl SurfaceWrapper {
    /// A surface on `window` and a device that can present to it.
    pub fn new(window: Arc<Window>, instance: wgpu::Instance) -> Result<(Self, Gpu), AppError> {
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| AppError::Surface(e.to_string()))?;
        let gpu = Gpu::with_instance(instance.clone(), Some(&surface))?;
        let caps = surface.get_capabilities(&gpu.adapter);
        // A plain unorm format: the present pass encodes sRGB exactly as
        // the PNG files do, and egui draws in gamma space.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| AppError::Surface("the surface offers no format".into()))?;
        let inner = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: inner.width.max(1),
            height: inner.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&gpu.device, &config);
        let wrapper = Self {
            window,
            instance,
            adapter: gpu.adapter.clone(),
            device: gpu.device.clone(),
            surface,
            config,
        };
        Ok((wrapper, gpu))
    }

    pub fn format(&self) -> wgpu::TextureFormat {
        self.config.format
    }

    /// The surface size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.config.width, self.config.height)
    }

    /// Follows a window resize (a zero size is ignored: minimised windows
    /// draw nothing).
    pub fn resize(&mut self, width: u32, height: u32) {
        if width > 0 && height > 0 {
            self.config.width = width;
            self.config.height = height;
            self.configure();
        }
    }

    fn configure(&self) {
        self.surface.configure(&self.device, &self.config);
    }

    /// The next frame to draw into, or `None` if this one is to be skipped
    /// (timeout, occluded, or a surface that was just reconfigured or
    /// recreated).
    pub fn acquire(&mut self) -> Result<Option<wgpu::SurfaceTexture>, AppError> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => Ok(Some(t)),
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                // Draw this one, reconfigure before the next.
                self.configure();
                Ok(Some(t))
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                self.configure();
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                self.surface = self
                    .instance
                    .create_surface(self.window.clone())
                    .map_err(|e| AppError::Surface(e.to_string()))?;
                let caps = self.surface.get_capabilities(&self.adapter);
                if !caps.formats.contains(&self.config.format) {
                    return Err(AppError::Surface(
                        "the recreated surface lost its format".into(),
                    ));
                }
                self.configure();
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                Err(AppError::Surface("surface validation error".into()))
            }
        }
    }
}
