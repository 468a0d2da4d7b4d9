// Imperfect shadow maps (Ritschel et al. 2008), see src/render/ism.rs:
// `place` puts the scene's point samples where their triangles are now,
// `splat` projects each VPL's subset of them into its paraboloid map (one
// dispatch for all VPLs), `pull` and `push` fill the holes level by level.
//
// A map is a pyramid of R², (R/2)², …, 1 texels, `level.w` u32 per VPL.
// A texel holds this frame's tag in its top 8 bits and the distance's
// float bits 30..7, inverted, below (`encode_depth`): atomicMax keeps the
// nearest point of this frame, any earlier frame's value loses to it, and
// a texel whose tag is not this frame's is a hole. So the maps need no
// clearing, except when the tag wraps after 255 frames (src/render/ism.rs).
// The distance keeps 16 mantissa bits: 1.5·10⁻⁵ relative.

// Must match `IsmU` in src/render/ism.rs.
struct Ism {
    // VPLs with a map, points per VPL, points in all, R (level 0's size)
    counts: vec4<u32>,
    // x: size of the level written (pull) or filled (push), y: its first
    // texel, z: the other level's first texel, w: texels per VPL (stride)
    level: vec4<u32>,
    // x: this frame's tag, 1 to 255
    frame: vec4<u32>,
    pad: array<vec4<u32>, 13>,
}

// Must match `IsmVpl` in src/render/ism.rs.
struct IsmVpl {
    // xyz: eye, w: the first point of its subset (bits)
    eye: vec4<f32>,
    normal: vec4<f32>,
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
}

@group(0) @binding(0) var<uniform> ism: Ism;
@group(0) @binding(1) var<storage, read_write> maps: array<atomic<u32>>;
@group(0) @binding(2) var<storage, read> ism_vpls: array<IsmVpl>;
@group(0) @binding(3) var<storage, read_write> points: array<vec4<f32>>;
// Per point: its triangle and barycentrics (b1, b2 as bits).
@group(0) @binding(4) var<storage, read> samples: array<vec4<u32>>;
// The scene's triangle soup, 9 floats per triangle.
@group(0) @binding(5) var<storage, read> vertices: array<f32>;

fn vertex(t: u32, k: u32) -> vec3<f32> {
    let i = 9u * t + 3u * k;
    return vec3<f32>(vertices[i], vertices[i + 1u], vertices[i + 2u]);
}

@compute @workgroup_size(64)
fn place(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x + id.y * 65535u * 64u;
    if (i >= ism.counts.z) {
        return;
    }
    let s = samples[i];
    let a = vertex(s.x, 0u);
    let b1 = bitcast<f32>(s.y);
    let b2 = bitcast<f32>(s.z);
    let p = a + b1 * (vertex(s.x, 1u) - a) + b2 * (vertex(s.x, 2u) - a);
    points[i] = vec4<f32>(p, 1.0);
}

// Empties every texel of this frame's maps (a compute pass: on lavapipe
// much faster than a buffer clear).
@compute @workgroup_size(64)
fn clear(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x + id.y * 65535u * 64u;
    if (i < ism.counts.x * ism.level.w) {
        atomicStore(&maps[i], 0u);
    }
}

// Distance `d` as this frame's texel value: larger for nearer.
fn encode_depth(d: f32) -> u32 {
    return (ism.frame.x << 24u) | (0xffffffu - (bitcast<u32>(max(d, 1e-30)) >> 7u));
}

// Whether texel value `e` was written this frame.
fn current(e: u32) -> bool {
    return (e >> 24u) == ism.frame.x;
}

@compute @workgroup_size(64)
fn splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.y;
    if (id.x >= ism.counts.y || v >= ism.counts.x) {
        return;
    }
    let vp = ism_vpls[v];
    let first = bitcast<u32>(vp.eye.w);
    let p = points[(first + id.x) % ism.counts.z].xyz;
    let d = p - vp.eye.xyz;
    let dist = length(d);
    if (dist <= 0.0) {
        return;
    }
    let l = vec3<f32>(dot(d, vp.tangent.xyz), dot(d, vp.bitangent.xyz), dot(d, vp.normal.xyz)) / dist;
    if (l.z <= 0.0) {
        return;
    }
    let r = ism.counts.w;
    let uv = paraboloid(l);
    let t = min(vec2<u32>(uv * f32(r)), vec2<u32>(r - 1u));
    atomicMax(&maps[v * ism.level.w + t.y * r + t.x], encode_depth(dist));
}

// Pull: each texel of the coarser level is the mean distance of its
// children that hold one and lie within NEAR_SHARE of the nearest of them
// (a hole if none does). Leaning to the nearest, a hole beside a near
// surface's points takes that surface's distance rather than a blend with
// the background behind (measured with 1024 points a map on the Cornell
// box: relMSE 0.0185 against 0.0221 for the plain mean).
const NEAR_SHARE: f32 = 1.1;

// Invocation `id` of a pull or push dispatch (x over the level's texels,
// y over the maps): (texel x, texel y, the map's first texel), or x =
// 0xffffffff past the level or the last map.
fn level_texel(id: vec3<u32>) -> vec3<u32> {
    let r = ism.level.x;
    if (id.x >= r * r || id.y >= ism.counts.x) {
        return vec3<u32>(0xffffffffu, 0u, 0u);
    }
    return vec3<u32>(id.x % r, id.x / r, id.y * ism.level.w);
}

@compute @workgroup_size(64)
fn pull(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = level_texel(id);
    if (t.x == 0xffffffffu) {
        return;
    }
    let r = ism.level.x;
    let base = t.z;
    let c = t.xy;
    var d = vec4<f32>(-1.0);
    var nearest = 3e38;
    for (var k = 0u; k < 4u; k++) {
        let f = 2u * c + vec2<u32>(k & 1u, k >> 1u);
        let e = atomicLoad(&maps[base + ism.level.z + f.y * (2u * r) + f.x]);
        if (current(e)) {
            d[k] = ism_distance(e);
            nearest = min(nearest, d[k]);
        }
    }
    var sum = 0.0;
    var n = 0.0;
    for (var k = 0u; k < 4u; k++) {
        if (d[k] >= 0.0 && d[k] <= nearest * NEAR_SHARE) {
            sum += d[k];
            n += 1.0;
        }
    }
    var out = 0u;
    if (n > 0.0) {
        out = encode_depth(sum / n);
    }
    atomicStore(&maps[base + ism.level.y + c.y * r + c.x], out);
}

// Push: each hole of the finer level takes its parent's distance.
@compute @workgroup_size(64)
fn push(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = level_texel(id);
    if (t.x == 0xffffffffu) {
        return;
    }
    let r = ism.level.x;
    let base = t.z;
    let f = t.xy;
    let i = base + ism.level.y + f.y * r + f.x;
    if (!current(atomicLoad(&maps[i]))) {
        let c = f / 2u;
        atomicStore(&maps[i], atomicLoad(&maps[base + ism.level.z + c.y * (r / 2u) + c.x]));
    }
}
