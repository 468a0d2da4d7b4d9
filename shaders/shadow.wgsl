// Shadow atlas: depth of the scene from one shadow view per draw (reversed
// Z), and the id of the surface seen (`surfaces` in src/gpu/scene.rs).
// The view is bound with a dynamic offset; the viewport and scissor select
// its tile. A scene with alpha-tested materials uses `vs_masked`/
// `fs_masked`, which discard the holes (and bind the materials); the plain
// pair keeps the opaque case as cheap as it was.

@group(0) @binding(0) var<uniform> view: View;
// (Bindings 2–4, the materials, only in the alpha-testing pipeline:
// `ShadowPass::new`. The surface id is the bits of tris[6].y.)

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) surface: u32,
}

struct VOutMasked {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) surface: u32,
    @location(1) bary: vec2<f32>,
    // Triangle + 1 if alpha-tested, else 0.
    @location(2) @interpolate(flat) masked: u32,
}

@vertex
fn vs(@location(0) pos: vec3<f32>, @builtin(vertex_index) vi: u32) -> VOut {
    var out: VOut;
    out.clip = view.view_proj * vec4<f32>(pos, 1.0);
    out.surface = bitcast<u32>(tris[(vi / 3u) * TRI_STRIDE + 6u].y);
    return out;
}

@vertex
fn vs_masked(@location(0) pos: vec3<f32>, @builtin(vertex_index) vi: u32) -> VOutMasked {
    var out: VOutMasked;
    let tri = vi / 3u;
    out.clip = view.view_proj * vec4<f32>(pos, 1.0);
    out.surface = bitcast<u32>(tris[tri * TRI_STRIDE + 6u].y);
    let k = vi % 3u;
    out.bary = vec2<f32>(select(0.0, 1.0, k == 1u), select(0.0, 1.0, k == 2u));
    out.masked = select(0u, tri + 1u, tri_masked(tri));
    return out;
}

@fragment
fn fs(in: VOut) -> @location(0) vec4<u32> {
    return vec4<u32>(in.surface, 0u, 0u, 0u);
}

@fragment
fn fs_masked(in: VOutMasked) -> @location(0) vec4<u32> {
    if (in.masked != 0u && is_hole(in.masked - 1u, in.bary.x, in.bary.y)) {
        discard;
    }
    return vec4<u32>(in.surface, 0u, 0u, 0u);
}

// Clears one tile before it is drawn again (kept maps: the rest of the
// atlas keeps what it holds): a triangle over the viewport at reversed
// depth 0 (infinitely far), surface id 0 (nothing seen).
@vertex
fn vs_clear(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let x = f32(vi & 1u) * 4.0 - 1.0;
    let y = f32(vi >> 1u) * 4.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs_clear() -> @location(0) vec4<u32> {
    return vec4<u32>(0u);
}
