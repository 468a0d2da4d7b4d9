// Shadow atlas: depth of the scene from one shadow view per draw (reversed
// Z), and the id of the surface seen (`surfaces` in src/render/scene.rs).
// The view is bound with a dynamic offset; the viewport and scissor select
// its tile.

@group(0) @binding(0) var<uniform> view: View;
// The scene's triangles, 7 vec4 each; the surface id is the bits of [6].y.
@group(0) @binding(1) var<storage, read> tris: array<vec4<f32>>;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) surface: u32,
}

@vertex
fn vs(@location(0) pos: vec3<f32>, @builtin(vertex_index) vi: u32) -> VOut {
    var out: VOut;
    out.clip = view.view_proj * vec4<f32>(pos, 1.0);
    out.surface = bitcast<u32>(tris[(vi / 3u) * 7u + 6u].y);
    return out;
}

@fragment
fn fs(in: VOut) -> @location(0) vec4<u32> {
    return vec4<u32>(in.surface, 0u, 0u, 0u);
}
