// The bias compensation's gather at its secondary points (src/render/
// compensate.rs): each point's VPL sum over its pixel's interleaving
// subset, in one dispatch over the image. The primary gather
// (shaders/indirect.wgsl) runs a dispatch per chunk with the chunk in a
// uniform buffer, which pays where every pixel sums every VPL of its
// subset; here most points are dead (no surface within the clamp's reach,
// or G ≤ g_max there) and the rest sum one VPL in SUBSAMPLE, so on a CPU
// adapter the per-dispatch cost of one dispatch per chunk and step was
// most of the time (measured in docs/renderer.md, Bias compensation). Per
// chunk it sums the VPLs whose index is the chunk's random offset modulo
// SUBSAMPLE and adds that sum times SUBSAMPLE to the chunks before: every
// VPL is equally likely, so the estimate stays unbiased. There is no edges
// pass at these points; an undecided lookup takes its ray here.

// False only for benchmarks of the unshadowed roof.
override SHADOWS: bool = true;
// Where the shadow map is undecided, trace the ray (with exact edges);
// otherwise the map's depth answer stands.
override INLINE_RAYS: bool = true;
// One VPL in SUBSAMPLE of each chunk, weighted SUBSAMPLE
// (`compensate::SUBSAMPLE`).
override SUBSAMPLE: u32 = 4u;

@group(1) @binding(0) var<storage, read> points: array<GPixel>;
// Binding 1: the VPL slots (shaders/vpl_slots.wgsl).
@group(1) @binding(2) var<storage, read_write> received: array<vec4<f32>>;
// Per interleaving subset: its first chunk and its VPLs
// (`VplChunks::subsets` in src/render/chunks.rs).
@group(1) @binding(3) var<storage, read> subsets: array<vec2<u32>>;

// A 32-bit integer hash (PCG's output permutation).
fn secondary_hash(v: u32) -> u32 {
    let s = v * 747796405u + 2891336453u;
    let w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let i = id.y * sh.width + id.x;
    let px = points[i];
    var total = vec3<f32>(0.0);
    if (px.position.w != 0.0) {
        let x = px.position.xyz;
        let n = px.normal.xyz;
        let surface = bitcast<u32>(px.normal.w);
        let l = chunk_lookups();
        let key = u32(l.view.y);
        let range = subsets[pixel_subset(id.xy, sh.interleave)];
        let last = range.x * CHUNK + range.y;
        var c = range.x;
        var begin = c * CHUNK;
        loop {
            if (begin >= last) {
                break;
            }
            let end = min(begin + CHUNK, last);
            let start = secondary_hash(key ^ secondary_hash(c)) % SUBSAMPLE;
            var sum = vec3<f32>(0.0);
            for (var g = begin + start; g < end; g += SUBSAMPLE) {
                let v = slot_vpl(g);
                let t = slot_term(v, x, n, surface, SHADOWS, l);
                var vis = t.y;
                if (t.z == RAY || (INLINE_RAYS && t.z == UNDECIDED)) {
                    vis = ray_visibility(v, x, n, l.view.w);
                }
                sum += v.power.rgb * (t.x * vis);
            }
            sum *= f32(SUBSAMPLE);
            if (c == range.x) {
                total = sum;
            } else {
                total = sum + total;
            }
            c++;
            begin = c * CHUNK;
        }
    }
    received[i] = vec4<f32>(total, 1.0);
}
