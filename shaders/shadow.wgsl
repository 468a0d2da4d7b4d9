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

// A VPL's map after its triangles: a band around every triangle whose
// projection is narrower than THIN texels, flagged with EDGE_FLAG.
// Rasterisation samples texel centres, so a triangle that thin (a 28 mm
// wall seen edge-on) can fall between them and leave no texel at all: the
// map would light what it hides, and no lookup could tell. The band is a
// quad (two triangles, 6 vertices a triangle) along the triangle's longest
// edge, MARGIN texels wider on every side, at the triangle's nearest
// depth: every texel whose centre lies within MARGIN of the triangle shows
// it, flagged, and the lookup sends a flagged texel nearer than the
// receiver to an exact ray (shaders/hemicube.wgsl). A triangle that is not
// thin, or crosses the view's plane (it is near the VPL, and large in its
// view), gives an empty band. Must match `EDGE_FLAG` there.
const EDGE_FLAG: u32 = 0x80000000u;
const THIN: f32 = 2.0;
const MARGIN: f32 = 1.5;

@vertex
fn vs_thin(@builtin(vertex_index) vi: u32) -> VOut {
    let tri = vi / 6u;
    let t = tri * TRI_STRIDE;
    var c: array<vec4<f32>, 3>;
    for (var i = 0u; i < 3u; i++) {
        c[i] = view.view_proj * vec4<f32>(tris[t + i].xyz, 1.0);
    }
    var out: VOut;
    out.surface = bitcast<u32>(tris[t + 6u].y) | EDGE_FLAG;
    // Outside the clip volume: the band's triangles are not drawn.
    out.clip = vec4<f32>(2.0, 2.0, 0.5, 1.0);
    if (c[0].w <= 0.0 || c[1].w <= 0.0 || c[2].w <= 0.0) {
        return out;
    }
    let scale = 0.5 * view.texels.xy;
    var s: array<vec2<f32>, 3>;
    var z = 0.0;
    for (var i = 0u; i < 3u; i++) {
        s[i] = c[i].xy / c[i].w * scale;
        // Reversed Z: the nearest is the largest.
        z = max(z, c[i].z / c[i].w);
    }
    // The longest edge, from s[a] to s[b]; s[o] the third corner.
    var a = 0u;
    var len = length(s[1] - s[0]);
    if (length(s[2] - s[1]) > len) {
        a = 1u;
        len = length(s[2] - s[1]);
    }
    if (length(s[0] - s[2]) > len) {
        a = 2u;
        len = length(s[0] - s[2]);
    }
    let b = (a + 1u) % 3u;
    let o = (a + 2u) % 3u;
    let d = select(vec2<f32>(1.0, 0.0), (s[b] - s[a]) / len, len > 0.0);
    var n = vec2<f32>(-d.y, d.x);
    var h = dot(s[o] - s[a], n);
    if (h < 0.0) {
        n = -n;
        h = -h;
    }
    if (h >= THIN) {
        return out;
    }
    // Corner k of the band's two triangles (0, 1, 2), (0, 2, 3): along d
    // from -MARGIN to len + MARGIN, along n from -MARGIN to h + MARGIN.
    let k = array<u32, 6>(0u, 1u, 2u, 0u, 2u, 3u)[vi % 6u];
    let along = select(-MARGIN, len + MARGIN, k == 1u || k == 2u);
    let across = select(-MARGIN, h + MARGIN, k >= 2u);
    let p = s[a] + along * d + across * n;
    out.clip = vec4<f32>(p / scale, z, 1.0);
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
