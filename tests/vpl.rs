//! Photons, candidates and the CDF sampler, on the CPU.

mod common;

use bounce::scene::emitters::Emitters;
use bounce::scene::generate;
use bounce::scene::open;
use bounce::vpl::importance::{self, geometry};
use bounce::vpl::{self, Pool, SamplerKind, luminance, photons};
use common::*;
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

fn pool(name_or_text: &str, paths: usize, seed: u64) -> (bounce::scene::World, Pool) {
    let scene = if name_or_text.starts_with('{') {
        scene_from(name_or_text)
    } else {
        open(name_or_text).unwrap()
    };
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let e = Emitters::new(&w);
    let p = photons::shoot(&w, &bvh, &e, paths, seed, 0);
    (w, p)
}

/// `s` asked for `n` VPLs (at `frame`) from a pool of `paths` paths (seeded)
/// that holds fewer: `n` VPLs (with repeats), every weight finite and
/// positive.
fn more_than_the_pool(
    s: &mut dyn bounce::vpl::VplSampler,
    (paths, seed): (usize, u64),
    n: usize,
    frame: u64,
) {
    let (_, p) = pool("cornell_box", paths, seed);
    let imp = vec![1.0; p.candidates.len()];
    let (chosen, _) = s.select(&p, &imp, n, frame, &|_| true);
    assert_eq!(chosen.len(), n);
    assert!(
        chosen
            .iter()
            .all(|c| c.weight.is_finite() && c.weight > 0.0)
    );
}

#[test]
fn photon_paths_are_fixed_per_seed() {
    let (_, a) = pool("cornell_box", 500, 1);
    let (_, b) = pool("cornell_box", 500, 1);
    let (_, c) = pool("cornell_box", 500, 2);
    assert_eq!(a.candidates, b.candidates);
    assert_ne!(a.candidates, c.candidates);
    // Path k is the same whatever else is shot: a pool of 200 paths is a
    // prefix of the pool of 500.
    let (_, d) = pool("cornell_box", 200, 1);
    assert_eq!(&a.candidates[..d.candidates.len()], &d.candidates[..]);
    assert!(
        a.candidates
            .iter()
            .all(|c| c.power.is_finite() && c.power.min_element() >= 0.0)
    );
}

/// Emitter vertices carry radiance × area: (π / M) Σ P₀ is the emitted power.
#[test]
fn emitter_vertices_carry_the_emitted_power() {
    let (w, p) = pool("cornell_box", 1000, 3);
    let phi = Emitters::new(&w).power();
    let sum: f64 = p
        .candidates
        .iter()
        .filter(|c| c.bounce == 0)
        .map(|c| luminance(c.power))
        .sum();
    let est = std::f64::consts::PI * sum / p.paths as f64;
    assert!((est - phi).abs() / phi < 1e-4, "{est} vs {phi}");
    // Every path starts on the emitter here.
    assert_eq!(
        p.candidates.iter().filter(|c| c.bounce == 0).count(),
        p.paths
    );
}

/// Instant radiosity with the whole pool, evaluated on the CPU (a convex box
/// needs no visibility, and face centres keep the geometry term bounded)
/// gives the furnace's E / (1 − ρ): the candidates' power is right at every
/// bounce and Russian roulette is unbiased. At ρ = 0.95 a fifth of the light
/// comes from paths of more than 32 vertices: with the path length capped
/// at 32 (the old `MAX_BOUNCES`) it reads 16.5 against 20 and fails.
#[test]
fn the_full_pool_solves_the_furnace() {
    for rho in [0.5f32, 0.8, 0.95] {
        let (_, p) = pool(&generate::furnace(rho, 1.0), 40_000, 4);
        let expected = 1.0 / (1.0 - rho as f64);
        for (x, n) in [
            (Vec3::new(0.0, 0.0, -1.0), Vec3::Z),
            (Vec3::new(1.0, 0.0, 0.0), Vec3::NEG_X),
            (Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y),
        ] {
            let mut l = 1.0f64; // emission
            for c in &p.candidates {
                let g = geometry(c.pos, c.normal, x, n, f32::INFINITY);
                l += luminance(c.power) * (rho * FRAC_1_PI * g) as f64 / p.paths as f64;
            }
            assert!(
                (l - expected).abs() / expected < 0.02,
                "ρ = {rho} at {x}: {l} against {expected}"
            );
        }
    }
}

