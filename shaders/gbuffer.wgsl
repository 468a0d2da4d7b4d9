// G-buffer, raster half: a visibility buffer of (triangle + 1, barycentrics).
// 0 in the first channel marks the background. Alpha-tested triangles
// discard their holes.


@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var<storage, read> tris: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> materials: array<Material>;
@group(0) @binding(3) var textures: texture_2d_array<f32>;
@group(0) @binding(4) var tex_sampler: sampler;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) bary: vec2<f32>,
    @location(1) @interpolate(flat) tri: u32,
    @location(2) @interpolate(flat) masked: u32,
}

@vertex
fn vs(@location(0) pos: vec3<f32>, @builtin(vertex_index) vi: u32) -> VOut {
    var out: VOut;
    out.clip = cam.view_proj * vec4<f32>(pos, 1.0);
    let k = vi % 3u;
    out.bary = vec2<f32>(select(0.0, 1.0, k == 1u), select(0.0, 1.0, k == 2u));
    out.tri = vi / 3u;
    out.masked = select(0u, 1u, tri_masked(out.tri));
    return out;
}

@fragment
fn fs(in: VOut) -> @location(0) vec4<u32> {
    if (in.masked != 0u && is_hole(in.tri, in.bary.x, in.bary.y)) {
        discard;
    }
    return vec4<u32>(in.tri + 1u, bitcast<u32>(in.bary.x), bitcast<u32>(in.bary.y), 0u);
}
