// Exact shadow rays for the (pixel, VPL) pairs the indirect pass left
// undecided (and left out of its sum), their light added to the pixel's
// VPL sum (see src/render/edges.rs).
@group(1) @binding(0) var<storage, read> gbuf: array<GPixel>;
// Binding 1: the VPL slots (shaders/vpl_slots.wgsl).
@group(1) @binding(2) var<storage, read> edges: array<u32>;
@group(1) @binding(3) var<storage, read_write> irradiance: array<vec4<f32>>;
// Per interleaving subset: its first chunk and its VPLs
// (`VplChunks::subsets` in src/render/chunks.rs).
@group(1) @binding(4) var<storage, read> subsets: array<vec2<u32>>;

// The light VPL `v` sends to `x` if nothing is in between (before albedo / π).
fn ray_light(v: Vpl, o: vec3<f32>, g: f32) -> vec3<f32> {
    let hit = occluded(o, v.position.xyz - o);
    return v.power.rgb * (g * (1.0 - f32(hit)));
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let i = id.y * sh.width + id.x;
    let px = gbuf[i];
    if (px.position.w != 0.0) {
        let x = px.position.xyz;
        let n = px.normal.xyz;
        let surface = bitcast<u32>(px.normal.w);
        let l = chunk_lookups();
        // How far rays start off the receiver.
        let o = x + n * l.view.w;
        let c = edges[i * sh.edge_slots];
        let count = min(c, sh.edge_slots - 1u);
        var fix = vec3<f32>(0.0);
        for (var e = 0u; e < count; e++) {
            let v = slot_vpl(edges[i * sh.edge_slots + 1u + e]);
            let t = slot_term(v, x, n, surface, true, l);
            fix += ray_light(v, o, t.x);
        }
        if (c >= sh.edge_slots) {
            // Out of slots: the undecided VPLs past the recorded ones kept
            // the map's answer in the sum; replace it by the ray's. The
            // pixel gathered its subset's VPLs, which lie in consecutive
            // chunks from the subset's first.
            var seen = 0u;
            let range = subsets[pixel_subset(id.xy, sh.interleave)];
            for (var k = 0u; k < range.y; k++) {
                let v = slot_vpl(range.x * CHUNK + k);
                let t = slot_term(v, x, n, surface, true, l);
                if (t.z == UNDECIDED) {
                    seen++;
                    if (seen > count) {
                        fix += ray_light(v, o, t.x) - v.power.rgb * (t.x * t.y);
                    }
                }
            }
        }
        if (count > 0u || c >= sh.edge_slots) {
            irradiance[i] = vec4<f32>(irradiance[i].rgb + fix, 1.0);
        }
    }
}
