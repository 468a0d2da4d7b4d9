//! Display of a solved mesh: every leaf drawn with its corners' Gouraud
//! values (`Mesh::vertex_values`, area-weighted over the elements that
//! share a vertex, T-junctions on their coarser edge's line), on the side
//! the camera sees. The value interpolated is the incident radiance
//! H = D + Σ F B (plus the ambient term while unconverged), and the pixel's
//! radiance is emission + albedo × H with the albedo looked up per pixel
//! (base colour × texture × COLOR_0): the solve used each element's mean
//! albedo, the display multiplies the texture's detail back in.

use super::Solved;
use super::mesh::Mesh;
use crate::frame::Frame;
use crate::gpu::layout::*;
use crate::gpu::scene::{GpuScene, material_layout};
use crate::gpu::{Gpu, GpuError, Res, bind_group, texture_2d};
use crate::scene::{Camera, Scene, World};
use glam::{Vec2, Vec3};
use wgpu::ShaderStages as S;

pub const SOURCE: &str = concat!(
    include_str!("../../shaders/common.wgsl"),
    include_str!("../../shaders/material.wgsl"),
    include_str!("../../shaders/scene_bindings.wgsl"),
    include_str!("../../shaders/radiosity_display.wgsl")
);

crate::gpu_struct! {
    /// Must match `DisplayVertex` in `shaders/radiosity_display.wgsl` (vertex
    /// attributes 0–5).
    pub struct DisplayVertex [pub DISPLAY_VERTEX_SIZE = 60] {
        pos: [f32; 3],
        material: u32,
        uv: [f32; 2],
        color: [f32; 3],
        front: [f32; 3],
        back: [f32; 3],
    }
}

/// The format of the display's image (linear radiance), which the
/// window's present pass samples as it is.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The corners of every drawn triangle (`Mesh::fans`: watertight at
/// T-junctions) with their Gouraud values; `incident` is the display's
/// value per element ([`Solved::display_incident`]).
pub fn vertices(world: &World, mesh: &Mesh, incident: &[Vec3]) -> Vec<DisplayVertex> {
    let at = super::nodal::gouraud(world, mesh, incident);
    let fans = mesh.fans();
    let mut out = Vec::with_capacity(fans.len() * 3);
    for (k, corners) in fans {
        let tri = mesh.leaves[k as usize].tri as usize;
        let side = |e: usize| mesh.elements[e].vertices.map(|v| at[v as usize]);
        let (front, back) = (side(2 * k as usize), side(2 * k as usize + 1));
        for c in corners {
            out.push(DisplayVertex {
                pos: c.p.to_array(),
                material: world.shading[tri].material,
                uv: world.uv(tri, c.b).to_array(),
                color: world.vertex_color(tri, c.b).truncate().to_array(),
                front: c.value(front).to_array(),
                back: c.value(back).to_array(),
            });
        }
    }
    out
}

/// A mesh's Gouraud-shaded values on the GPU, drawn from any camera.
pub struct Display {
    /// The scene whose material buffers and textures `bind_group` binds,
    /// where the display made its own (`new`); `None` where it shares the
    /// renderer's (`with_materials`).
    _scene: Option<GpuScene>,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    camera: wgpu::Buffer,
    /// The vertices drawn (none until `set`), and their count.
    vertices: Option<wgpu::Buffer>,
    vertex_count: u32,
    /// The render targets of the last size drawn, reused while it holds.
    targets: Option<Targets>,
}

struct Targets {
    size: (u32, u32),
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    row: u32,
}

impl Targets {
    fn new(gpu: &Gpu, (w, h): (u32, u32)) -> Self {
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING;
        let color = texture_2d(&gpu.device, "radiosity image", (w, h), FORMAT, usage);
        let depth = texture_2d(
            &gpu.device,
            "radiosity depth",
            (w, h),
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let row = (w * 16).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = gpu.buffer(
            "radiosity readback",
            row as u64 * h as u64,
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        );
        Self {
            size: (w, h),
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            readback,
            row,
        }
    }
}

impl Display {
    /// The display of a solved scene, with a GPU scene of its own for the
    /// materials (`bounce radiosity`: no renderer beside it).
    pub fn new(gpu: &Gpu, scene: &Scene, world: &World, solved: &Solved) -> Result<Self, GpuError> {
        let gscene = GpuScene::new(gpu, scene, world)?;
        let mut d = Self::with_materials(gpu, &gscene)?;
        d.set(
            gpu,
            &vertices(world, &solved.mesh, &solved.display_incident()),
        )?;
        d._scene = Some(gscene);
        Ok(d)
    }

