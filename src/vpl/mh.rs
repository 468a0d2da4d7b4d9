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
//! - **Following the target** (maximal coupling). When p changes from
//!   p_{t−1} to p_t (the light, the camera or the geometry moved), a chain
//!   in state x keeps it with probability min(1, p_t(x)/p_{t−1}(x)) and
//!   otherwise moves to a draw from the residual (p_t − p_{t−1})⁺, normalised.
//!   If the chains' marginals summed to N·p_{t−1}, they now sum to N·p_t
//!   exactly, at every frame, however fast the target moves; and no
//!   coupling keeps more chains: a share TV(p_{t−1}, p_t) moves, the least
//!   that the change of p requires. A state whose path no longer reaches
//!   its bounce, or whose p_t is 0, has keep probability 0. (This replaced
//!   proposing faster where p changed, r = rate + 2·|ln(p_t/p_{t−1})|: that
//!   moved more chains and only approached p_t; TE MH/cdf 0.357 against
//!   0.338 with the coupling, 8 seeds on `cornell_room`.)
//! - **Laziness.** Then each chain proposes an MH move with probability r,
//!   the `rate`, and otherwise keeps its state. The coupling already keeps
//!   the marginals exact, so the rate only sets how fast a still view's VPL
//!   set renews itself; every move is a jump that costs flicker, so the
//!   default is low (0.02: TE MH/cdf on `cornell_room` 0.338 at 0.1, 0.278
//!   at 0.05, 0.247 at 0.02, with per-frame relMSE 0.95, 0.95, 0.92 of
//!   cdf's; docs/sampling-and-flicker.md, Flicker). A state that lights none of the view points
//!   (shadows included, `importance::lights_any`) proposes every frame
//!   (r = 1): it spends a VPL on nothing.
//! - **Acceptance.** A proposing chain moves from x to y ~ q with
//!   probability min(1, p(y) r(y) q(x) / (p(x) r(x) q(y))): with r in the
//!   ratio the state-dependent laziness still leaves p invariant.
//! - **Weights.** 1/(M·N·p(x)) per chain, exact because p is. The estimate
//!   Σ f(x_i)/(N p(x_i)) is unbiased because the chains' marginals sum to
//!   N·p; each chain need not be distributed as p alone. That lets a reset
//!   draw chain i from stratum i of p's CDF (the `stratified` sample), and
//!   the coupling and the p-invariant MH steps keep the sum exact, so a
//!   low-rate chain set stays close to a stratified sample.
//! - **Past frames' states** (`history`, default 4). Each frame's estimate
//!   also gathers the chains' states of the last `history − 1` frames,
//!   re-traced in the current scene, as further sample sets: the set of
//!   frame t−j holds N draws whose marginals summed to N·p_{t−j}. With the
//!   balance heuristic over the sets (multi-sample MIS), a state s gets
//!   weight m_s / (M·N·Σ_j p_{t−j}(s)), m_s the number of sets that hold it
//!   in its chain, and the estimate is unbiased for this frame's sum
//!   wherever p_t > 0 covers it (the defensive share makes sure). A chain
//!   that moves thus fades its old VPL out over `history` frames instead of
//!   dropping it, and a kept state's weight follows the mean of p over the
//!   frames rather than p_t alone. It costs the VPLs the past states add:
//!   the share of chains that moved in the last `history − 1` frames. On
//!   the scene family (16 scenes, moving light) TE MH/CDF's median went
//!   0.194 → 0.167 at 4 (0.153 at 8, with 1.5 × N VPLs under a fast light),
//!   the moving camera's 0.460 → 0.425 (docs/sampling-and-flicker.md).
//! - **Replacing states outright** (an invisible state, say) would not be
//!   an MH move: it biases the chains towards visible candidates while
//!   their weights still assume p.
//! - **Jointly stratified proposals.** Chain i proposes from stratum π(i)
//!   of q, π a fresh random permutation each frame: each chain's proposal
//!   is still q, but the accepted moves stay spread out.
//! - **Per-frame error.** Chains that have mixed are independent draws
//!   from p, whose error is plain inverse-CDF sampling's (`cdf`);
//!   stratified draws (`stratified`) beat that by 10–20 % at N = 128. A
//!   chain set that started from a stratified draw keeps most of it at a low
//!   rate, because the coupling moves only the chains that the change of p
//!   requires. Chains kept stratified for ever would need strata in p-space,
//!   which move with the view (the CDF of p shifts by up to 0.15 of a stratum
//!   per frame with the test's moving camera, `examples/sampler_proxy.rs`);
//!   a version with per-chain p-space strata was tried and was not more
//!   accurate.
//! - **Reset** (camera cut, scene reload) re-draws every chain.

