//! Per-pass GPU timings from timestamp queries, where the adapter has them.
//! Without the feature every call is a no-op and `read` returns nothing.

use super::Gpu;

const MAX_PASSES: u32 = 32;

pub struct Timer {
    set: Option<wgpu::QuerySet>,
    resolve: Option<wgpu::Buffer>,
    readback: Option<wgpu::Buffer>,
    /// This frame's labelled passes, in query order (a cell, so that passes
    /// can be timed through a shared `&Timer`).
    labels: std::cell::RefCell<Vec<&'static str>>,
    period_ns: f32,
}

impl Timer {
    pub fn new(gpu: &Gpu) -> Self {
        if !gpu.caps.timestamps {
            return Self {
                set: None,
                resolve: None,
                readback: None,
                labels: Default::default(),
                period_ns: 0.0,
            };
        }
        let n = 2 * MAX_PASSES;
        let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: n,
        });
        let size = n as u64 * wgpu::QUERY_SIZE as u64;
        let resolve = gpu.buffer(
            "timestamps",
            size,
            wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        );
        let readback = gpu.buffer(
            "timestamps readback",
            size,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        Self {
            set: Some(set),
            resolve: Some(resolve),
            readback: Some(readback),
            labels: Default::default(),
            period_ns: gpu.queue.get_timestamp_period(),
        }
    }

    pub fn begin_frame(&mut self) {
        self.labels.get_mut().clear();
    }

    fn slot(&self, label: &'static str) -> Option<(&wgpu::QuerySet, u32)> {
        let set = self.set.as_ref()?;
        let mut labels = self.labels.borrow_mut();
        if labels.len() as u32 >= MAX_PASSES {
            return None;
        }
        labels.push(label);
        Some((set, 2 * (labels.len() as u32 - 1)))
    }

    pub fn compute(&self, label: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        self.slot(label)
            .map(|(query_set, i)| wgpu::ComputePassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: Some(i),
                end_of_pass_write_index: Some(i + 1),
            })
    }

    pub fn render(&self, label: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        self.slot(label)
            .map(|(query_set, i)| wgpu::RenderPassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: Some(i),
                end_of_pass_write_index: Some(i + 1),
            })
    }

    /// Resolves this frame's queries; call once, after the last pass.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let (Some(set), Some(res), Some(rb)) = (&self.set, &self.resolve, &self.readback) {
            let n = 2 * self.labels.borrow().len() as u32;
            if n > 0 {
                encoder.resolve_query_set(set, 0..n, res, 0);
                encoder.copy_buffer_to_buffer(res, 0, rb, 0, n as u64 * wgpu::QUERY_SIZE as u64);
            }
        }
    }

    /// Milliseconds per labelled pass (after the frame's submission).
    pub fn read(&self, gpu: &Gpu) -> Vec<(&'static str, f64)> {
        let Some(rb) = &self.readback else {
            return Vec::new();
        };
        let labels = self.labels.borrow();
        if labels.is_empty() {
            return Vec::new();
        }
        let Ok(bytes) = gpu.read_buffer(rb) else {
            return Vec::new();
        };
        let ticks: &[u64] = bytemuck::cast_slice(&bytes);
        labels
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                (
                    l,
                    ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64
                        * self.period_ns as f64
                        * 1e-6,
                )
            })
            .collect()
    }
}