    /// A display that binds the materials of `materials` (the renderer's
    /// scene in the window: no second GPU scene), with nothing to draw
    /// until [`Display::set`].
    pub fn with_materials(gpu: &Gpu, materials: &GpuScene) -> Result<Self, GpuError> {
        let module = gpu.shader("radiosity display", SOURCE)?;
        let mut entries = vec![uniform(0, false, S::VERTEX)];
        entries.extend(material_layout(1, S::FRAGMENT, S::FRAGMENT));
        let bgl = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("radiosity display"),
                entries: &entries,
            });
        let layout = wgpu::VertexBufferLayout {
            array_stride: DISPLAY_VERTEX_SIZE as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![
                0 => Float32x3, 1 => Uint32, 2 => Float32x2,
                3 => Float32x3, 4 => Float32x3, 5 => Float32x3
            ],
        };
        let pipeline = crate::gpu::raster_pipeline(
            gpu,
            "radiosity display",
            (&module, ("vs_display", "fs_display")),
            &bgl,
            layout,
            (
                wgpu::TextureFormat::Depth32Float,
                wgpu::CompareFunction::Less,
            ),
            Some(FORMAT),
        );
        let camera = gpu.buffer(
            "radiosity camera",
            crate::gpu::camera::CAMERA_SIZE as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let mut res = vec![Res::Buf(&camera)];
        res.extend(materials.material_resources());
        let bind_group = bind_group(gpu, "radiosity display", &bgl, &res);
        Ok(Self {
            _scene: None,
            pipeline,
            bind_group,
            camera,
            vertices: None,
            vertex_count: 0,
            targets: None,
        })
    }

    /// Replaces the vertices drawn ([`vertices`]): a new solution, or the
    /// same solve further on. The buffer is rewritten in place while its
    /// size holds.
    pub fn set(&mut self, gpu: &Gpu, v: &[DisplayVertex]) -> Result<(), GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(v);
        super::hemicube::fits(gpu, bytes.len() as u64)?;
        match &self.vertices {
            Some(b) if b.size() == bytes.len() as u64 && !bytes.is_empty() => {
                gpu.queue.write_buffer(b, 0, bytes)
            }
            _ => {
                self.vertices = (!bytes.is_empty()).then(|| {
                    gpu.buffer_init(
                        "radiosity vertices",
                        bytes,
                        wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    )
                })
            }
        }
        self.vertex_count = v.len() as u32;
        Ok(())
    }

    /// Records the image from `camera` into the colour target of size
    /// `(w, h)`, made or reused.
    fn encode(&mut self, gpu: &Gpu, camera: &Camera, (w, h): (u32, u32)) -> wgpu::CommandEncoder {
        let cam = crate::gpu::camera::camera_uniform(camera, (w, h), Vec2::ZERO, None);
        gpu.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(&cam));
        if self.targets.as_ref().is_none_or(|t| t.size != (w, h)) {
            self.targets = Some(Targets::new(gpu, (w, h)));
        }
        let t = self.targets.as_ref().expect("made above");
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = crate::gpu::color_depth_pass(
                &mut enc,
                "radiosity display",
                (&t.color_view, wgpu::LoadOp::Clear(wgpu::Color::BLACK)),
                (
                    &t.depth_view,
                    wgpu::LoadOp::Clear(1.0),
                    wgpu::StoreOp::Discard,
                ),
                None,
            );
            if let Some(v) = &self.vertices {
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.bind_group, &[]);
                pass.set_vertex_buffer(0, v.slice(..));
                pass.draw(0..self.vertex_count, 0..1);
            }
        }
        enc
    }

    /// Draws the linear radiance image from `camera` on the GPU and returns
    /// its texture ([`FORMAT`], black where nothing is hit), with no copy
    /// back: the window presents it as it is. The texture is the display's
    /// own and is drawn over by the next call of the same size. Returns
    /// once the GPU has drawn it (and the work submitted before it).
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        size: (u32, u32),
    ) -> Result<wgpu::Texture, GpuError> {
        let enc = self.encode(gpu, camera, size);
        let index = gpu.queue.submit([enc.finish()]);
        gpu.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: None,
            })
            .map_err(|e| GpuError::Runtime(e.to_string()))?;
        Ok(self.targets.as_ref().expect("made by encode").color.clone())
    }

    /// The linear radiance image from `camera`, read back (black where
    /// nothing is hit).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        size: (u32, u32),
    ) -> Result<Frame, GpuError> {
        let mut enc = self.encode(gpu, camera, size);
        let t = self.targets.as_ref().expect("made by encode");
        crate::gpu::copy_texture(&mut enc, &t.color, &t.readback, t.row);
        gpu.queue.submit([enc.finish()]);
        let bytes = gpu.read_buffer(&t.readback)?;
        Ok(frame_from_rows(&bytes, t.size, t.row))
    }
}

