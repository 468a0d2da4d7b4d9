//! Form factors on the GPU by the hemicube (Cohen & Greenberg 1985).
//!
//! From a shooter's centre, element ids are rendered into the five faces
//! of a hemicube around its normal, the way `render/shadow.rs` renders a
//! VPL's hemicube: the full face along the normal and the upper halves of
//! the four side faces, reversed Z with an infinite far plane, one draw
//! per face with its own viewport and its matrix at a dynamic offset. The
//! z-buffer keeps the nearest element per texel, so visibility is exact at
//! the hemicube's resolution. Each texel then adds its delta form factor to
//! the element it shows:
//!
//! ```text
//! top face (x, y, 1):  ΔF = ΔA / (π (x² + y² + 1)²)
//! side face (1, y, z): ΔF = z ΔA / (π (y² + z² + 1)²)
//! ```
//!
//! (the cosines at the shooter and at the face over π r², ΔA = (2/R)²),
//! normalised to sum to 1 over the hemisphere. A batch of shooters renders
//! side by side into one atlas (R wide, 3R high each) and is read back once.
//! The result is the point-to-area factor F(dA_i → A_j) at the shooter's
//! centre, the classical approximation of F_ij; its errors are aliasing
//! (an element smaller than a few texels from the shooter) and the
//! centre standing for the whole shooter (elements near it).

use crate::gpu::layout::*;
use crate::gpu::projection::{frustum_reversed, look_to};
use crate::gpu::{Gpu, GpuError, Res, bind_group, texture_2d};
use glam::Vec3;
use wgpu::ShaderStages as S;

pub const SOURCE: &str = include_str!("../../shaders/radiosity.wgsl");
const VIEW_STRIDE: u64 = 256;
crate::gpu_struct! {
    /// Must match `HemicubeView` in `shaders/radiosity.wgsl`.
    struct GpuView [pub VIEW_SIZE = VIEW_STRIDE as usize] {
        view_proj: [f32; 16],
        /// x: the shooter's own leaf (u32::MAX: none).
        skip: [u32; 4],
        pad: [[f32; 4]; 11],
    }
}

/// The side faces start this far (tan of the elevation) above the
/// shooter's plane: geometry in that plane, its own surface and coplanar
/// neighbours, which rounding would otherwise scatter into the horizon
/// row with either facing, is not seen. The band's form factor is
/// 2·10⁻⁷ of the hemisphere.
pub const HORIZON: f64 = 1e-3;

/// Default face resolution R (texels across the full face).
pub const DEFAULT_RES: u32 = 128;
/// Widest atlas (texels); sets the batch size.
const MAX_ATLAS: u32 = 8192;

/// A sparse row of form factors: (element, F) sorted by element.
pub type Row = Vec<(u32, f32)>;

/// Where a hemicube stands: a point, its unit normal, and the leaf it lies
/// on, if any, which it does not see (its plane runs through the eye, so
/// clipping may leave slivers of it on the horizon, either side up).
#[derive(Clone, Copy, Debug)]
pub struct Shooter {
    pub centre: Vec3,
    pub normal: Vec3,
    pub leaf: Option<u32>,
}

/// Delta form factors of one shooter's tile, R wide and 3R high: the top
/// face in rows 0..R, then the four half faces (R/2 rows each, the row at
/// the top of each nearest the normal), normalised to sum to 1.
pub fn delta_form_factors(res: u32) -> Vec<f32> {
    let r = res as usize;
    let h = r / 2;
    let texel = 2.0 / res as f64;
    let da = texel * texel;
    let c = |i: usize| -1.0 + (i as f64 + 0.5) * texel;
    let mut out = vec![0.0f64; r * 3 * r];
    for y in 0..r {
        for x in 0..r {
            let (u, v) = (c(x), c(y));
            let q = 1.0 + u * u + v * v;
            out[y * r + x] = da / (std::f64::consts::PI * q * q);
        }
    }
    // Side faces span z in [HORIZON, 1] over R/2 rows.
    let dz = (1.0 - HORIZON) / h as f64;
    for face in 0..4 {
        for row in 0..h {
            let z = 1.0 - (row as f64 + 0.5) * dz;
            for x in 0..r {
                let u = c(x);
                let q = 1.0 + u * u + z * z;
                out[(r + face * h + row) * r + x] = z * texel * dz / (std::f64::consts::PI * q * q);
            }
        }
    }
    let sum: f64 = out.iter().sum();
    out.iter().map(|d| (d / sum) as f32).collect()
}

pub struct Hemicube {
    res: u32,
    batch: u32,
    delta: Vec<f32>,
    pipeline: wgpu::RenderPipeline,
    views: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    vertex_count: u32,
    elements: usize,
    ids: wgpu::Texture,
    ids_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    row_bytes: u32,
    /// Near plane: 10⁻⁶ of the scene's size.
    near: f32,
}

