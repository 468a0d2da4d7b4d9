//! What a frame cost and chose: per-stage timings and sampler statistics.

use std::time::Instant;

/// The CPU-side stage that waits for the GPU passes and the read-back.
pub const GPU_STAGE: &str = "gpu + readback";

/// What one frame cost and chose.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// CPU stages, milliseconds.
    pub cpu_ms: Vec<(&'static str, f64)>,
    /// GPU passes from timestamp queries (empty without the feature).
    pub gpu_ms: Vec<(&'static str, f64)>,
    pub total_ms: f64,
    /// Light paths shot (the estimator's M: `--paths`, or what the
    /// automatic count chose).
    pub paths: usize,
    pub candidates: usize,
    pub vpls: usize,
    pub acceptance: f64,
    pub kept: f64,
    /// Where this frame's VPL shadows came from.
    pub sources: VplSources,
    /// The shadow mode used (`auto` resolved).
    pub shadows: &'static str,
}

impl FrameStats {
    /// Every timed stage: CPU stages, GPU passes, then "total".
    pub fn stages(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.cpu_ms
            .iter()
            .chain(&self.gpu_ms)
            .copied()
            .chain(std::iter::once(("total", self.total_ms)))
    }

    /// Share of the frame spent in CPU stages (all but waiting on the GPU).
    pub fn cpu_share(&self) -> f64 {
        let cpu: f64 = self
            .cpu_ms
            .iter()
            .filter(|(k, _)| *k != GPU_STAGE)
            .map(|(_, v)| v)
            .sum();
        share(cpu, self.total_ms)
    }
}

/// `part / total` in [0, 1]; 0 for an empty or invalid total.
fn share(part: f64, total: f64) -> f64 {
    if total.is_nan() || total <= 0.0 {
        0.0
    } else {
        (part / total).clamp(0.0, 1.0)
    }
}

/// Per-stage timings summed over frames, in first-seen order.
#[derive(Clone, Debug, Default)]
pub struct StageTimes {
    sums: Vec<(&'static str, f64)>,
    frames: usize,
}

impl StageTimes {
    pub fn add(&mut self, stats: &FrameStats) {
        for (k, v) in stats.stages() {
            match self.sums.iter_mut().find(|(n, _)| *n == k) {
                Some(e) => e.1 += v,
                None => self.sums.push((k, v)),
            }
        }
        self.frames += 1;
    }

    /// Mean milliseconds per frame of stage `k` (0 if never timed).
    pub fn mean(&self, k: &str) -> f64 {
        self.sums
            .iter()
            .find(|(n, _)| *n == k)
            .map_or(0.0, |e| e.1 / self.frames.max(1) as f64)
    }

    /// (stage, mean ms) for every stage seen.
    pub fn means(&self) -> Vec<(&'static str, f64)> {
        self.sums
            .iter()
            .map(|&(k, v)| (k, v / self.frames.max(1) as f64))
            .collect()
    }

    /// Mean share of the frames spent in CPU stages, the same formula as
    /// [`FrameStats::cpu_share`] applied to the means.
    pub fn cpu_share(&self) -> f64 {
        let total = self.mean("total");
        share(total - self.mean(GPU_STAGE), total)
    }
}

/// A stopwatch that records one lap per CPU stage.
pub struct Laps {
    last: Instant,
    pub laps: Vec<(&'static str, f64)>,
}

impl Laps {
    pub fn start() -> Self {
        Self {
            last: Instant::now(),
            laps: Vec::new(),
        }
    }

    /// Ends the stage `label` (the time since the previous lap).
    pub fn lap(&mut self, label: &'static str) {
        let now = Instant::now();
        self.laps
            .push((label, now.duration_since(self.last).as_secs_f64() * 1e3));
        self.last = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_share_leaves_out_the_gpu_wait() {
        let s = FrameStats {
            cpu_ms: vec![("photons", 10.0), ("selection", 5.0), (GPU_STAGE, 85.0)],
            total_ms: 100.0,
            ..Default::default()
        };
        assert!((s.cpu_share() - 0.15).abs() < 1e-12);
        let mut t = StageTimes::default();
        t.add(&s);
        t.add(&s);
        assert!((t.cpu_share() - 0.15).abs() < 1e-12);
        let zero = FrameStats { total_ms: 0.0, ..s };
        assert_eq!(zero.cpu_share(), 0.0);
    }
}

/// A frame's VPLs by shadow source.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VplSources {
    /// Exact hemicubes (kept or drawn this frame).
    pub maps: usize,
    /// Shadow rays.
    pub rays: usize,
    /// Imperfect shadow maps.
    pub ism: usize,
    /// Hemicubes drawn this frame (the rest of `maps` were kept).
    pub drawn: usize,
}

impl std::fmt::Display for VplSources {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} hemicubes ({} drawn), {} rays, {} imperfect",
            self.maps, self.drawn, self.rays, self.ism
        )
    }
}
