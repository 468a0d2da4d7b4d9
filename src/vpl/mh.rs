//! Temporally coherent VPLs: Metropolis–Hastings independent-chain
//! resampling (after Barák, Bittner & Havran, EGSR 2013), with chains whose
//! state is a candidate's identity, one chain per stratum.
//!
//! - **Chains and state.** One chain per VPL slot; the state is (light path
//!   k, bounce), not a position. The pool is re-shot every frame with each
//!   path's fixed random numbers, so a kept state is the same light path
//!   re-traced in the current scene: it follows a moving light or moving
//!   geometry instead of jumping. This is what keeps VPLs steady when the
//!   light moves, where position-based chains jump.
//! - **Target.** p = 0.9·f/Σf + 0.1·P/ΣP (view importance f with a defensive
//!   share of power P), normalised exactly over the enumerated pool: no noisy
//!   normaliser.
//! - **Proposal.** q is view-independent: an even mix of the power share and
//!   the uniform distribution over lit candidates. q is not proportional to
//!   p, so where p did not change most proposals are rejected and chains
//!   stay; and p/q ≤ 0.9·(f/Σf)/(0.5/K) + 0.2 is bounded (K lit candidates,
//!   f/P bounded by the geometry clamp), so q's tails are heavier than p's
//!   and no chain gets stuck.
//! - **Laziness.** Each frame a chain proposes with probability
//!   r(x) = rate + ADAPT·|ln(p_t(x)/p_{t−1}(x))| (capped at 1; `rate`
//!   defaults to 0.1) and otherwise keeps its state: chains stay where the
//!   target did not change and adapt where it did. The mixture of "stay" and
//!   an MH step still leaves p invariant when r enters the acceptance ratio.
//! - **Acceptance.** A proposing chain moves from x to y ~ q with
//!   probability min(1, p(y) r(y) q(x) / (p(x) r(x) q(y))), r the proposal
//!   rate of a state (below).
//! - **Weights.** 1/(M·N·p(x)) per chain, exact because p is.
//! - **Invalid states.** A state whose path no longer reaches that bounce,
//!   or whose p is 0, is replaced at once by a draw from p (stratified by
//!   chain index as the CDF baseline draws, so a reset starts from the
//!   baseline's sample). A state that lights none of the view points
//!   (shadows included, tested by `importance::lights_any`) proposes
//!   every frame instead of lazily; the rates enter the acceptance ratio,
//!   min(1, p(y) r(y) q(x) / (p(x) r(x) q(y))), so p stays invariant and the
//!   estimate unbiased. (Replacing such states outright would not be an MH
//!   move: it biases the chains towards visible candidates while their
//!   weights still assume p.)
//! - **Jointly stratified proposals.** Chain i proposes from stratum π(i)
//!   of q, π a fresh random permutation each frame: each chain's proposal
//!   is still q, but the accepted moves stay spread out.
//! - **Per-frame error.** Once mixed, chains whose marginals are all p and
//!   that move independently are independent draws from p, so the error of
//!   one frame tends to that of plain inverse-CDF sampling (`cdf`), and MH
//!   matches it (README). Stratified inverse-CDF draws (`stratified`) avoid
//!   repeats and clusters and beat independent draws by 10–20 % at N = 128;
//!   no sampler of independent chains with exact 1/(N·p) weights can match
//!   that in the steady state. Chains that stay stratified would need strata
//!   in p-space, and those move with the view (the CDF of p shifts by up to
//!   0.15 of a stratum per frame with the test's moving camera, measured by
//!   `examples/sampler_proxy.rs`), so chains that a boundary crosses must
//!   jump; a version with per-chain p-space strata was tried and was not
//!   more accurate.
//! - **Reset** (camera cut, scene reload) re-draws every chain.

use super::{Chosen, Input, Pool, SamplerStats, VplSampler, luminance};
use crate::sampling::{self, Distribution, uniform};

/// Default probability that a chain proposes a move in a frame.
pub const DEFAULT_RATE: f64 = 0.1;

pub struct MhSampler {
    seed: u64,
    rate: f64,
    /// (path, bounce) per chain; `None` until first drawn.
    chains: Vec<Option<(u32, u32)>>,
    /// Last frame's target p by candidate identity (sorted).
    prev: Vec<((u32, u32), f64)>,
}

/// How much faster a chain proposes when the target at its state changed:
/// r = rate + ADAPT · |ln(p_t / p_{t−1})|.
pub const ADAPT: f64 = 2.0;

impl MhSampler {
    /// `rate`: the probability that a chain proposes a move in a frame.
    pub fn new(seed: u64, rate: f64) -> Self {
        Self {
            seed,
            rate: rate.clamp(0.0, 1.0),
            chains: Vec::new(),
            prev: Vec::new(),
        }
    }

    /// The chains' states.
    pub fn states(&self) -> &[Option<(u32, u32)>] {
        &self.chains
    }
}

