//! Monte Carlo building blocks shared by the reference tracer and the photon
//! shooter: seeded random streams, hemisphere and triangle sampling, and a
//! discrete distribution sampled by inverse CDF.

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};

/// Every random choice in bounce draws from a `Pcg32` stream whose seed is
/// derived from a user seed and the identity of the work item (a pixel, a
/// light path), so results do not depend on thread scheduling.
pub type Rng = rand_pcg::Pcg32;

/// A stream keyed by `(seed, key)`: the same pair always gives the same numbers.
pub fn stream(seed: u64, key: u64) -> Rng {
    Rng::new(
        mix64(seed ^ mix64(key.wrapping_add(0x9e37_79b9_7f4a_7c15))),
        mix64(key ^ mix64(seed)) | 1,
    )
}

/// Sample `index` of work item `key` (a pixel's i-th path): its own stream,
/// so the numbers one sample draws do not depend on how many the samples
/// before it drew. `key` must be below 2⁴⁰ (a pixel index is: 10⁶ × 10⁶
/// pixels).
pub fn sample_stream(seed: u64, key: u64, index: u32) -> Rng {
    stream(seed, key ^ (u64::from(index) << 40))
}

/// Salts that keep the streams of different stages apart: a stage draws from
/// `stream(seed ^ SALT, key)`. Each is its name in ASCII.
pub mod salt {
    /// "photons!": light path k of the photon stage.
    pub const PHOTONS: u64 = 0x7068_6f74_6f6e_7321;
    /// "jitter": the sub-pixel jitter of an accumulated frame.
    pub const JITTER: u64 = 0x6a69_7474_6572;
    /// "permute!": MH's per-frame permutation of proposal strata.
    pub const MH_PERMUTE: u64 = 0x7065_726d_7574_6521;
    /// "mh_chain": one MH chain's stream.
    pub const MH_CHAIN: u64 = 0x6d68_5f63_6861_696e;
    /// "cdf_samp": the inverse-CDF samplers' per-frame stream.
    pub const CDF: u64 = 0x6364_665f_7361_6d70;
    /// "compens8": the bias compensation's per-frame key.
    pub const COMPENSATE: u64 = 0x636f_6d70_656e_7338;
    /// "sky_latt": the sky's directions per accumulated frame.
    pub const SKY: u64 = 0x736b_795f_6c61_7474;
    /// "walk_rad": particle k of the stochastic radiosity solver.
    pub const WALK: u64 = 0x7761_6c6b_5f72_6164;
    /// "emitNEE!": the direct pass's points on the emitters (`--emitters rays`).
    pub const EMITTERS: u64 = 0x656d_6974_4e45_4521;
}

/// A seeded stream for one-off uses (tests, generators).
pub fn seeded(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// SplitMix64's finaliser: a bijective 64-bit hash.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[inline]
pub fn uniform(rng: &mut Rng) -> f32 {
    rng.random::<f32>()
}

#[inline]
pub fn uniform2(rng: &mut Rng) -> Vec2 {
    Vec2::new(rng.random::<f32>(), rng.random::<f32>())
}

/// Point `n` of Roberts' R2 sequence, shifted by `shift` (a
/// Cranley–Patterson rotation) and wrapped into [0, 1)²: the additive
/// recurrence n·(1/φ₂, 1/φ₂²) on the plastic number φ₂, a low-discrepancy
/// sequence that stays well spread at every prefix length. With a uniform
/// `shift` each point is uniform on its own, so a frame it jitters stays
/// unbiased; being irrational, it is equidistributed jointly with any
/// periodic schedule (the interleaving's K² rotation).
pub fn r2(n: u64, shift: Vec2) -> Vec2 {
    const G: f64 = 1.324_717_957_244_746;
    let a = (1.0 / G, 1.0 / (G * G));
    let n = n as f64;
    let wrap = |x: f64| (x - x.floor()) as f32;
    let p = Vec2::new(
        wrap(shift.x as f64 + n * a.0),
        wrap(shift.y as f64 + n * a.1),
    );
    // f32 rounding can give exactly 1.0 from just below it.
    p.min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
}

/// Point `n` of the Halton sequence in bases 2 and 3 (radical inverses).
pub fn halton23(n: u64) -> Vec2 {
    let inverse = |mut n: u64, base: u64| {
        let (mut x, mut f) = (0.0f64, 1.0f64);
        while n > 0 {
            f /= base as f64;
            x += f * (n % base) as f64;
            n /= base;
        }
        x as f32
    };
    Vec2::new(inverse(n, 2), inverse(n, 3))
}

/// An orthonormal basis around `n` (Duff et al. 2017, branchless).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A cosine-distributed direction around the unit normal `n`; pdf = cosθ/π.
pub fn cosine_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    let r = u.x.sqrt();
    let phi = std::f32::consts::TAU * u.y;
    let (t, b) = basis(n);
    let z = (1.0 - u.x).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize()
}

/// Uniform barycentrics (b1, b2) on a triangle; the point is
/// `(1-b1-b2) v0 + b1 v1 + b2 v2`.
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    // Heitz 2019, "A low-distortion map between triangle and square".
    let (mut b0, mut b1) = (u.x / 2.0, u.y / 2.0);
    let offset = b1 - b0;
    if offset > 0.0 {
        b1 += offset;
    } else {
        b0 -= offset;
    }
    Vec2::new(b1, 1.0 - b0 - b1).clamp(Vec2::ZERO, Vec2::ONE)
}

