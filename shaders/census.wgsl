// The pair census (src/render/census.rs): every (pixel, VPL) pair of the
// last frame's gather, looked up again, counted by how its visibility is
// decided and, where the map is undecided, why. A diagnostic run after the
// frame (`--stats`, `bounce bench`), never part of it.
@group(1) @binding(0) var<storage, read> gbuf: array<GPixel>;
// Binding 1: the VPL slots (shaders/vpl_slots.wgsl).
// The gather's edge slots (its own record, compared with the census's).
@group(1) @binding(2) var<storage, read> edges: array<u32>;
@group(1) @binding(3) var<storage, read> subsets: array<vec2<u32>>;
// Must match `Census::COUNTS` in src/render/census.rs, in this order.
@group(1) @binding(4) var<storage, read_write> counts: array<atomic<u32>, 18>;

fn add(i: u32, n: u32) {
    if (n > 0u) {
        atomicAdd(&counts[i], n);
    }
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let i = id.y * sh.width + id.x;
    let px = gbuf[i];
    if (px.position.w == 0.0) {
        return;
    }
    let x = px.position.xyz;
    let n = px.normal.xyz;
    let surface = bitcast<u32>(px.normal.w);
    let l = chunk_lookups();
    // pairs, ray, map (hemicube), map (ISM), undecided (hemicube),
    // undecided (ISM), coplanar, contact, resolution-limited, ISM edge,
    // ISM pyramid, contact with a texel nearer than the receiver
    var c: array<u32, 12>;
    let range = subsets[pixel_subset(id.xy, sh.interleave)];
    for (var k = 0u; k < range.y; k++) {
        let v = slot_vpl(range.x * CHUNK + k);
        census_cause = 0u;
        let t = slot_term(v, x, n, surface, true, l);
        if (t.x <= 0.0) {
            continue;
        }
        c[0]++;
        let imperfect = v.tiles[2].z > 0.5;
        if (t.z == RAY) {
            c[1]++;
        } else if (t.z != UNDECIDED) {
            c[select(2u, 3u, imperfect)]++;
        } else if (imperfect) {
            c[5]++;
            c[9] += u32((census_cause & CAUSE_ISM_EDGE) != 0u);
            c[10] += u32((census_cause & CAUSE_ISM_PYRAMID) != 0u);
        } else {
            c[4]++;
            let co = (census_cause & CAUSE_COPLANAR) != 0u;
            c[select(7u, 6u, co)]++;
            c[8] += u32((census_cause & CAUSE_NEAR) == 0u);
            c[11] += u32(!co && (census_cause & CAUSE_NEARER) != 0u);
        }
    }
    add(0u, 1u);
    for (var j = 0u; j < 11u; j++) {
        add(1u + j, c[j]);
    }
    add(17u, c[11]);
    // The undecided pairs the slots hold, those past them, and the pixels
    // that ran out: by the census, then as the gather recorded them.
    let undecided = c[4] + c[5];
    let room = sh.edge_slots - 1u;
    add(12u, min(undecided, room));
    add(13u, undecided - min(undecided, room));
    add(14u, u32(undecided > room));
    let e = edges[i * sh.edge_slots];
    add(15u, min(e, room));
    add(16u, u32(e >= sh.edge_slots));
}
