// Classical radiosity (src/radiosity/): element ids into the five faces of
// a shooter's hemicube (`vs`, `fs`), and the Gouraud display of the solved
// mesh (`vs_display`, `fs_display`, with material.wgsl bound).

// Must match `GpuView` in src/radiosity/hemicube.rs.
struct HemicubeView {
    view_proj: mat4x4<f32>,
    // x: the shooter's own leaf, not drawn (0xffffffff: none)
    skip: vec4<u32>,
    pad: array<vec4<f32>, 11>,
}

@group(0) @binding(0) var<uniform> hview: HemicubeView;

struct IdOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) leaf: u32,
}

@vertex
fn vs(@location(0) pos: vec3<f32>, @location(1) leaf: u32) -> IdOut {
    var out: IdOut;
    out.clip = hview.view_proj * vec4<f32>(pos, 1.0);
    out.leaf = leaf;
    return out;
}

// Element id + 1 (0: nothing, the sky): leaf k's front side is element 2k,
// its back 2k + 1. A leaf's corners are counter-clockwise around its
// geometric normal, so the front is the side that sees it counter-clockwise.
@fragment
fn fs(in: IdOut, @builtin(front_facing) front: bool) -> @location(0) vec4<u32> {
    if (in.leaf == hview.skip.x) {
        discard;
    }
    return vec4<u32>(2u * in.leaf + select(2u, 1u, front), 0u, 0u, 0u);
}
