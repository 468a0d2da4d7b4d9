//! Limits of a loaded scene, checked before its first frame allocates
//! anything big: instanced triangles, extent, radiance.

/// Triangles an instanced scene may have (each costs about 150 bytes
/// across the world, the BVH and the GPU buffers: 2²⁴ are about 2.5 GB).
pub const MAX_TRIANGLES: u64 = 1 << 24;
/// Largest coordinate extent (bounding-box diagonal) of a scene, metres:
/// the renderer works with the squared diagonal in f32.
pub const MAX_EXTENT: f32 = 1e18;
/// Smallest extent of a scene with triangles, metres.
pub const MIN_EXTENT: f32 = 1e-12;
/// Largest emitted radiance or light intensity (one channel): far above any
/// physical source, and low enough that sums of them stay finite in f32.
pub const MAX_RADIANCE: f32 = 1e20;

/// Limits of the loaded scene, checked before the first frame allocates
/// anything big: its instanced triangle count, and finite bounds of a sane
/// size at the start, the end and three times between.
pub fn scene(scene: &crate::scene::Scene) -> Result<(), String> {
    // Triangles per node instance; the instancing visits each node once.
    let mut reachable = vec![false; scene.nodes.len()];
    let mut stack = scene.roots.clone();
    while let Some(n) = stack.pop() {
        if !std::mem::replace(&mut reachable[n], true) {
            stack.extend(&scene.nodes[n].children);
        }
    }
    let triangles: u64 = scene
        .nodes
        .iter()
        .zip(&reachable)
        .filter(|(_, r)| **r)
        .filter_map(|(n, _)| n.mesh)
        .map(|m| {
            scene.meshes[m]
                .iter()
                .map(|p| p.indices.len() as u64)
                .sum::<u64>()
        })
        .sum();
    if triangles > MAX_TRIANGLES {
        return Err(format!(
            "the scene instances {triangles} triangles; bounce renders at most {MAX_TRIANGLES}"
        ));
    }
    for m in scene.materials.iter() {
        if m.emission.max_element() > MAX_RADIANCE {
            return Err(format!(
                "material '{}' emits {} W/(sr m²); bounce accepts at most {MAX_RADIANCE:e}",
                m.name.as_deref().unwrap_or("unnamed"),
                m.emission.max_element()
            ));
        }
    }
    for (i, l) in scene.lights.iter().enumerate() {
        if l.intensity.max_element() > MAX_RADIANCE {
            return Err(format!(
                "light {i} has intensity {}; bounce accepts at most {MAX_RADIANCE:e}",
                l.intensity.max_element()
            ));
        }
    }
    let d = scene.duration();
    for t in [0.0, 0.25 * d, 0.5 * d, 0.75 * d, d] {
        let w = scene.world(t);
        let at = if d > 0.0 {
            format!(" at {t} s")
        } else {
            String::new()
        };
        let (lo, hi) = w.bounds;
        if w.triangles.is_empty() {
            continue;
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(format!(
                "the node transforms take vertices to infinity{at} (a scale or translation too large)"
            ));
        }
        // In f64: the f32 length of a 1e30 m box overflows.
        let extent = (hi.as_dvec3() - lo.as_dvec3()).length();
        if !(MIN_EXTENT as f64..=MAX_EXTENT as f64).contains(&extent) {
            return Err(format!(
                "the scene spans {extent:.3e} m{at}; bounce renders scenes from {MIN_EXTENT:e} to {MAX_EXTENT:e} m across"
            ));
        }
        if let Some(l) = w.lights.iter().find(|l| !l.position.is_finite()) {
            return Err(format!(
                "a light is placed at a non-finite position {}{at}",
                l.position
            ));
        }
    }
    Ok(())
}
