// G-buffer, raster half: a visibility buffer of (triangle + 1, barycentrics).
// 0 in the first channel marks the background.


@group(0) @binding(0) var<uniform> cam: Camera;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) bary: vec2<f32>,
    @location(1) @interpolate(flat) tri: u32,
}

@vertex
fn vs(@location(0) pos: vec3<f32>, @builtin(vertex_index) vi: u32) -> VOut {
    var out: VOut;
    out.clip = cam.view_proj * vec4<f32>(pos, 1.0);
    let k = vi % 3u;
    out.bary = vec2<f32>(select(0.0, 1.0, k == 1u), select(0.0, 1.0, k == 2u));
    out.tri = vi / 3u;
    return out;
}

@fragment
fn fs(in: VOut) -> @location(0) vec4<u32> {
    return vec4<u32>(in.tri + 1u, bitcast<u32>(in.bary.x), bitcast<u32>(in.bary.y), 0u);
}