/// The Cornell box's pool (400 paths), the importance of its candidates,
/// and a test function — the light one candidate sends to one view point —
/// with its exact full-pool estimate.
struct Setup {
    pool: Pool,
    imp: Vec<f64>,
    x: importance::ViewPoint,
    full: f64,
}

impl Setup {
    fn new() -> Self {
        let scene = open("cornell_box").unwrap();
        let (w, bvh) = world_and_bvh(&scene, 0.0);
        let pool = photons::shoot(&w, &bvh, &Emitters::new(&w), 400, 5, 0);
        let pts = importance::view_points(&w, &bvh, &w.camera(None), 64, 64, 64);
        let imp = importance::importance(&pool.candidates, &pts, 100.0);
        let x = pts[pts.len() / 2];
        let mut s = Self {
            pool,
            imp,
            x,
            full: 0.0,
        };
        s.full = s.pool.candidates.iter().map(|c| s.g(c)).sum::<f64>() / s.pool.paths as f64;
        s
    }

    fn g(&self, c: &vpl::Candidate) -> f64 {
        luminance(c.power) * geometry(c.pos, c.normal, self.x.pos, self.x.normal, 100.0) as f64
    }
}

/// The CDF sampler's weighted N-VPL estimate averages to the full pool's.
#[test]
fn cdf_selection_is_unbiased() {
    let t = Setup::new();
    let (p, imp, full) = (&t.pool, &t.imp, t.full);
    let g = |c: &vpl::Candidate| t.g(c);
    assert!(full > 0.0);
    for kind in [SamplerKind::Cdf, SamplerKind::Stratified] {
        let mut s = vpl::make_sampler(kind, 9, (0.1, 1));
        let frames = 4000;
        let mut mean = 0.0;
        for f in 0..frames {
            let (chosen, _) = s.select(p, imp, 64, f, &|_| true);
            assert_eq!(chosen.len(), 64);
            mean += chosen
                .iter()
                .map(|c| c.weight * g(&p.candidates[c.candidate]))
                .sum::<f64>();
        }
        mean /= frames as f64;
        assert!(
            (mean - full).abs() / full < 0.02,
            "{kind:?}: {mean} vs {full}"
        );
    }
}

