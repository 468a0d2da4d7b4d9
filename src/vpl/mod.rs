//! Virtual point lights: photons shot from the lights become candidates, and
//! a sampler picks N of them by their importance to the current view.
//!
//! A candidate's `power` P is defined so that its contribution to a surface
//! point x with albedo ρ(x) is
//!
//! ```text
//! L(x) = ρ(x)/π · P · cosθ_y · cosθ_x / d²   (times visibility)
//! ```
//!
//! for every bounce: emitter vertices (bounce 0) carry radiance × area, and
//! reflected vertices carry incident flux × ρ(y)/π. The instant-radiosity
//! estimate over the whole pool is Σ_c P_c(·) / M for M light paths; a
//! sampler that picks candidate c with probability q_c gives it the weight
//! 1 / (M · N · q_c), which keeps the estimate unbiased.

pub mod cdf;
pub mod importance;
pub mod mh;
pub mod photons;
pub mod stage;

use glam::Vec3;

/// One diffuse vertex of a light path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub pos: Vec3,
    /// Unit normal on the side the VPL emits into.
    pub normal: Vec3,
    /// RGB power, see the module docs.
    pub power: Vec3,
    /// Light-path index k.
    pub path: u32,
    /// Vertex index along the path: 0 = on an emitter.
    pub bounce: u32,
}

/// Everything shot for one frame.
#[derive(Clone, Debug, Default)]
pub struct Pool {
    pub candidates: Vec<Candidate>,
    /// Number of light paths shot (the estimator's M).
    pub paths: usize,
}

/// A chosen VPL: the candidate, its estimator weight and its slot (the
/// draw or the MH chain that chose it, 0..N). A slot keeps its meaning from
/// frame to frame: interleaving assigns VPLs to pixel subsets by slot, so a
/// chain that keeps its state keeps its subset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chosen {
    pub candidate: usize,
    pub weight: f64,
    pub slot: usize,
}

/// Whether `chosen[k]` is its slot's first entry: the slot's own VPL (an
/// MH chain's later entries are its past frames' states; a slot's entries
/// are adjacent).
pub fn first_of_slot(chosen: &[Chosen], k: usize) -> bool {
    k == 0 || chosen[k - 1].slot != chosen[k].slot
}

/// The number of slots (chains or draws) in `chosen`: N.
pub fn slots(chosen: &[Chosen]) -> usize {
    (0..chosen.len())
        .filter(|&k| first_of_slot(chosen, k))
        .count()
}

/// Per-frame sampler statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SamplerStats {
    /// Share of proposals accepted (MH); 1 for samplers that redraw.
    pub acceptance: f64,
    /// Shares of the chains (MH; 0 otherwise) that made an accepted MH move
    /// this frame, that left their state to follow the changed target,
    /// and whose state no longer exists (its path stops short, or p is 0;
    /// these are among `followed` once there is a previous frame).
    pub moved: f64,
    pub followed: f64,
    pub invalid: f64,
}

/// Which sampler picks the VPLs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SamplerKind {
    /// Temporally coherent Metropolis–Hastings chains (bounce's own).
    #[default]
    Mh,
    /// Fresh inverse-CDF sampling every frame, N independent uniforms (the baseline).
    Cdf,
    /// Fresh inverse-CDF sampling every frame with stratified (jittered)
    /// uniforms: a stronger per-frame baseline that no independent-chain
    /// sampler can match (see `mh.rs`).
    Stratified,
}

impl SamplerKind {
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Mh => "mh",
            SamplerKind::Cdf => "cdf",
            SamplerKind::Stratified => "stratified",
        }
    }
}

/// Whether candidate `i` (a pool index) lights any view point, shadows
/// included. Samplers ask only for the few candidates they hold.
pub type Visible<'a> = &'a (dyn Fn(usize) -> bool + Sync);

