//! The scene's acceleration structure for hardware ray queries
//! (`Features::EXPERIMENTAL_RAY_QUERY`): one BLAS over the triangle soup of
//! `GpuScene::vertices` (triangle i is primitive i), opaque, in one TLAS
//! instance with the identity transform. Rebuilt whenever the geometry
//! moved. Only for scenes without alpha-tested materials: a hole must be
//! no hit, which an opaque BLAS cannot say (those scenes take the
//! software BVH, `shaders/bvh.wgsl`).

use super::Gpu;

pub struct Accel {
    pub blas: wgpu::Blas,
    pub tlas: wgpu::Tlas,
    size: wgpu::BlasTriangleGeometrySizeDescriptor,
}

impl Accel {
    /// The structure for `triangles` triangles of `vertices` (12-byte
    /// positions, 3 a triangle; made with `BufferUsages::BLAS_INPUT`),
    /// built.
    pub fn new(gpu: &Gpu, vertices: &wgpu::Buffer, triangles: u32) -> Self {
        let size = wgpu::BlasTriangleGeometrySizeDescriptor {
            vertex_format: wgpu::VertexFormat::Float32x3,
            vertex_count: 3 * triangles,
            index_format: None,
            index_count: None,
            flags: wgpu::AccelerationStructureGeometryFlags::OPAQUE,
        };
        let blas = gpu.device.create_blas(
            &wgpu::CreateBlasDescriptor {
                label: Some("scene blas"),
                flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
                update_mode: wgpu::AccelerationStructureUpdateMode::Build,
            },
            wgpu::BlasGeometrySizeDescriptors::Triangles {
                descriptors: vec![size.clone()],
            },
        );
        let mut tlas = gpu.device.create_tlas(&wgpu::CreateTlasDescriptor {
            label: Some("scene tlas"),
            max_instances: 1,
            flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
            update_mode: wgpu::AccelerationStructureUpdateMode::Build,
        });
        let identity = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        tlas[0] = Some(wgpu::TlasInstance::new(&blas, identity, 0, 0xff));
        let a = Self { blas, tlas, size };
        a.build(gpu, vertices);
        a
    }

    /// Builds the BLAS from `vertices` as they are now, and the TLAS.
    pub fn build(&self, gpu: &Gpu, vertices: &wgpu::Buffer) {
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        let entry = wgpu::BlasBuildEntry {
            blas: &self.blas,
            geometry: wgpu::BlasGeometries::TriangleGeometries(vec![wgpu::BlasTriangleGeometry {
                size: &self.size,
                vertex_buffer: vertices,
                first_vertex: 0,
                vertex_stride: 12,
                index_buffer: None,
                first_index: None,
                transform_buffer: None,
                transform_buffer_offset: None,
            }]),
        };
        enc.build_acceleration_structures(std::iter::once(&entry), std::iter::once(&self.tlas));
        gpu.queue.submit([enc.finish()]);
    }
}