use super::{Chosen, Input, Pool, SamplerStats, VplSampler, luminance};
use crate::sampling::{self, Distribution, uniform};

/// Default probability that a chain proposes a move in a frame.
pub const DEFAULT_RATE: f64 = 0.02;

/// Default number of frames whose chain states each frame's estimate
/// gathers (this one's and the last `history − 1`), with balance-heuristic
/// weights over their sample sets (see the module docs, "Past frames'
/// states"); 1 = this frame's alone.
pub const DEFAULT_HISTORY: usize = 4;

/// Most frames `--mh-history` may gather.
pub const MAX_HISTORY: usize = 16;

/// One past frame: the chains' states and the target p by identity (sorted).
type Past = (Vec<Option<(u32, u32)>>, Vec<((u32, u32), f64)>);

/// p of `id` in a past frame's sorted table; 0 where it was no candidate.
fn p_of(table: &[((u32, u32), f64)], id: (u32, u32)) -> f64 {
    table
        .binary_search_by(|e| e.0.cmp(&id))
        .map_or(0.0, |k| table[k].1)
}

pub struct MhSampler {
    seed: u64,
    rate: f64,
    /// (path, bounce) per chain; `None` until first drawn.
    chains: Vec<Option<(u32, u32)>>,
    /// Frames whose states each estimate gathers (1 to [`MAX_HISTORY`]).
    history: usize,
    /// The last max(1, `history − 1`) frames, newest first: the newest's p
    /// is what the chains follow from, and the first `history − 1` are the
    /// sets each estimate gathers.
    past: std::collections::VecDeque<Past>,
}

/// Per-frame event counts of the chains.
#[derive(Default)]
struct Counts {
    proposed: usize,
    accepted: usize,
    followed: usize,
    invalid: usize,
}

impl Counts {
    fn stats(&self, n: usize) -> SamplerStats {
        let share = |v: usize| v as f64 / n.max(1) as f64;
        SamplerStats {
            acceptance: if self.proposed > 0 {
                self.accepted as f64 / self.proposed as f64
            } else {
                0.0
            },
            moved: share(self.accepted),
            followed: share(self.followed),
            invalid: share(self.invalid),
        }
    }
}

impl MhSampler {
    /// `rate`: the probability that a chain proposes a move in a frame.
    pub fn new(seed: u64, rate: f64) -> Self {
        Self {
            seed,
            rate: rate.clamp(0.0, 1.0),
            chains: Vec::new(),
            history: DEFAULT_HISTORY,
            past: Default::default(),
        }
    }