/// What a sampler selects from in one frame.
pub struct Input<'a> {
    pub pool: &'a Pool,
    /// Each candidate's importance to the view.
    pub importance: &'a [f64],
    /// VPLs wanted.
    pub n: usize,
    /// Frames since the last reset; samplers draw their random numbers from
    /// streams keyed by it.
    pub frame: u64,
    pub visible: Visible<'a>,
}

impl Input<'_> {
    /// The selection pmf p and its distribution, or `None` when there is
    /// nothing to select (no VPLs asked for, no paths, no light).
    pub fn target(&self) -> Option<(Vec<f64>, crate::sampling::Distribution)> {
        let p = selection_pmf(self.pool, self.importance);
        let dist = crate::sampling::Distribution::new(p.iter().copied());
        (!dist.is_empty() && self.n > 0 && self.pool.paths > 0).then_some((p, dist))
    }
}

/// Picks N VPLs from a pool, given each candidate's importance.
pub trait VplSampler: Send {
    /// Selects `n` VPLs; see [`Input`].
    fn select(
        &mut self,
        pool: &Pool,
        importance: &[f64],
        n: usize,
        frame: u64,
        visible: Visible<'_>,
    ) -> (Vec<Chosen>, SamplerStats) {
        self.choose(&Input {
            pool,
            importance,
            n,
            frame,
            visible,
        })
    }
    /// The sampler's own selection, called by [`VplSampler::select`].
    fn choose(&mut self, input: &Input<'_>) -> (Vec<Chosen>, SamplerStats);
    /// Forget temporal history (camera cut, scene reload).
    fn reset(&mut self);
}

/// A sampler; `(rate, history)`: the MH chains' proposal rate per frame and
/// the frames whose states each estimate gathers.
pub fn make_sampler(
    kind: SamplerKind,
    seed: u64,
    (rate, history): (f64, usize),
) -> Box<dyn VplSampler> {
    match kind {
        SamplerKind::Mh => Box::new(mh::MhSampler::new(seed, rate).with_history(history)),
        SamplerKind::Cdf => Box::new(cdf::CdfSampler::new(seed, false)),
        SamplerKind::Stratified => Box::new(cdf::CdfSampler::new(seed, true)),
    }
}

/// Channel mean, the scalar used for all power comparisons.
pub fn luminance(c: Vec3) -> f64 {
    ((c.x + c.y + c.z) / 3.0) as f64
}

/// The selection distribution: importance mixed with a defensive share of
/// power, so every candidate that carries light has a non-zero probability
/// even if the view points missed its contribution.
pub const DEFENSIVE: f64 = 0.1;

/// q_c for every candidate (sums to 1), or all zeros for an empty or dark pool.
pub fn selection_pmf(pool: &Pool, importance: &[f64]) -> Vec<f64> {
    let f_total: f64 = importance
        .iter()
        .filter(|v| v.is_finite() && **v > 0.0)
        .sum();
    let p: Vec<f64> = pool
        .candidates
        .iter()
        .map(|c| luminance(c.power).max(0.0))
        .collect();
    let p_total: f64 = p.iter().sum();
    if p_total <= 0.0 || !p_total.is_finite() {
        return vec![0.0; pool.candidates.len()];
    }
    let (wf, wp) = if f_total > 0.0 && f_total.is_finite() {
        (1.0 - DEFENSIVE, DEFENSIVE)
    } else {
        (0.0, 1.0)
    };
    importance
        .iter()
        .zip(&p)
        .map(|(&f, &pc)| {
            let f = if f.is_finite() && f > 0.0 { f } else { 0.0 };
            wf * f / f_total.max(f64::MIN_POSITIVE) + wp * pc / p_total
        })
        .collect()
}

/// A VPL's frame: eye position (off its surface) and orthonormal basis.
#[derive(Clone, Copy, Debug)]
pub struct VplFrame {
    pub eye: glam::Vec3,
    pub n: glam::Vec3,
    pub t: glam::Vec3,
    pub b: glam::Vec3,
}