#[test]
fn selection_keeps_every_lit_candidate_possible() {
    let (_, p) = pool("cornell_box", 100, 6);
    // Importance zero everywhere but one candidate.
    let mut imp = vec![0.0; p.candidates.len()];
    imp[3] = 1.0;
    let q = vpl::selection_pmf(&p, &imp);
    assert!((q.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    for (c, qc) in p.candidates.iter().zip(&q) {
        assert_eq!(*qc > 0.0, luminance(c.power) > 0.0);
    }
    assert!(q[3] > vpl::DEFENSIVE * 0.5);
}

#[test]
fn empty_and_small_pools() {
    // No light: no candidates, no VPLs, no panic.
    let scene = bounce::scene::load_file(&samples_dir().join("Box.gltf")).unwrap();
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let p = photons::shoot(&w, &bvh, &Emitters::new(&w), 100, 1, 0);
    assert!(p.candidates.is_empty());
    let mut s = vpl::make_sampler(SamplerKind::Cdf, 1, (0.1, 1));
    assert!(s.select(&p, &[], 16, 0, &|_| true).0.is_empty());
    // N larger than the pool: N VPLs (with repeats), weights still unbiased.
    more_than_the_pool(s.as_mut(), (2, 7), 50, 0);
}

/// The MH sampler on a static pool: chains mostly stay (that is the point),
/// none is stuck for good, and the weighted estimate averages to the full
/// pool's.
#[test]
fn mh_chains_stay_move_and_are_unbiased() {
    let t = Setup::new();
    let (p, imp, full) = (&t.pool, &t.imp, t.full);
    let g = |c: &vpl::Candidate| t.g(c);
    let mut s = vpl::mh::MhSampler::new(9, vpl::mh::DEFAULT_RATE);
    let n = 64;
    let frames = 6000;
    let (mut mean, mut acc) = (0.0, 0.0);
    let mut first: Vec<Option<(u32, u32)>> = Vec::new();
    let mut moved = vec![false; n];
    let mut kept = 0usize;
    let mut prev: Vec<usize> = Vec::new();
    for f in 0..frames {
        let (chosen, st) = vpl::VplSampler::select(&mut s, p, imp, n, f, &|_| true);
        assert_eq!(vpl::slots(&chosen), n);
        assert!(
            chosen
                .iter()
                .all(|c| c.weight.is_finite() && c.weight > 0.0)
        );
        mean += chosen
            .iter()
            .map(|c| c.weight * g(&p.candidates[c.candidate]))
            .sum::<f64>();
        acc += st.acceptance;
        // Each slot's own state (its first entry; the second is last
        // frame's state).
        let ids: Vec<usize> = chosen
            .iter()
            .enumerate()
            .filter(|&(k, _)| vpl::first_of_slot(&chosen, k))
            .map(|(_, c)| c.candidate)
            .collect();
        kept += ids.iter().zip(&prev).filter(|(a, b)| a == b).count();
        prev = ids;
        if f == 0 {
            first = s.states().to_vec();
        } else {
            for (i, st) in s.states().iter().enumerate() {
                moved[i] |= *st != first[i];
            }
        }
    }
    mean /= frames as f64;
    let kept = kept as f64 / ((frames - 1) as f64 * n as f64);
    let acc = acc / frames as f64;
    assert!(
        (mean - full).abs() / full < 0.03,
        "MH estimate {mean} vs full pool {full}"
    );
    assert!(
        kept > 0.85,
        "chains should mostly stay in a static scene: kept {kept:.3}"
    );
    assert!(
        acc > 0.05 && acc < 0.99,
        "acceptance {acc:.3}: q ∝ p would accept everything"
    );
    assert!(
        moved.iter().all(|&m| m),
        "a chain never moved in {frames} frames"
    );
}

#[test]
fn mh_hard_cases() {
    let mut s = vpl::make_sampler(
        SamplerKind::Mh,
        3,
        (vpl::mh::DEFAULT_RATE, vpl::mh::DEFAULT_HISTORY),
    );
    // Empty pool (no light): nothing, and no panic; the chains wait.
    let empty = Pool {
        candidates: Vec::new(),
        paths: 100,
    };
    assert!(s.select(&empty, &[], 16, 0, &|_| true).0.is_empty());
    // f = 0 for every candidate: the defensive power share still picks VPLs.
    let (_, p) = pool("cornell_box", 50, 8);
    let zeros = vec![0.0; p.candidates.len()];
    let (chosen, _) = s.select(&p, &zeros, 32, 1, &|_| true);
    assert_eq!(chosen.len(), 32);
    assert!(chosen.iter().all(|c| c.weight.is_finite()));
    // N larger than the pool.
    more_than_the_pool(s.as_mut(), (3, 9), 100, 2);
    // Candidates that light no view point are left at once: every chain
    // proposes, so most leave within a frame.
    s.reset();
    let imp = vec![1.0; p.candidates.len()];
    s.select(&p, &imp, 32, 0, &|_| true);
    let (chosen, st) = s.select(&p, &imp, 32, 1, &|i| i % 2 == 0);
    assert!(st.acceptance > 0.3, "{}", st.acceptance);
    assert!(chosen.iter().all(|c| c.weight.is_finite()));
}

/// VPLs stay on their light's side of a thin wall, and sit off their
/// surfaces by the same distance wherever the scene is: two rooms share a
/// 1 mm wall and only room A has a light, so every candidate and its
/// shadow-map eye (`vpl_frames`, offset `World::ray_offset`) lies in room A;
/// the Cornell box moved 2·10⁴ m by a node has the same candidates and eye
/// offsets as at the origin (the world is anchored at its bounds' centre).
/// Mutation check: photon rays started behind their surface (the offset
/// along −n) pass the wall and leave candidates in room B, and without the
/// anchor the moved box's candidates differ; either fails this test.
#[test]
fn vpls_stay_on_their_side_of_a_thin_wall_at_any_offset() {
    let scene = scene_from(&generate::two_rooms(0.001, false));
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let p = photons::shoot(&w, &bvh, &Emitters::new(&w), 20_000, 3, 0);
    assert!(
        p.candidates.len() > 20_000,
        "{} candidates",
        p.candidates.len()
    );
    // Room A's face of the wall, in the anchored world.
    let wall = -scene.anchor.x as f32;
    let offset = w.ray_offset();
    assert!(
        offset < 0.001,
        "eye offset {offset} m is thicker than the wall"
    );
    for c in &p.candidates {
        let eye = c.pos + c.normal * offset;
        assert!(
            c.pos.x <= wall && eye.x <= wall,
            "a VPL at {} (eye {eye}) is past the wall at x = {wall}",
            c.pos
        );
    }
    let at = |offset: f64| {
        let text = generate::builtin("cornell_box").unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let roots = v["scenes"][0]["nodes"].clone();
        let nodes = v["nodes"].as_array_mut().unwrap();
        nodes.push(serde_json::json!({ "translation": [offset, 0.0, -offset], "children": roots }));
        let parent = nodes.len() - 1;
        v["scenes"][0]["nodes"] = serde_json::json!([parent]);
        let scene = scene_from(&v.to_string());
        let (w, bvh) = world_and_bvh(&scene, 0.0);
        let p = photons::shoot(&w, &bvh, &Emitters::new(&w), 2000, 4, 0);
        (p.candidates, w.ray_offset())
    };
    let (c0, o0) = at(0.0);
    let (c1, o1) = at(2e4);
    assert_eq!(o0, o1, "the eye offset depends on the position");
    assert_eq!(c0, c1, "the candidates depend on the position");
}

/// Under a fast-moving target, the MH chains' marginals follow p_t exactly
/// (the maximal coupling, `vpl/mh.rs`): a synthetic pool of 200 candidates
/// on a line, whose importance bump moves by 20 candidates (more than its
/// width) a frame. Over 400 seeds, the weighted estimate of the bump's
/// leading half (where p rose, so where lagging chains are missing) at every
/// frame matches the exact sum within 2 %, and so does the trailing half
/// (where p fell, so where last frame's states, which each frame also
/// gathers, lie). Mutation checks: chains that
/// leave their state for a fresh draw from p_t instead of the residual
/// (p_t − p_{t−1})⁺ give 0.855 of it at frame 1; the earlier sampler
/// (faster proposals where p changed, r = rate + 2·|ln(p_t/p_{t−1})|, and
/// no coupling) gives 0.187: its chains lag behind the target. Past
/// frames' states (`MhSampler::with_history`, default 4) weighted like this
/// frame's draws, 1/(N·p_t), instead of by the balance heuristic over the
/// frames' sets, 1/(N·Σ_j p_{t−j}), give 1.50× the trailing half at frame 1
/// (and 1.053× the pool's sum in `mh_chains_stay_move_and_are_unbiased`); a
/// state that several sets hold weighted once, not once per set, gives
/// 0.92× here and 0.26× there.
#[test]
fn mh_chains_follow_a_moving_target_exactly() {
    let m = 200;
    let pool = Pool {
        candidates: (0..m as u32)
            .map(|k| vpl::Candidate {
                pos: Vec3::ZERO,
                normal: Vec3::Y,
                power: Vec3::ONE,
                path: k,
                bounce: 0,
            })
            .collect(),
        paths: m,
    };
    let centre = |t: u64| 40.0 + 20.0 * t as f64;
    let bump = |t: u64, k: usize| (-((k as f64 - centre(t)) / 8.0).powi(2)).exp();
    let (n, seeds, frames) = (32, 400, 6u64);
    // Per frame, the estimates of the leading and the trailing half.
    let mut est = vec![[0.0f64; 2]; frames as usize];
    let half = |t: u64, k: usize| usize::from(k as f64 <= centre(t));
    for seed in 0..seeds {
        let mut s = vpl::mh::MhSampler::new(seed, vpl::mh::DEFAULT_RATE);
        for t in 0..frames {
            let imp: Vec<f64> = (0..m).map(|k| bump(t, k)).collect();
            let (chosen, _) = vpl::VplSampler::select(&mut s, &pool, &imp, n, t, &|_| true);
            assert_eq!(vpl::slots(&chosen), n);
            for c in &chosen {
                est[t as usize][half(t, c.candidate)] += c.weight * imp[c.candidate];
            }
        }
    }
    for t in 0..frames {
        for (h, name) in [(0, "leading"), (1, "trailing")] {
            let exact: f64 = (0..m)
                .filter(|&k| half(t, k) == h)
                .map(|k| bump(t, k))
                .sum::<f64>()
                / m as f64;
            let e = est[t as usize][h] / seeds as f64;
            assert!(
                (e - exact).abs() < 0.02 * exact,
                "frame {t}: the chains' estimate of the {name} half {e:.5} vs exact {exact:.5}"
            );
        }
    }
}

/// The automatic path count (`VplStage::fit_paths`): on `sunlit_room`,
/// lit by the default sky and sun through a window, most light paths land
/// outside and light nothing the camera sees, so the pool grows to a
/// multiple of its base; on the Cornell box, where nearly every path
/// does, it stays at the base, the same pool bit for bit. Either way the
/// base paths are unchanged and the pool stays in path order (MH finds its
/// states by binary search). Measured: `sunlit_room` 8 × its 1024 paths
/// from this 64 × 48 view (4 × from 256 × 192). Mutation: a factor of 1
/// everywhere fails the first assertion.
#[test]
fn the_path_count_follows_what_the_view_needs() {
    use bounce::vpl::stage::{self, VplStage};
    let base = 1024;
    let mut factors = Vec::new();
    for name in ["sunlit_room", "cornell_box"] {
        let mut scene = open(name).unwrap();
        // The default sky and sun, as the command line adds them.
        let _ = scene.apply_lighting(&bounce::scene::lighting::Request {
            sky: None,
            sun: None,
            no_default: false,
        });
        let (w, bvh) = world_and_bvh(&scene, 0.0);
        let cam = w.camera(None);
        let points = importance::view_points(&w, &bvh, &cam, 64, 48, 256);
        let mut stage = VplStage::new(SamplerKind::Mh, 1, (0.02, 4));
        let focus = stage.fit_focus(&w, cam.position, &points);
        assert_eq!(
            focus.is_some(),
            name == "sunlit_room",
            "{name}: focus {focus:?}"
        );
        let g_max = 100.0 / (w.diagonal() * w.diagonal());
        let plain = stage::shoot(&w, &bvh, (base, true, focus), 3, 0);
        let mut pool = plain.clone();
        let mut imp = importance::importance(&pool.candidates, &points, g_max);
        let paths = (base, true, focus);
        let view = (points.as_slice(), g_max);
        stage.fit_paths(&w, &bvh, (&mut pool, &mut imp), paths, (3, 0), view);
        println!("{name}: {} paths of {base}", pool.paths);
        assert_eq!(imp.len(), pool.candidates.len());
        assert_eq!(
            pool.candidates[..plain.candidates.len()],
            plain.candidates[..]
        );
        assert!(
            pool.candidates
                .windows(2)
                .all(|p| (p[0].path, p[0].bounce) < (p[1].path, p[1].bounce))
        );
        assert!(
            pool.candidates
                .iter()
                .all(|c| (c.path as usize) < pool.paths)
        );
        factors.push(pool.paths / base);
    }
    assert!(
        factors[0] >= 4,
        "sunlit_room shot {} × its base",
        factors[0]
    );
    assert_eq!(
        factors[1], 1,
        "the Cornell box shot {} × its base",
        factors[1]
    );
}
