//! The baseline: N VPLs drawn afresh each frame by inverse-CDF sampling of
//! the selection distribution, from N independent uniforms (`cdf`) or from
//! stratified (jittered) ones (`stratified`, one uniform per 1/N of the CDF).

use super::{Chosen, Input, SamplerStats, VplSampler};
use crate::sampling::{self, uniform};

pub struct CdfSampler {
    seed: u64,
    stratified: bool,
}

impl CdfSampler {
    pub fn new(seed: u64, stratified: bool) -> Self {
        Self { seed, stratified }
    }
}

impl VplSampler for CdfSampler {
    fn choose(&mut self, input: &Input<'_>) -> (Vec<Chosen>, SamplerStats) {
        let (pool, n, frame) = (input.pool, input.n, input.frame);
        let mut out = Vec::with_capacity(n);
        let Some((_, dist)) = input.target() else {
            return (
                out,
                SamplerStats {
                    acceptance: 1.0,
                    ..Default::default()
                },
            );
        };
        let mut rng = sampling::stream(self.seed ^ sampling::salt::CDF, frame);
        for i in 0..n {
            let u = if self.stratified {
                (i as f32 + uniform(&mut rng)) / n as f32
            } else {
                uniform(&mut rng)
            };
            if let Some((c, qc)) = dist.sample(u.min(1.0 - f32::EPSILON)) {
                out.push(Chosen {
                    candidate: c,
                    weight: 1.0 / (pool.paths as f64 * n as f64 * qc),
                    slot: i,
                });
            }
        }
        (
            out,
            SamplerStats {
                acceptance: 1.0,
                ..Default::default()
            },
        )
    }

    fn reset(&mut self) {}
}