/// Index of candidate (path, bounce) in a pool (candidates are in path, then
/// bounce order).
pub fn find(pool: &Pool, id: (u32, u32)) -> Option<usize> {
    pool.candidates
        .binary_search_by(|c| (c.path, c.bounce).cmp(&id))
        .ok()
}

/// The proposal: half power share, half uniform (over candidates with power).
pub fn proposal_pmf(pool: &Pool) -> Vec<f64> {
    let p: Vec<f64> = pool
        .candidates
        .iter()
        .map(|c| luminance(c.power).max(0.0))
        .collect();
    let total: f64 = p.iter().sum();
    let lit = p.iter().filter(|&&v| v > 0.0).count();
    if total <= 0.0 || !total.is_finite() || lit == 0 {
        return vec![0.0; p.len()];
    }
    p.iter()
        .map(|&v| {
            if v > 0.0 {
                0.5 * v / total + 0.5 / lit as f64
            } else {
                0.0
            }
        })
        .collect()
}

impl VplSampler for MhSampler {
    fn choose(&mut self, input: &Input<'_>) -> (Vec<Chosen>, SamplerStats) {
        let (pool, n, frame, visible) = (input.pool, input.n, input.frame, input.visible);
        let q = proposal_pmf(pool);
        let proposal = Distribution::new(q.iter().copied());
        let mut out = Vec::with_capacity(n);
        let target = input.target().filter(|_| !proposal.is_empty());
        let Some((p, target)) = target else {
            // Nothing to light with: keep the chains for when light returns.
            return (out, SamplerStats { acceptance: 0.0 });
        };
        if self.chains.len() != n {
            self.chains = vec![None; n];
        }
        // Lazy chains propose with probability `rate`, but always from a state
        // that lights no view point. The rate enters the acceptance ratio, so
        // this state-dependent laziness still leaves p invariant.
        let prev = &self.prev;
        let base = self.rate;
        let rate = |x: usize| {
            if !visible(x) {
                return 1.0;
            }
            let c = &pool.candidates[x];
            match prev.binary_search_by(|e| e.0.cmp(&(c.path, c.bounce))) {
                Ok(k) if prev[k].1 > 0.0 && p[x] > 0.0 => {
                    (base + ADAPT * (p[x] / prev[k].1).ln().abs()).min(1.0)
                }
                _ => 1.0,
            }
        };
        // Proposals are jointly stratified: chain i draws its proposal from
        // stratum π(i) of q, for a fresh random permutation π each frame. Each
        // chain's proposal is still q (π(i) is uniform and independent of the
        // states), so every chain keeps p invariant; together the accepted
        // moves stay spread out like a stratified sample.
        let mut frame_rng = sampling::stream(self.seed ^ sampling::salt::MH_PERMUTE, frame);
        let mut perm: Vec<usize> = (0..n).collect();
        for k in (1..n).rev() {
            let j = ((uniform(&mut frame_rng) * (k + 1) as f32) as usize).min(k);
            perm.swap(k, j);
        }
        let (mut proposed, mut accepted) = (0usize, 0usize);
        for (i, chain) in self.chains.iter_mut().enumerate() {
            let mut rng = sampling::stream(
                self.seed ^ sampling::salt::MH_CHAIN,
                frame.wrapping_mul(1 << 20) ^ i as u64,
            );
            let (u0, u1, u2) = (uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let current = chain.and_then(|id| find(pool, id)).filter(|&x| p[x] > 0.0);
            let x = match current {
                None => target
                    .sample(((i as f32 + u0) / n as f32).min(1.0 - f32::EPSILON))
                    .map(|(c, _)| c),
                Some(x) if (u2 as f64) >= rate(x) => Some(x),
                Some(x) => {
                    proposed += 1;
                    let u = ((perm[i] as f32 + u0) / n as f32).min(1.0 - f32::EPSILON);
                    let y = proposal.sample(u).map_or(x, |(c, _)| c);
                    let a = if p[x] * q[y] > 0.0 {
                        (p[y] * rate(y) * q[x] / (p[x] * rate(x) * q[y])).min(1.0)
                    } else {
                        0.0
                    };
                    if y != x && (u1 as f64) < a {
                        accepted += 1;
                        Some(y)
                    } else {
                        Some(x)
                    }
                }
            };
            let Some(x) = x else { continue };
            let c = &pool.candidates[x];
            *chain = Some((c.path, c.bounce));
            out.push(Chosen {
                candidate: x,
                weight: 1.0 / (n as f64 * pool.paths as f64 * target.pmf(x)),
                slot: i,
            });
        }
        self.prev = pool
            .candidates
            .iter()
            .zip(&p)
            .map(|(c, &v)| ((c.path, c.bounce), v))
            .collect();
        let acceptance = if proposed > 0 {
            accepted as f64 / proposed as f64
        } else {
            0.0
        };
        (out, SamplerStats { acceptance })
    }

    fn reset(&mut self) {
        self.chains.clear();
        self.prev.clear();
    }
}