/// A discrete distribution over `n` items, sampled by inverse CDF.
#[derive(Clone, Debug, Default)]
pub struct Distribution {
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution {
    /// Weights must be finite and non-negative; others count as zero.
    pub fn new(weights: impl IntoIterator<Item = f64>) -> Self {
        let mut cdf = Vec::new();
        let mut acc = 0.0;
        for w in weights {
            if w.is_finite() && w > 0.0 {
                acc += w;
            }
            cdf.push(acc);
        }
        Self { cdf, total: acc }
    }

    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.total <= 0.0
    }

    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of item `i`.
    pub fn pmf(&self, i: usize) -> f64 {
        if self.total <= 0.0 || i >= self.cdf.len() {
            return 0.0;
        }
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        (self.cdf[i] - lo) / self.total
    }

    /// The item whose CDF interval holds `u` in [0, 1), and its probability.
    /// `None` when every weight is zero.
    pub fn sample(&self, u: f32) -> Option<(usize, f64)> {
        self.sample_f64(u as f64)
    }

    /// [`Distribution::sample`] at f64 resolution, for distributions over
    /// so many items that 2⁻²⁴ steps of `u` would round their probabilities.
    pub fn sample_f64(&self, u: f64) -> Option<(usize, f64)> {
        if self.total <= 0.0 {
            return None;
        }
        let target = u.clamp(0.0, 1.0) * self.total;
        let mut i = self.cdf.partition_point(|&c| c <= target);
        if i >= self.cdf.len() {
            i = self.cdf.len() - 1;
        }
        // Skip zero-weight items that share the boundary.
        while self.pmf(i) == 0.0 && i > 0 {
            i -= 1;
        }
        Some((i, self.pmf(i)))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn distribution_matches_weights() {
        let d = Distribution::new([1.0, 0.0, 3.0, f64::NAN, 4.0]);
        assert!((d.pmf(0) - 0.125).abs() < 1e-12);
        assert_eq!(d.pmf(1), 0.0);
        assert_eq!(d.pmf(3), 0.0);
        let mut counts = [0usize; 5];
        let n = 80_000;
        for k in 0..n {
            let (i, p) = d.sample((k as f32 + 0.5) / n as f32).unwrap();
            assert!(p > 0.0);
            counts[i] += 1;
        }
        assert_eq!(counts[1] + counts[3], 0);
        assert!((counts[2] as f64 / n as f64 - 0.375).abs() < 1e-3);
        assert!(Distribution::new([0.0, 0.0]).sample(0.5).is_none());
    }

    #[test]
    fn cosine_hemisphere_has_the_right_mean_cosine() {
        // E[cos θ] under pdf cos/π is 2/3.
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut rng = seeded(1);
        let m: f32 = (0..100_000)
            .map(|_| cosine_hemisphere(n, uniform2(&mut rng)).dot(n))
            .sum::<f32>()
            / 1e5;
        assert!((m - 2.0 / 3.0).abs() < 5e-3, "{m}");
    }

    #[test]
    fn triangle_samples_are_uniform() {
        let mut rng = seeded(2);
        let mut inside_half = 0;
        for _ in 0..100_000 {
            let b = uniform_triangle(uniform2(&mut rng));
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
            // The sub-triangle b1 + b2 < 1/√2 holds half the area.
            if b.x + b.y < std::f32::consts::FRAC_1_SQRT_2 {
                inside_half += 1;
            }
        }
        assert!((inside_half as f32 / 1e5 - 0.5).abs() < 0.01);
    }

    /// Smallest toroidal distance between any two of `points`.
    pub(crate) fn min_distance(points: &[Vec2]) -> f32 {
        let mut m = f32::INFINITY;
        for (i, a) in points.iter().enumerate() {
            for b in &points[i + 1..] {
                let d = (*a - *b).abs();
                m = m.min(d.min(Vec2::ONE - d).length());
            }
        }
        m
    }

    /// R2 stays in [0, 1)² and is well spread at every prefix: 64 of its
    /// points lie at least 0.07 apart (0.0786 measured), where 64 uniform
    /// points are 0.011 apart in the median and 0.033 at the 99.9th
    /// percentile. Mutation: independent uniform points instead fail it.
    #[test]
    fn r2_points_are_spread_and_wrap() {
        let shift = Vec2::new(0.93, 0.41);
        let pts: Vec<Vec2> = (0..64).map(|n| r2(n, shift)).collect();
        assert!(
            pts.iter()
                .all(|p| p.cmpge(Vec2::ZERO).all() && p.cmplt(Vec2::ONE).all())
        );
        assert_eq!(pts[0], shift);
        assert!(min_distance(&pts) > 0.07, "{}", min_distance(&pts));
        assert!(
            min_distance(&pts[..16]) > 0.15,
            "{}",
            min_distance(&pts[..16])
        );
        // Far along the sequence it is still in range (f64 arithmetic).
        let far = r2(u64::MAX / 3, Vec2::splat(0.999_999));
        assert!(far.cmplt(Vec2::ONE).all() && far.cmpge(Vec2::ZERO).all());
    }
}