    /// Gathers the states of the last `history` frames (this one's
    /// included; clamped to 1..=[`MAX_HISTORY`]).
    pub fn with_history(mut self, history: usize) -> Self {
        self.history = history.clamp(1, MAX_HISTORY);
        self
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
            return (out, SamplerStats::default());
        };
        // Past frames' states: the other sample sets of the estimator below
        // (none after a reset or a change of N).
        if self.chains.len() != n {
            self.chains = vec![None; n];
            self.past.clear();
        }
        // Last frame's p of each current candidate (0 for a new identity).
        let prev: &[_] = self.past.front().map_or(&[], |f| &f.1);
        let before: Vec<f64> = pool
            .candidates
            .iter()
            .map(|c| p_of(prev, (c.path, c.bounce)))
            .collect();
        let base = self.rate;
        // Lazy chains propose with probability `rate`, but always from a
        // state that lights no view point. The rate enters the acceptance
        // ratio, so this state-dependent laziness still leaves p invariant.
        let rate = |x: usize| if visible(x) { base } else { 1.0 };
        // The residual (p_t − p_{t−1})⁺: where chains that leave their
        // states go, so that the chains' marginals sum to N·p_t again.
        let residual = if prev.is_empty() {
            Distribution::new(std::iter::empty())
        } else {
            Distribution::new(p.iter().zip(&before).map(|(a, b)| (a - b).max(0.0)))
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
        let stratum = |k: usize, u: f32| ((k as f32 + u) / n as f32).min(1.0 - f32::EPSILON);
        let mut st = Counts::default();
        // The past frames whose sets each estimate gathers, and one chain's
        // states in them (reused from chain to chain).
        let gathered = || self.past.iter().take(self.history - 1);
        let mut states: Vec<(usize, f64)> = Vec::with_capacity(self.history);
        for (i, chain) in self.chains.iter_mut().enumerate() {
            let mut rng = sampling::stream(
                self.seed ^ sampling::salt::MH_CHAIN,
                frame.wrapping_mul(1 << 20) ^ i as u64,
            );
            let (u0, u1, u2) = (uniform(&mut rng), uniform(&mut rng), uniform(&mut rng));
            let (u3, u4) = (uniform(&mut rng), uniform(&mut rng));
            let current = chain.and_then(|id| find(pool, id)).filter(|&x| p[x] > 0.0);
            if chain.is_some() && current.is_none() {
                st.invalid += 1;
            }
            // 1. Follow the target: keep x with probability
            // min(1, p_t(x)/p_{t−1}(x)), otherwise move to a draw from the
            // residual. Marginals that summed to N·p_{t−1} now sum to N·p_t,
            // and only a share TV(p_{t−1}, p_t) of the chains moves.
            let follow = |st: &mut Counts| {
                st.followed += 1;
                residual
                    .sample(stratum(perm[(i + n / 2) % n], u4))
                    .map(|(c, _)| c)
            };
            let current = match current {
                Some(x) if !residual.is_empty() => {
                    let keep = if before[x] > 0.0 {
                        p[x] / before[x]
                    } else {
                        1.0
                    };
                    if (u3 as f64) < keep {
                        Some(x)
                    } else {
                        follow(&mut st)
                    }
                }
                None if !residual.is_empty() && chain.is_some() => follow(&mut st),
                other => other,
            };
            // 2. A lazy MH step that leaves p_t invariant.
            let x = match current {
                None => target.sample(stratum(i, u0)).map(|(c, _)| c),
                Some(x) if (u2 as f64) >= rate(x) => Some(x),
                Some(x) => {
                    st.proposed += 1;
                    let y = proposal.sample(stratum(perm[i], u0)).map_or(x, |(c, _)| c);
                    let a = if p[x] * q[y] > 0.0 {
                        (p[y] * rate(y) * q[x] / (p[x] * rate(x) * q[y])).min(1.0)
                    } else {
                        0.0
                    };
                    if y != x && (u1 as f64) < a {
                        st.accepted += 1;
                        Some(y)
                    } else {
                        Some(x)
                    }
                }
            };
            if let Some(x) = x {
                let c = &pool.candidates[x];
                *chain = Some((c.path, c.bounce));
            }
            // This chain's states in this frame and the past ones, re-traced
            // now (a state whose path no longer reaches its bounce carries
            // no light this frame), with how many of the sets hold each.
            states.clear();
            let past = gathered().filter_map(|(chains, table)| {
                let id = chains.get(i).copied().flatten()?;
                (p_of(table, id) > 0.0).then_some(id)
            });
            for s in x.into_iter().chain(past.filter_map(|id| find(pool, id))) {
                match states.iter_mut().find(|e| e.0 == s) {
                    Some(e) => e.1 += 1.0,
                    None => states.push((s, 1.0)),
                }
            }
            for &(s, times) in &states {
                let id = (pool.candidates[s].path, pool.candidates[s].bounce);
                // The balance heuristic over the frames' sets: each set
                // holds N draws whose marginals sum to N·p of its frame.
                let sum_p = target.pmf(s) + gathered().map(|(_, t)| p_of(t, id)).sum::<f64>();
                out.push(Chosen {
                    candidate: s,
                    weight: times / (n as f64 * pool.paths as f64 * sum_p),
                    slot: i,
                });
            }
        }
        let table = pool
            .candidates
            .iter()
            .enumerate()
            .map(|(k, c)| ((c.path, c.bounce), target.pmf(k)))
            .collect();
        self.past.push_front((self.chains.clone(), table));
        self.past.truncate((self.history - 1).max(1));
        (out, st.stats(n))
    }

    fn reset(&mut self) {
        self.chains.clear();
        self.past.clear();
    }
}
