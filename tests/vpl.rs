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
/// bounce and Russian roulette is unbiased.
#[test]
fn the_full_pool_solves_the_furnace() {
    for rho in [0.5f32, 0.8] {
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

/// The CDF sampler's weighted N-VPL estimate averages to the full pool's.
#[test]
fn cdf_selection_is_unbiased() {
    let scene = open("cornell_box").unwrap();
    let (w, bvh) = world_and_bvh(&scene, 0.0);
    let e = Emitters::new(&w);
    let p = photons::shoot(&w, &bvh, &e, 400, 5, 0);
    let pts = importance::view_points(&w, &bvh, &w.camera(None), 64, 64, 64);
    let imp = importance::importance(&p.candidates, &pts, 100.0);
    // Test function: light reaching one view point.
    let x = pts[pts.len() / 2];
    let g = |c: &vpl::Candidate| {
        luminance(c.power) * geometry(c.pos, c.normal, x.pos, x.normal, 100.0) as f64
    };
    let full: f64 = p.candidates.iter().map(g).sum::<f64>() / p.paths as f64;
    assert!(full > 0.0);
    let mut s = vpl::make_sampler(SamplerKind::Cdf, 9);
    let frames = 4000;
    let mut mean = 0.0;
    for f in 0..frames {
        let (chosen, _) = s.select(&p, &imp, 64, f);
        assert_eq!(chosen.len(), 64);
        mean += chosen
            .iter()
            .map(|c| c.weight * g(&p.candidates[c.candidate]))
            .sum::<f64>();
    }
    mean /= frames as f64;
    assert!((mean - full).abs() / full < 0.02, "{mean} vs {full}");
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
    let mut s = vpl::make_sampler(SamplerKind::Cdf, 1);
    assert!(s.select(&p, &[], 16, 0).0.is_empty());
    // N larger than the pool: N VPLs (with repeats), weights still unbiased.
    let (_, p) = pool("cornell_box", 2, 7);
    let imp = vec![1.0; p.candidates.len()];
    let (chosen, _) = s.select(&p, &imp, 50, 0);
    assert_eq!(chosen.len(), 50);
    assert!(
        chosen
            .iter()
            .all(|c| c.weight.is_finite() && c.weight > 0.0)
    );
}