/// A frame from RGBA32F rows `row` bytes apart.
fn frame_from_rows(bytes: &[u8], (w, h): (u32, u32), row: u32) -> Frame {
    let texels: &[f32] = bytemuck::cast_slice(bytes);
    let stride = row as usize / 4;
    let pixels = (0..h as usize)
        .flat_map(|y| {
            (0..w as usize).map(move |x| {
                let p = &texels[y * stride + 4 * x..];
                Vec3::new(p[0], p[1], p[2])
            })
        })
        .collect();
    Frame::from_pixels(w, h, pixels)
}

/// Reads an image [`Display::draw`] returned back as a frame (for a
/// screenshot of what the window shows).
pub fn read_image(gpu: &Gpu, texture: &wgpu::Texture) -> Result<Frame, GpuError> {
    let size = (texture.width(), texture.height());
    let row = (size.0 * 16).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = gpu.buffer(
        "radiosity screenshot",
        row as u64 * size.1 as u64,
        wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
    );
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    crate::gpu::copy_texture(&mut enc, texture, &readback, row);
    gpu.queue.submit([enc.finish()]);
    let bytes = gpu.read_buffer(&readback)?;
    Ok(frame_from_rows(&bytes, size, row))
}

/// The mesh's element edges drawn over `frame` as the camera sees them (for
/// `bounce radiosity --edges`): each leaf edge sampled at about one point a
/// pixel, a point drawn where a ray from the camera reaches it (within 0.1 %
/// of its distance, or on its own triangle), in `colour` (linear).
pub fn draw_edges(
    frame: &mut crate::frame::Frame,
    mesh: &super::mesh::Mesh,
    bvh: &crate::trace::Bvh,
    camera: &crate::scene::Camera,
    colour: Vec3,
) {
    let (w, h) = (frame.width, frame.height);
    let tan = (0.5 * camera.yfov).tan();
    let aspect = w as f32 / h as f32;
    // Film position (pixels) of a world point in front of the camera.
    let film = |p: Vec3| -> Option<(f32, f32)> {
        let d = p - camera.position;
        let z = d.dot(camera.forward);
        if z <= camera.znear {
            return None;
        }
        let sx = d.dot(camera.right) / (z * tan * aspect);
        let sy = d.dot(camera.up) / (z * tan);
        Some(((sx + 1.0) * 0.5 * w as f32, (1.0 - sy) * 0.5 * h as f32))
    };
    let mut seen = std::collections::HashSet::new();
    for l in &mesh.leaves {
        for i in 0..3 {
            let (a, b) = (l.p[i], l.p[(i + 1) % 3]);
            let key = [a, b].map(|p| (p + Vec3::ZERO).to_array().map(f32::to_bits));
            if !seen.insert(if key[0] < key[1] {
                key
            } else {
                [key[1], key[0]]
            }) {
                continue;
            }
            let (Some(fa), Some(fb)) = (film(a), film(b)) else {
                continue;
            };
            let steps =
                ((fa.0 - fb.0).abs().max((fa.1 - fb.1).abs()).ceil() as usize).clamp(1, 4096);
            for k in 0..=steps {
                let p = a.lerp(b, k as f32 / steps as f32);
                let Some((x, y)) = film(p) else { continue };
                if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
                    continue;
                }
                let d = p - camera.position;
                let dist = d.length();
                let visible = match bvh.intersect(
                    &crate::trace::Ray::new(camera.position, d / dist),
                    dist * 1.001,
                ) {
                    None => true,
                    Some(hit) => hit.tri == l.tri || hit.t >= dist * 0.999,
                };
                if visible {
                    frame.pixels[(y as u32 * w + x as u32) as usize] = colour;
                }
            }
        }
    }
}