impl Hemicube {
    /// A hemicube renderer over `triangles`, each (leaf k, corners): leaf
    /// k's front is element 2k, its back 2k + 1 (`Mesh::fans` gives them
    /// watertight), R = `res` (even, ≥ 8). `elements`: the element count.
    pub fn new(
        gpu: &Gpu,
        triangles: &[(u32, [Vec3; 3])],
        elements: usize,
        res: u32,
    ) -> Result<Self, GpuError> {
        let res = res.clamp(8, 2048) & !1;
        let limit = gpu.limits().max_texture_dimension_2d.min(MAX_ATLAS);
        let batch = (limit / res).clamp(1, 64);
        let module = gpu.shader("radiosity hemicube", SOURCE)?;
        let bgl = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("hemicube"),
                entries: &[uniform(0, true, S::VERTEX | S::FRAGMENT)],
            });
        let pipeline = id_pipeline(gpu, &module, &bgl);
        let views = gpu.buffer(
            "hemicube views",
            batch as u64 * 5 * VIEW_STRIDE,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let bind_group = bind_group(gpu, "hemicube", &bgl, &[Res::BufSized(&views, VIEW_STRIDE)]);
        let positions: Vec<[f32; 4]> = triangles
            .iter()
            .flat_map(|(k, t)| t.map(|p| [p.x, p.y, p.z, f32::from_bits(*k)]))
            .collect();
        fits(gpu, positions.len() as u64 * 16)?;
        let vertices = gpu.buffer_init(
            "hemicube vertices",
            bytemuck::cast_slice(&positions),
            wgpu::BufferUsages::VERTEX,
        );
        let size = (batch * res, 3 * res);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let ids = texture_2d(
            &gpu.device,
            "hemicube ids",
            size,
            wgpu::TextureFormat::R32Uint,
            usage,
        );
        let depth = texture_2d(
            &gpu.device,
            "hemicube depth",
            size,
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let row_bytes = (size.0 * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = gpu.buffer(
            "hemicube readback",
            row_bytes as u64 * size.1 as u64,
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        );
        let (lo, hi) = triangles.iter().flat_map(|t| t.1).fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        Ok(Self {
            res,
            batch,
            delta: delta_form_factors(res),
            pipeline,
            views,
            bind_group,
            vertices,
            vertex_count: positions.len() as u32,
            elements,
            ids_view: ids.create_view(&Default::default()),
            ids,
            depth_view: depth.create_view(&Default::default()),
            readback,
            row_bytes,
            near: 1e-6 * (hi - lo).length().max(1e-6),
        })
    }

    /// Shooters per GPU submission.
    pub fn batch(&self) -> usize {
        self.batch as usize
    }

    pub fn res(&self) -> u32 {
        self.res
    }

    /// Form-factor rows from shooters: row k holds
    /// F(dA_k → A_j) for every element j it sees. Any number of points;
    /// they are rendered `batch()` at a time.
    pub fn rows(&self, gpu: &Gpu, points: &[Shooter]) -> Result<Vec<Row>, GpuError> {
        let mut out = Vec::with_capacity(points.len());
        let mut acc = vec![0.0f32; self.elements];
        for chunk in points.chunks(self.batch as usize) {
            let ids = self.render(gpu, chunk)?;
            let r = self.res as usize;
            let words = self.row_bytes as usize / 4;
            for k in 0..chunk.len() {
                let mut touched = Vec::new();
                for y in 0..3 * r {
                    let line = &ids[y * words + k * r..y * words + k * r + r];
                    let delta = &self.delta[y * r..y * r + r];
                    for (&id, &d) in line.iter().zip(delta) {
                        if id == 0 || d == 0.0 {
                            continue;
                        }
                        let j = (id - 1) as usize;
                        if acc[j] == 0.0 {
                            touched.push(j as u32);
                        }
                        acc[j] += d;
                    }
                }
                touched.sort_unstable();
                out.push(
                    touched
                        .iter()
                        .map(|&j| (j, std::mem::take(&mut acc[j as usize])))
                        .collect(),
                );
            }
        }
        Ok(out)
    }

    /// Renders up to `batch` hemicubes and reads the id atlas back.
    fn render(&self, gpu: &Gpu, points: &[Shooter]) -> Result<Vec<u32>, GpuError> {
        let r = self.res;
        let n = self.near;
        let top = frustum_reversed(-n, n, -n, n, n);
        let half = frustum_reversed(-n, n, HORIZON as f32 * n, n, n);
        let mut views = Vec::with_capacity(points.len() * 5);
        let mut rects = Vec::with_capacity(points.len() * 5);
        let skips: Vec<u32> = points.iter().map(|p| p.leaf.unwrap_or(u32::MAX)).collect();
        for (k, p) in points.iter().enumerate() {
            let (c, normal) = (p.centre, p.normal);
            let (t, b) = rotated_basis(c, normal);
            let x = k as u32 * r;
            views.push(top * look_to(c, normal, b));
            rects.push((rects.len() as u32, [x, 0, r, r]));
            for (f, dir) in [t, -t, b, -b].into_iter().enumerate() {
                views.push(half * look_to(c, dir, normal));
                rects.push((rects.len() as u32, [x, r + f as u32 * r / 2, r, r / 2]));
            }
        }
        let mut data = vec![0u8; views.len() * VIEW_STRIDE as usize];
        for (i, m) in views.iter().enumerate() {
            let v = GpuView {
                view_proj: m.to_cols_array(),
                skip: [skips[i / 5], 0, 0, 0],
                pad: [[0.0; 4]; 11],
            };
            let at = i * VIEW_STRIDE as usize;
            data[at..at + VIEW_SIZE].copy_from_slice(bytemuck::bytes_of(&v));
        }
        gpu.queue.write_buffer(&self.views, 0, &data);
        let vertices = (&self.vertices, self.vertex_count);
        let bytes = crate::gpu::draw_and_read(
            gpu,
            "hemicube",
            (&self.ids_view, wgpu::Color::TRANSPARENT),
            (&self.depth_view, 0.0),
            (&self.ids, &self.readback, self.row_bytes),
            |pass| {
                pass.set_pipeline(&self.pipeline);
                crate::gpu::draw_tiles(pass, &self.bind_group, vertices, &rects, VIEW_STRIDE);
            },
        )?;
        Ok(bytemuck::cast_slice(&bytes).to_vec())
    }
}

/// Refuses a vertex buffer of `bytes` that the device cannot hold, with a
/// message that says what to do.
pub(crate) fn fits(gpu: &Gpu, bytes: u64) -> Result<(), GpuError> {
    let max = gpu.limits().max_buffer_size;
    if bytes > max {
        return Err(GpuError::Runtime(format!(
            "the radiosity mesh needs a {} MB vertex buffer, more than the device's {} MB; use fewer --elements",
            bytes >> 20,
            max >> 20
        )));
    }
    Ok(())
}

/// The id pass: (position, leaf) vertices, reversed-Z depth test, both
/// sides drawn (the fragment shader tells them apart).
fn id_pipeline(
    gpu: &Gpu,
    module: &wgpu::ShaderModule,
    bgl: &wgpu::BindGroupLayout,
) -> wgpu::RenderPipeline {
    let vertices = wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32],
    };
    crate::gpu::raster_pipeline(
        gpu,
        "hemicube ids",
        (module, ("vs", "fs")),
        bgl,
        vertices,
        (
            wgpu::TextureFormat::Depth32Float,
            wgpu::CompareFunction::Greater,
        ),
        Some(wgpu::TextureFormat::R32Uint),
    )
}

