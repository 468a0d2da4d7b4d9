// Indirect light (and area lights' direct light) from the VPLs, with a
// clamped geometry term and per-VPL hemicube shadows: each pixel's sum over
// its interleaving subset, before albedo.
//
// VPLs come in chunks of a uniform buffer (one dispatch per chunk, bound
// with a dynamic offset): every invocation reads the same VPL at the same
// time, which uniform loads serve far faster than storage loads on software
// devices. The hemicube projection is computed from the VPL's frame rather
// than loaded as five matrices, for the same reason.

// Set at pipeline creation from the adapter's uniform-buffer limit by
// `indirect::source` in src/render/indirect.rs, which fails if this line
// changes. (An override constant cannot size an array in a uniform buffer.)
const VPL_CHUNK: u32 = 511u;

// False only for benchmarks of the unshadowed roof.
override SHADOWS: bool = true;
// Where the shadow map is undecided, record the VPL for an exact ray in the
// edges pass (src/render/edges.rs). A map cannot resolve an occluder
// thinner than its texel footprint, such as a 1 mm wall where it meets a
// floor; the ray can.
override EXACT_EDGES: bool = true;

// Read the pixels from the deinterleaved G-buffer (shaders/split.wgsl)
// rather than straight from the G-buffer, every K-th pixel.
override DEINTERLEAVED: bool = false;

// Must match `ChunkHeader` + VPL_CHUNK × `GpuVpl` in src/render/indirect.rs.
struct Chunk {
    // x: VPLs in this chunk, y: 1 for its subset's first chunk, z: the
    // interleaving subset whose pixels it lights, w: the chunk's index
    header: vec4<u32>,
    // xy: uv size of a full face, zw: of a half face
    face_uv: vec4<f32>,
    // x: near plane of the VPL views (far: infinite), y: the frame's
    // random key (an integer below 2²³) for the compensation's SUBSAMPLE
    // offset (shaders/secondary.wgsl),
    // z: angle of one texel, w: how far exact shadow rays start off the
    // receiver
    view: vec4<f32>,
    // imperfect shadow maps: x: map side R, y: u32 per map, z: depth bias
    // (world units, before the receiver's cosine), w: the frame's tag
    ism: vec4<f32>,
    pad: array<vec4<f32>, 4>,
    vpls: array<Vpl, VPL_CHUNK>,
}

@group(1) @binding(0) var<storage, read> gbuf: array<GPixel>;
@group(1) @binding(1) var<uniform> chunk: Chunk;
@group(1) @binding(2) var<storage, read_write> irradiance: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read_write> edges: array<u32>;
@group(1) @binding(4) var<storage, read> split: array<GPixel>;

// One dispatch per chunk over the pixels of its subset: invocation (u, v)
// is pixel (u K + sx, v K + sy), (sx, sy) the subset's place in the K×K
// tile. Every invocation of a dispatch reads the same VPLs.
@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = sh.interleave;
    let s = chunk.header.z;
    let p = id.xy * k + vec2<u32>(s % k, s / k);
    if (p.x >= sh.width || p.y >= sh.height) {
        return;
    }
    let i = p.y * sh.width + p.x;
    let first = chunk.header.y == 1u;
    var px: GPixel;
    if (DEINTERLEAVED) {
        let bw = (sh.width + k - 1u) / k;
        let bh = (sh.height + k - 1u) / k;
        px = split[s * bw * bh + id.y * bw + id.x];
    } else {
        px = gbuf[i];
    }
    var sum = vec3<f32>(0.0);
    var recorded = 0u;
    var overflow = false;
    if (px.position.w != 0.0) {
        let x = px.position.xyz;
        let n = px.normal.xyz;
        let surface = bitcast<u32>(px.normal.w);
        if (EXACT_EDGES && !first) {
            let c = edges[i * sh.edge_slots];
            recorded = min(c, sh.edge_slots - 1u);
            overflow = c >= sh.edge_slots;
        }
        let count = chunk.header.x;
        for (var j = 0u; j < count; j++) {
            let v = chunk.vpls[j];
            let t = vpl_term(v, x, n, surface, SHADOWS, chunk.view.z, chunk.face_uv, chunk.view.x, chunk.ism);
            var vis = t.y;
            if (t.z == RAY) {
                // A VPL without a map.
                vis = ray_visibility(v, x, n, chunk.view.w);
            } else if (EXACT_EDGES && t.z == UNDECIDED) {
                if (recorded < sh.edge_slots - 1u) {
                    // Left to the edges pass, which adds it with the ray's
                    // visibility.
                    edges[i * sh.edge_slots + 1u + recorded] = chunk.header.w * VPL_CHUNK + j;
                    recorded++;
                    vis = 0.0;
                } else {
                    // Out of slots: the edges pass re-gathers this pixel.
                    overflow = true;
                }
            }
            sum += v.power.rgb * (t.x * vis);
        }
    }
    if (!first) {
        sum += irradiance[i].rgb;
    }
    irradiance[i] = vec4<f32>(sum, 1.0);
    if (EXACT_EDGES) {
        // The count, or edge_slots for a pixel that ran out of slots.
        edges[i * sh.edge_slots] = select(recorded, sh.edge_slots, overflow);
    }
    // The edges pass adds the exact rays' corrections; the filter pass
    // (src/render/filter.rs) reconstructs the tile's sum, multiplies by
    // albedo / π, adds the direct light and blends the running mean.
}