/// A tangent frame around `n`, turned about it by an angle hashed from the
/// point: neighbouring shooters then alias differently, so the aliasing of
/// small receivers (an element a texel or two across) averages out over
/// the shooters instead of adding up. Deterministic: the same point always
/// gets the same frame.
fn rotated_basis(p: Vec3, n: Vec3) -> (Vec3, Vec3) {
    let (t, b) = crate::sampling::basis(n);
    let h = p.to_array().iter().fold(0x9e37_79b9_7f4a_7c15u64, |h, x| {
        crate::sampling::mix64(h ^ x.to_bits() as u64)
    });
    let a = (h >> 40) as f32 / (1u64 << 24) as f32 * std::f32::consts::TAU;
    let (s, c) = a.sin_cos();
    (t * c + b * s, b * c - t * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_form_factors_sum_to_one_and_match_the_analytic_face_shares() {
        let d = delta_form_factors(256);
        let r = 256;
        let sum: f64 = d.iter().map(|&x| x as f64).sum();
        assert!((sum - 1.0).abs() < 1e-5);
        // Before normalising, the top face holds 0.5541 of the hemisphere
        // (its analytic share, from Lambert's formula for a square): the
        // normalised top share must agree, so the side faces' cosines are
        // right too.
        let top: f64 = d[..r * r].iter().map(|&x| x as f64).sum();
        let analytic = 4.0 * (0.5f64.sqrt() * (0.5f64.sqrt()).atan()) / std::f64::consts::PI;
        assert!((top - analytic).abs() < 2e-4, "top {top} vs {analytic}");
    }
}
